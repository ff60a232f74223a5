"""Sweeps on Dask: the frames of a sequence, and renders over lights x views, as Dask tasks.

:func:`run_tasks` maps a pure function over items on a Dask cluster: a
:class:`distributed.LocalCluster` of ``workers`` single-threaded worker
processes by default, or an existing scheduler by address. Each task is
retried ``retries`` times where it raises, and a worker lost mid-task is
replaced by its nanny while the scheduler reschedules what it held (up to
``distributed.scheduler.allowed-failures`` losses per task). Results come
back in the items' order and equal the serial run's, bit for bit where the
function is deterministic: the same function runs on the same inputs.
Nothing is written until every result is in (the callers write one file
set with :func:`passive3d.io.atomic_write_set`). A sweep never waits for
ever: each task loads its function and arguments inside the task, so one a
worker cannot load (a module it lacks) fails the sweep with a
:class:`passive3d.errors.SweepError` naming the task; a task that killed its
workers, tasks cancelled with the workers that held their inputs, and a
cluster without a worker for ``no_workers_s`` end it the same way.

* :func:`sweep_sequence` — every frame of a moving scene designed and
  encoded as one task (each frame cold: frames in parallel cannot start
  from each other; for Claim 1 the same as the sequential run).
* :func:`sweep_animation` — the same, and each frame's preview images
  (target and display under the frame's light) rendered on the worker that
  designed it, so only the images travel back, never the design; without
  phase stacks the wrapped phases (two float32 frames, ~17 MB at
  1920 x 1080) stay on the worker too.
* :func:`sweep_encode` — frames designed in order (a warm-started Algorithm 1
  sequence: a chain, each frame from the previous one, so not parallel
  tasks), each encoded and its preview rendered as one task.
* :func:`sweep_renders` — a design rendered under every light from every
  view; the design is sent to the workers once.

The heavy evaluations run their units through :func:`run_tasks` as well:
the report's sections (:func:`passive3d.report.run_report`), the real-depth
evaluation and the wave judge (``benchmarks/eval_real_depth.py``,
``benchmarks/judge_wave.py``: one task per scene and method, or per
pair). Their tasks take scene names (each worker loads and designs the scene
itself) rather than arrays. A task function from a script outside the
package is sent to the workers by value (they need only passive3d).

Dask and distributed are the optional extra ``dask``
(``pip install passive3d[dask]``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import os
import sys
import sysconfig
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import CancelledError
from typing import Any

import numpy as np

from .design.core import Design
from .dynamic.motion import Pose, posed_scene
from .dynamic.preview import render_pair
from .dynamic.sequence import FrameDesign, design_frame, encode_frame
from .errors import ConfigError, SweepError
from .geometry import DisplayGeometry
from .render import CollimatedLight, OrthographicCamera, image
from .scene import Scene

#: Task retries where a task raises (Dask's ``retries=``).
RETRIES = 2


def _require_dask():
    try:
        import distributed
    except ImportError:
        raise ConfigError("sweeps on Dask need dask and distributed: pip install 'passive3d[dask]'") from None
    return distributed


@contextlib.contextmanager
def _environ_kept(keys) -> Iterator[None]:
    """Put ``keys`` of this process's environment back as they were on exit."""
    before = {k: os.environ.get(k) for k in keys}
    try:
        yield
    finally:
        for k, v in before.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


