"""The ``render`` command: one image of a design's target or display."""

from __future__ import annotations

import io
import json
from pathlib import Path

import click
import numpy as np
from tqdm import tqdm

from ..design.basrelief import claim1
from ..designfile import load_design
from ..io import atomic_write_bytes
from ..errors import ConfigError
from ..render import (AreaLight, CollimatedLight, HitCache, OrthographicCamera, PerspectiveCamera, PointLight,
                      Sampling, default_grid, image)
from ..scene import gallery
from ..units import parse_angle, parse_length, parse_slope


def _split(spec: str, what: str) -> tuple[str, list[str]]:
    kind, _, rest = spec.partition(":")
    parts = [p.strip() for p in rest.split(",") if p.strip()]
    if not parts:
        raise ConfigError(f"{what} {spec!r}: expected KIND:VALUES, e.g. "
                          + ("'collimated:0.01,0,1deg'" if what == "light" else "'ortho:0,0,1deg'"))
    return kind.strip().lower(), parts


def parse_light(spec: str):
    """``collimated:LX,LY[,SIZE]`` (tangents, angle), ``point:X,Y,Z[,R]`` or ``area:X,Y,Z,R`` (lengths)."""
    kind, p = _split(spec, "light")
    try:
        if kind == "collimated" and len(p) in (2, 3):
            size = parse_angle(p[2]) if len(p) == 3 else None
            d = (parse_slope(p[0]), parse_slope(p[1]))
            return CollimatedLight(d) if size is None else CollimatedLight(d, size)
        if kind in ("point", "area") and len(p) in (3, 4):
            pos = tuple(parse_length(v) for v in p[:3])
            cls = PointLight if kind == "point" else AreaLight
            return cls(pos) if len(p) == 3 else cls(pos, parse_length(p[3]))
    except ConfigError as exc:
        raise ConfigError(f"light {spec!r}: {exc}") from None
    except Exception as exc:  # unit errors
        raise ConfigError(f"light {spec!r}: {exc}") from None
    raise ConfigError(f"light {spec!r}: use collimated:LX,LY[,SIZE], point:X,Y,Z[,R] or area:X,Y,Z,R")


def parse_camera(spec: str):
    """``ortho:VX,VY[,ACCEPTANCE]`` or ``persp:X,Y,Z[,APERTURE_RADIUS]``."""
    kind, p = _split(spec, "camera")
    try:
        if kind == "ortho" and len(p) in (2, 3):
            d = (parse_slope(p[0]), parse_slope(p[1]))
            return OrthographicCamera(d) if len(p) == 2 else OrthographicCamera(d, parse_angle(p[2]))
        if kind == "persp" and len(p) in (3, 4):
            pos = tuple(parse_length(v) for v in p[:3])
            return PerspectiveCamera(pos) if len(p) == 3 else PerspectiveCamera(pos, parse_length(p[3]))
    except Exception as exc:
        raise ConfigError(f"camera {spec!r}: {exc}") from None
    raise ConfigError(f"camera {spec!r}: use ortho:VX,VY[,ACCEPTANCE] or persp:X,Y,Z[,APERTURE]")


def load_design_or_gallery(spec: str):
    """A design file (``.npz``) or a gallery scene name designed on the fly by Claim 1."""
    if spec in gallery.GALLERY:
        scene, geom = gallery.load(spec)
        return claim1(scene, geom)
    return load_design(spec)


def _png(values: np.ndarray, scale: float | None) -> bytes:
    from PIL import Image as PILImage

    m = scale or max(float(values.max()), 1e-12)
    img = (np.clip(values / m, 0, 1) * 255).round().astype(np.uint8)
    buf = io.BytesIO()
    PILImage.fromarray(img).save(buf, format="PNG")
    return buf.getvalue()


@click.command("render")
@click.argument("design")
@click.option("--light", "light_spec", default="collimated:0,0", show_default=True,
              help="collimated:LX,LY[,SIZE] | point:X,Y,Z[,R] | area:X,Y,Z,R (tangents toward the light; "
                   "lengths with units, z < 0 in front)")
@click.option("--camera", "camera_spec", default="ortho:0,0", show_default=True,
              help="ortho:VX,VY[,ACCEPTANCE] | persp:X,Y,Z[,APERTURE]")
@click.option("--side", type=click.Choice(["display", "target", "both"]), default="both", show_default=True)
@click.option("--optics", type=click.Choice(["paraxial", "exact"]), default="paraxial", show_default=True)
@click.option("--samples", nargs=2, type=int, default=(4, 16), show_default=True,
              help="positions and directions per pixel axis (reference estimator)")
@click.option("--estimator", type=click.Choice(["auto", "reference", "hitplane"]), default="auto",
              show_default=True,
              help="auto: the converged hit-plane estimator where it applies (telecentric camera, "
                   "paraxial optics, not a target of wide lobes nor a display it refuses; a focus "
                   "other than z = 0 emulated), else the sampled reference at --samples")
@click.option("-o", "--output", type=click.Path(dir_okay=False), required=True,
              help="PNG; with --side both, target and display side by side")
def render_cmd(design, light_spec, camera_spec, side, optics, samples, estimator, output):
    """Render DESIGN (a design file or a gallery scene name) under a light and a camera."""
    light = parse_light(light_spec)
    camera = parse_camera(camera_spec)
    sampling = Sampling(*samples)
    d = load_design_or_gallery(design)
    sides = ("target", "display") if side == "both" else (side,)
    # auto: per side, render.image's policy (the hit-plane estimator where it applies, else the reference)
    cache = HitCache()
    ims = []
    for s in sides:
        with tqdm(total=default_grid(d).ny, desc=s, unit="row", leave=False) as bar:
            ims.append(image(d, light, camera, side=s, optics=optics, sampling=sampling, progress=bar.update,
                             estimator=estimator, cache=cache))
    used = {s: im.meta["estimator"] for s, im in zip(sides, ims)}
    scale = max(max(float(im.values.max()) for im in ims), 1e-12)
    values = np.concatenate([im.values for im in ims], axis=1)
    out = Path(output)
    atomic_write_bytes(out, _png(values, scale))
    summary = {s: {"mean": float(im.values.mean()), "lost": float(im.lost.mean()),
                   "seconds": round(im.seconds, 3)} for s, im in zip(sides, ims)}
    est = used[sides[0]] if len(set(used.values())) == 1 else used
    click.echo(json.dumps({"output": str(out), "scale": scale, "estimator": est, **summary}))


COMMANDS = [render_cmd]
