"""What every presenter shares: the :class:`Figure` it returns and the wording of common numbers."""

from __future__ import annotations

from dataclasses import dataclass, field

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402

#: Points between a strip's title and its axes: clears the per-image labels drawn above the strip.
ROW_TITLE_PAD = 14
#: Colour-bar label of rendered images on a common scale.
RADIANCE = "radiance / light's radiance"


@dataclass
class Figure:
    """One presented figure: the matplotlib figure, its caption and measured numbers (label -> text)."""

    fig: object
    caption: str
    numbers: dict = field(default_factory=dict)


def imshow_mm(ax, values: np.ndarray, grid, vmax: float | None = None, cmap: str = "gray"):
    """Show ``values`` over ``grid``'s extent, axes labelled in mm (small ticks).

    Parameters
    ----------
    ax : matplotlib Axes
    values : ndarray (ny, nx)
    grid : Grid
    vmax : float, optional
        Top of the grey scale (default the image's maximum).
    cmap : str

    Returns
    -------
    matplotlib AxesImage
        For a colour bar.
    """
    l, r, b, t = grid.extent
    shown = ax.imshow(values, cmap=cmap, vmin=0, vmax=vmax or max(float(values.max()), 1e-12),
                      extent=(l * 1e3, r * 1e3, b * 1e3, t * 1e3), interpolation="nearest")
    ax.set_xlabel("x (mm)", fontsize=7)
    ax.set_ylabel("y (mm)", fontsize=7)
    ax.tick_params(labelsize=6)
    return shown


def err_text(err: float | None) -> str:
    """A relative L1 error to three decimals, or "target dark" (None)."""
    return "target dark" if err is None else f"{err:.3f}"


def ratio_text(ratio: float | None) -> str:
    """A brightness ratio to two decimals, or "target dark" (None)."""
    return "target dark" if ratio is None else f"{ratio:.2f}"


def design_note(design_seconds: dict, admm_tol: float | None) -> str:
    """Design times per scene and Algorithm 1's ADMM tolerance, e.g. ``"step 1.2 s (ADMM tol 0.001)"``."""
    return ", ".join(f"{n} {s:.1f} s" for n, s in design_seconds.items()) + f" (ADMM tol {admm_tol:g})"


def add_renderer_notes(nums: dict, notes) -> None:
    """Add the renderer's notes (which images the reference made, and why) to ``nums``, if any."""
    if notes:
        nums["renderer"] = "; ".join(sorted(set(notes)))


def estimator_sentence(log) -> str:
    """The caption's sentence saying which estimator made a figure's images.

    Parameters
    ----------
    log : sequence of (str, str)
        ``(estimator, reason)`` per image, as the experiments record them.

    Returns
    -------
    str
        Empty without images.
    """
    kinds = {k for k, _ in log}
    parts = []
    if "hitplane" in kinds:
        txt = ("the hit-plane estimator (passive3d.render.hitplane: converged, telecentric camera, "
               "paraxial optics)")
        if any(k == "hitplane" and w for k, w in log):
            txt += ("; it focuses on z = 0, so a camera focused at depth f is emulated by moving the pixel "
                    "grid by f v (where that camera's rays cross z = 0), with the blur of a camera focused "
                    "on z = 0")
        parts.append(txt)
    if "reference" in kinds:
        why = sorted({w for k, w in log if k == "reference"})
        parts.append("the reference estimator (sampled positions x directions, not converged: 10-20 % "
                     "per pixel, the mean within a few per cent) for " + ", ".join(
                         "scenes with wide lobes (S_BRDF >= 0.05), where the hit-plane estimator is not "
                         "validated (targets; displays with parabolic bumps)"
                         if w == "wide lobes" else w for w in why))
    if "wave" in kinds:
        n = sorted({w for k, w in log if k == "wave"})
        parts.append("the wave estimator (passive3d.render.waveimage: the display simulated in wave optics "
                     f"from its SLM frames, {', '.join(n)} of the light's disc)")
    return ("Images: " + "; ".join(parts) + ".") if parts else ""


def with_sentence(caption: str, log) -> str:
    """``caption`` followed by :func:`estimator_sentence` of ``log`` (one space between)."""
    return caption + " " + estimator_sentence(log)
