"""Benchmark: Algorithm 1 at the prototype's resolution vs a generic QP modelling layer.

Scene: the Fig. 13 step edge with logos on the prototype (D = 35 mm, S_M ≈ 0.02,
Ω_M = 0.04), front grid 192x108 (one node per 80 um dot) and 384x216, back
layer 1920x1080. The step's flank is steeper than the angular range, so its
facets are invisible and impose no Eq. (18) constraint; the front QP is solved
with hard constraints when they are feasible (else the documented fallback,
softened Eq. 18), and every solver here solves that same problem.

Prints, for each size: the full design time (problem + fast front QP + back
layer) and its parts; the same QP stated in cvxpy the way a user would first
write it (solved with OSQP, high accuracy) and the exact PIQP reference; the
ratio of times, objective values and their relative difference, the largest
constraint violation, and peak memory (tracemalloc: Python and numpy
allocations; plus the process's peak RSS). The cvxpy problem is stated at
192x108 only (at 384x216 it was not measured: its canonicalisation alone
takes minutes here).

The machine is a shared 2-core box; timings vary with the other load on it.
Run: ``python benchmarks/bench_global.py [--no-cvxpy] [--big]``.
"""

from __future__ import annotations

import argparse
import os
import resource
import time
import tracemalloc

import numpy as np

from passive3d.design import global_qp as q
from passive3d.design.backlayer import design_back_layer
from passive3d.geometry import prototype
from passive3d.scene.synthetic import prototype_step_logos


def cvxpy_problem(problem: q.FrontProblem, soft: bool):
    """The front QP written directly in cvxpy (hard Eq. 18 boxes, or the softened penalty)."""
    import cvxpy as cp

    ny, nx = problem.shape
    dy, dx = problem.grid.pitch
    W, P = problem.weight, problem.power
    z = cp.Variable((ny, nx))
    zxx = (z[:, 2:] - 2 * z[:, 1:-1] + z[:, :-2]) / dx ** 2
    zyy = (z[2:, :] - 2 * z[1:-1, :] + z[:-2, :]) / dy ** 2
    zxy = (z[1:, 1:] - z[1:, :-1] - z[:-1, 1:] + z[:-1, :-1]) / (dx * dy)
    wc = 0.25 * (W[1:, 1:] + W[1:, :-1] + W[:-1, 1:] + W[:-1, :-1])
    sx = (z[:, 1:] - z[:, :-1]) / dx
    sy = (z[1:, :] - z[:-1, :]) / dy
    gam = q._penalty(problem, None)
    big = 1e3
    lox, hix = np.clip(problem.back_lo_x, -big, big), np.clip(problem.back_hi_x, -big, big)
    loy, hiy = np.clip(problem.back_lo_y, -big, big), np.clip(problem.back_hi_y, -big, big)
    wbar = float(W.mean())
    cost = (0.5 * cp.sum(cp.multiply(W[:, 1:-1], cp.square(zxx + P[:, 1:-1])))
            + 0.5 * cp.sum(cp.multiply(W[1:-1, :], cp.square(zyy + P[1:-1, :])))
            + cp.sum(cp.multiply(wc, cp.square(zxy))))
    S = problem.slope_bound
    cons = [cp.abs(sx) <= S, cp.abs(sy) <= S, cp.sum(z) == 0]
    if soft:
        cost = cost + 0.5 * gam * (cp.sum_squares(cp.pos(sx - hix)) + cp.sum_squares(cp.pos(lox - sx))
                                   + cp.sum_squares(cp.pos(sy - hiy)) + cp.sum_squares(cp.pos(loy - sy)))
    else:
        cons += [sx >= lox, sx <= hix, sy >= loy, sy <= hiy]
    # scale the cost like the reference (the objective is ~1e12 in SI units)
    return cp.Problem(cp.Minimize(cost / wbar), cons), z, wbar


