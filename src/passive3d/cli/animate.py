"""The ``animate`` command: a moving scene designed into an SLM frame sequence and its preview."""

from __future__ import annotations

from pathlib import Path

import click

from ..dynamic.motion import Motion, Pose, load_animated_scene, scene_sequence
from ..dynamic.preview import PREVIEW_FORMATS, encode_video, light_path, preview_frame, render_pair
from ..dynamic.sequence import SEQUENCE_METHODS, assemble_sequence, design_sequence, sequence_files
from ..errors import ConfigError
from ..io import atomic_write_set
from ..progress import Steps
from ..scene import gallery
from ..units import parse_slope
from .design import choose_method, resolve_scene
from .paths import OUT_DIR
from .progress import bar


def _front_shape(text: str | None) -> tuple[int, int] | None:
    if text is None:
        return None
    try:
        ny, nx = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ConfigError(f"--front-shape {text!r}: write it as NYxNX, e.g. 108x192") from None
    if ny < 2 or nx < 2:
        raise ConfigError(f"--front-shape {text!r}: at least 2 nodes per axis")
    return ny, nx


def _load(spec: str):
    """A gallery name, a scene file, or a scene file with ``[motion]``: (scene, geometry, motion)."""
    if spec in gallery.GALLERY or not Path(spec).suffix.lower() == ".toml":
        scene, geometry = resolve_scene(spec)
        return scene, geometry, None
    return load_animated_scene(spec)


@click.command("animate")
@click.argument("scene")
@click.option("-o", "--out", "out_dir", required=True, type=OUT_DIR,
              help="Output folder: numbered SLM frames, phase stacks, sidecars, sequence.json, preview.")
@click.option("--frames", default=24, show_default=True, type=click.IntRange(1, 10000), help="Number of frames.")
@click.option("--fps", default=60.0, show_default=True, type=click.FloatRange(min=0.01), help="Display rate (frames/s).")
@click.option("--method", default="auto", show_default=True,
              type=click.Choice(("auto",) + SEQUENCE_METHODS), help="Design method of every frame.")
@click.option("--front-shape", default=None, help="Algorithm 1 front grid NYxNX (default one node per dot).")
@click.option("--cold", is_flag=True, help="Design every frame from scratch (no warm start).")
@click.option("--light-sweep", default="0.01", show_default=True,
              help="The preview's light moves from -SWEEP to +SWEEP (tangent or angle, e.g. '0.5 deg') along x.")
@click.option("--preview", "preview_fmt", default="auto", show_default=True,
              type=click.Choice(("auto", "none") + PREVIEW_FORMATS), help="Preview video format.")
@click.option("--no-phase-stack", is_flag=True, help="Leave out the float32 phase stacks (frames x ny x nx).")
@click.option("--workers", default=None, type=click.IntRange(1, 256),
              help="Design the frames (and render their preview) as Dask tasks on a local cluster of N worker "
              "processes. Warm-started Algorithm 1 frames are a chain (each starts from the previous one): they "
              "are designed here in order and only encoded and previewed on the workers; with --cold every frame "
              "is one task.")
