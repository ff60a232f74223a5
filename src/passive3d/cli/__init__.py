"""The ``passive3d`` command line: a thin layer over library calls.

:func:`main` is the console entry point. It loads the commands
(:mod:`passive3d.cli.group`, which imports every stage) inside its own error
handling, so a Ctrl-C while the heavy modules load ends in the same one line
as a Ctrl-C later on, and a bad input in one line with exit code 2.
"""

from __future__ import annotations

import os
import signal
import sys
import threading

from ..errors import Passive3DError


def main(argv: list[str] | None = None) -> int:
    """Run the command line; errors become one line on stderr and an exit code.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success, 2 for a project error (bad input), 130 after Ctrl-C,
        click's own code for a usage error.
    """
    sigints: list[int] = []
    previous = _watch_sigint(sigints)
    try:
        import click  # loaded here, inside the handler: a Ctrl-C during start-up is one line too

        from .group import get_cli

        try:
            # without standalone mode, click returns the code of a command's Exit instead of raising it
            code = get_cli().main(args=argv, prog_name="passive3d", standalone_mode=False)
            if isinstance(code, int) and not isinstance(code, bool):
                return code
        except click.exceptions.Abort:
            sys.stderr.write("interrupted\n")  # click turns Ctrl-C inside a command into Abort
            return 130
        except click.ClickException as exc:
            exc.show()
            return exc.exit_code
        except click.exceptions.Exit as exc:
            return exc.exit_code
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return 130
    except Passive3DError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    except Exception as exc:
        # a Ctrl-C while a module loads can surface wrapped (Python turns an exception inside
        # a class body's __set_name__ into a RuntimeError caused by it; C extensions into others)
        if sigints or _caused_by_interrupt(exc):
            sys.stderr.write("interrupted\n")
            return 130
        raise
    finally:
        if previous is not None:
            # as the process's entry point (no argv), the command is done: a late Ctrl-C during the
            # interpreter's exit changes nothing and must not print a traceback; called from Python,
            # the caller's handler comes back
            signal.signal(signal.SIGINT, signal.SIG_IGN if argv is None else previous)
    return 0


def _watch_sigint(sigints: list):
    """Record each SIGINT in ``sigints`` and raise KeyboardInterrupt as Python does; the old handler.

    Only in the main thread (elsewhere signals cannot be handled); returns None there.
    """
    if threading.current_thread() is not threading.main_thread():
        return None

    def on_sigint(signum, frame):
        sigints.append(signum)
        if _in_compiler_callback(frame):
            # an exception raised inside llvmlite's ctypes callbacks is printed and dropped: ask
            # again in 50 ms, when the main thread is back in Python code
            retry = threading.Timer(0.05, os.kill, (os.getpid(), signal.SIGINT))
            retry.daemon = True
            retry.start()
            return
        raise KeyboardInterrupt

    return signal.signal(signal.SIGINT, on_sigint)


def _in_compiler_callback(frame) -> bool:
    """Whether ``frame`` runs inside numba's code generator (llvmlite calls back into Python there)."""
    while frame is not None:
        if "llvmlite" in frame.f_code.co_filename:
            return True
        frame = frame.f_back
    return False


def _caused_by_interrupt(exc: BaseException) -> bool:
    """Whether ``exc`` was raised because of a KeyboardInterrupt somewhere in its chain."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
