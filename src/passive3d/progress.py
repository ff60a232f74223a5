"""Progress reports of long computations: one callback protocol for the whole library.

A library function with a loop that can take seconds takes an optional
``progress`` argument, a callable ``progress(done, total)`` (:data:`Progress`):
it is called with ``0 <= done <= total`` whenever a step of the loop is done,
``done`` never decreasing, and last with ``done == total`` when the function
finishes normally (a loop that stops early, a converged iteration, jumps to
the end). The same ``(done, total)`` may come twice (a nested loop's last
report and its caller's). ``total`` may grow while the function runs (a loop whose length is
only known part-way), never shrink. ``None`` (the default everywhere) reports
nothing and costs nothing. The callback is told, never asked: it cannot change
the result, so a function with a ``progress`` argument stays a pure function of
its other arguments.

Nothing here draws. The command line draws the bars (``passive3d.cli.progress``:
tqdm on stderr, only when stderr is a terminal unless ``--progress`` asks for
them), and library callers pass whatever callable they like (a list's
``append`` of tuples in the tests).

:class:`Steps` counts one loop's steps for a callback; :func:`span` hands a
sub-range of a caller's steps to a nested loop with its own total.
"""

from __future__ import annotations

from typing import Callable

__all__ = ["Progress", "Steps", "span"]

#: ``progress(done, total)``: steps done so far and the steps in all (see the module docstring).
Progress = Callable[[int, int], object]


class Steps:
    """A loop's step counter that reports to a ``progress(done, total)`` callback.

    Parameters
    ----------
    progress : callable(done, total) or None
        The callback (:data:`Progress`); None: counting only, nothing reported.
    total : int
        Steps in all (>= 0).
    start : bool
        Report ``(0, total)`` at once, so a bar appears before the first step.
    """

    __slots__ = ("progress", "total", "done")

    def __init__(self, progress: Progress | None, total: int, start: bool = True) -> None:
        self.progress = progress
        self.total = max(int(total), 0)
        self.done = 0
        if start:
            self._report()

    def _report(self) -> None:
        if self.progress is not None:
            self.progress(self.done, self.total)

    def advance(self, n: int = 1) -> None:
        """Count ``n`` more steps done (clipped to the total) and report.

        Parameters
        ----------
        n : int
            Steps just done (>= 0).
        """
        self.done = min(self.done + max(int(n), 0), self.total)
        self._report()

    def grow(self, n: int) -> None:
        """Add ``n`` steps to the total (a loop whose length became known part-way) and report.

        Parameters
        ----------
        n : int
            Steps to add (>= 0).
        """
        self.total += max(int(n), 0)
        self._report()

    def finish(self) -> None:
        """Count every step done (a loop that stopped early) and report ``(total, total)`` if not yet told."""
        if self.done < self.total:
            self.done = self.total
            self._report()


def span(progress: Progress | None, offset: int, width: int, total: int) -> Progress | None:
    """A callback for a nested loop that fills steps ``offset .. offset + width`` of a caller's ``total``.

    The nested loop reports ``(d, n)`` on its own scale; the caller's
    callback sees ``(offset + floor(width d / n), total)``, monotone when ``d``
    is.

    Parameters
    ----------
    progress : callable(done, total) or None
        The caller's callback; None gives None (nothing to report).
    offset : int
        The caller's steps done before the nested loop starts.
    width : int
        The caller's steps the nested loop stands for.
    total : int
        The caller's steps in all.

    Returns
    -------
    callable(done, total) or None
    """
    if progress is None:
        return None

    def nested(done: int, n: int) -> None:
        frac = 1.0 if n <= 0 else min(max(done / n, 0.0), 1.0)
        progress(offset + int(width * frac), total)

    return nested
