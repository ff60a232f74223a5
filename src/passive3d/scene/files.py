"""What every scene-file reader shares: the file checks and the limits on decoded images."""

from __future__ import annotations

from pathlib import Path

from ..errors import SceneError

#: Largest image (pixels) a loader decodes; beyond it the file is refused as
#: a likely decompression bomb before any pixel is decoded.
MAX_IMAGE_PIXELS = 100_000_000


def file_suffix(path: Path) -> str:
    """The lower-case suffix of ``path`` (``".png"``, ``""`` for none)."""
    return path.suffix.lower()


def require_file(path: str | Path, what: str) -> Path:
    """``path`` as a :class:`~pathlib.Path`, if it names an existing file.

    Parameters
    ----------
    path : str or Path
    what : str
        What the file is meant to be, for the message (``"height map"``).

    Returns
    -------
    Path

    Raises
    ------
    SceneError
        If there is no such file.
    """
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"{what} {str(path)!r}: no such file")
    return path


def error_text(exc: BaseException) -> str:
    """A one-line description of a third-party decoder's exception: its type and first line."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__