@contextlib.contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """A Dask client: of a new local cluster (``workers`` processes), or of ``scheduler``.

    Parameters
    ----------
    workers : int, optional
        Worker processes of the local cluster (one thread each, ``NUMBA_NUM_THREADS=1``; BLAS keeps its threads); default 2.
    scheduler : str, optional
        Address of an existing scheduler (``tcp://host:8786``); then ``workers`` is not read.

    Yields
    ------
    distributed.Client
        Closed (with its cluster) on exit.
    """
    distributed = _require_dask()
    import dask

    if scheduler is not None:
        try:
            client = distributed.Client(scheduler, timeout="10s")
        except OSError as exc:
            raise ConfigError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = 2 if workers is None else int(workers)
    if n < 1:
        raise ConfigError(f"--workers must be at least 1, got {n}")
    # one thread per worker process, its compiled kernels too: n workers share the cores without
    # oversubscribing them. BLAS keeps the client's thread count (Dask would set it to 1 before the
    # workers start): the wave camera's resampling is a complex matrix product whose last bits
    # depend on how many threads BLAS splits it over (2.5e-16 relative, measured), and the
    # workers must give the serial run's numbers
    blas = {k: os.environ.get(k, str(os.cpu_count() or 1)) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                                                        "MKL_NUM_THREADS")}
    env = {"NUMBA_NUM_THREADS": "1", **blas}
    # BLAS reads its variables when numpy loads, so they go in before the spawn; the nannies set
    # them in this process's environment too (os.environ.update before each spawn, a restart
    # included), PYTHONHASHSEED, which a nanny adds to them itself, and __DASK_PARENT_PID (its
    # children's process titles): all put back as they were
    spawn = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}), **blas}
    with _environ_kept({*spawn, "PYTHONHASHSEED", "__DASK_PARENT_PID"}), dask.config.set({"distributed.nanny.pre-spawn-environ": spawn}), \
            distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                     silence_logs=logging.ERROR, env=env) as cluster, \
            distributed.Client(cluster) as client:
        yield client


def _fn_bytes(fn: Callable) -> bytes:
    """``fn`` pickled for the workers: by value where its module is a script outside the package.

    Workers import functions by their module's name; a benchmark script
    imported by its path is nowhere on theirs, so its functions (and the
    module's functions they call) travel as code. Everything else (the
    package, the standard library, installed packages) travels by name.
    """
    import cloudpickle

    name = getattr(fn, "__module__", None) or "__main__"
    module = sys.modules.get(name)
    origin = getattr(getattr(module, "__spec__", None), "origin", None)
    installed = {sysconfig.get_paths()[k] for k in ("stdlib", "platstdlib", "purelib", "platlib")}
    if (name == "__main__" or name == __package__ or name.startswith(f"{__package__}.") or module is None
            or not origin or not origin.endswith(".py") or any(origin.startswith(p + "/") for p in installed)
            or name in cloudpickle.list_registry_pickle_by_value()):
        return cloudpickle.dumps(fn)  # __main__ goes by value already; the rest is importable on the workers
    cloudpickle.register_pickle_by_value(module)
    try:
        return cloudpickle.dumps(fn)
    finally:
        cloudpickle.unregister_pickle_by_value(module)


def _task_runner() -> Callable:
    """The function every task runs: it loads its function, item and shared arguments, then calls it.

    Defined inside this function, it is pickled by value and needs nothing
    but the standard library to load on a worker. A task whose function or
    arguments do not load there (a module the worker lacks, another
    passive3d) returns ``(False, message)``: the loading happens inside the
    task, not in Dask's messages, where a worker that cannot read a task
    closes itself and its nanny with it, and the sweep waits for ever.
    """

    def run_task(item: bytes, own: bytes, fn: bytes, common: bytes) -> tuple[bool, Any]:
        import pickle

        try:
            call, arg, kwargs = pickle.loads(fn), pickle.loads(item), pickle.loads(common)
            kwargs.update(pickle.loads(own))
        except Exception as exc:  # noqa: BLE001 - any failure to load is the task's answer
            return False, f"{type(exc).__name__}: {exc}"
        return True, call(arg, **kwargs)

    return run_task


def _task_name(k: int, total: int, item: Any) -> str:
    """``task k/total (item)``, the item's repr cut to one short line."""
    text = " ".join(repr(item).split())
    return f"task {k + 1}/{total} ({text if len(text) <= 60 else text[:57] + '...'})"


#: Seconds a sweep waits on a cluster without a single worker before it gives up.
NO_WORKERS_S = 30.0


