"""The paper's figures as experiments: pure computations returning frozen dataclasses of numbers and images.

Each figure of the paper is an experiment here (no matplotlib) and a
presenter in :mod:`passive3d.viz.presenters` (the figure and its caption,
written from the experiment's numbers). ``passive3d report`` and ``passive3d
figure`` call the same experiments. Every image is rendered by
:func:`passive3d.experiments.rendering.render`, the one place that picks an
estimator.

Modules: :mod:`.context` (settings, design and hit-table caches),
:mod:`.rendering` (the estimator adapter), :mod:`.claims` (Fig. 3, Claim 2,
Fig. 5), :mod:`.lightfields` (Figs. 6, 16), :mod:`.parallax` (Figs. 9, 12's
parallax, 14), :mod:`.lighting` (Figs. 10-13, 15), :mod:`.wave` (Fig. 17).
"""

from .context import ESTIMATORS, PROFILES, Context, Profile, design_of
from .rendering import WIDE_LOBE_SLOPE, render

__all__ = ["ESTIMATORS", "PROFILES", "WIDE_LOBE_SLOPE", "Context", "Profile", "design_of", "render"]