@click.option("--scheduler", default=None, help="As --workers, on an existing Dask scheduler (tcp://host:8786).")
def animate_cmd(scene: str, out_dir: str, frames: int, fps: float, method: str, front_shape: str | None,
                cold: bool, light_sweep: str, preview_fmt: str, no_phase_stack: bool, workers: int | None,
                scheduler: str | None) -> None:
    """Design every frame of SCENE in motion and write its SLM frame sequence and a preview.

    SCENE is a gallery name, a .toml scene file, or a scene file with a [motion] table
    of keyframes (depth offset, relief amplitude, shift; docs/animation.md). Nothing is
    written unless every frame succeeds; the folder's set is replaced in one step.
    """
    sc, geom, motion = _load(scene)
    motion = motion or Motion(((0.0, Pose()),))
    name = choose_method(sc, method)
    sweep = parse_slope(light_sweep)
    poses = motion.poses(frames)
    shape = _front_shape(front_shape)
    extra = {"source": scene, "light_sweep_tangent": sweep}
    lights = light_path(frames, sweep) if preview_fmt != "none" else None
    chain = name == "algorithm1" and not cold  # each frame warm-started from the previous one
    if (workers is not None or scheduler is not None) and not chain:
        files, shots, total = _on_dask(sc, geom, poses, lights, name, fps, shape, workers, scheduler,
                                       not no_phase_stack, extra)
        if lights is not None:
            data, fmt = _preview(sc.name, shots, lights, fps, preview_fmt)
            files[f"preview.{fmt}"] = data
        atomic_write_set(out_dir, files)
        click.echo(f"{sc.name}: {frames} frames by {name} on Dask ({'closed form' if name == 'claim1' else 'cold'}, "
                   f"each frame one task{', preview rendered by the workers' if lights is not None else ''}), "
                   f"{total:.2f} s, {len(files)} files in {out_dir}")
        return
    designs = []
    with bar("design", "frame") as progress:
        steps = Steps(progress, frames)
        for fd in design_sequence(scene_sequence(sc, motion, frames), geom, name, warm_start=not cold,
                                  front_shape=shape):
            designs.append(fd)
            steps.advance()
    if workers is not None or scheduler is not None:
        files, shots, total = _encode_on_dask(designs, poses, lights, fps, workers, scheduler, not no_phase_stack,
                                              extra)
        if lights is not None:
            data, fmt = _preview(sc.name, shots, lights, fps, preview_fmt)
            files[f"preview.{fmt}"] = data
        atomic_write_set(out_dir, files)
        design_s = sum(fd.seconds for fd in designs)
        click.echo(f"{sc.name}: {frames} frames by {name}, warm-started: designed here in order (each frame "
                   f"starts from the previous one's, so they are not parallel tasks; --cold makes each one a task), "
                   f"design {design_s:.2f} s; encoded{' and previewed' if lights is not None else ''} on Dask "
                   f"{total:.2f} s, {len(files)} files in {out_dir}")
        return
    files, index = sequence_files(designs, fps, poses=[p.to_json() for p in poses], phase_stack=not no_phase_stack,
                                  extra=extra)
    if lights is not None:
        shots = []
        with bar("preview", "frame") as progress:
            steps = Steps(progress, frames)
            for fd, lt in zip(designs, lights):
                shots.append(render_pair(fd.design, lt))
                steps.advance()
        data, fmt = _preview(sc.name, shots, lights, fps, preview_fmt)
        files[f"preview.{fmt}"] = data
    atomic_write_set(out_dir, files)
    total = sum(fd.seconds for fd in designs)
    click.echo(f"{sc.name}: {frames} frames by {name} ({'closed form' if name == 'claim1' else 'cold' if cold else 'warm-started'}), "
               f"design {total:.2f} s ({frames / total:.1f} frames/s), {len(files)} files in {out_dir}")


def _preview(name: str, shots: list, lights: list, fps: float, fmt: str) -> tuple[bytes, str]:
    """The preview video of every frame's (target, display, grid) on one colour scale."""
    vmax = max(float(max(t.max(), d.max())) for t, d, _ in shots) or 1.0
    pics = [preview_frame(t, d, g, f"{name}: frame {i}, t = {i / fps:.3f} s, light "
                          f"({lt[0]:+.4f}, {lt[1]:+.4f}), camera on axis", vmax)
            for i, ((t, d, g), lt) in enumerate(zip(shots, lights))]
    return encode_video(pics, min(fps, 30.0), fmt)


def _on_dask(sc, geom, poses, lights, method, fps, shape, workers, scheduler, phase_stack, extra):
    """Every frame designed, encoded and (with ``lights``) rendered as a Dask task; the file set once all are in."""
    import time

    from ..sweep import dask_client, sweep_animation

    t0 = time.perf_counter()
    with dask_client(workers, scheduler) as client, bar("frames", "frame") as progress:
        parts, shots = sweep_animation(sc, geom, poses, lights, method, fps, client=client, front_shape=shape,
                                       phase_stack=phase_stack, progress=progress)
    files, _ = assemble_sequence(parts, fps, geom.slm_shape, phase_stack,
                                 {**extra, "dask": {"workers": workers, "scheduler": scheduler}})
    return files, shots, time.perf_counter() - t0


def _encode_on_dask(designs, poses, lights, fps, workers, scheduler, phase_stack, extra):
    """Designed frames encoded and (with ``lights``) previewed as Dask tasks; the file set once all are in."""
    import time

    from ..sweep import dask_client, sweep_encode

    t0 = time.perf_counter()
    with dask_client(workers, scheduler) as client, bar("frames", "frame") as progress:
        parts, shots = sweep_encode(designs, poses, lights, fps, client=client, phase_stack=phase_stack,
                                    progress=progress)
    files, _ = assemble_sequence(parts, fps, designs[0].design.geometry.slm_shape, phase_stack,
                                 {**extra, "dask": {"workers": workers, "scheduler": scheduler}})
    return files, shots, time.perf_counter() - t0


COMMANDS = [animate_cmd]
