"""Benchmark: Algorithm 1 at the prototype's resolution vs a generic QP modelling layer.

Scene: the Fig. 13 step edge with logos on the prototype (D = 35 mm, S_M ≈ 0.02,
Ω_M = 0.04), front grid 192x108 (one node per 80 um dot) and 384x216, back
layer 1920x1080. The step's flank is steeper than the angular range, so its
facets are invisible and impose no Eq. (18) constraint; the front QP is solved
with hard constraints when they are feasible (else the documented fallback,
softened Eq. 18), and every solver here solves that same problem.

Prints, for each size: the full design time (problem + fast front QP + back
layer) and its parts, also with the coarse-to-fine start; the same QP stated in cvxpy the way a user would first
write it (OSQP at eps 1e-5 with polishing, or Clarabel) and the exact PIQP reference; the
ratio of times, objective values and their relative difference, the largest
constraint violation, and peak memory (tracemalloc: Python and numpy
allocations; plus the process's peak RSS). The cvxpy problem is stated at
``--cvxpy-shape`` (default 192x108); at 384x216 only the fast path runs.

The machine is a shared 2-core box; timings vary with the other load on it.
Run: ``python benchmarks/bench_global.py [--cvxpy osqp,clarabel|none] [--cvxpy-shape 54x96] [--big]``.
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
    """The front QP written directly in cvxpy (hard Eq. 18 boxes, or the softened penalty).

    Written as a user would: heights as one matrix variable, differences by
    slicing, weights by ``multiply``. The one concession to the solver is
    units: heights in multiples of ``Δx Δy`` and the cost divided by the mean
    weight, so the numbers are of order one (in metres the objective is ~1e12
    and OSQP stalls).
    """
    import cvxpy as cp

    ny, nx = problem.shape
    dy, dx = problem.grid.pitch
    W, P = problem.weight, problem.power
    s_z = dx * dy
    u = cp.Variable((ny, nx))
    z = s_z * u
    zxx = (z[:, 2:] - 2 * z[:, 1:-1] + z[:, :-2]) / dx ** 2
    zyy = (z[2:, :] - 2 * z[1:-1, :] + z[:-2, :]) / dy ** 2
    zxy = (z[1:, 1:] - z[1:, :-1] - z[:-1, 1:] + z[:-1, :-1]) / (dx * dy)
    wc = 0.25 * (W[1:, 1:] + W[1:, :-1] + W[:-1, 1:] + W[:-1, :-1])
    sx = (z[:, 1:] - z[:, :-1]) / dx
    sy = (z[1:, :] - z[:-1, :]) / dy
    wbar = float(W.mean())
    gam = q._penalty(problem, None) / wbar
    big = 1e3
    lox, hix = np.clip(problem.back_lo_x, -big, big), np.clip(problem.back_hi_x, -big, big)
    loy, hiy = np.clip(problem.back_lo_y, -big, big), np.clip(problem.back_hi_y, -big, big)
    cost = (0.5 * cp.sum(cp.multiply(W[:, 1:-1] / wbar, cp.square(zxx + P[:, 1:-1])))
            + 0.5 * cp.sum(cp.multiply(W[1:-1, :] / wbar, cp.square(zyy + P[1:-1, :])))
            + cp.sum(cp.multiply(wc / wbar, cp.square(zxy))))
    S = problem.slope_bound
    cons = [cp.abs(sx) <= S, cp.abs(sy) <= S, cp.sum(u) == 0]
    if soft:
        cost = cost + 0.5 * gam * (cp.sum_squares(cp.pos(sx - hix)) + cp.sum_squares(cp.pos(lox - sx))
                                   + cp.sum_squares(cp.pos(sy - hiy)) + cp.sum_squares(cp.pos(loy - sy)))
    else:
        cons += [sx >= lox, sx <= hix, sy >= loy, sy <= hiy]
    return cp.Problem(cp.Minimize(cost), cons), u, s_z


def solve_cvxpy(prob: q.FrontProblem, soft: bool, solver: str):
    """State and solve the cvxpy problem; returns (seconds, heights, status, RSS growth in bytes)."""
    import cvxpy as cp

    # timed without tracemalloc (it slows cvxpy's Python canonicalisation
    # several-fold); its memory is the growth of the process's peak RSS
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    cpp, u, s_z = cvxpy_problem(prob, soft)
    try:
        if solver == "osqp":
            # default-ish accuracy (OSQP's defaults are 1e-3), polishing on
            cpp.solve(solver=cp.OSQP, eps_abs=1e-5, eps_rel=1e-5, max_iter=100000, polish=True)
        else:
            cpp.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as exc:
        return time.perf_counter() - t0, None, f"failed ({exc})", 0
    t = time.perf_counter() - t0
    rss = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0) * 1024
    z = s_z * np.asarray(u.value)
    return t, z - z.mean(), cpp.status, rss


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
    # coarse-to-fine start (half the nodes per axis first), full design, best of `repeats`
    from passive3d.design.algorithm1 import algorithm1

    t_c2f = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        d = algorithm1(scene, geo, front_shape=shape, coarse_to_fine=True)
        t = time.perf_counter() - t0
        t_c2f = t if t_c2f is None or t < t_c2f else t_c2f
    rep = d.params["front"]
    rel_c2f = abs(rep["objective"] - ref.objective) / abs(ref.objective)
    print(f"full design c2f    {t_c2f:7.3f} s  (coarse-to-fine start; fine QP {rep['iterations']} it)  "
          f"objective rel diff to PIQP {rel_c2f:.2e}  Eq.13 excess {rep['front_slope_excess_eq13']:.2e}  "
          f"Eq.18 excess {rep['back_slope_excess_eq18']:.2e}  ratio vs plain {tt / t_c2f:.2f}x")
    for solver in with_cvxpy:
        t_cv, zc, status, peak_cv = solve_cvxpy(prob, sol.soft, solver)
        if zc is None:
            print(f"cvxpy + {solver:8s}   {t_cv:7.3f} s  {status}")
            continue
        obj_cv = q.objective(prob, zc, soft=sol.soft)
        fv_, bv_, _, _ = q._violations(prob, zc)
        fv = max(fv_, 0.0 if sol.soft else bv_)
        rel_cv = abs(sol.objective - obj_cv) / abs(obj_cv)
        print(f"cvxpy + {solver:8s}   {t_cv:7.3f} s  objective {obj_cv:.10e}  rel diff {rel_cv:.2e}  "
              f"max violation {fv:.2e}  peak RSS growth {peak_cv / 2**20:.1f} MiB  status {status}")
        print(f"ratio cvxpy+{solver} / fast front QP {t_cv / tq:6.1f}x   / full fast design {t_cv / tt:6.1f}x")
    print(f"peak RSS of the process so far {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")
    print(f"back layer: nonintegrable residual rms {back.residual_rms:.3e}, max {back.residual_max:.3e}; "
          f"slope max {back.slope_max:.4f} vs S_M {geo.slope_bound:.4f}, "
          f"{100 * back.slope_excess_fraction:.2f}% of active cells over")
    print("front report:", sol.report())


EVAL_SCENES = ("synthetic-step", "synthetic-relief", "synthetic-tilt", "step-edge-logos", "step-edge-mirror")


def evaluate(outdir: str | None, scenes=EVAL_SCENES) -> None:
    """Disparity (traced, ±Ω_M) and image errors (renderer, Sampling(2, 4)) of Algorithm 1
    vs the refinement on the gallery's depth scenes; figures into ``outdir``."""
    import matplotlib.pyplot as plt

    from passive3d.design.algorithm1 import algorithm1
    from passive3d.design.refine import refined, view_disparity
    from passive3d.scene.gallery import load
    from passive3d.viz import global_figures as gf

    print("\n== evaluation: disparity between views ±Ω_M (traced through the front layer; "
          "target 2 z Ω exactly) and image error over views x lights in {-Ω/2, 0, Ω/2}^2 "
          "(renderer, Sampling(2, 4), paraxial)")
    print(f"{'scene':18s} {'method':10s} {'design s':>8s} {'disp ratio':>10s} {'depth gain':>10s} "
          f"{'relL1 mean':>10s} {'relL1 max':>9s} {'PSNR dB':>8s}")
    for name in scenes:
        scene, geo = load(name)
        D, Om = geo.layer_distance, geo.angular_range
        designs = {"algorithm1": algorithm1(scene, geo), "refined": refined(scene, geo)}
        disp, pairs = {}, {}
        for key, d in designs.items():
            r = view_disparity(d.front.height, d.front.grid, scene, D, Om)
            err = gf.image_errors(d)
            disp[key] = r
            print(f"{name:18s} {key:10s} {d.provenance['design_seconds']:8.2f} {r.ratio:10.3f} "
                  f"{r.gain:10.3f} {err['rel_l1_mean']:10.3f} {err['rel_l1_max']:9.3f} "
                  f"{err['psnr_mean_db']:8.1f}")
        print(f"{name:18s} {'target':10s} {'':8s} {1.0:10.3f} {1.0:10.3f}   (2 z Ω / Δd: "
              f"{2 * r.depth.min() * Om / scene.dot_size:.1f}-{2 * r.depth.max() * Om / scene.dot_size:.1f} dots)")
        if outdir:
            first = next(iter(designs.values()))
            pairs["target"] = gf.view_pair(first, "target")
            for key, d in designs.items():
                pairs[key] = gf.view_pair(d, "display")
            fig, ax = gf.plot_views(pairs, first)
            fig.savefig(os.path.join(outdir, f"global-{name}-views.png"), dpi=80)
            plt.close(fig)
            fig, ax = gf.plot_disparity(disp, scene.dot_size)
            ax.set_title(f"{name}: disparity between views ±Ω_M", fontsize=9)
            fig.savefig(os.path.join(outdir, f"global-{name}-disparity.png"), dpi=90)
            plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--eval", metavar="OUTDIR", nargs="?", const="", default=None,
                    help="run the Algorithm 1 vs refined evaluation instead (figures into OUTDIR)")
    ap.add_argument("--cvxpy", default="osqp", help="comma list of cvxpy solvers (osqp, clarabel) or 'none'")
    ap.add_argument("--cvxpy-shape", default="108x192", help="front grid (rows x cols) of the cvxpy comparison")
    ap.add_argument("--big", action="store_true", help="also run the 384x216 front grid (fast path only)")
    args = ap.parse_args()
    if args.eval is not None:
        if args.eval:
            os.makedirs(args.eval, exist_ok=True)
        print(f"machine: shared 2-core box (load average {os.getloadavg()[0]:.1f})")
        evaluate(args.eval or None)
        return
    print("machine: shared 2-core box (other engineers' jobs running; load average "
          f"{os.getloadavg()[0]:.1f}); best of 3 for the fast path")
    geo = prototype()
    scene = prototype_step_logos()
    solvers = [] if args.cvxpy == "none" else [s.strip() for s in args.cvxpy.split(",")]
    cshape = tuple(int(v) for v in args.cvxpy_shape.split("x"))
    run((108, 192), scene, geo, solvers if cshape == (108, 192) else [])
    if cshape != (108, 192):
        run(cshape, scene, geo, solvers)
    if args.big:
        run((216, 384), scene, geo, [], repeats=1)

if __name__ == "__main__":
    main()
