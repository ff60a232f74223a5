"""Sweeps on Dask: a two-worker local cluster gives the serial results; a killed worker is survived."""

from __future__ import annotations

import dataclasses
import functools
import importlib
import os
import signal
import sys
import time

import numpy as np
import pytest

pytest.importorskip("distributed")

from passive3d.design import claim1  # noqa: E402
from passive3d.dynamic import Motion, Pose  # noqa: E402
from passive3d.errors import ConfigError, SweepError  # noqa: E402
from passive3d.scene import gallery  # noqa: E402
from passive3d.sweep import dask_client, run_tasks, sweep_renders, sweep_sequence  # noqa: E402


def small_bunny():
    scene, geom = gallery.load("bunny-front")
    return scene, dataclasses.replace(geom, slm_shape=(660, 900))


@pytest.fixture(scope="module")
def client():
    with dask_client(workers=2) as c:
        yield c


def _same_frames(a, b):
    assert len(a) == len(b)
    for (fa, ea, wa), (fb, eb, wb) in zip(a, b):
        assert set(fa) == set(fb)
        for name in fa:
            if name.endswith(".png"):
                assert fa[name] == fb[name], name
        for layer in wa:
            assert np.array_equal(wa[layer], wb[layer])
        assert ea["pose"] == eb["pose"] and ea["index"] == eb["index"]


def test_two_worker_cluster_gives_the_serial_results(client):
    scene, geom = small_bunny()
    poses = Motion(((0.0, Pose(amplitude=0.3)), (1.0, Pose(0.2e-3, 1.0, (0.3e-3, 0.0))))).poses(4)
    serial = sweep_sequence(scene, geom, poses, "claim1", 30.0)
    seen = []
    on_dask = sweep_sequence(scene, geom, poses, "claim1", 30.0, client=client,
                             progress=lambda done, total: seen.append((done, total)))
    _same_frames(serial, on_dask)
    assert seen[-1] == (4, 4)
    design = claim1(scene, geom)
    lights, views = [(-0.01, 0.0), (0.01, 0.0)], [(0.0, 0.0)]
    ser = sweep_renders(design, lights, views, estimator="hitplane")
    par = sweep_renders(design, lights, views, client=client, estimator="hitplane")
    assert ser.shape[:2] == (2, 1) and np.array_equal(ser, par)


def test_a_worker_killed_mid_sweep_is_survived(client):
    scene, geom = small_bunny()
    poses = Motion(((0.0, Pose(amplitude=0.2)), (1.0, Pose()))).poses(6)
    serial = sweep_sequence(scene, geom, poses, "claim1", 30.0)
    pids = list(client.run(os.getpid).values())
    killed = []

    def kill_one(done, total):
        if done == 1 and not killed:
            os.kill(pids[0], signal.SIGKILL)  # the nanny starts a new worker; its tasks are rescheduled
            killed.append(pids[0])

    on_dask = sweep_sequence(scene, geom, poses, "claim1", 30.0, client=client, progress=kill_one)
    assert killed
    _same_frames(serial, on_dask)
    assert pids[0] not in client.run(os.getpid).values()  # that worker is gone, its task ran elsewhere


def test_serial_path_without_a_client():
    assert run_tasks(abs, [-1, 2, -3]) == [1, 2, 3]


def _affine(item, factor, offset):
    return item * factor + offset


def test_shared_arguments_by_group_give_each_task_its_group(client):
    two, ten = {"factor": 2}, {"factor": np.full(3, 10)}  # an array: a group is sent whole, once
    items, shared = [1, 2, 3], [two, ten, two]
    serial = run_tasks(_affine, items, common={"offset": 1}, shared=shared)
    on_dask = run_tasks(_affine, items, client, common={"offset": 1}, shared=shared)
    for want, s, d in zip([3, np.full(3, 21), 7], serial, on_dask):
        assert np.array_equal(s, want) and np.array_equal(d, want)
    with pytest.raises(ConfigError, match=r"^shared must give one dict of arguments per item: 2 for 3 items$"):
        run_tasks(_affine, items, shared=[two, ten])
    with pytest.raises(ConfigError, match=r"^shared and common both give factor$"):
        run_tasks(_affine, items, client, common={"factor": 1, "offset": 0}, shared=shared)


def test_a_task_that_cannot_be_loaded_on_a_worker_fails_naming_it(client, tmp_path, monkeypatch):
    # a module this process imports after the workers started: they cannot import it
    (tmp_path / "here_only.py").write_text("def inc(x):\n    return x + 1\n\n\nclass Item:\n"
                                           "    def __repr__(self):\n        return 'Item()'\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "here_only", raising=False)
    here_only = importlib.import_module("here_only")
    try:
        with pytest.raises(SweepError, match=r"^task 2/2 \(Item\(\)\) cannot be loaded on a Dask worker: "
                                             r"ModuleNotFoundError: No module named 'here_only'"):
            run_tasks(abs, [-1, here_only.Item()], client)
        # a function by name (a partial of it is pickled by reference): the same, for the first task
        with pytest.raises(SweepError, match=r"^task 1/2 \(3\) cannot be loaded .*No module named 'here_only'"):
            run_tasks(functools.partial(here_only.inc), [3, 4], client)
    finally:
        sys.modules.pop("here_only", None)
    assert run_tasks(abs, [-5, 6], client) == [5, 6]  # the cluster lost nothing


def _close_worker_and_nanny(item):
    """What a worker does that cannot read a task message: it closes, and its nanny with it."""
    import distributed

    worker = distributed.get_worker()
    worker.loop.add_callback(worker.close, nanny=True, reason="test")
    time.sleep(60)


def test_a_cluster_left_without_workers_ends_the_sweep_and_its_variables_go(monkeypatch):
    monkeypatch.delenv("PYTHONHASHSEED", raising=False)
    before = dict(os.environ)
    with dask_client(workers=2) as c:
        assert os.environ.get("PYTHONHASHSEED") == "6640"  # what each nanny sets here before it spawns
        t0 = time.monotonic()
        # the scattered inputs went with the workers: the scheduler cancels the tasks, the sweep names one
        with pytest.raises(SweepError, match=r"^task [12]/2 \([12]\) was cancelled by the Dask scheduler "
                                             r"\(already forgotten\): the workers that held its inputs are gone$"):
            run_tasks(_close_worker_and_nanny, [1, 2], c, no_workers_s=2.0)
        assert time.monotonic() - t0 < 15
    assert dict(os.environ) == before  # the nannies' variables are gone with them


def test_a_cluster_without_workers_ends_the_sweep_in_its_bound():
    import distributed

    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as c:
        t0 = time.monotonic()
        with pytest.raises(SweepError, match=r"^no Dask worker joined within 1 s: the 3 tasks never ran$"):
            run_tasks(abs, [1, 2, 3], c, no_workers_s=1.0)
        assert time.monotonic() - t0 < 5
