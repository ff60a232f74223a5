"""Ctrl-C and kill -9 during ``passive3d slm``: one line, and the old frame set or the new one."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from passive3d.design.methods import get_method
from passive3d.designfile import save_design
from passive3d.scene import gallery


def _cli(*args, **kw):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    return subprocess.Popen([sys.executable, "-m", "passive3d", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=env, **kw)


def _concurrently(*jobs):
    """Run the callables ``jobs`` in threads at once; their results in order (a failure re-raised).

    The trials below spend most of their time waiting on command lines (Python's start, the
    writers' announced delays), so independent ones share the wall clock. Each chain of trials
    still runs in order in its own output folder.
    """
    with ThreadPoolExecutor(max_workers=len(jobs)) as pool:
        futures = [pool.submit(job) for job in jobs]
        return [f.result() for f in futures]


def _ok(*args):
    """A command line that must succeed (a callable for :func:`_concurrently`)."""
    def job():
        proc = _cli(*args)
        assert proc.wait(timeout=300) == 0, proc.stderr.read()
    return job


@pytest.fixture(scope="module")
def frame_sets(tmp_path_factory):
    """Two designs and the complete frame set of each (bytes by file name)."""
    root = tmp_path_factory.mktemp("interrupt")
    names = ("bunny-front", "bunny-behind")
    paths = []
    for name in names:
        scene, disp = gallery.load(name)
        paths.append(save_design(get_method(gallery.GALLERY[name].method)(scene, disp), root / f"{name}.npz"))
    _concurrently(*(_ok("slm", str(p), "-o", str(root / f"ref-{name}")) for name, p in zip(names, paths)))
    sets = [{f.name: f.read_bytes() for f in (root / f"ref-{name}").iterdir()} for name in names]
    return root, paths, sets


def _which_set(folder: Path, sets) -> int:
    have = {f.name: f.read_bytes() for f in folder.iterdir()}
    for i, s in enumerate(sets):
        if have == s:
            return i
    raise AssertionError(f"a mix: {sorted(have)} matches neither complete set")


#: Independent chains of trials (own output folder each) that run at once; the trials of a chain
#: follow each other over its folder, as a user's repeated runs would.
SLM_LANES = 2


def _slm_lane(root: Path, paths, sets, how, lane: int, delays) -> set:
    out = root / f"live-{how.name}-{lane}"
    shutil.copytree(root / "ref-bunny-front", out)  # the first design's whole set, as its run wrote it
    seen = set()
    for j, delay in enumerate(delays):  # the designs alternate over the folder
        proc = _cli("slm", str(paths[(j + 1) % 2]), "-o", str(out))
        time.sleep(delay)
        proc.send_signal(how)
        rc = proc.wait(timeout=120)
        err = proc.stderr.read().decode()
        assert "Traceback" not in err, err
        if how == signal.SIGINT:
            assert rc in (0, 130, -signal.SIGINT), (rc, err)
            assert rc != 130 or err.strip().splitlines()[-1] == "interrupted"
        seen.add(_which_set(out, sets))
    leftovers = [p.name for p in root.iterdir() if p.name.startswith(f".{out.name}.")
                 and not p.name.endswith(".lock")]
    done = _cli("slm", str(paths[1]), "-o", str(out))
    assert done.wait(timeout=300) == 0
    assert _which_set(out, sets) == 1
    assert not [p.name for p in root.iterdir() if p.name.startswith(f".{out.name}.")
                and not p.name.endswith(".lock")], leftovers
    return seen


@pytest.mark.slow
@pytest.mark.parametrize("how", [signal.SIGINT, signal.SIGKILL], ids=["ctrl-c", "kill-9"])
def test_interrupted_slm_leaves_a_whole_set_and_one_line(frame_sets, how):
    root, paths, sets = frame_sets
    delays = [float(d) for d in np.random.default_rng(3).uniform(0.0, 2.0, 10)]  # 10 signals in all
    _concurrently(*(lambda lane=lane: _slm_lane(root, paths, sets, how, lane, delays[lane::SLM_LANES])
                    for lane in range(SLM_LANES)))


# -- ``passive3d design``: interrupted inside its output write ----------------------------------

#: Run the command line with every ``os.fsync`` and ``os.rename`` announced on a marks file and
#: slowed by a delay first, so that a signal sent after the k-th mark lands inside the set's write
#: (after a file's bytes, before its fsync; before / after the swap). With ``P3D_NO_EXCHANGE`` the
#: writer takes the two-rename path of systems without an atomic exchange. Test-only: the
#: library is not changed.
_HOOK = r"""
import os, sys, time
marks, delay = os.environ["P3D_MARKS"], float(os.environ["P3D_DELAY"])
def announce(word):
    with open(marks, "a") as fh:
        fh.write(word + "\n")
    time.sleep(delay)
real_fsync, real_rename = os.fsync, os.rename
def fsync(fd):
    announce("fsync")
    real_fsync(fd)
def rename(a, b, **kw):
    announce("rename")
    real_rename(a, b, **kw)
os.fsync, os.rename = fsync, rename
if os.environ.get("P3D_NO_EXCHANGE"):
    import passive3d.io
    passive3d.io._exchange = lambda a, b: False
from passive3d.cli import main
sys.exit(main())
"""

_TINY = """
[scene]
name = "tiny"
description = "a glossy plane"
dot_size = "80 um"
samples_per_dot = 4
size = ["1.6 mm", "3.2 mm"]

[depth]
source = "plane"
depth = "34 mm"

[[brdf]]
name = "glossy"
beta = 0.008

[materials]
default = "glossy"

[display]
preset = "prototype"
slm_shape = [270, 480]
slm_pitch = "8 um"
"""
#: The two designs whose sets replace each other: the default base depth, and another one.
_OPTIONS = ([], ["--depth", "34.2 mm"])
_DELAY = 0.4


def _hooked(args, marks: Path, no_exchange: bool):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path), P3D_MARKS=str(marks), P3D_DELAY=str(_DELAY))
    if no_exchange:
        env["P3D_NO_EXCHANGE"] = "1"
    return subprocess.Popen([sys.executable, "-c", _HOOK, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=env)


def _design_set(folder: Path) -> dict:
    """The set as a reader compares it: the design's bytes, and its report without the run's timings."""
    import json
    have = {f.name: f.read_bytes() for f in folder.iterdir()}
    if "tiny.slopes.json" in have:
        rep = json.loads(have["tiny.slopes.json"])
        rep.pop("timings_s", None)
        have["tiny.slopes.json"] = json.dumps(rep, sort_keys=True).encode()
    return have


@pytest.fixture(scope="module")
def design_sets(tmp_path_factory):
    root = tmp_path_factory.mktemp("design-interrupt")
    scene = root / "tiny.toml"
    scene.write_text(_TINY)
    _concurrently(*(_ok("design", str(scene), "-o", str(root / f"ref{k}"), *opts) for k, opts in enumerate(_OPTIONS)))
    sets = [_design_set(root / f"ref{k}") for k in range(len(_OPTIONS))]
    assert sets[0]["tiny.npz"] != sets[1]["tiny.npz"] and sorted(sets[0]) == sorted(sets[1])

    def count(no_exchange):  # how many marks a whole write over a set makes, on each path
        m, folder = root / f"count-{no_exchange}.marks", root / f"count-{no_exchange}"
        assert _cli("design", str(scene), "-o", str(folder), *_OPTIONS[0]).wait(timeout=300) == 0
        proc = _hooked(["design", str(scene), "-o", str(folder), *_OPTIONS[1]], m, no_exchange)
        assert proc.wait(timeout=300) == 0, proc.stderr.read()
        return m.read_text().split()
    marks = dict(zip((False, True), _concurrently(lambda: count(False), lambda: count(True))))
    return root, scene, sets, marks


def _wait_marks(path: Path, k: int, proc, timeout: float = 120.0) -> None:
    t0 = time.perf_counter()
    while not (path.exists() and len(path.read_text().split()) >= k):
        assert proc.poll() is None, proc.stderr.read()
        assert time.perf_counter() - t0 < timeout
        time.sleep(0.01)


#: Chains of trials over their own folders that run at once (trial k in chain k mod DESIGN_LANES).
DESIGN_LANES = 3


def _design_lane(root, scene, sets, how, no_exchange, lane, trials):
    """Signals after mark k of a write, for each (k, delay) of ``trials``, over one folder in turn."""
    from passive3d.io import clean_leftovers
    out = root / f"live-{how.name}-{no_exchange}-{lane}"
    shutil.copytree(root / "ref0", out)  # the first design's set, as its run wrote it
    current, seen = 0, []
    for k, delay in trials:
        new = 1 - current
        m = root / f"trial-{how.name}-{no_exchange}-{k}.marks"
        proc = _hooked(["design", str(scene), "-o", str(out), *_OPTIONS[new]], m, no_exchange)
        _wait_marks(m, k, proc)
        time.sleep(delay)  # inside the delay after mark k
        proc.send_signal(how)
        rc = proc.wait(timeout=120)
        err = proc.stderr.read().decode()
        assert "Traceback" not in err, err
        if how == signal.SIGINT:
            assert rc == 130 and err.strip() == "interrupted", (k, rc, err)
            # Ctrl-C cleans up after itself: no staged or aside folder is left
            assert not [p.name for p in root.iterdir() if p.name.startswith(f".{out.name}.")
                        and not p.name.endswith(".lock")], k
        else:
            assert rc == -signal.SIGKILL
            clean_leftovers(out)  # what the next write of the folder does first
        have = _design_set(out)
        assert have in sets, (k, sorted(have))  # the old set or the new one, never a mix, never nothing
        current = sets.index(have)
        seen.append((k, current == new))
    assert not [p.name for p in root.iterdir() if p.name.startswith(f".{out.name}.") and not p.name.endswith(".lock")]
    return seen


@pytest.mark.slow
@pytest.mark.parametrize("no_exchange", [False, True], ids=["exchange", "two-renames"])
@pytest.mark.parametrize("how", [signal.SIGINT, signal.SIGKILL], ids=["ctrl-c", "kill-9"])
def test_interrupted_design_write_leaves_the_old_set_or_the_new_one(design_sets, how, no_exchange):
    root, scene, sets, marks = design_sets
    n = len(marks[no_exchange])
    assert marks[no_exchange].count("fsync") >= 3  # both files and the staged folder, at least
    rng = np.random.default_rng(11)
    # after every mark of the write: a kill lands inside it
    trials = [(k, float(rng.uniform(0.0, 0.8 * _DELAY))) for k in range(1, n + 1)]
    lanes = _concurrently(*(lambda lane=lane: _design_lane(root, scene, sets, how, no_exchange, lane,
                                                           trials[lane::DESIGN_LANES])
                            for lane in range(min(DESIGN_LANES, n))))
    seen = sorted(s for lane in lanes for s in lane)
    assert [k for k, _ in seen] == list(range(1, n + 1))
    # the kills landed on both sides of the swap: some left the old set, some the new one
    assert any(landed for _, landed in seen) and not all(landed for _, landed in seen), seen


@pytest.mark.slow
@pytest.mark.parametrize("command", ["design", "scene-list"])
def test_ctrl_c_in_the_first_second_is_one_line(design_sets, command):
    """A Ctrl-C while Python starts, the stages load or kernels compile: 'interrupted', never a traceback."""
    root, scene, _, _ = design_sets
    args = ["design", str(scene), "-o", str(root / "early")] if command == "design" else ["scene", "list"]
    outcomes = []
    for delay in np.linspace(0.0, 1.0, 11):
        proc = _cli(*args)
        time.sleep(float(delay))
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=120)
        err = proc.stderr.read().decode()
        assert "Traceback" not in err, (delay, err)
        # before main handles SIGINT the process just ends (-2, nothing printed); once main runs, one
        # line. Under ``python -m`` the interpreter may also end a run that printed it by SIGINT (-2,
        # which a shell reports as 130, as it does exit code 130)
        assert rc in (0, 130, -signal.SIGINT), (delay, rc, err)
        assert err.strip() in ("", "interrupted") if rc else True, (delay, err)
        assert rc != 130 or err.strip() == "interrupted", (delay, err)
        outcomes.append(rc)
    assert any(rc in (130, -signal.SIGINT) for rc in outcomes), outcomes  # some landed while it ran


@pytest.fixture(scope="module")
def slm_sets(design_sets):
    """The frame sets of the two tiny designs (written once, for both signals)."""
    root, _, _, _ = design_sets
    designs = [root / f"ref{k}" / "tiny.npz" for k in range(2)]
    refs = [root / f"slm-ref{k}" for k in range(2)]
    _concurrently(*(_ok("slm", str(d), "-o", str(r)) for d, r in zip(designs, refs)))
    sets = [{f.name: f.read_bytes() for f in r.iterdir()} for r in refs]
    assert sets[0]["front.npy"] != sets[1]["front.npy"] or sets[0]["back.npy"] != sets[1]["back.npy"]
    return root, designs, refs, sets


def _slm_write_lane(root, designs, refs, sets, how, lane, ks):
    from passive3d.io import clean_leftovers
    out = root / f"slm-live-{how.name}-{lane}"
    shutil.copytree(refs[0], out)  # the first design's frames, as its run wrote them
    current, seen = 0, []
    for k in ks:
        new = 1 - current
        m = root / f"slm-trial-{how.name}-{k}.marks"
        proc = _hooked(["slm", str(designs[new]), "-o", str(out)], m, False)
        _wait_marks(m, k, proc)
        time.sleep(0.5 * _DELAY)
        proc.send_signal(how)
        rc = proc.wait(timeout=120)
        err = proc.stderr.read().decode()
        assert "Traceback" not in err, err
        if how == signal.SIGINT:
            assert rc == 130 and err.strip() == "interrupted", (k, rc, err)
        else:
            clean_leftovers(out)
        have = {f.name: f.read_bytes() for f in out.iterdir()}
        assert have in sets, (k, sorted(have))
        current = sets.index(have)
        seen.append((k, current == new))
    assert not [p.name for p in root.iterdir() if p.name.startswith(f".{out.name}.") and not p.name.endswith(".lock")]
    return seen


#: Chains of signalled ``slm`` writes that run at once (the k of chain j: ks[j::SLM_WRITE_LANES]).
SLM_WRITE_LANES = 2


@pytest.mark.slow
@pytest.mark.parametrize("how", [signal.SIGINT, signal.SIGKILL], ids=["ctrl-c", "kill-9"])
def test_interrupted_slm_write_leaves_the_old_frames_or_the_new_ones(slm_sets, how):
    """As for ``design``: signals after chosen marks of the frame set's write (10 files, one swap)."""
    root, designs, refs, sets = slm_sets
    n = len(sets[0]) + 2  # one fsync per file, the staged folder's and the parent's
    ks = (1, n // 2, n - 2, n - 1, n)  # after the first file, mid-set, before and after the swap
    lanes = _concurrently(*(lambda lane=lane: _slm_write_lane(root, designs, refs, sets, how, lane,
                                                              ks[lane::SLM_WRITE_LANES])
                            for lane in range(SLM_WRITE_LANES)))
    seen = [s for lane in lanes for s in lane]
    assert sorted(k for k, _ in seen) == sorted(ks)
    assert any(landed for _, landed in seen) and not all(landed for _, landed in seen), seen
