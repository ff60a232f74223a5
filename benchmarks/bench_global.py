"""Benchmark: Algorithm 1 at the prototype's resolution vs a generic QP modelling layer.

Scene: the Fig. 13 step edge with logos on the prototype (D = 35 mm, S_M ≈ 0.02,
Ω_M = 0.04), front grid 192x108 (one node per 80 um dot) and 384x216, back
layer 1920x1080. The step's flank is steeper than the angular range, so its
facets are invisible and impose no Eq. (18) constraint; the front QP is solved
with hard constraints when they are feasible (else the documented fallback,
softened Eq. 18), and every solver here solves that same problem.

Prints, for each size: the full design time (problem + fast front QP with its
coarse-to-fine ladder + back layer) and its parts against the issue's aim
(1 s at 192x108, 3 s at 384x216) with the headroom; the same design with the
previous defaults (plain start from zero, σ 0.3, relaxation 1.6) measured in
the same run, and the ratio; a warm restart; peak memory (tracemalloc: Python
and numpy allocations; plus the process's peak RSS); the exact PIQP reference
(objective, relative difference, constraint excess); and at 192x108 the same
QP stated in cvxpy the way a user would first write it (OSQP at eps 1e-5 with
polishing, or Clarabel): time, ratio, objective, largest violation, memory.
At 384x216 PIQP takes minutes and runs only with ``--reference-big``.

The machine is a shared 2-core box; timings vary with the other load on it
(the load average is printed with each size). Fast-path times are the best
of ``--repeats``.
Run: ``python benchmarks/bench_global.py [--cvxpy osqp,clarabel|none] [--cvxpy-shape 54x96]
[--big] [--reference-big] [--repeats 3]``.
"""

from __future__ import annotations

import argparse
import os
import resource
import time
import tracemalloc

import numpy as np

from passive3d.design import qp as q
from passive3d.design.algorithm1 import algorithm1
from passive3d.geometry import prototype
from passive3d.io import atomic_write_set, check_output, figure_bytes
from passive3d.scene.synthetic import prototype_step_logos

#: The issue's speed aims (s) per front grid (rows, cols).
AIMS = {(108, 192): 1.0, (216, 384): 3.0}
#: The previous defaults, kept as the in-run baseline: plain start from zero
#: and the earlier ADMM parameters.
BASELINE = {"coarse_to_fine": False, "sigma": 0.3, "relaxation": 1.6}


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
    gam = q.penalty_weight(problem, None) / wbar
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


def best_of(fn, repeats: int):
    """``(seconds, result)`` of the fastest of ``repeats`` calls."""
    best = None
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        out = fn()
        t = time.perf_counter() - t0
        if best is None or t < best[0]:
            best = (t, out)
    return best


def _load() -> str:
    return "load average " + ", ".join(f"{v:.2f}" for v in os.getloadavg())


