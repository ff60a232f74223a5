"""Comparisons of a display image with its target that the experiments report."""

from __future__ import annotations

import numpy as np

from ..metrics import rel_l1
from ..render import Image


def rel_l1_or_none(display, target) -> float | None:
    """Relative L1 of ``display`` to ``target`` (Images or arrays); None where the target is dark.

    Parameters
    ----------
    display, target : Image or ndarray
        Same shape.

    Returns
    -------
    float or None
    """
    t = getattr(target, "values", target)
    return rel_l1(display, target) if float(np.abs(t).sum()) > 0 else None


def mean_ratio(display: Image, target: Image) -> float | None:
    """Mean brightness of ``display`` over ``target``'s; None where the target is dark.

    Parameters
    ----------
    display, target : Image

    Returns
    -------
    float or None
    """
    return float(display.values.mean()) / float(target.values.mean()) if target.values.mean() > 0 else None
