"""The two dependency files pip installs from: the lock (CI's exact versions) and the lower bounds.

    python scripts/deps.py lock  > constraints.txt     # run with the venv's python (make lock)
    python scripts/deps.py lower > lower-bounds.txt    # each >= bound of pyproject.toml as ==

``lock`` walks the requirements of ``passive3d[all,slmsuite]`` in the running
environment (slmsuite only where it is installed, as by ``make test-slmsuite``) (the package, its extras and everything they pull in, whatever
the platform markers select here) and prints ``name==version`` for each, so
``pip install -c constraints.txt -e '.[all]'`` rebuilds the same set. Only
what the project needs is listed, not whatever else the venv holds.

``lower`` reads ``pyproject.toml``'s runtime dependencies and the extras
given with ``--extras`` (default ``test,scenes``) and prints every lower
bound as a pin; ``make lower-bounds`` installs those into a separate venv and
runs a fast subset of the tests.
"""

from __future__ import annotations

import argparse
import re
import sys
import tomllib
from importlib import metadata
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]
PROJECT = "passive3d"
#: Never locked: the installer's own tools (a pin would also reach the isolated build of the package).
UNLOCKED = {"pip", "setuptools", "wheel"}


def _extras_of(req: Requirement) -> set[str]:
    return set(req.extras)


def lock(extras: tuple[str, ...] = ("all", "slmsuite")) -> list[str]:
    """``name==version`` for the installed closure of ``passive3d[extras]``, sorted by name."""
    todo: list[tuple[str, set[str]]] = [(PROJECT, set(extras))]
    seen: dict[str, set[str]] = {}
    pins: dict[str, str] = {}
    while todo:
        name, wanted = todo.pop()
        key = canonicalize_name(name)
        done = seen.get(key)
        if done is not None and wanted <= done:
            continue
        seen[key] = (done or set()) | wanted
        try:
            dist = metadata.distribution(name)
        except metadata.PackageNotFoundError:
            continue  # a requirement this platform's markers skip, or an optional one not installed
        if key != canonicalize_name(PROJECT) and key not in UNLOCKED:
            pins[key] = dist.version
        for text in dist.requires or []:
            req = Requirement(text)
            active = [e for e in seen[key] | {""}]
            if req.marker is not None and not any(req.marker.evaluate({"extra": e}) for e in active):
                continue
            todo.append((req.name, _extras_of(req)))
    return [f"{k}=={v}" for k, v in sorted(pins.items())]


def lower(extras: tuple[str, ...]) -> list[str]:
    """Each ``>=`` bound of the runtime dependencies and ``extras`` as ``name==bound``."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    texts = list(project["dependencies"])
    for e in extras:
        texts += project["optional-dependencies"][e]
    out = {}
    for text in texts:
        req = Requirement(text)
        if canonicalize_name(req.name) == canonicalize_name(PROJECT):
            continue
        bounds = [s.version for s in req.specifier if s.operator == ">="]
        if not bounds:
            sys.exit(f"deps.py: {text!r} has no lower bound (>=)")
        out[canonicalize_name(req.name)] = bounds[0]
    return [f"{k}=={v}" for k, v in sorted(out.items())]


def main() -> None:
    """Print the lock or the lower bounds (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=["lock", "lower"])
    ap.add_argument("--extras", default=None,
                    help="comma-separated extras (lock: all,slmsuite, where installed; lower: test,scenes)")
    a = ap.parse_args()
    if a.what == "lock":
        extras = tuple((a.extras or "all,slmsuite").split(","))
        lines = lock(extras)
        head = ("# The exact versions CI installs (make install: pip install -c constraints.txt -e '.[all]';\n"
                "# make test-slmsuite adds the slmsuite extra).\n"
                f"# Written by: make lock (python scripts/deps.py lock), from a venv where the suite passes.\n"
                f"# Python {sys.version.split()[0]}.")
    else:
        extras = tuple((a.extras or "test,scenes").split(","))
        lines = lower(extras)
        head = (f"# The lower bounds of pyproject.toml (runtime + {','.join(extras)}) as pins: make lower-bounds.\n"
                "# Written by: python scripts/deps.py lower.")
    print(head)
    print("\n".join(lines))
    if not re.fullmatch(r"[\w.\-=\n]*", "\n".join(lines)):
        sys.exit("deps.py: unexpected characters in a pin")


if __name__ == "__main__":
    main()