def run(shape, scene, geo, cvxpy_solvers, repeats: int = 3, reference: bool = True,
        baseline_repeats: int | None = None):
    print(f"\n== front grid {shape[1]}x{shape[0]}, back layer {geo.slm_shape[1]}x{geo.slm_shape[0]} "
          f"({_load()})")
    # compile the kernels once (cached on disk afterwards), outside the timing
    algorithm1(scene, geo, front_shape=shape, max_iter=20)
    algorithm1(scene, geo, front_shape=shape, max_iter=20, **BASELINE)
    t_new, d = best_of(lambda: algorithm1(scene, geo, front_shape=shape), repeats)
    tm, rep = d.provenance["timings_s"], d.params["front"]
    levels = d.params.get("front_levels") or []
    ladder = " + ".join(f"{lv['shape'][1]}x{lv['shape'][0]}:{lv['iterations']}" for lv in levels)
    aim = AIMS.get(tuple(shape))
    verdict = (f"aim {aim:.0f} s {'met' if t_new <= aim else 'NOT met'}, headroom "
               f"{100 * (1 - t_new / aim):.0f} %" if aim else "")
    print(f"full design        {t_new:7.3f} s  (problem {tm['problem_s']:.3f}, front QP "
          f"{tm['front_qp_s']:.3f} [coarse-to-fine, iterations {ladder}], back layer "
          f"{tm['back_layer_s']:.3f})  {verdict}")
    t_base, db = best_of(lambda: algorithm1(scene, geo, front_shape=shape, **BASELINE),
                         baseline_repeats or repeats)
    tb = db.provenance["timings_s"]
    print(f"baseline           {t_base:7.3f} s  (previous defaults: start from zero, σ 0.3, "
          f"relaxation 1.6; front QP {tb['front_qp_s']:.3f} [{db.params['front']['iterations']} it], "
          f"back layer {tb['back_layer_s']:.3f})  ratio baseline / new {t_base / t_new:.2f}x, "
          f"front QP {tb['front_qp_s'] / tm['front_qp_s']:.2f}x")
    print(f"                   ({_load()})")
    prob = q.build_problem(scene, geo, d.front.grid)
    sol, _ = q.solve_coarse_to_fine(scene, geo, prob)
    t0 = time.perf_counter()
    warm = q.solve(prob, warm=sol)
    print(f"front QP warm      {time.perf_counter() - t0:7.3f} s  [{warm.iterations} it] (same frame again)")
    tracemalloc.start()
    algorithm1(scene, geo, front_shape=shape)
    peak_fast = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    print(f"peak memory fast   {peak_fast / 2**20:7.1f} MiB (full design)")
    viol = max(rep["front_slope_excess_eq13"],
               0.0 if rep["fallback_softened_eq18"] else rep["back_slope_excess_eq18"])
    print(f"fast objective     {rep['objective']:.10e}  soft={rep['fallback_softened_eq18']}  "
          f"max violation {viol:.2e}")
    t_fast_qp = tm["front_qp_s"]
    if reference:
        tracemalloc.start()
        t0 = time.perf_counter()
        ref = q.solve_piqp(prob, soft=sol.soft)
        t_piqp = time.perf_counter() - t0
        peak_piqp = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        rel = abs(rep["objective"] - ref.objective) / abs(ref.objective)
        rel_b = abs(db.params["front"]["objective"] - ref.objective) / abs(ref.objective)
        print(f"PIQP (exact)       {t_piqp:7.3f} s  objective {ref.objective:.10e}  rel diff {rel:.2e} "
              f"(baseline {rel_b:.2e})  Eq.13 excess {ref.front_violation:.2e}  peak "
              f"{peak_piqp / 2**20:.1f} MiB  ratio PIQP / fast QP {t_piqp / t_fast_qp:.1f}x")
    for solver in cvxpy_solvers:
        t_cv, zc, status, peak_cv = solve_cvxpy(prob, sol.soft, solver)
        if zc is None:
            print(f"cvxpy + {solver:8s}   {t_cv:7.3f} s  {status}")
            continue
        obj_cv = q.objective(prob, zc, soft=sol.soft)
        fv_, bv_, _, _ = q.violations(prob, zc)
        fv = max(fv_, 0.0 if sol.soft else bv_)
        rel_cv = abs(rep["objective"] - obj_cv) / abs(obj_cv)
        print(f"cvxpy + {solver:8s}   {t_cv:7.3f} s  objective {obj_cv:.10e}  rel diff {rel_cv:.2e}  "
              f"max violation {fv:.2e}  peak RSS growth {peak_cv / 2**20:.1f} MiB  status {status}")
        print(f"ratio cvxpy+{solver} / fast front QP {t_cv / t_fast_qp:6.1f}x   / full fast design "
              f"{t_cv / t_new:6.1f}x")
    print(f"peak RSS of the process so far {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")
    back = d.params["back"]
    print(f"back layer: nonintegrable residual rms {back['nonintegrable_residual_rms']:.3e}, max "
          f"{back['nonintegrable_residual_max']:.3e}; slope max {back['back_slope_max']:.4f} vs S_M "
          f"{geo.slope_bound:.4f}, {100 * back['back_slope_excess_fraction']:.2f}% of active cells over, "
          f"{back['slope_bound_passes']} bound passes")
    print("front report:", rep)
    print(f"({_load()})")


EVAL_SCENES = ("synthetic-step", "synthetic-relief", "synthetic-tilt", "synthetic-character", "step-edge-logos",
               "step-edge-mirror")


