"""The ``render`` command: one image of a design's target or display."""

from __future__ import annotations

import io
import json
from pathlib import Path

import click
import numpy as np

from ..design.basrelief import claim1
from ..designfile import load_design
from ..errors import ConfigError, UnitError
from ..io import atomic_write_bytes, save_figure
from ..render import (
    AreaLight,
    CollimatedLight,
    HitCache,
    OrthographicCamera,
    PerspectiveCamera,
    PointLight,
    Sampling,
    image,
)
from ..scene import gallery
from ..units import parse_angle, parse_length, parse_slope
from ..wave import SlmRealism, WaveSettings
from ..wave.spectra import led, white
from .paths import OUT_FILE
from .progress import bar

#: ``--wavelengths``: the design wavelength alone, a 20 nm LED around it, or white light (400-700 nm).
SPECTRA = ("one", "led", "white")
#: Seconds a wave run goes before its progress bar appears.
PROGRESS_DELAY_S = 2.0


def _split(spec: str, what: str) -> tuple[str, list[str]]:
    kind, _, rest = spec.partition(":")
    parts = [p.strip() for p in rest.split(",") if p.strip()]
    if not parts:
        raise ConfigError(f"{what} {spec!r}: expected KIND:VALUES, e.g. "
                          + ("'collimated:0.01,0,1deg'" if what == "light" else "'ortho:0,0,1deg'"))
    return kind.strip().lower(), parts


def _value(spec: str, what: str, name: str, text: str, parse):
    """``parse(text)``; a unit error names the value (``X = '0'`` of ``point:...``) and the fix."""
    try:
        return parse(text)
    except UnitError as exc:
        if str(exc).startswith("missing unit"):
            unit = "deg" if parse is parse_angle else "mm"
            raise ConfigError(f"{what} {spec!r}: {name} = {text!r} has no unit; write it with one, "
                              f"e.g. '{text}{unit}'") from None
        raise ConfigError(f"{what} {spec!r}: {name} = {text!r}: {exc}") from None


def _lengths(spec: str, what: str, names: str, texts: list[str]) -> tuple[float, ...]:
    """Lengths ``texts`` named ``names``; every value without a unit named in one line."""
    bare = []
    for n, v in zip(names, texts):
        try:
            parse_length(v)
        except UnitError as exc:
            if str(exc).startswith("missing unit"):
                bare.append(f"{n} = {v!r}")
    if len(bare) > 1:
        raise ConfigError(f"{what} {spec!r}: {' and '.join(bare)} have no unit; write every length with one, "
                          f"e.g. '{texts[0]}mm'")
    return tuple(_value(spec, what, n, v, parse_length) for n, v in zip(names, texts))


def _build(spec: str, what: str, cls, *args):
    """``cls(*args)``; an out-of-range value becomes one line naming ``spec``."""
    try:
        return cls(*args)
    except Exception as exc:
        raise ConfigError(f"{what} {spec!r}: {exc}") from None


def parse_light(spec: str):
    """``collimated:LX,LY[,SIZE]`` (tangents, angle), ``point:X,Y,Z[,R]`` or ``area:X,Y,Z,R`` (lengths)."""
    kind, p = _split(spec, "light")
    if kind == "collimated" and len(p) in (2, 3):
        d = (_value(spec, "light", "LX", p[0], parse_slope), _value(spec, "light", "LY", p[1], parse_slope))
        if len(p) == 2:
            return _build(spec, "light", CollimatedLight, d)
        return _build(spec, "light", CollimatedLight, d, _value(spec, "light", "SIZE", p[2], parse_angle))
    if kind in ("point", "area") and len(p) in (3, 4):
        pos = _lengths(spec, "light", "XYZ", p[:3])
        cls = PointLight if kind == "point" else AreaLight
        if len(p) == 3:
            return _build(spec, "light", cls, pos)
        return _build(spec, "light", cls, pos, _value(spec, "light", "R", p[3], parse_length))
    raise ConfigError(f"light {spec!r}: use collimated:LX,LY[,SIZE], point:X,Y,Z[,R] or area:X,Y,Z,R")


