"""Figures and evaluation of the global design (Algorithm 1 and its refinement, Fig. 9).

* :func:`view_pair` renders the two extreme views ``v = ±view`` with the light
  mirrored (``l = -v``), so the half-vector stays 0 and only parallax differs
  (as in Fig. 14).
* :func:`image_errors` compares target and display over a small grid of
  lights and views (relative L1 and PSNR).
* :func:`anaglyph` fuses a left/right pair into a red/cyan image (Fig. 9).
* ``plot_*`` functions take and return ``(fig, ax)``.
"""

from __future__ import annotations

import itertools
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .. import metrics  # noqa: E402
from ..design.core import Design  # noqa: E402
from ..design.refine import Disparity  # noqa: E402
from ..render import CollimatedLight, HitCache, OrthographicCamera, Sampling, choose_estimator, image, shade, trace  # noqa: E402
from .render_figures import suptitle  # noqa: E402

#: The extreme views sit just inside ±Ω_M: exactly at the range edge half of a
#: facet lobe is cropped (Fig. 5b) and the images lose half their light.
EDGE_VIEW = 0.95
#: A view/light pair whose target mean is below this fraction of the brightest
#: pair's counts as dark: it enters the stray-light figure, not the relative errors.
DARK_FRACTION = 0.02
#: Sampling of the evaluation renders when the sampled reference is asked for
#: (``sampling=``); by default they use the renderer's choice (``estimator="auto"``).
EVAL_SAMPLING = Sampling(2, 4)
#: Reference sampling where the renderer's policy
#: (:func:`passive3d.render.choose_estimator`) leaves an image to the sampled
#: reference: targets of wide lobes, and displays of wide lobes on Eq. (7)'s
#: parabolas (Claim 1); folded ones (Algorithm 1) the hit-plane estimator
#: renders at :data:`passive3d.render.hitplane.WIDE_LOBE_PER_DOT` samples per dot.
WIDE_LOBE_SAMPLING = Sampling(4, 8)
#: Full angular size (rad) of the extended light of the second image error
#: (:func:`image_errors` ``light_size``): a 10 cm lamp at 1.4 m.
EXTENDED_LIGHT = math.radians(4.0)


def _images(design: Design, side: str, cameras, lights, sampling: Sampling | None, seed: int):
    """``images[i][j]``: ``side`` of ``design`` seen by ``cameras[i]`` under ``lights[j]``.

    Without ``sampling`` the renderer's policy picks the estimator
    (:func:`passive3d.render.choose_estimator`): the converged hit-plane
    estimator (``render.image(..., estimator="auto")`` from one kept table per
    side), or the sampled reference at :data:`WIDE_LOBE_SAMPLING` (targets of
    wide lobes, displays of wide lobes on parabolic bumps). The reference
    traces each camera once and shades it for every light (the same numbers
    as ``render.image``).
    """
    if sampling is None and choose_estimator(design, cameras[0], "paraxial", side)[0] != "reference":
        cache = HitCache()
        return [[image(design, l, c, side=side, estimator="auto", cache=cache).values for l in lights]
                for c in cameras]
    sampling = (sampling or WIDE_LOBE_SAMPLING).with_seed(seed)
    out = []
    for c in cameras:
        b = trace(design, c, side=side, sampling=sampling)
        out.append([shade(b, l).values for l in lights])
    return out


