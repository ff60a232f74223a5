"""The ``passive3d`` command line's entry: ``python -m passive3d ...`` and the ``passive3d`` script.

:func:`run` installs a one-line Ctrl-C handler before anything else is
imported, so a Ctrl-C while the command line itself loads ends like one
later on ("interrupted", exit 130); :func:`passive3d.cli.main` then installs
its own. (Before the interpreter has set up its own signal handling a
Ctrl-C simply ends the process, with no output.)
"""

import os
import signal
import sys


def _interrupted(signum, frame) -> None:
    os.write(2, b"interrupted\n")
    os._exit(130)


def run() -> int:
    """Run the command line (the console entry point).

    Returns
    -------
    int
        The exit code of :func:`passive3d.cli.main`.
    """
    signal.signal(signal.SIGINT, _interrupted)
    from .cli import main  # loaded after the handler: see the module docstring

    return main()


if __name__ == "__main__":
    sys.exit(run())