def run_tasks(fn: Callable, items: Sequence, client: Any | None = None, retries: int = RETRIES,
              progress: Callable[[int, int], None] | None = None, common: dict | None = None,
              no_workers_s: float = NO_WORKERS_S, shared: Sequence[dict] | None = None) -> list:
    """``fn(item, **common, **shared[k])`` of every ``items[k]``, as Dask tasks on ``client`` (serially without one).

    Every task's function, item and shared arguments are pickled here and
    loaded inside the task, so one that cannot be loaded on a worker fails
    that task and the sweep, naming it, rather than the worker. The sweep
    never waits for ever: a task that kills its workers
    (``distributed.scheduler.allowed-failures`` times) and a cluster left
    without workers for ``no_workers_s`` end it too.

    ``shared`` gives groups of tasks their own arguments (a scene's design
    for the tasks of that scene): each distinct dict (by identity) is
    pickled once and sent to every worker once, as ``common`` is (so a lost
    worker loses no input), and each task loads its own copy: a task sees
    what the dict held when the sweep started. Serially the tasks of a group
    get that one dict's objects.

    Parameters
    ----------
    fn : callable
        A pure, module-level function (workers import it; a script's function
        is sent by value).
    items : sequence
        One task per item.
    client : distributed.Client, optional
        Where to run; None runs the loop in this process (the serial reference).
    retries : int
        Re-runs of a task that raises.
    progress : callable(done, total), optional
        Called as results arrive.
    common : dict, optional
        Keyword arguments shared by every task, sent to the workers once.
    no_workers_s : float
        Seconds (s) without any worker on the cluster after which the sweep
        fails.
    shared : sequence of dict, optional
        Per item, more keyword arguments (``shared[k]`` for ``items[k]``; no
        name of ``common``); tasks given the same dict share its transfer.

    Returns
    -------
    list
        The results in the items' order.

    Raises
    ------
    SweepError
        A task cannot be loaded on a worker, killed its workers, or the
        cluster had no worker for ``no_workers_s``; the first such task named.
    ConfigError
        ``shared`` does not give one dict per item, or repeats a name of ``common``.
    Exception
        What a task raised, after its retries.
    """
    common = dict(common or {})
    total = len(items)
    own = [{}] * total if shared is None else list(shared)
    if len(own) != total or not all(isinstance(s, dict) for s in own):
        raise ConfigError(f"shared must give one dict of arguments per item: {len(own)} for {total} items")
    clash = sorted({k for s in {id(s): s for s in own}.values() for k in s} & set(common))
    if clash:
        raise ConfigError(f"shared and common both give {', '.join(clash)}")
    if client is None:
        out = []
        for k, it in enumerate(items):
            out.append(fn(it, **common, **own[k]))
            if progress:
                progress(k + 1, total)
        return out
    distributed = _require_dask()
    import cloudpickle
    from distributed.scheduler import KilledWorker

    items = list(items)
    groups = {id(s): s for s in own}  # each distinct dict once
    try:  # scatter waits for a worker
        fn_key, common_key = client.scatter([_fn_bytes(fn), cloudpickle.dumps(common)], broadcast=True, hash=False,
                                            timeout=no_workers_s)
        group_keys = dict(zip(groups, client.scatter([cloudpickle.dumps(s) for s in groups.values()],
                                                     broadcast=True, hash=False, timeout=no_workers_s)))
    except TimeoutError:
        raise SweepError(f"no Dask worker joined within {no_workers_s:g} s: the {total} tasks never ran") from None
    futures = client.map(_task_runner(), [cloudpickle.dumps(it) for it in items], [group_keys[id(s)] for s in own],
                         retries=retries, pure=False, fn=fn_key, common=common_key)
    order = {f.key: k for k, f in enumerate(futures)}
    results: list = [None] * total
    done = 0
    ac = distributed.as_completed(futures)
    workers_seen = time.monotonic()
    checked = 0.0
    try:
        while done < total:
            batch = ac.next_batch(block=False)
            if not batch:
                now = time.monotonic()
                if now - checked >= 1.0:
                    checked = now
                    if client.nthreads():
                        workers_seen = now
                    elif now - workers_seen > no_workers_s:
                        k = min(order[f.key] for f in futures if not f.done())
                        raise SweepError(f"{_task_name(k, total, items[k])} and {total - done - 1} more never ran: "
                                         f"the Dask cluster has had no worker for {no_workers_s:g} s (a worker that "
                                         "cannot read its task message closes itself and its nanny)")
                time.sleep(0.05)
                continue
            for fut in batch:
                k = order[fut.key]
                try:
                    loaded, value = fut.result()
                except CancelledError as exc:
                    raise SweepError(f"{_task_name(k, total, items[k])} was cancelled by the Dask scheduler "
                                     f"({getattr(exc, 'reason', None) or 'no reason given'}): the workers that held "
                                     "its inputs are gone") from None
                except KilledWorker as exc:
                    raise SweepError(f"{_task_name(k, total, items[k])} was running on {exc.allowed_failures + 1} "
                                     "workers that died; Dask gives it up (distributed.scheduler.allowed-failures)"
                                     ) from None
                if not loaded:
                    raise SweepError(f"{_task_name(k, total, items[k])} cannot be loaded on a Dask worker: {value} "
                                     "(the workers need the packages and modules this process has)")
                results[k] = value
                done += 1
                if progress:
                    progress(done, total)
    finally:
        if done < total:
            client.cancel(futures)
    return results


