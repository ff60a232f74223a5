"""Algorithm 1 of the paper (Sec. 4): the global design for scenes with real depth.

1. Front layer: the QP of :mod:`passive3d.design.qp` (Eqs. 11-13, 16, 18).
2. Mapping f by tracing through the front layer (Sec. 4.2).
3. Back layer by Eq. (15)/(17), integrated, bumps carried through f
   (:mod:`passive3d.design.backlayer`).

:func:`algorithm1` is the paper's method; :func:`assemble_design` adds the back
layer to a solved front layer and packs both into a :class:`Design`.
"""

from __future__ import annotations

import time

from ..geometry import DisplayGeometry
from ..grid import Cuts, Grid
from ..scene import Scene
from .backlayer import BackLayerCache, design_back_layer
from .core import Design, Layer
from .feasibility import front_window
from .qp import (
    COARSEST_SIDE,
    FrontProblem,
    FrontSolution,
    SceneFacets,
    build_problem,
    front_grid_for,
    scene_facets,
    solve,
    solve_coarse_to_fine,
)


def front_problem(scene: Scene, geometry: DisplayGeometry, front_shape: tuple[int, int] | None,
                  timings: dict) -> tuple[FrontProblem, SceneFacets]:
    """The front-layer QP of ``scene`` on its front grid, with the scene's visible facets.

    Parameters
    ----------
    scene : Scene
        The target.
    geometry : DisplayGeometry
        The display designed for.
    front_shape : (ny, nx) or None
        Front-layer grid; None: one node per dot over the whole layer.
    timings : dict
        Gets ``"problem_s"``, the seconds the assembly took.

    Returns
    -------
    problem : FrontProblem
        The assembled QP.
    facets : SceneFacets
        The visible facet ranges it was built from (reused by the coarse levels).
    """
    t0 = time.perf_counter()
    grid = front_grid_for(geometry, scene, front_shape)
    facets = scene_facets(scene, geometry.angular_range)
    problem = build_problem(scene, geometry, grid, facets=facets)
    timings["problem_s"] = time.perf_counter() - t0
    return problem, facets


def assemble_design(scene: Scene, geometry: DisplayGeometry, sol: FrontSolution,
                    back_grid: Grid | None, method: str, timings: dict,
                    extra: dict | None = None, workers: int | None = None,
                    back_cache: BackLayerCache | None = None, cuts: Cuts | None = None,
                    snap_kinks: bool = False) -> Design:
    """Design the back layer for a solved front layer and pack both layers into a :class:`Design`.

    Parameters
    ----------
    scene : Scene
        Target the front layer was solved for.
    geometry : DisplayGeometry
        Display.
    sol : FrontSolution
        Solved front layer (heights in m on its grid).
    back_grid : Grid, optional
        Back-layer grid; None for the SLM grid.
    method : str
        Method name recorded in the design.
    timings : dict
        Stage times (s) so far; ``back_layer_s`` is added (in place).
    extra : dict, optional
        More entries for ``params``.
    workers : int, optional
        Threads for the back layer's DCTs.
    back_cache : BackLayerCache, optional
        The previous frame's back layer (a sequence; updated in place): the back
        layer is kept or refined from it where the frame allows
        (:class:`~passive3d.design.backlayer.BackLayerCache`);
        ``params["back"]["incremental"]`` then says how.
    cuts : (cut_x, cut_y), optional
        A torn front layer's cut edges (:attr:`passive3d.design.core.Layer.cuts`):
        kept on the front layer, read one-sided by the back layer's mapping.
    snap_kinks : bool
        The back layer's folded bumps with their kinks on cell edges
        (:func:`~passive3d.design.backlayer.design_back_layer`; an option).

    Returns
    -------
    Design
        Both layers; ``params`` holds the front grid, the front and back
        reports and ``extra``; ``provenance`` the stage times and their sum.
    """
    t0 = time.perf_counter()
    back = design_back_layer(scene, geometry, sol.height, sol.grid, back_grid, workers=workers,
                             cache=back_cache, cuts=cuts, snap_kinks=snap_kinks)
    timings["back_layer_s"] = time.perf_counter() - t0
    params = {
        "front_shape": list(sol.grid.shape),
        "front_pitch_m": list(sol.grid.pitch),
        "front": sol.report(),
        "back": back.report() if back_cache is None else {**back.report(), "incremental": dict(back_cache.last)},
        **(extra or {}),
    }
    return Design(
        front=Layer(sol.height, sol.grid, cuts),
        back=Layer(back.height, back.grid),
        geometry=geometry,
        scene=scene,
        method=method,
        params=params,
        active_front=front_window(scene, geometry, sol.grid),
        active_back=back.active,
        provenance={"timings_s": timings, "design_seconds": sum(timings.values())},
        bump_profile=back.bump_profile,
    )


