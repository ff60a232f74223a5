"""Transactional outputs: single files and sets of files survive interruption and kill -9."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from passive3d import io as pio


def _set(tag: str, n: int = 4, size: int = 1 << 16) -> dict[str, bytes]:
    return {f"f{i}.bin": (tag.encode() * (size // len(tag) + 1))[:size] for i in range(n)}


def _tags(folder: Path) -> set[str]:
    return {p.read_bytes()[:8].decode() for p in folder.glob("f*.bin")}


def test_a_set_lands_whole_and_keeps_other_files(tmp_path):
    out = tmp_path / "frames"
    pio.atomic_write_set(out, _set("AAAAAAAA"))
    (out / "notes.txt").write_text("mine")
    (out / "sub").mkdir()
    (out / "sub" / "x").write_text("kept")
    pio.atomic_write_set(out, _set("BBBBBBBB"))
    assert _tags(out) == {"BBBBBBBB"}
    assert (out / "notes.txt").read_text() == "mine" and (out / "sub" / "x").read_text() == "kept"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".") and not p.name.endswith(".lock")] == []
    assert oct((out / "f0.bin").stat().st_mode & 0o777) == oct(pio._default_mode())


def test_an_interrupted_set_leaves_the_old_one(tmp_path, monkeypatch):
    out = tmp_path / "frames"
    pio.atomic_write_set(out, _set("AAAAAAAA"))
    calls = {"n": 0}
    real = os.fsync

    def flaky(fd):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(fd)

    monkeypatch.setattr(os, "fsync", flaky)
    with pytest.raises(KeyboardInterrupt):
        pio.atomic_write_set(out, _set("BBBBBBBB"))
    monkeypatch.undo()
    assert _tags(out) == {"AAAAAAAA"} and len(list(out.glob("f*.bin"))) == 4
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(pio._STAGE_SUFFIX)]


def test_without_an_atomic_exchange_a_kill_between_renames_is_recovered(tmp_path, monkeypatch):
    out = tmp_path / "frames"
    pio.atomic_write_set(out, _set("AAAAAAAA"))
    monkeypatch.setattr(pio, "_exchange", lambda a, b: False)
    real = os.rename
    calls = {"n": 0}

    def dies_on_second(a, b):
        calls["n"] += 1
        if calls["n"] >= 2:
            raise SystemExit("killed")  # as if the process died right here: no later rename runs either
        return real(a, b)

    monkeypatch.setattr(os, "rename", dies_on_second)
    with pytest.raises(SystemExit):
        pio.atomic_write_set(out, _set("BBBBBBBB"))
    monkeypatch.setattr(os, "rename", real)
    assert not out.exists()  # the old set sits beside it
    monkeypatch.setattr(pio, "_pid_alive", lambda pid: False)  # its writer is gone
    pio.clean_leftovers(out)
    assert _tags(out) == {"AAAAAAAA"}
    monkeypatch.undo()
    pio.atomic_write_set(out, _set("CCCCCCCC"))
    assert _tags(out) == {"CCCCCCCC"}


def test_without_an_atomic_exchange_an_interrupt_between_renames_puts_the_old_set_back(tmp_path, monkeypatch):
    out = tmp_path / "frames"
    pio.atomic_write_set(out, _set("AAAAAAAA"))
    monkeypatch.setattr(pio, "_exchange", lambda a, b: False)
    real = os.rename
    calls = {"n": 0}

    def ctrl_c_on_second(a, b):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt  # a Ctrl-C between moving the old set aside and the new one in
        return real(a, b)

    monkeypatch.setattr(os, "rename", ctrl_c_on_second)
    with pytest.raises(KeyboardInterrupt):
        pio.atomic_write_set(out, _set("BBBBBBBB"))
    monkeypatch.undo()
    assert _tags(out) == {"AAAAAAAA"}  # at once, not only after the next write's clean-up
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".frames.") and not p.name.endswith(".lock")]


def test_leftovers_of_dead_writers_are_cleaned_live_ones_kept(tmp_path):
    target = tmp_path / "design.npz"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    pid = int(dead.stdout)
    stale = tmp_path / f".design.npz.{pid}.abc123.tmp"
    stale.write_bytes(b"x" * 1000)
    live = tmp_path / f".design.npz.{os.getpid()}.def456.tmp"
    live.write_bytes(b"y")
    pio.atomic_write_bytes(target, b"new")
    assert not stale.exists() and live.exists() and target.read_bytes() == b"new"


def test_set_names_must_be_plain(tmp_path):
    with pytest.raises(ValueError, match="plain names"):
        pio.atomic_write_set(tmp_path / "o", {"../x": b""})


_WRITER = textwrap.dedent("""
    import sys
    from passive3d import io as pio
    out, n = sys.argv[1], 0
    print("ready", flush=True)
    while True:
        tag = f"{n:08d}"
        pio.atomic_write_set(out, {f"f{i}.bin": tag.encode() * 200000 for i in range(4)})
        n += 1
""")


@pytest.mark.slow
def test_kill_9_never_leaves_a_mix_or_nothing(tmp_path):
    """20 kill -9 at random moments of a loop of 6.4 MB sets: a whole set is always there."""
    out = tmp_path / "frames"
    pio.atomic_write_set(out, {f"f{i}.bin": b"seedseed" for i in range(4)})
    rng = np.random.default_rng(7)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    for _ in range(20):
        proc = subprocess.Popen([sys.executable, "-c", _WRITER, str(out)], stdout=subprocess.PIPE, env=env)
        assert proc.stdout.readline().strip() == b"ready"
        time.sleep(float(rng.uniform(0.0, 0.3)))
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        pio.clean_leftovers(out)
        tags = _tags(out)
        assert len(tags) == 1 and len(list(out.glob("f*.bin"))) == 4, tags
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(".") and not p.name.endswith(".lock")]
    assert leftovers == []