def parse_camera(spec: str):
    """``ortho:VX,VY[,ACCEPTANCE]`` or ``persp:X,Y,Z[,APERTURE_RADIUS]``."""
    kind, p = _split(spec, "camera")
    if kind == "ortho" and len(p) in (2, 3):
        d = (_value(spec, "camera", "VX", p[0], parse_slope), _value(spec, "camera", "VY", p[1], parse_slope))
        if len(p) == 2:
            return _build(spec, "camera", OrthographicCamera, d)
        return _build(spec, "camera", OrthographicCamera, d, _value(spec, "camera", "ACCEPTANCE", p[2], parse_angle))
    if kind == "persp" and len(p) in (3, 4):
        pos = _lengths(spec, "camera", "XYZ", p[:3])
        if len(p) == 3:
            return _build(spec, "camera", PerspectiveCamera, pos)
        return _build(spec, "camera", PerspectiveCamera, pos, _value(spec, "camera", "APERTURE", p[3], parse_length))
    raise ConfigError(f"camera {spec!r}: use ortho:VX,VY[,ACCEPTANCE] or persp:X,Y,Z[,APERTURE]")


def load_design_or_gallery(spec: str):
    """A design file (``.npz``) or a gallery scene name designed on the fly by Claim 1."""
    if spec in gallery.GALLERY:
        scene, geom = gallery.load(spec)
        return claim1(scene, geom)
    return load_design(spec)


def _png(values: np.ndarray, exposure: float | None, scale: int = 1) -> bytes:
    """8-bit grey PNG of ``values``: ``exposure`` shows white, each value a ``scale`` x ``scale`` block."""
    from PIL import Image as PILImage

    m = exposure or max(float(values.max()), 1e-12)
    img = (np.clip(values / m, 0, 1) * 255).round().astype(np.uint8)
    if scale > 1:
        img = np.repeat(np.repeat(img, scale, axis=0), scale, axis=1)
    buf = io.BytesIO()
    PILImage.fromarray(img).save(buf, format="PNG")
    return buf.getvalue()


def wave_settings(design, wavelengths: str = "one", phases: str = "frames", fringing: str = "0um",
                  fill_factor: float = 1.0, directions: int | None = None) -> WaveSettings:
    """The :class:`WaveSettings` of ``render --optics wave`` from its options.

    Parameters
    ----------
    design : Design
        Gives the design wavelength λ0 (the LED's centre).
    wavelengths : {"one", "led", "white"}
        λ0 alone, a 20 nm LED centred on λ0 (11 wavelengths), or 400-700 nm (31).
    phases : {"frames", "wrapped", "design"}
    fringing : str
        Full width at half maximum of the SLMs' fringing, a length with units ("0um", "2um").
    fill_factor : float
        Linear fraction of a cell that modulates, in (0, 1].
    directions : int, optional
        Plane-wave directions (or emitters) per wavelength; None: the default.

    Returns
    -------
    WaveSettings
    """
    try:
        realism = SlmRealism(fill_factor=fill_factor, fringing=parse_length(fringing))
    except Exception as exc:  # unit errors and out-of-range values
        raise ConfigError(f"--fringing/--fill-factor: {exc}") from None
    spectrum = {}
    if wavelengths != "one":
        lam, w = led(design.geometry.wavelength) if wavelengths == "led" else white()
        spectrum = {"wavelengths": tuple(float(v) for v in lam), "weights": tuple(float(v) for v in w)}
    extra = {} if directions is None else {"n_directions": directions}
    return WaveSettings(phases=phases, realism=realism, **spectrum, **extra)


def _render_side(d, light, camera, side, optics, sampling, estimator, cache, wave):
    """One side's image: the display in wave optics when ``optics == "wave"``, else the geometric estimator."""
    if optics == "wave" and side == "display":
        with bar("display (wave)", "direction", delay=PROGRESS_DELAY_S) as progress:
            return image(d, light, camera, side=side, progress=progress, estimator="wave", wave=wave)
    geo = "paraxial" if optics == "wave" else optics
    with bar(side, "row") as progress:
        return image(d, light, camera, side=side, optics=geo, sampling=sampling, progress=progress,
                     estimator=estimator, cache=cache)


@click.command("render")
@click.argument("design")
@click.option("--light", "light_spec", default="collimated:0,0", show_default=True,
              help="collimated:LX,LY[,SIZE] | point:X,Y,Z[,R] | area:X,Y,Z,R (tangents toward the light; "
                   "lengths with units, z < 0 in front)")
@click.option("--camera", "camera_spec", default="ortho:0,0", show_default=True,
              help="ortho:VX,VY[,ACCEPTANCE] | persp:X,Y,Z[,APERTURE]")
@click.option("--side", type=click.Choice(["display", "target", "both"]), default="both", show_default=True)
@click.option("--optics", type=click.Choice(["paraxial", "exact", "wave"]), default="paraxial", show_default=True,
              help="wave: the display simulated in wave optics from its SLM frames (ortho cameras, "
                   "collimated or point lights); a target beside it is rendered paraxially")
@click.option("--samples", nargs=2, type=int, default=(4, 16), show_default=True,
              help="positions and directions per pixel axis (reference estimator)")