def algorithm1(scene: Scene, geometry: DisplayGeometry, front_shape: tuple[int, int] | None = None,
               solver: str = "admm", soft: bool | None = None, back_grid: Grid | None = None,
               warm: FrontSolution | None = None, workers: int | None = None,
               coarse_to_fine: bool = True, coarsest: int = COARSEST_SIDE,
               snap_kinks: bool = False, **solver_options) -> Design:
    """Design both layers by Algorithm 1.

    Parameters
    ----------
    scene : Scene
    geometry : DisplayGeometry
    front_shape : (ny, nx), optional
        Front-layer grid; default one node per dot over the whole layer.
    solver : {"admm", "piqp"}
        Fast DCT-ADMM path or the exact interior-point reference.
    soft : bool or None
        Force (True) or forbid (False) the infeasibility fallback; ``None``
        uses it only when the hard problem fails (see :func:`passive3d.design.qp.solve`).
    back_grid : Grid, optional
        Default: the SLM grid.
    warm : FrontSolution, optional
        Warm start (e.g. the previous frame of dynamic content); replaces the
        coarse-to-fine start.
    workers : int, optional
        Threads for the FFTs of the front-layer solver and the back layer's
        Poisson integration (default: the solvers' own choice).
    coarse_to_fine : bool
        Fast path only (default on): start from a ladder of coarser grids,
        each half the nodes per axis down to ``coarsest`` nodes on the short
        side (:func:`passive3d.design.qp.solve_coarse_to_fine`); the finest level is
        solved to the full tolerance either way. ``False`` starts from zero.
    coarsest : int
        Shortest side of the coarsest level.
    snap_kinks : bool
        The back layer's folded bumps with their kinks on SLM cell edges
        (:func:`~passive3d.design.backlayer.design_back_layer`; an option).
    **solver_options
        Passed to the front-layer solver, e.g. ``tol``, ``max_iter``, ``rho``,
        ``sigma``, ``relaxation``, ``polish`` of :func:`passive3d.design.qp.solve_admm`
        (the fast path ends with a conjugate-gradient polish where no slope
        constraint binds).

    Returns
    -------
    Design
        ``params["front"]`` and ``params["back"]`` hold the constraint and
        integrability reports (``params["front_levels"]``: shape, iterations
        and seconds per coarse-to-fine level); ``provenance["timings_s"]`` the
        stage times.
    """
    timings: dict = {}
    problem, facets = front_problem(scene, geometry, front_shape, timings)
    t0 = time.perf_counter()
    opts = dict(solver_options)
    levels = None
    if solver == "admm":
        opts.setdefault("workers", workers)
        if coarse_to_fine and warm is None:
            sol, levels = solve_coarse_to_fine(scene, geometry, problem, soft=soft,
                                               coarsest=coarsest, facets=facets, **opts)
        else:
            sol = solve(problem, solver=solver, soft=soft, warm=warm, **opts)
    else:
        sol = solve(problem, solver=solver, soft=soft, **opts)
    timings["front_qp_s"] = time.perf_counter() - t0
    extra = {"front_levels": levels} if levels is not None else None
    return assemble_design(scene, geometry, sol, back_grid, "algorithm1", timings, extra=extra,
                           workers=workers, snap_kinks=bool(snap_kinks))