def run(shape, scene, geo, with_cvxpy: bool, repeats: int = 3):
    print(f"\n== front grid {shape[1]}x{shape[0]}, back layer {geo.slm_shape[1]}x{geo.slm_shape[0]}")
    grid = q.front_grid_for(geo, scene, shape)
    # compile the kernels once (cached on disk afterwards), outside the timing
    warm_prob = q.build_problem(scene, geo, grid)
    warm_sol = q.solve(warm_prob, max_iter=20)
    design_back_layer(scene, geo, warm_sol.height, warm_sol.grid)
    # fast path, best of `repeats` (cold start each time)
    best = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        prob = q.build_problem(scene, geo, grid)
        t1 = time.perf_counter()
        sol = q.solve(prob)
        t2 = time.perf_counter()
        back = design_back_layer(scene, geo, sol.height, sol.grid)
        t3 = time.perf_counter()
        times = (t1 - t0, t2 - t1, t3 - t2, t3 - t0)
        if best is None or times[3] < best[0][3]:
            best = (times, sol, back)
    (tp, tq, tb, tt), sol, back = best
    print(f"full design        {tt:7.3f} s  (problem {tp:.3f}, front QP {tq:.3f} [{sol.iterations} it], "
          f"back layer {tb:.3f})")
    t0 = time.perf_counter()
    warm = q.solve(prob, soft=True, warm=sol)
    print(f"front QP warm      {time.perf_counter() - t0:7.3f} s  [{warm.iterations} it] (same frame again)")
    tracemalloc.start()
    q.solve(prob)
    design_back_layer(scene, geo, sol.height, sol.grid)
    peak_fast = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    print(f"peak memory fast   {peak_fast / 2**20:7.1f} MiB")
    print(f"fast objective     {sol.objective:.10e}  soft={sol.soft}  max violation "
          f"{max(sol.front_violation, 0.0 if sol.soft else sol.back_violation):.2e}")
    tracemalloc.start()
    t0 = time.perf_counter()
    ref = q.solve_piqp(prob, soft=sol.soft)
    t_piqp = time.perf_counter() - t0
    peak_piqp = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    rel = abs(sol.objective - ref.objective) / abs(ref.objective)
    print(f"PIQP (exact)       {t_piqp:7.3f} s  objective {ref.objective:.10e}  rel diff {rel:.2e}  "
          f"Eq.13 excess {ref.front_violation:.2e}  peak {peak_piqp / 2**20:.1f} MiB  "
          f"ratio PIQP/fast-QP {t_piqp / tq:.1f}x")
    if with_cvxpy:
        import cvxpy as cp

        # timed without tracemalloc (it slows cvxpy's Python canonicalisation
        # several-fold); its memory is the growth of the process's peak RSS
        rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        t0 = time.perf_counter()
        cpp, z, wbar = cvxpy_problem(prob, sol.soft)
        cpp.solve(solver=cp.OSQP, eps_abs=1e-7, eps_rel=1e-7, max_iter=200000)
        t_cv = time.perf_counter() - t0
        peak_cv = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0) * 1024
        zc = np.asarray(z.value) - np.mean(z.value)
        obj_cv = q.objective(prob, zc, soft=sol.soft)
        fv_, bv_, _, _ = q._violations(prob, zc)
        fv = max(fv_, 0.0 if sol.soft else bv_)
        rel_cv = abs(sol.objective - obj_cv) / abs(obj_cv)
        print(f"cvxpy + OSQP       {t_cv:7.3f} s  objective {obj_cv:.10e}  rel diff {rel_cv:.2e}  "
              f"max violation {fv:.2e}  peak RSS growth {peak_cv / 2**20:.1f} MiB  status {cpp.status}")
        print(f"ratio cvxpy / fast front QP {t_cv / tq:6.1f}x   cvxpy / full fast design {t_cv / tt:6.1f}x")
    print(f"peak RSS of the process so far {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")
    print(f"back layer: nonintegrable residual rms {back.residual_rms:.3e}, max {back.residual_max:.3e}; "
          f"slope max {back.slope_max:.4f} vs S_M {geo.slope_bound:.4f}, "
          f"{100 * back.slope_excess_fraction:.2f}% of active cells over")
    print("front report:", sol.report())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--no-cvxpy", action="store_true")
    ap.add_argument("--big", action="store_true", help="also run the 384x216 front grid")
    args = ap.parse_args()
    print("machine: shared 2-core box (other engineers' jobs running; load average "
          f"{os.getloadavg()[0]:.1f}); best of 3 for the fast path")
    geo = prototype()
    scene = prototype_step_logos()
    run((108, 192), scene, geo, not args.no_cvxpy)
    if args.big:
        run((216, 384), scene, geo, False, repeats=1)


if __name__ == "__main__":
    main()