def frame_task(item: tuple[int, Pose], scene: Scene, geometry: DisplayGeometry, method: str, fps: float,
               front_shape: tuple[int, int] | None = None) -> tuple[dict[str, bytes], dict, dict[str, np.ndarray]]:
    """One frame of a moving scene, designed (cold) and encoded: :func:`passive3d.dynamic.sequence.encode_frame`'s result.

    Parameters
    ----------
    item : (index, Pose)
        Frame number and its pose.
    scene : Scene
        The scene at pose 0.
    geometry : DisplayGeometry
        The display.
    method : {"claim1", "algorithm1"}
        Design method.
    fps : float
        Display rate (frames/s).
    front_shape : (ny, nx), optional
        Algorithm 1's front grid.

    Returns
    -------
    files, entry, wrapped
        As :func:`passive3d.dynamic.sequence.encode_frame`.
    """
    i, pose = item
    t0 = time.perf_counter()
    design, sol = design_frame(posed_scene(scene, pose, i), geometry, method, None, front_shape)
    fd = FrameDesign(i, design, None, time.perf_counter() - t0, False)
    return encode_frame(fd, fps, None, pose.to_json())


def sweep_sequence(scene: Scene, geometry: DisplayGeometry, poses: Sequence[Pose], method: str, fps: float,
                   client: Any | None = None, front_shape: tuple[int, int] | None = None,
                   progress: Callable[[int, int], None] | None = None) -> list:
    """Every frame of a moving scene as one task each (see :func:`frame_task`).

    Parameters
    ----------
    scene : Scene
        The scene at pose 0.
    geometry : DisplayGeometry
        The display.
    poses : sequence of Pose
        One per frame.
    method : {"claim1", "algorithm1"}
        Design method.
    fps : float
        Display rate (frames/s).
    client : distributed.Client, optional
        None: serially in this process.
    front_shape : (ny, nx), optional
        Algorithm 1's front grid.
    progress : callable(done, total), optional
        Called as frames arrive.

    Returns
    -------
    list
        :func:`passive3d.dynamic.sequence.encode_frame` results in frame order (for
        :func:`passive3d.dynamic.sequence.assemble_sequence`).
    """
    return run_tasks(frame_task, list(enumerate(poses)), client, progress=progress,
                     common={"scene": scene, "geometry": geometry, "method": method, "fps": fps,
                             "front_shape": front_shape})


