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
set with :func:`passive3d.io.atomic_write_set`).

* :func:`sweep_sequence` — every frame of a moving scene designed and
  encoded as one task (each frame cold: frames in parallel cannot start
  from each other; for Claim 1 the same as the sequential run).
* :func:`sweep_renders` — a design rendered under every light from every
  view; the design is sent to the workers once.

Dask and distributed are the optional extra ``dask``
(``pip install passive3d[dask]``).
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np

from .design.core import Design
from .dynamic.motion import Pose, posed_scene
from .dynamic.sequence import FrameDesign, design_frame, encode_frame
from .errors import ConfigError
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
def dask_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """A Dask client: of a new local cluster (``workers`` processes), or of ``scheduler``.

    Parameters
    ----------
    workers : int, optional
        Worker processes of the local cluster (one thread each, ``NUMBA_NUM_THREADS=1``); default 2.
    scheduler : str, optional
        Address of an existing scheduler (``tcp://host:8786``); then ``workers`` is not read.

    Yields
    ------
    distributed.Client
        Closed (with its cluster) on exit.
    """
    distributed = _require_dask()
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
    # oversubscribing them
    env = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    with distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=logging.ERROR, env=env) as cluster, \
            distributed.Client(cluster) as client:
        yield client


def run_tasks(fn: Callable, items: Sequence, client: Any | None = None, retries: int = RETRIES,
              progress: Callable[[int, int], None] | None = None, common: dict | None = None) -> list:
    """``[fn(item, **common) for item in items]``, as Dask tasks on ``client`` (serially without one).

    Parameters
    ----------
    fn : callable
        A pure, module-level function (workers import it).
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

    Returns
    -------
    list
        The results in the items' order.
    """
    common = dict(common or {})
    total = len(items)
    if client is None:
        out = []
        for k, it in enumerate(items):
            out.append(fn(it, **common))
            if progress:
                progress(k + 1, total)
        return out
    distributed = _require_dask()
    shared = {k: client.scatter(v, broadcast=True) if isinstance(v, (Scene, Design, np.ndarray)) else v
              for k, v in common.items()}
    futures = client.map(fn, list(items), retries=retries, pure=False, **shared)
    order = {f.key: k for k, f in enumerate(futures)}
    results: list = [None] * total
    done = 0
    for fut in distributed.as_completed(futures):
        results[order[fut.key]] = fut.result()
        done += 1
        if progress:
            progress(done, total)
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
    import time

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
