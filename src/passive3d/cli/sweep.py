"""The ``sweep`` commands: renders of a design over lights x views as Dask tasks."""

from __future__ import annotations

import io
import json
import time

import click
import numpy as np

from ..errors import ConfigError
from ..io import atomic_write_set
from ..units import parse_slope
from .design import choose_method, resolve_scene
from .paths import OUT_DIR
from .progress import bar


def _tangents(text: str, what: str) -> list[float]:
    try:
        return [parse_slope(v.strip()) for v in text.split(",") if v.strip()]
    except Exception as exc:
        raise ConfigError(f"--{what} {text!r}: {exc}") from None


@click.group("sweep")
def sweep_group() -> None:
    """Sweeps as Dask tasks (a local cluster by default, --scheduler for an existing one)."""


@sweep_group.command("renders")
@click.argument("scene")
@click.option("-o", "--out", "out_dir", required=True, type=OUT_DIR,
              help="Output folder: renders.npy (lights x views x ny x nx) and renders.json.")
@click.option("--lights", default="-0.01,0,0.01", show_default=True,
              help="Light directions along x (tangents or angles, comma-separated).")
@click.option("--views", default="0", show_default=True, help="View directions along x (tangents or angles).")
@click.option("--estimator", default="auto", show_default=True, help="Render estimator (passive3d render).")
@click.option("--workers", default=2, show_default=True, type=click.IntRange(0, 256),
              help="Worker processes of the local cluster; 0 renders serially in this process.")
@click.option("--scheduler", default=None, help="Address of an existing Dask scheduler (tcp://host:8786).")
def renders_cmd(scene: str, out_dir: str, lights: str, views: str, estimator: str, workers: int,
                scheduler: str | None) -> None:
    """Render SCENE's design (its default method) under every light from every view."""
    from ..design.methods import get_method
    from ..sweep import dask_client, sweep_renders

    sc, geom = resolve_scene(scene)
    design = get_method(choose_method(sc, "auto"))(sc, geom)
    lx, vx = _tangents(lights, "lights"), _tangents(views, "views")
    if not lx or not vx:
        raise ConfigError("--lights and --views need at least one direction each")
    lts, vws = [(v, 0.0) for v in lx], [(v, 0.0) for v in vx]
    t0 = time.perf_counter()
    with bar("renders", "image") as progress:
        if workers == 0 and scheduler is None:
            stack = sweep_renders(design, lts, vws, None, estimator, progress)
        else:
            with dask_client(workers, scheduler) as client:
                stack = sweep_renders(design, lts, vws, client, estimator, progress)
    seconds = time.perf_counter() - t0
    buf = io.BytesIO()
    np.save(buf, stack, allow_pickle=False)
    meta = {"scene": sc.name, "method": design.method, "lights": lts, "views": vws, "estimator": estimator,
            "shape": list(stack.shape), "axes": ["light", "view", "y", "x"], "units": "radiance ratio",
            "seconds": seconds, "workers": workers, "scheduler": scheduler}
    atomic_write_set(out_dir, {"renders.npy": buf.getvalue(),
                               "renders.json": (json.dumps(meta, indent=1) + "\n").encode()})
    click.echo(f"{sc.name}: {stack.shape[0]} lights x {stack.shape[1]} views in {seconds:.2f} s -> {out_dir}")


COMMANDS = [sweep_group]
