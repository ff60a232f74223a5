"""The first ``passive3d render`` after ``make demo`` against a warm one (target: within 3 s).

Each command runs as a user runs it, in a fresh process (``python -m passive3d``),
with its own empty kernel cache (``NUMBA_CACHE_DIR`` in a temporary folder, so
the project's own cache is never touched). Two set-ups, in the same run:

* baseline: ``passive3d demo`` alone (what ``make demo`` ran before it warmed
  the kernels): the demo designs by Claim 1 and renders nothing, so the first
  render compiles the renderer's kernels;
* now: ``passive3d warm`` then ``passive3d demo`` (what ``make demo`` runs).

Then ``passive3d render <demo design>`` twice. Printed per command: wall
seconds, CPU seconds (user + system of the process) and the kernels numba
compiled and saved (``NUMBA_DEBUG_CACHE`` lines "data saved"). Wall times on a
shared machine include other jobs' load; CPU seconds and the kernel counts
do not. ``--quick`` skips the baseline (about half the time).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

RENDER = ["render", "{design}", "--light", "collimated:-0.01,0", "-o", "{out}/bunny.png"]
#: The first render may take this much longer than a warm one (wall seconds).
TARGET_S = 3.0


def run(args: list[str], cache: Path, work: Path) -> tuple[float, float, int]:
    """``python -m passive3d ARGS`` in a fresh process: wall s, CPU s, kernels compiled."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), NUMBA_DEBUG_CACHE="1", MPLBACKEND="Agg")
    if env.get("PYTHONPATH"):  # the commands run in a temporary folder: relative entries made absolute
        env["PYTHONPATH"] = os.pathsep.join(str(Path(p).resolve()) for p in env["PYTHONPATH"].split(os.pathsep))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "passive3d", *args], env=env, cwd=work,
                          capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        sys.exit(f"passive3d {' '.join(args)} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    compiled = sum(line.startswith("[cache] data saved") for line in (proc.stdout + proc.stderr).splitlines())
    return wall, cpu, compiled


def setup(name: str, first: list[list[str]]) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        cache, out = work / "kernel-cache", work / "out"
        rows = {}
        for args in first:
            rows[" ".join(args)] = run(args, cache, work)
        render = [a.format(design=out / "demo" / "bunny-behind.npz", out=out) for a in RENDER]
        rows["render (first)"] = run(render, cache, work)
        rows["render (warm)"] = run(render, cache, work)
    print(f"\n{name}")
    for label, (wall, cpu, compiled) in rows.items():
        print(f"  {label:<28} {wall:7.1f} s wall {cpu:7.1f} s CPU {compiled:4d} kernels compiled")
    gap = rows["render (first)"][0] - rows["render (warm)"][0]
    cpu_gap = rows["render (first)"][1] - rows["render (warm)"][1]
    print(f"  first render - warm render: {gap:+.1f} s wall, {cpu_gap:+.1f} s CPU "
          f"(target: within {TARGET_S:g} s)")
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the baseline (demo without warm)")
    opts = ap.parse_args()
    print(f"load average at start: {' '.join(f'{v:.1f}' for v in os.getloadavg())}")
    if not opts.quick:
        setup("baseline: empty cache, passive3d demo, then render twice", [["demo", "-o", "out/demo"]])
    setup("now (make demo): empty cache, passive3d warm and demo, then render twice",
          [["warm"], ["demo", "-o", "out/demo"]])
    print(f"load average at end: {' '.join(f'{v:.1f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
