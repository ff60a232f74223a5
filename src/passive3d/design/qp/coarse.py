"""Coarse-to-fine start of the front-layer QP's fast path.

The QP is built for the same scene on a ladder of grids with half the nodes
per axis each (:func:`coarse_to_fine_shapes`); each level is solved by ADMM
started from the level below, interpolated (:func:`upsampled_start`). The
coarse levels fix the smooth, long-wavelength part of the lens, which a
DCT-ADMM started from zero spends most of its iterations on.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ...geometry import DisplayGeometry
from ...grid import Grid, bilinear
from ...scene import Scene
from .admm import ADMM_TOLERANCE
from .problem import FrontProblem, SceneFacets, build_problem, front_grid_for, scene_facets
from .solution import FrontSolution
from .solve import solve

#: Coarse-to-fine start: the coarsest level keeps at least this many nodes on
#: its shorter side (measured on the prototype step with logos: 3 levels at
#: 192x108 take 220 fine iterations instead of 290 from zero, and land 5x
#: closer to the exact objective).
COARSEST_SIDE = 24
#: The coarse levels only provide a start: they stop at this multiple of the
#: tolerance (measured: the fine level's iterations and final objective do not
#: change from 1x to 10x, the coarse levels take 10-20 fewer iterations).
COARSE_TOLERANCE_FACTOR = 10.0


def upsampled_start(coarse: FrontSolution, grid: Grid) -> FrontSolution:
    """A warm start on ``grid`` from a solution on a coarser grid (heights only).

    The heights are interpolated bilinearly; the ADMM state is not carried.
    (Interpolating the coarse splitting variables and scaled duals as well
    was tried: the interpolated duals violate the fine grid's stationarity
    ``K'y = 0``, and the fine ADMM then took 4110 iterations instead of 220
    on the prototype step with logos.)

    Parameters
    ----------
    coarse : FrontSolution
        Solution on a coarser grid.
    grid : Grid
        The finer grid.

    Returns
    -------
    FrontSolution
        Heights on ``grid`` (m, mean zero), without ADMM state or report.
    """
    X, Y = grid.mesh()
    z = bilinear(coarse.height, coarse.grid, X, Y)
    return FrontSolution(z - z.mean(), grid, math.nan, coarse.solver, 0, 0.0, coarse.soft, math.nan,
                         math.nan, np.zeros((grid.shape[0], grid.shape[1] - 1)),
                         np.zeros((grid.shape[0] - 1, grid.shape[1])), False, None)


def coarse_to_fine_shapes(shape: tuple[int, int], coarsest: int = COARSEST_SIDE
                          ) -> list[tuple[int, int]]:
    """The grid ladder of :func:`solve_coarse_to_fine`, coarsest first, ``shape`` last.

    Halves the node count per axis while the shorter side stays at least
    ``coarsest`` nodes (192x108 -> 48x27, 96x54, 192x108).

    Parameters
    ----------
    shape : (ny, nx)
        The finest grid.
    coarsest : int
        Smallest shorter side of a level (at least 3 is used).

    Returns
    -------
    list of (ny, nx)
        The level shapes, coarsest first.
    """
    out = [(int(shape[0]), int(shape[1]))]
    while min(out[-1]) // 2 >= max(int(coarsest), 3):
        out.append((out[-1][0] // 2, out[-1][1] // 2))
    return out[::-1]


def solve_coarse_to_fine(scene: Scene, geometry: DisplayGeometry, problem: FrontProblem,
                         soft: bool | None = None, coarsest: int = COARSEST_SIDE,
                         facets: SceneFacets | None = None,
                         **options) -> tuple[FrontSolution, list[dict]]:
    """Solve ``problem`` by the fast path, started from a ladder of coarser grids.

    Each level's QP is built for the same scene on a grid of half the nodes
    per axis (:func:`coarse_to_fine_shapes`), solved warm-started from the
    level below (:func:`upsampled_start`), and the finest level is
    ``problem`` itself, solved to the full tolerance: the result is the
    solution of ``problem`` whatever the start. With ``warm`` in ``options``
    (a previous frame on this grid) the ladder is skipped.

    Parameters
    ----------
    scene : Scene
        Target the problem was built for.
    geometry : DisplayGeometry
        Display the problem was built for.
    problem : FrontProblem
        The finest level.
    soft : bool or None
        Mode of :func:`~passive3d.design.qp.solve.solve` at every level.
    coarsest : int
        Smallest shorter side of a level (:func:`coarse_to_fine_shapes`).
    facets : SceneFacets, optional
        :func:`scene_facets` of the scene, shared by the levels' problems.
    **options
        Passed to :func:`~passive3d.design.qp.admm.solve_admm` (``warm``: skip the
        ladder; ``tol``: the finest level's, the coarse levels stop at
        :data:`COARSE_TOLERANCE_FACTOR` times it).

    Returns
    -------
    solution : FrontSolution
        The solution of ``problem``.
    levels : list of dict
        Per level: ``shape``, ``iterations``, ``seconds``, ``soft``.
    """
    options = dict(options)
    warm = options.pop("warm", None)
    # a given warm start (e.g. the previous frame) is better than any ladder
    shapes = [problem.shape] if warm is not None else coarse_to_fine_shapes(problem.shape, coarsest)
    grids = [front_grid_for(geometry, scene, shape) for shape in shapes[:-1]] + [problem.grid]
    if len(grids) > 1 and facets is None:
        facets = scene_facets(scene, geometry.angular_range)
    levels: list[dict] = []
    coarse_options = dict(options)
    coarse_options["tol"] = COARSE_TOLERANCE_FACTOR * options.get("tol", ADMM_TOLERANCE)
    coarse_options["polish"] = False  # a start needs no polish
    for k, grid in enumerate(grids[:-1]):
        t0 = time.perf_counter()
        sol = solve(build_problem(scene, geometry, grid, facets=facets), solver="admm", soft=soft,
                    warm=warm, **coarse_options)
        levels.append({"shape": list(grid.shape), "iterations": sol.iterations,
                       "seconds": time.perf_counter() - t0, "soft": sol.soft})
        # the next level starts from these heights, interpolated
        warm = upsampled_start(sol, grids[k + 1])
    sol = solve(problem, solver="admm", soft=soft, warm=warm, **options)
    levels.append({"shape": list(problem.shape), "iterations": sol.iterations,
                   "seconds": sol.seconds, "soft": sol.soft})
    return sol, levels