def evaluate(outdir: str | None, scenes=EVAL_SCENES) -> None:
    """Disparity (traced, ±Ω_M) and image errors (renderer, hit-plane estimator) of Algorithm 1
    vs the refinement on the gallery's depth scenes; figures into ``outdir``, written as one file
    set once every scene is done (:func:`passive3d.io.atomic_write_set`)."""
    from passive3d.design.algorithm1 import algorithm1
    from passive3d.design.refine import refined, view_disparity
    from passive3d.scene.gallery import load
    from passive3d.viz import global_figures as gf

    print("\n== evaluation: disparity between views ±Ω_M (traced through the front layer; "
          "target 2 z Ω exactly) and image error over views x lights in {-Ω/2, 0, Ω/2}^2 "
          "(renderer, converged hit-plane estimator, paraxial; lit pairs only, stray = display "
          "mean on dark pairs / brightest target mean)")
    print("   (relL1 4deg: the same pairs under a 4 deg light, which averages over the lobe edges "
          "that 4 of the 9 pairs sit on)")
    print(f"{'scene':18s} {'method':10s} {'design s':>8s} {'disp ratio':>10s} {'depth gain':>10s} "
          f"{'relL1 mean':>10s} {'relL1 max':>9s} {'PSNR dB':>8s} {'lit':>4s} {'stray max':>9s} "
          f"{'relL1 4deg':>10s} {'max 4deg':>8s}")
    files: dict[str, bytes] = {}
    for name in scenes:
        scene, geo = load(name)
        D, Om = geo.layer_distance, geo.angular_range
        designs = {"algorithm1": algorithm1(scene, geo), "refined": refined(scene, geo)}
        disp, pairs = {}, {}
        for key, d in designs.items():
            r = view_disparity(d.front.height, d.front.grid, scene, D, Om)
            err = gf.image_errors(d)
            wide = gf.image_errors(d, light_size=gf.EXTENDED_LIGHT)
            disp[key] = r
            print(f"{name:18s} {key:10s} {d.provenance['design_seconds']:8.2f} {r.ratio:10.3f} "
                  f"{r.gain:10.3f} {err['rel_l1_mean']:10.3f} {err['rel_l1_max']:9.3f} "
                  f"{err['psnr_mean_db']:8.1f} {len(err['pairs']):4d} {err['stray_max']:9.3f} "
                  f"{wide['rel_l1_mean']:10.3f} {wide['rel_l1_max']:8.3f}", flush=True)
        print(f"{name:18s} {'target':10s} {'':8s} {1.0:10.3f} {1.0:10.3f}   (2 z Ω / Δd: "
              f"{2 * r.depth.min() * Om / scene.dot_size:.1f}-{2 * r.depth.max() * Om / scene.dot_size:.1f} dots)")
        if outdir:
            first = next(iter(designs.values()))
            pairs["target"] = gf.view_pair(first, "target")
            for key, d in designs.items():
                pairs[key] = gf.view_pair(d, "display")
            fig, ax = gf.plot_views(pairs, first)
            files[f"global-{name}-views.png"] = figure_bytes(fig, dpi=80)
            fig, ax = gf.plot_disparity(disp, scene.dot_size)
            ax.set_title(f"{name}: disparity between views ±Ω_M", fontsize=9)
            files[f"global-{name}-disparity.png"] = figure_bytes(fig, dpi=90)
    if outdir:
        atomic_write_set(outdir, files)
        print(f"wrote {len(files)} figures to {outdir} (one set)")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--eval", metavar="OUTDIR", nargs="?", const="", default=None,
                    help="run the Algorithm 1 vs refined evaluation instead (figures into OUTDIR)")
    ap.add_argument("--cvxpy", default="osqp", help="comma list of cvxpy solvers (osqp, clarabel) or 'none'")
    ap.add_argument("--cvxpy-shape", default="108x192", help="front grid (rows x cols) of the cvxpy comparison")
    ap.add_argument("--big", action="store_true", help="also run the 384x216 front grid")
    ap.add_argument("--reference-big", action="store_true",
                    help="also solve the 384x216 QP with PIQP (minutes)")
    ap.add_argument("--repeats", type=int, default=3, help="fast-path timings: best of this many")
    args = ap.parse_args()
    if args.eval is not None:
        if args.eval:
            check_output(args.eval, kind="folder")
        print(f"machine: shared 2-core box ({_load()})")
        evaluate(args.eval or None)
        return
    print(f"machine: shared 2-core box, other engineers' jobs running ({_load()}); "
          f"fast-path times are the best of {args.repeats}")
    geo = prototype()
    scene = prototype_step_logos()
    solvers = [] if args.cvxpy == "none" else [s.strip() for s in args.cvxpy.split(",")]
    cshape = tuple(int(v) for v in args.cvxpy_shape.split("x"))
    run((108, 192), scene, geo, solvers if cshape == (108, 192) else [], repeats=args.repeats)
    if cshape != (108, 192):
        run(cshape, scene, geo, solvers, repeats=args.repeats)
    if args.big:
        run((216, 384), scene, geo, [], repeats=args.repeats, reference=args.reference_big,
            baseline_repeats=1)


if __name__ == "__main__":
    main()
