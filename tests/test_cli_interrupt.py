"""Ctrl-C and kill -9 during ``passive3d slm``: one line, and the old frame set or the new one."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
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


@pytest.fixture(scope="module")
def frame_sets(tmp_path_factory):
    """Two designs and the complete frame set of each (bytes by file name)."""
    root = tmp_path_factory.mktemp("interrupt")
    sets, paths = [], []
    for name in ("bunny-front", "bunny-behind"):
        scene, disp = gallery.load(name)
        p = save_design(get_method(gallery.GALLERY[name].method)(scene, disp), root / f"{name}.npz")
        out = root / f"ref-{name}"
        proc = _cli("slm", str(p), "-o", str(out))
        assert proc.wait(timeout=300) == 0, proc.stderr.read()
        sets.append({f.name: f.read_bytes() for f in out.iterdir()})
        paths.append(p)
    return root, paths, sets


def _which_set(folder: Path, sets) -> int:
    have = {f.name: f.read_bytes() for f in folder.iterdir()}
    for i, s in enumerate(sets):
        if have == s:
            return i
    raise AssertionError(f"a mix: {sorted(have)} matches neither complete set")


@pytest.mark.slow
@pytest.mark.parametrize("how", [signal.SIGINT, signal.SIGKILL], ids=["ctrl-c", "kill-9"])
def test_interrupted_slm_leaves_a_whole_set_and_one_line(frame_sets, how):
    root, paths, sets = frame_sets
    out = root / f"live-{how.name}"
    first = _cli("slm", str(paths[0]), "-o", str(out))
    assert first.wait(timeout=300) == 0
    rng = np.random.default_rng(3)
    seen = set()
    for k in range(10):
        proc = _cli("slm", str(paths[(k + 1) % 2]), "-o", str(out))
        time.sleep(float(rng.uniform(0.0, 2.0)))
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
