"""Figures of the wave-optics study: Fig. 17 (geometric vs wave) and chromatic lobes of wrapping."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ..lightfield import Lightfield
from ..wave.fig17 import Fig17Result, surface
from .render_figures import suptitle

#: display gamma of the "amplified" row, revealing weak side lobes (Fig. 17, 4th row)
LOBE_GAMMA = 0.3


def _lightfield_image(ax, lf: Lightfield, gamma: float = 1.0, vmax: float | None = None):
    img = np.clip(lf.values, 0, None)
    top = vmax if vmax is not None else img.max()
    img = (img / max(top, 1e-300)) ** gamma
    e = lf.x_edges
    da = lf.dalpha
    return ax.imshow(img, origin="lower", aspect="auto", cmap="inferno", vmin=0, vmax=1,
                     extent=(e[0] * 1e3, e[-1] * 1e3, math.degrees(lf.alpha[0] - da / 2),
                             math.degrees(lf.alpha[-1] + da / 2)))


def plot_fig17(result: Fig17Result, fig=None) -> tuple:
    """Fig. 17: columns geometric, continuous wave, and each SLM pitch; rows surface, zoom, lightfield, gamma.

    Returns ``(fig, axes)`` with ``axes`` of shape (4, 2 + number of pitches).
    """
    s = result.setup
    keys = list(result.wave)  # "continuous", then the pitches
    ncol = 1 + len(keys)
    if fig is None:
        fig = plt.figure(figsize=(3.1 * ncol, 10.5), constrained_layout=True)
    axes = fig.subplots(4, ncol, squeeze=False)
    x = s.x()
    z, _ = surface(s, x)
    zoom = (x >= -0.5 * s.width + s.dot * 0) & (x < -0.5 * s.width + 2 * s.dot)
    geo = result.geometric_fine or result.geometric
    waves = result.wave_fine or result.wave
    top = geo.values.max()
    for c in range(ncol):
        if c == 0:
            title, curve, label, lf = "(a) geometric optics", z * 1e6, "height z (um)", geo
        else:
            key = keys[c - 1]
            ph = result.phases[key]
            lf = waves[key]
            name = "continuous surface" if key == "continuous" else f"SLM pitch {key}"
            letter = "bcdefgh"[c - 1]
            title = f"({letter}) wave, {name}\nTV distance {result.distance[key]:.3f}"
            curve, label = ph, "phase (rad)"
        ax = axes[0, c]
        ax.plot(x * 1e3, curve, lw=0.6, color="k")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("x (mm)", fontsize=8)
        ax.set_ylabel(label, fontsize=8)
        ax = axes[1, c]
        ax.plot(x[zoom] * 1e3, curve[zoom], lw=0.8, color="k", drawstyle="steps-mid")
        ax.set_xlabel("x (mm), two dots", fontsize=8)
        ax.set_ylabel(label, fontsize=8)
        shown = _lightfield_image(axes[2, c], lf, 1.0, top), _lightfield_image(axes[3, c], lf, LOBE_GAMMA, top)
        for r in (2, 3):
            axes[r, c].set_xlabel("x (mm)", fontsize=8)
            axes[r, c].set_ylabel("alpha_out (deg)", fontsize=8)
        axes[3, c].set_title(f"gamma {LOBE_GAMMA}", fontsize=8)
    for r, label in ((2, "L / geometric peak"), (3, f"(L / geometric peak)^{LOBE_GAMMA}")):
        cb = fig.colorbar(shown[r - 2], ax=axes[r, :], fraction=0.02, pad=0.01)
        cb.set_label(label, fontsize=8)
        cb.ax.tick_params(labelsize=7)
    for ax in axes.flat:
        ax.tick_params(labelsize=7)
    suptitle(fig, f"Quadratic surface, uniform BRDF beta = {s.beta:g}, dot {s.dot * 1e6:g} um, "
                 f"alpha_in = {math.degrees(s.alpha_in):g} deg, Delta_a = {math.degrees(s.delta_a):g} deg, "
                 f"lambda = {s.wavelength * 1e9:g} nm", fontsize=10)
    return fig, axes


def plot_lightfields(panels: list[tuple[str, Lightfield]], gamma: float = LOBE_GAMMA, fig=None) -> tuple:
    """A row of lightfields (e.g. one per illumination spectrum), each scaled to its own peak."""
    if fig is None:
        fig = plt.figure(figsize=(3.2 * len(panels), 3.4), constrained_layout=True)
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    for ax, (title, lf) in zip(axes, panels):
        shown = _lightfield_image(ax, lf, gamma)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("x (mm)", fontsize=8)
        ax.set_ylabel("alpha_out (deg)", fontsize=8)
        ax.tick_params(labelsize=7)
    cb = fig.colorbar(shown, ax=list(axes), fraction=0.02, pad=0.01)
    cb.set_label(f"(L / each panel's peak)^{gamma:g}", fontsize=8)
    return fig, axes


def write_wave_figures(setup, outdir, dpi: int = 110) -> dict:
    """Compute and write ``fig17.png``, ``wave_chromatic.png`` and ``fig17.json`` into ``outdir``.

    Every file is rendered in memory first and written atomically.
    """
    import json
    from pathlib import Path

    from ..io import atomic_write_bytes, figure_bytes
    from ..wave import spectra
    from ..wave.fig17 import pitch_label, run
    from ..wave.lightfield import polychromatic_lightfield_1d

    outdir = Path(outdir)
    res = run(setup, fine_per_dot=8)
    fig, _ = plot_fig17(res)
    png17 = figure_bytes(fig, "png", dpi=dpi)

    # chromatic lobes: the 8 um (or the middle) SLM pattern under an LED and white light
    pitch_key = pitch_label(8e-6) if pitch_label(8e-6) in res.phases else list(res.phases)[-1]
    x = setup.x()
    alpha = setup.alpha()
    fine = res.geometric_fine.x_edges
    lam0 = setup.wavelength
    panels = [(f"{pitch_key}, {lam0 * 1e9:g} nm", res.wave_fine[pitch_key])]
    for name, (lam, w) in (("LED 633 nm, 20 nm FWHM", spectra.led(lam0, 20e-9, 7)),
                           ("white 400-700 nm", spectra.white(400e-9, 700e-9, 16))):
        panels.append((f"{pitch_key}, {name}",
                       polychromatic_lightfield_1d(res.phases[pitch_key], setup.dx, lam0, lam, w, setup.delta_a,
                                                   alpha, fine, setup.alpha_in, float(x[0]))))
    lam, w = spectra.white(400e-9, 700e-9, 16)
    panels.append(("continuous surface, white 400-700 nm",
                   polychromatic_lightfield_1d(res.phases["continuous"], setup.dx, lam0, lam, w, setup.delta_a,
                                               alpha, fine, setup.alpha_in, float(x[0]))))
    fig, _ = plot_lightfields(panels)
    suptitle(fig, f"Chromatic lobes of wrapping modulo {setup.phase_range / math.pi:g} pi at {lam0 * 1e9:g} nm "
                 f"(gamma {LOBE_GAMMA})", fontsize=10)
    pngc = figure_bytes(fig, "png", dpi=dpi)
    summary = {
        "setup": {k: (list(v) if isinstance(v, tuple) else v) for k, v in setup.__dict__.items()},
        "metric": "total-variation distance between per-dot binned lightfields (fraction of light misplaced)",
        "tv_distance": res.distance,
        "stray_fraction": res.stray,
        "files": ["fig17.png", "wave_chromatic.png", "fig17.json"],
    }
    atomic_write_bytes(outdir / "fig17.png", png17)
    atomic_write_bytes(outdir / "wave_chromatic.png", pngc)
    atomic_write_bytes(outdir / "fig17.json", (json.dumps(summary, indent=1) + "\n").encode())
    return summary