def animation_task(item: tuple[int, Pose, tuple[float, float] | None], scene: Scene, geometry: DisplayGeometry,
                   method: str, fps: float, front_shape: tuple[int, int] | None = None, phase_stack: bool = True,
                   estimator: str = "auto") -> tuple[tuple[dict[str, bytes], dict, dict[str, np.ndarray]], tuple | None]:
    """One frame designed (cold) and encoded, and its preview images rendered where it was designed.

    Parameters
    ----------
    item : (index, Pose, light or None)
        Frame number, its pose and the preview light's direction (tangents;
        None: no preview images).
    scene : Scene
        The scene at pose 0.
    geometry : DisplayGeometry
        The display.
    method : {"claim1", "algorithm1"}
        Design method.
    fps : float
        Display rate (frames/s).
    front_shape : (ny, nx), optional
        Algorithm 1's front grid.
    phase_stack : bool
        Send the wrapped phases back (False: an empty dict in their place,
        ~17 MB less per 1920 x 1080 frame).
    estimator : str
        Of the preview images (:func:`passive3d.dynamic.preview.render_pair`).

    Returns
    -------
    part : (files, entry, wrapped)
        As :func:`passive3d.dynamic.sequence.encode_frame`.
    shot : (target, display, grid) or None
        :func:`passive3d.dynamic.preview.render_pair` of the frame's design.
    """
    i, pose, light = item
    t0 = time.perf_counter()
    design, _ = design_frame(posed_scene(scene, pose, i), geometry, method, None, front_shape)
    fd = FrameDesign(i, design, None, time.perf_counter() - t0, False)
    return encode_task((fd, pose.to_json(), light), fps, phase_stack, estimator)


def sweep_animation(scene: Scene, geometry: DisplayGeometry, poses: Sequence[Pose],
                    lights: Sequence[tuple[float, float]] | None, method: str, fps: float, client: Any | None = None,
                    front_shape: tuple[int, int] | None = None, phase_stack: bool = True,
                    progress: Callable[[int, int], None] | None = None) -> tuple[list, list]:
    """Every frame of a moving scene and its preview images as one task each (see :func:`animation_task`).

    Parameters
    ----------
    scene : Scene
        The scene at pose 0 (sent to the workers once).
    geometry : DisplayGeometry
        The display.
    poses : sequence of Pose
        One per frame.
    lights : sequence of (lx, ly), optional
        The preview light of each frame (:func:`passive3d.dynamic.preview.light_path`); None: no preview.
    method : {"claim1", "algorithm1"}
        Design method.
    fps : float
        Display rate (frames/s).
    client : distributed.Client, optional
        None: serially in this process.
    front_shape : (ny, nx), optional
        Algorithm 1's front grid.
    phase_stack : bool
        Whether the wrapped phases come back (for the phase stacks).
    progress : callable(done, total), optional
        Called as frames arrive.

    Returns
    -------
    parts : list
        :func:`passive3d.dynamic.sequence.encode_frame` results in frame order.
    shots : list
        ``(target, display, grid)`` per frame, or None per frame without ``lights``.
    """
    if lights is not None and len(lights) != len(poses):
        raise ConfigError(f"{len(lights)} preview lights for {len(poses)} frames")
    items = [(i, p, None if lights is None else tuple(lights[i])) for i, p in enumerate(poses)]
    out = run_tasks(animation_task, items, client, progress=progress,
                    common={"scene": scene, "geometry": geometry, "method": method, "fps": fps,
                            "front_shape": front_shape, "phase_stack": phase_stack})
    return [part for part, _ in out], [shot for _, shot in out]


def encode_task(item: tuple[FrameDesign, dict | None, tuple[float, float] | None], fps: float,
                phase_stack: bool = True, estimator: str = "auto"
                ) -> tuple[tuple[dict[str, bytes], dict, dict[str, np.ndarray]], tuple | None]:
    """One designed frame encoded, and its preview images rendered: :func:`animation_task` without the design.

    Parameters
    ----------
    item : (FrameDesign, pose or None, light or None)
        The frame, its pose (JSON, for its sidecar) and the preview light's
        direction (tangents; None: no preview images).
    fps : float
        Display rate (frames/s).
    phase_stack : bool
        Send the wrapped phases back (False: an empty dict in their place).
    estimator : str
        Of the preview images (:func:`passive3d.dynamic.preview.render_pair`).

    Returns
    -------
    part : (files, entry, wrapped)
        As :func:`passive3d.dynamic.sequence.encode_frame`.
    shot : (target, display, grid) or None
        :func:`passive3d.dynamic.preview.render_pair` of the frame's design.
    """
    fd, pose, light = item
    files, entry, wrapped = encode_frame(fd, fps, None, pose)
    shot = None if light is None else render_pair(fd.design, light, estimator)
    return (files, entry, wrapped if phase_stack else {}), shot


