"""Outputs: atomic file writes and figure saving, the one place for both policies.

Every file passive3d writes goes through :func:`atomic_write_bytes` (a temp
file in the target's folder, fsync, rename), so an interrupted run leaves the
old file or the new one, never a torn one. Every matplotlib figure is turned
into bytes by :func:`figure_bytes` and written by :func:`save_figure`.
"""

from __future__ import annotations

import io
import os
import tempfile
from pathlib import Path

#: Resolution of saved figures (dots per inch) unless a caller asks for another.
FIGURE_DPI = 130


def _default_mode() -> int:
    """Permission bits a plain ``open()`` would give a new file (0o666 less the umask)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` via a temp file in the same folder and a rename.

    Parameters
    ----------
    path : str or path-like
        Destination; its folder is created if missing.
    data : bytes
        The whole content.

    Returns
    -------
    Path
        ``path``. The file gets the usual permissions of a new file (not the
        private 0600 of the temporary file), so other users' SLM software can
        read it; on any error the temporary file is removed and ``path`` is
        left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, _default_mode())
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """:func:`atomic_write_bytes` of ``text`` encoded as UTF-8."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def figure_bytes(fig, fmt: str = "png", dpi: int = FIGURE_DPI, tight: bool = False, close: bool = True) -> bytes:
    """Encode a matplotlib figure.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    fmt : str
        Any format matplotlib writes (``"png"``, ``"svg"``, ``"pdf"``).
    dpi : int
        Dots per inch.
    tight : bool
        Crop to the drawn content (``bbox_inches="tight"``).
    close : bool
        Close the figure afterwards (frees pyplot's reference).

    Returns
    -------
    bytes
    """
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi, **({"bbox_inches": "tight"} if tight else {}))
    if close:
        import matplotlib.pyplot as plt

        plt.close(fig)
    return buf.getvalue()


def save_figure(fig, path: str | os.PathLike, dpi: int = FIGURE_DPI, tight: bool = True) -> Path:
    """Write ``fig`` to ``path`` atomically (format from the suffix, PNG by default) and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or path-like
    dpi : int
        Dots per inch.
    tight : bool
        Crop to the drawn content.

    Returns
    -------
    Path
    """
    path = Path(path)
    return atomic_write_bytes(path, figure_bytes(fig, path.suffix.lstrip(".") or "png", dpi, tight))