@click.option("--estimator", type=click.Choice(["auto", "reference", "hitplane"]), default="auto",
              show_default=True,
              help="auto: the converged hit-plane estimator where it applies (telecentric camera, "
                   "paraxial optics, not a target of wide lobes nor a display it refuses; a focus "
                   "other than z = 0 emulated), else the sampled reference at --samples")
@click.option("--wavelengths", type=click.Choice(SPECTRA), default="one", show_default=True,
              help="--optics wave: the design wavelength, a 20 nm LED around it, or white light")
@click.option("--phases", type=click.Choice(["frames", "wrapped", "design"]), default="frames", show_default=True,
              help="--optics wave: the encoded frames (LUT, wrap, 8 bits), wrapped but unquantised, "
                   "or the design's continuous phase")
@click.option("--fringing", default="0um", show_default=True,
              help="--optics wave: FWHM of the SLMs' fringing (a length, e.g. 2um)")
@click.option("--fill-factor", type=float, default=1.0, show_default=True,
              help="--optics wave: linear fraction of an SLM cell that modulates (gaps absorb)")
@click.option("--directions", type=int, default=None,
              help="--optics wave: plane-wave directions per wavelength sampling the light's disc "
                   f"[default: {WaveSettings().n_directions}]")
@click.option("--raw", is_flag=True,
              help="Write the bare image instead of the labelled figure: 8-bit grey, one pixel per dot "
                   "(target and display side by side with --side both), white at --exposure")
@click.option("--scale", type=click.IntRange(1, 64), default=1, show_default=True,
              help="With --raw: each dot drawn as N x N pixels")
@click.option("--exposure", type=click.FloatRange(0, None, min_open=True), default=None,
              help="With --raw: the radiance shown white (1 = a mirror; default the brightest pixel, "
                   "printed as 'exposure')")
@click.option("-o", "--output", type=OUT_FILE, required=True,
              help="Figure (.png, .svg or .pdf): target | display | difference, labelled; "
                   "with --raw a PNG of the image itself")
def render_cmd(design, light_spec, camera_spec, side, optics, samples, estimator, wavelengths, phases, fringing,
               fill_factor, directions, raw, scale, exposure, output):
    """Render DESIGN (a design file or a gallery scene name) under a light and a camera.

    Writes a labelled figure by default (axes in mm, a colourbar, the light and view in
    degrees, the estimator named; with both sides the difference and its relative L1
    error); --raw writes the image's values as grey levels instead.
    """
    light = parse_light(light_spec)
    camera = parse_camera(camera_spec)
    sampling = Sampling(*samples)
    d = load_design_or_gallery(design)
    sides = ("target", "display") if side == "both" else (side,)
    if optics == "wave" and "display" not in sides:
        raise ConfigError("--optics wave images the display: use --side display or both")
    wave = wave_settings(d, wavelengths, phases, fringing, fill_factor, directions) if optics == "wave" else None
    # auto: per side, render.image's policy (the hit-plane estimator where it applies, else the reference)
    cache = HitCache()
    ims = [_render_side(d, light, camera, s, optics, sampling, estimator, cache, wave) for s in sides]
    used = {s: im.meta["estimator"] for s, im in zip(sides, ims)}
    out = Path(output)
    if raw and out.suffix.lower() != ".png":
        raise ConfigError(f"--raw writes a PNG; got --output {str(out)!r}")
    if not raw and out.suffix.lower() not in (".png", ".svg", ".pdf"):
        raise ConfigError(f"--output must end in .png, .svg or .pdf, got {str(out)!r}")
    white = exposure or max(max(float(im.values.max()) for im in ims), 1e-12)
    if raw:
        atomic_write_bytes(out, _png(np.concatenate([im.values for im in ims], axis=1), white, scale))
    else:
        fig = ims[-1].plot(reference=ims[0] if len(ims) == 2 else None)
        save_figure(fig, out)
    summary = {s: {"mean": float(im.values.mean()), "lost": float(im.lost.mean()),
                   "seconds": round(im.seconds, 3)} for s, im in zip(sides, ims)}
    for s, im in zip(sides, ims):
        if "wave" in im.meta:
            summary[s]["wave"] = {"energy": im.meta["wave"]["energy"],
                                  "window_shape": im.meta["wave"]["plan"]["window_shape"],
                                  "oversample": im.meta["wave"]["plan"]["oversample"]}
    est = used[sides[0]] if len(set(used.values())) == 1 else used
    info = {"output": str(out), "exposure": white} if raw else {"output": str(out)}
    click.echo(json.dumps({**info, "estimator": est, **summary}))


COMMANDS = [render_cmd]