def view_pair(design: Design, side: str, view: float | None = None,
              sampling: Sampling | None = None, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Images from the views ``-view`` and ``+view`` (radians), light mirrored (half-vector 0).

    ``sampling``: render with the sampled reference at this sampling instead
    of the renderer's choice.
    """
    view = EDGE_VIEW * design.geometry.angular_range if view is None else view
    cams = [OrthographicCamera((s * view, 0.0)) for s in (-1.0, 1.0)]
    lights = [CollimatedLight((-s * view, 0.0)) for s in (-1.0, 1.0)]
    ims = _images(design, side, cams, lights, sampling, seed)
    return ims[0][0], ims[1][1]


def image_errors(design: Design, views: tuple[float, ...] = (-0.5, 0.0, 0.5),
                 lights: tuple[float, ...] = (-0.5, 0.0, 0.5), sampling: Sampling | None = None,
                 seed: int = 0, light_size: float | None = None) -> dict:
    """Target vs display over a grid of horizontal views and lights (fractions of Ω_M).

    ``light_size``: the lights' full angular size (rad; default the
    collimated light's 1°). A pair whose half-vector sits on a lobe's edge
    (on the Sec. 6.1 scenes the glossy lobe's edge is at ±Ω_M/4, reached by
    four of the nine default pairs) sees the target half lit, and there a
    lobe a few percent wider or narrower doubles or blacks out the display's
    image; an extended light (:data:`EXTENDED_LIGHT`) averages over the edge.

    Rendered by the renderer's choice (the converged hit-plane estimator from
    one table per side for all views and lights, the sampled reference at
    :data:`WIDE_LOBE_SAMPLING` for targets of wide lobes), or by the sampled
    reference at ``sampling``.
    Relative errors are taken over the *lit* pairs only: those whose target
    mean is at least :data:`DARK_FRACTION` of the brightest pair's (a
    relative error against a nearly black target measures nothing but the
    display's stray light). For the dark pairs the display's mean, relative
    to the brightest target mean, is reported as stray light.
    Returns the mean and worst relative L1 error and the mean PSNR (dB) over
    the lit pairs, ``pairs`` ``[(view, light, rel_l1, psnr), ...]``,
    ``dark_pairs`` ``[(view, light, stray), ...]`` and ``stray_max``.
    """
    Om = design.geometry.angular_range
    cams = [OrthographicCamera((v * Om, 0.0)) for v in views]
    size = {} if light_size is None else {"angular_size": float(light_size)}
    lits = [CollimatedLight((l * Om, 0.0), **size) for l in lights]
    T = _images(design, "target", cams, lits, sampling, seed)
    Dp = _images(design, "display", cams, lits, sampling, seed)
    bright = max(float(t.mean()) for row in T for t in row)
    rows, dark = [], []
    for i, v in enumerate(views):
        for j, l in enumerate(lights):
            t, d = T[i][j], Dp[i][j]
            if bright <= 0 or t.mean() < DARK_FRACTION * bright:
                dark.append((v, l, float(d.mean()) / bright if bright > 0 else float(d.mean())))
                continue
            rows.append((v, l, metrics.rel_l1(d, t), metrics.psnr(d, t)))
    e = np.array([r[2] for r in rows]) if rows else np.array([np.nan])
    p = np.array([r[3] for r in rows]) if rows else np.array([np.nan])
    finite = p[np.isfinite(p)]
    return {"rel_l1_mean": float(e.mean()), "rel_l1_max": float(e.max()),
            "psnr_mean_db": float(finite.mean()) if finite.size else float("nan"), "pairs": rows,
            "dark_pairs": dark, "stray_max": max((s for *_, s in dark), default=0.0)}


def anaglyph(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Red/cyan fusion: left view in red, right view in green and blue; shared scaling."""
    peak = max(float(np.percentile(left, 99.5)), float(np.percentile(right, 99.5)), 1e-300)
    L = np.clip(left / peak, 0, 1)
    R = np.clip(right / peak, 0, 1)
    return np.stack([L, R, R], axis=-1)


def _extent_mm(design: Design) -> tuple[float, float, float, float]:
    """The ``imshow`` extent (mm) of the scene footprint."""
    x0, x1, y0, y1 = design.scene.footprint
    return (x0 * 1e3, x1 * 1e3, y1 * 1e3, y0 * 1e3)


def plot_views(pairs: dict[str, tuple[np.ndarray, np.ndarray]], design: Design,
               fig=None, ax=None) -> tuple:
    """Left view, right view and their red/cyan fusion, one row per entry of ``pairs``.

    Rows are e.g. the target, Algorithm 1 and the refined design.
    """
    from matplotlib.patches import Patch

    n = len(pairs)
    if ax is None:
        fig, ax = plt.subplots(n, 3, figsize=(10, 3 * n + 0.4), squeeze=False, constrained_layout=True)
    ext = _extent_mm(design)
    for r, (name, (L, R)) in enumerate(pairs.items()):
        peak = max(float(np.percentile(L, 99.5)), float(np.percentile(R, 99.5)), 1e-300)
        for c, (img, title) in enumerate(((L, "view -Ω"), (R, "view +Ω"))):
            shown = ax[r, c].imshow(np.clip(img / peak, 0, 1), cmap="gray", vmin=0, vmax=1, extent=ext)
            ax[r, c].set_title(f"{name}: {title}", fontsize=9)
        fig.colorbar(shown, ax=ax[r, :2], fraction=0.03, pad=0.02, label="radiance / pair's 99.5 % quantile")
        ax[r, 2].imshow(anaglyph(L, R), extent=ext)
        ax[r, 2].set_title(f"{name}: red/cyan", fontsize=9)
        ax[r, 2].legend([Patch(color="red"), Patch(color="cyan")], ["view -Ω (left)", "view +Ω (right)"],
                        loc="upper right", fontsize=6, framealpha=0.8)
        for c in range(3):
            ax[r, c].set_xlabel("x (mm)", fontsize=8)
            ax[r, c].set_ylabel("y (mm)", fontsize=8)
            ax[r, c].tick_params(labelsize=7)
    suptitle(fig, f"{design.scene.name}: the extreme views -Ω and +Ω (light mirrored) and "
                 "their red/cyan fusion", fontsize=10)
    return fig, ax


def plot_disparity(results: dict[str, Disparity], dot: float, fig=None, ax=None) -> tuple:
    """Disparity (dots) between the extreme views vs x, averaged over rows.

    The target's ``2 z Ω / Δd`` is the reference line (Fig. 9's comparison).
    """
    if ax is None:
        fig, ax = plt.subplots(figsize=(6, 3.5))
    first = next(iter(results.values()))

    def prof(x, v):
        k = np.round(x / dot).astype(int)
        u = np.unique(k)
        return u * dot * 1e3, np.array([v[k == i].mean() for i in u]) / dot

    xt, t = prof(first.x, first.target)
    ax.plot(xt, t, "k-", lw=2, label="target")
    for (name, r), style in zip(results.items(), itertools.cycle(["C0--", "C3-", "C2-."])):
        x, d = prof(r.x, r.display)
        ax.plot(x, d, style, label=f"{name} (gain {r.gain:.2f})")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("disparity ±Ω (dots)")
    ax.set_title("Disparity between the extreme views, averaged over rows", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig, ax
