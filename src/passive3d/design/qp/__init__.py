"""The front-layer quadratic program of Algorithm 1 (paper Sec. 4.1), in 2D.

Modules, in import order:

* :mod:`.problem` — :class:`FrontProblem` and its assembly
  (:func:`build_problem`: neighbourhood weights and powers of Eqs. 11-12,
  the Eq. 13 bound and the Eq. 18 intervals from the scene's visible facets);
* :mod:`.operators` — finite-difference operators, data weights, the objective;
* :mod:`.solution` — :class:`FrontSolution` and its constraint report;
* :mod:`.admm_kernels` — compiled passes of the solvers;
* :mod:`.polish` — conjugate-gradient polish of a hard ADMM solution;
* :mod:`.admm` — :func:`solve_admm`, the fast path (DCT-diagonal ADMM);
* :mod:`.reference` — :func:`qp_matrices` and :func:`solve_piqp`, the exact reference;
* :mod:`.solve` — :func:`solve`: solver choice and the infeasibility fallback;
* :mod:`.coarse` — :func:`solve_coarse_to_fine`, the default start of Algorithm 1.

The public names of all of them are importable from this package.
"""

from .admm import (
    ADMM_RELAXATION,
    ADMM_RHO,
    ADMM_SIGMA,
    ADMM_TOLERANCE,
    CHECK_EVERY,
    WARM_STATE_BUDGET,
    WARM_STATE_FAR,
    solve_admm,
)
from .coarse import COARSE_TOLERANCE_FACTOR, COARSEST_SIDE, coarse_to_fine_shapes, solve_coarse_to_fine, upsampled_start
from .operators import SMALL_FFT, SOFT_PENALTY, data_weights, objective, penalty_weight
from .polish import POLISH_ITERATIONS, POLISH_RTOL, polish_unconstrained
from .problem import (
    EMPTY_INTERVAL,
    FLOOR_WEIGHT,
    FrontProblem,
    SceneFacets,
    box_sum,
    build_problem,
    front_grid_for,
    neighbourhood_weights,
    scene_facets,
    target_powers,
    tear_edges,
    tear_sides,
    torn_problem,
)
from .reference import QPMatrices, qp_matrices, solve_piqp
from .solution import FrontSolution, violations
from .solve import FEASIBLE_SLACK, solve, torn_pieces

__all__ = [
    "ADMM_RELAXATION", "ADMM_RHO", "ADMM_SIGMA", "ADMM_TOLERANCE", "CHECK_EVERY",
    "COARSE_TOLERANCE_FACTOR", "COARSEST_SIDE", "EMPTY_INTERVAL", "FEASIBLE_SLACK",
    "FLOOR_WEIGHT", "POLISH_ITERATIONS", "POLISH_RTOL", "SMALL_FFT", "SOFT_PENALTY", "WARM_STATE_BUDGET",
    "WARM_STATE_FAR",
    "FrontProblem", "FrontSolution", "QPMatrices", "SceneFacets",
    "box_sum", "build_problem", "coarse_to_fine_shapes", "data_weights", "front_grid_for",
    "neighbourhood_weights", "objective", "penalty_weight", "polish_unconstrained",
    "qp_matrices", "scene_facets", "solve", "solve_admm", "solve_coarse_to_fine", "solve_piqp",
    "target_powers", "tear_edges", "tear_sides", "torn_pieces", "torn_problem", "upsampled_start", "violations",
]
