"""The command line's progress bars: the one place that draws a library's ``progress(done, total)``.

Library functions report progress through the callback protocol of
:mod:`passive3d.progress` and draw nothing. A command asks :func:`bar` for a
callback; the bar is a tqdm bar on stderr, drawn only when it is wanted:
``passive3d --progress`` always, ``--no-progress`` never, and by default
only when stderr is a terminal (so pipes, log files and tests' captured
output get no bars; stdout, where commands print their results, never does).
Otherwise :func:`bar` gives None, and the library skips its reporting.
"""

from __future__ import annotations

import sys
from contextlib import contextmanager
from typing import Callable, Iterator

import click
from tqdm import tqdm

from ..progress import Progress

#: Key of the top-level ``--progress/--no-progress`` choice in the click context's ``meta``.
META_KEY = "passive3d.progress"


def wanted() -> bool:
    """Whether this command draws progress bars: ``--progress``/``--no-progress``, else stderr is a terminal."""
    ctx = click.get_current_context(silent=True)
    choice = None if ctx is None else ctx.meta.get(META_KEY)
    if choice is not None:
        return bool(choice)
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):  # a replaced or closed stderr
        return False


def _tqdm(desc: str, unit: str, delay: float = 0.0, leave: bool = False, position: int | None = None) -> tqdm:
    return tqdm(total=0, desc=desc, unit=unit, delay=delay, leave=leave, position=position,
                file=sys.stderr, dynamic_ncols=True)


def _callback(b: tqdm) -> Progress:
    """``progress(done, total)`` moving the tqdm bar ``b`` (its total follows ``total``)."""
    def update(done: int, total: int) -> None:
        if total != b.total:
            b.total = total
            b.refresh()
        if done > b.n:
            b.update(done - b.n)

    return update


@contextmanager
def bar(desc: str, unit: str = "step", *, delay: float = 0.0, leave: bool = False,
        position: int | None = None) -> Iterator[Progress | None]:
    """A ``progress(done, total)`` callback drawing one bar on stderr, or None when no bar is wanted.

    Parameters
    ----------
    desc : str
        The bar's label.
    unit : str
        What one step is ("row", "view", "iteration").
    delay : float
        Seconds before the bar appears (a quick run shows none).
    leave : bool
        Keep the finished bar on screen.
    position : int, optional
        Line of the bar (a nested bar: 1).

    Yields
    ------
    callable(done, total) or None
    """
    if not wanted():
        yield None
        return
    with _tqdm(desc, unit, delay, leave, position) as b:
        yield _callback(b)


@contextmanager
def nested_bars(desc: str, unit: str, inner_unit: str = "step"
                ) -> Iterator[tuple[Progress | None, Callable[[str], Progress | None] | None]]:
    """Two bars: the parts done of a run (``desc``) and, below it, the current part's own loop.

    Parameters
    ----------
    desc : str
        The outer bar's label.
    unit : str
        What one part is ("section").
    inner_unit : str
        What one step of a part is.

    Yields
    ------
    progress : callable(done, total) or None
        The outer bar's callback.
    on_part : callable(str) -> callable(done, total), or None
        Called with a part's name before it runs: closes the previous part's
        bar and returns a fresh one's callback. Both None when no bar is wanted.
    """
    if not wanted():
        yield None, None
        return
    current: list[tqdm] = []

    def close() -> None:
        while current:
            current.pop().close()

    def on_part(name: str) -> Progress:
        close()
        current.append(_tqdm(name, inner_unit, position=1))
        outer.set_postfix_str(name)
        return _callback(current[-1])

    with _tqdm(desc, unit, leave=True, position=0) as outer:
        try:
            yield _callback(outer), on_part
        finally:
            close()