def sweep_encode(frames: Sequence[FrameDesign], poses: Sequence[Pose], lights: Sequence[tuple[float, float]] | None,
                 fps: float, client: Any | None = None, phase_stack: bool = True,
                 progress: Callable[[int, int], None] | None = None) -> tuple[list, list]:
    """Frames designed elsewhere (in order, warm-started), each encoded and previewed as one task.

    A warm-started sequence is a chain: each Algorithm 1 frame starts from the
    previous frame's front solution and refines its back layer, so its
    frames cannot be designed as parallel tasks. They are designed in order
    by :func:`passive3d.dynamic.sequence.design_sequence` (the serial
    command's designs, bit for bit), and only their encoding and preview
    renders, independent per frame, run here as tasks (each design is sent
    to its worker, its front solution left out).

    Parameters
    ----------
    frames : sequence of FrameDesign
        The designed frames, in order.
    poses : sequence of Pose
        One per frame (for the sidecars).
    lights : sequence of (lx, ly), optional
        The preview light of each frame; None: no preview.
    fps : float
        Display rate (frames/s).
    client : distributed.Client, optional
        None: serially in this process.
    phase_stack : bool
        Whether the wrapped phases come back (for the phase stacks).
    progress : callable(done, total), optional
        Called as frames arrive.

    Returns
    -------
    parts : list
        :func:`passive3d.dynamic.sequence.encode_frame` results in frame order.
    shots : list
        ``(target, display, grid)`` per frame, or None per frame without ``lights``.
    """
    if len(poses) != len(frames) or (lights is not None and len(lights) != len(frames)):
        raise ConfigError(f"{len(frames)} frames, {len(poses)} poses and "
                          f"{'no' if lights is None else len(lights)} preview lights: one of each per frame")
    items = [(dataclasses.replace(fd, front=None), p.to_json(), None if lights is None else tuple(lights[k]))
             for k, (fd, p) in enumerate(zip(frames, poses))]
    out = run_tasks(encode_task, items, client, progress=progress, common={"fps": fps, "phase_stack": phase_stack})
    return [part for part, _ in out], [shot for _, shot in out]


def render_task(item: tuple[tuple[float, float], tuple[float, float]], design: Design,
                estimator: str = "auto") -> np.ndarray:
    """The display of ``design`` under a collimated light seen by a telecentric camera.

    Parameters
    ----------
    item : ((lx, ly), (vx, vy))
        Light direction and view direction (tangents).
    design : Design
        The design.
    estimator : str
        Passed to :func:`passive3d.render.image`.

    Returns
    -------
    ndarray
        Radiance ratios on the design's default pixel grid.
    """
    light, view = item
    return image(design, CollimatedLight(light), OrthographicCamera(view), side="display",
                 estimator=estimator).values


def sweep_renders(design: Design, lights: Sequence[tuple[float, float]], views: Sequence[tuple[float, float]],
                  client: Any | None = None, estimator: str = "auto",
                  progress: Callable[[int, int], None] | None = None) -> np.ndarray:
    """The display of ``design`` under every light from every view.

    Parameters
    ----------
    design : Design
        Sent to the workers once.
    lights, views : sequence of (x, y) tangents
        Light and camera directions.
    client : distributed.Client, optional
        None: serially in this process.
    estimator : str
        Passed to :func:`passive3d.render.image`.
    progress : callable(done, total), optional
        Called as images arrive.

    Returns
    -------
    ndarray, shape (len(lights), len(views), ny, nx)
        Radiance ratios.
    """
    items = [(tuple(lt), tuple(v)) for lt in lights for v in views]
    imgs = run_tasks(render_task, items, client, progress=progress, common={"design": design, "estimator": estimator})
    return np.stack(imgs).reshape(len(lights), len(views), *imgs[0].shape)
