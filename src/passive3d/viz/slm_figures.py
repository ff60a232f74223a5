"""The labelled Nyquist figure of a design's SLM frames (``passive3d figure nyquist``).

The ``<layer>_nyquist.png`` maps that ``passive3d slm`` writes hold one pixel
per SLM cell (their legend rides in the sidecar and the PNG's text chunks);
this figure shows the same per-cell steps with axes in mm, a labelled colour
bar, a legend for the aliased cells and the active window, and the verdict.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402
from matplotlib.patches import Patch, Rectangle  # noqa: E402

from ..io import save_figure  # noqa: E402
from ..slm.frames import SlmFrame  # noqa: E402
from .render_figures import suptitle  # noqa: E402

#: Red of the aliased cells, as in the map's palette (:data:`passive3d.slm.frames.NYQUIST_PALETTE`).
ALIASED_RGBA = (1.0, 0.0, 0.0, 1.0)


def plot_nyquist(frames: list[SlmFrame], max_aliased: float | None = None, name: str = "") -> tuple:
    """Per-cell phase steps of each SLM frame (Eq. 43) in mm, aliased cells in red, with the verdict.

    Parameters
    ----------
    frames : list of SlmFrame
        From :func:`passive3d.slm.encode_design`, one panel each.
    max_aliased : float, optional
        The largest aliased fraction of the active window allowed (the verdict; none without it).
    name : str
        What heads the title (default the design's scene).

    Returns
    -------
    (Figure, ndarray of Axes)
    """
    fig, axes = plt.subplots(1, len(frames), figsize=(6.2 * len(frames), 4.2), squeeze=False,
                             constrained_layout=True)
    axes = axes[0]
    verdicts = []
    for ax, fr in zip(axes, frames):
        ny, g = fr.nyquist, fr.encoded.frame
        l, r, b, t = g.extent
        ext = (l * 1e3, r * 1e3, b * 1e3, t * 1e3)
        shown = ax.imshow(np.minimum(ny.ratio, 1.0), cmap="gray", vmin=0, vmax=1, extent=ext,
                          interpolation="nearest")
        over = ny.ratio > 1.0
        ax.imshow(np.ma.masked_where(~over, over.astype(float)), cmap=ListedColormap([ALIASED_RGBA]), vmin=0,
                  vmax=1, extent=ext, interpolation="nearest")
        handles = [Patch(color="red")]
        labels = [f"step > pi (aliased): {ny.aliased_fraction_active:.2%} of the window, "
                  f"{ny.aliased_fraction:.2%} of the frame"]
        win = fr.sidecar["design"].get("active_window_m")
        if win:
            x0, x1, y0, y1 = (v * 1e3 for v in win)
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ls="--", color="tab:orange", lw=1))
            handles.append(Patch(fill=False, ls="--", ec="tab:orange"))
            labels.append("active window")
        ax.legend(handles, labels, loc="upper right", fontsize=7, framealpha=0.85)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_title(f"{fr.layer}: {g.nx} x {g.ny} cells of {fr.sidecar['pitch_m'] * 1e6:.3g} um, largest step "
                     f"{ny.max_ratio_active:.3g} pi in the window", fontsize=9)
        fig.colorbar(shown, ax=ax, fraction=0.035, pad=0.02, label="largest phase step to a neighbour (pi)")
        if max_aliased is not None:
            verdicts.append(f"{fr.layer} {'ok' if ny.aliased_fraction_active <= max_aliased else 'ALIASED'}")
    fr = frames[0]
    title = (f"{name or fr.sidecar['design']['scene']}: Nyquist map of the SLM frames (Eq. 43) at "
             f"{fr.sidecar['wavelength_m'] * 1e9:.4g} nm")
    if verdicts:
        title += f" - {', '.join(verdicts)} (at most {max_aliased:.0%} of the window above pi)"
    suptitle(fig, title, fontsize=10)
    return fig, axes


def write_nyquist(frames: list[SlmFrame], out: Path, max_aliased: float | None = None, name: str = "") -> dict:
    """Write ``nyquist.png`` (:func:`plot_nyquist`) into ``out``.

    Parameters
    ----------
    frames : list of SlmFrame
    out : Path
        Existing folder.
    max_aliased : float, optional
        The verdict's bound (fraction of the active window).
    name : str
        What heads the title.

    Returns
    -------
    dict
        Per layer: the largest step (pi) and the aliased fractions (active window, frame).
    """
    fig, _ = plot_nyquist(frames, max_aliased, name)
    save_figure(fig, out / "nyquist.png")
    return {fr.layer: {"max_step_over_pi_active": fr.nyquist.max_ratio_active,
                       "aliased_fraction_active": fr.nyquist.aliased_fraction_active,
                       "aliased_fraction": fr.nyquist.aliased_fraction} for fr in frames}
