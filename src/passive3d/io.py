"""Outputs: atomic file writes and figure saving, the one place for both policies.

Every file passive3d writes goes through :func:`atomic_write_bytes` (a temp
file in the target's folder, fsync, rename), so an interrupted run leaves the
old file or the new one, never a torn one. A set of files that belong
together (an SLM frame's image, phases and sidecar) goes through
:func:`atomic_write_set`: staged in a sibling folder and swapped in with one
atomic exchange, so an interrupted run leaves the old set or the new set,
never a mix and never nothing. Temporary files and folders that a killed run
left behind are removed by the next write beside them. Every matplotlib
figure is turned into bytes by :func:`figure_bytes` and written by
:func:`save_figure`. :func:`check_output` tells before any work whether a
file or folder can be written where a user asked for it.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import errno
import fcntl
import io
import os
import re
import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path

from .errors import OutputPathError

#: Resolution of saved figures (dots per inch) unless a caller asks for another.
FIGURE_DPI = 130


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _default_mode() -> int:
    """Permission bits a plain ``open()`` would give a new file (0o666 less the umask)."""
    return 0o666 & ~_umask()


#: Names of temporaries: ``.<target>.<pid>.<random><suffix>``, so a later run can tell a dead
#: writer's leftovers (its pid no longer runs) from a live concurrent writer's.
_TMP_SUFFIX = ".tmp"
_STAGE_SUFFIX = ".staging"
_OLD_SUFFIX = ".previous"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return pid != 0


def _leftovers(folder: Path, name: str, suffix: str) -> list[Path]:
    """Temporaries of ``name`` in ``folder`` whose writing process is gone."""
    pat = re.compile(rf"\.{re.escape(name)}\.(\d+)\.[^/]*{re.escape(suffix)}")
    out = []
    try:
        entries = list(folder.iterdir())
    except OSError:
        return out
    for p in entries:
        m = pat.fullmatch(p.name)
        if m and not _pid_alive(int(m.group(1))):
            out.append(p)
    return out


def _remove(p: Path) -> None:
    try:
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()
    except FileNotFoundError:
        pass


def clean_leftovers(path: str | os.PathLike) -> list[Path]:
    """Remove what killed writers of ``path`` left beside it; restore a set lost mid-swap.

    Parameters
    ----------
    path : str or path-like
        A file written by :func:`atomic_write_bytes` or a folder written by
        :func:`atomic_write_set`.

    Returns
    -------
    list of Path
        What was removed. If ``path`` is missing but the previous set of a
        swap that was killed half-way is still there (only on systems
        without an atomic exchange), that set is moved back to ``path``.
    """
    path = Path(path)
    removed = []
    for suffix in (_TMP_SUFFIX, _STAGE_SUFFIX):
        for p in _leftovers(path.parent, path.name, suffix):
            _remove(p)
            removed.append(p)
    for p in sorted(_leftovers(path.parent, path.name, _OLD_SUFFIX)):
        if not path.exists():
            os.rename(p, path)
        else:
            _remove(p)
            removed.append(p)
    return removed


def check_output(path: str | os.PathLike, kind: str = "file", what: str = "output") -> Path:
    """Check that a file or folder can be written at ``path``, before the work that makes it.

    Parameters
    ----------
    path : str or path-like
        Where the output goes; missing folders above it will be created.
    kind : {"file", "folder"}
        Whether ``path`` names one file or a folder of outputs.
    what : str
        How the error names the value (an option such as ``"-o"``).

    Returns
    -------
    Path
        ``path``, unchanged.

    Raises
    ------
    OutputPathError
        One line naming the path and the fix: ``path`` is a folder where a file
        is wanted (or a file where a folder is), a file stands where a folder
        above it would have to be made, or the nearest existing folder is not
        writable.
    """
    if kind not in ("file", "folder"):
        raise ValueError(f"kind must be 'file' or 'folder', got {kind!r}")
    path = Path(path)
    shown = str(path)
    if path.is_dir():
        if kind == "file":
            raise OutputPathError(f"{what} {shown!r} is a folder; give a file name inside it, "
                                  f"e.g. {str(path / 'image.png')!r}")
        if not os.access(path, os.W_OK | os.X_OK):
            raise OutputPathError(f"{what} {shown!r}: the folder is not writable; choose another")
        return path
    if path.exists() or path.is_symlink():
        if kind == "folder":
            raise OutputPathError(f"{what} {shown!r} is a file, not a folder; choose another path")
        if not os.access(path, os.W_OK) and not os.access(path.parent, os.W_OK):
            raise OutputPathError(f"{what} {shown!r}: the file is not writable; choose another path")
        return path
    for above in path.parents:
        if above.is_dir():
            if not os.access(above, os.W_OK | os.X_OK):
                raise OutputPathError(f"{what} {shown!r}: cannot write in {str(above)!r} (permission denied); "
                                      "choose another path")
            return path
        if above.exists() or above.is_symlink():
            raise OutputPathError(f"{what} {shown!r}: {str(above)!r} is a file, so no folder can be made there; "
                                  "choose another path")
    return path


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

    Raises
    ------
    OutputPathError
        Where :func:`check_output` finds that ``path`` cannot be written.
    """
    path = check_output(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    clean_leftovers(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=_TMP_SUFFIX, dir=path.parent)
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


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one atomic step (Linux ``renameat2``); False where unsupported."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(err, f"cannot swap {b} for its new content: {os.strerror(err)}")


def _fsync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _keep_others(old: Path, stage: Path, names: set[str]) -> None:
    """Hard-link what ``old`` holds beyond the new set into ``stage`` (copies where links fail)."""
    for entry in old.iterdir():
        if entry.name in names:
            continue
        dst = stage / entry.name
        if entry.is_dir() and not entry.is_symlink():
            shutil.copytree(entry, dst, symlinks=True, copy_function=_link_or_copy)
        else:
            _link_or_copy(entry, dst)


def _link_or_copy(src, dst) -> None:
    try:
        os.link(src, dst, follow_symlinks=False)
    except OSError:
        shutil.copy2(src, dst, follow_symlinks=False)


def atomic_write_set(folder: str | os.PathLike, files: Mapping[str, bytes]) -> list[Path]:
    """Write a set of files into ``folder`` so that readers see the old set or the new set, never a mix.

    The new files are written (and fsynced) into a staging folder beside
    ``folder``, together with hard links to whatever else ``folder`` holds,
    and the two folders are then exchanged in one atomic step
    (``renameat2(RENAME_EXCHANGE)``). Where the system has no atomic
    exchange, the old folder is renamed aside and the new one into place; a
    run killed between the two renames leaves the old set beside ``folder``,
    and the next write (or :func:`clean_leftovers`) moves it back. Writers
    of the same folder take turns on a lock file beside it
    (``.<folder>.lock``), so two runs writing different sets into one folder
    both land.

    Parameters
    ----------
    folder : str or path-like
        The output folder; created if missing. Files in it that are not in
        ``files`` are kept.
    files : mapping of str to bytes
        File names (plain names, no folders) and their content.

    Returns
    -------
    list of Path
        The written files, in ``files``' order.

    Raises
    ------
    OutputPathError
        Where :func:`check_output` finds that ``folder`` cannot be written.
    """
    folder = Path(folder)
    for name in files:
        if not name or name in (".", "..") or "/" in name or os.sep in name or "\0" in name:
            raise ValueError(f"file names of a set must be plain names, got {name!r}")
    check_output(folder, kind="folder")
    folder.parent.mkdir(parents=True, exist_ok=True)
    with open(folder.parent / f".{folder.name}.lock", "a+b") as lock:
        fcntl.flock(lock.fileno(), fcntl.LOCK_EX)  # released when the file closes, or the process dies
        clean_leftovers(folder)
        _swap_in(folder, files)
    return [folder / name for name in files]


def _swap_in(folder: Path, files: Mapping[str, bytes]) -> None:
    """Stage ``files`` (and links to ``folder``'s other entries) beside ``folder`` and swap them in."""
    stage = Path(tempfile.mkdtemp(prefix=f".{folder.name}.{os.getpid()}.", suffix=_STAGE_SUFFIX,
                                  dir=folder.parent))
    try:
        os.chmod(stage, 0o777 & ~_umask())  # a plain new folder's bits, not mkdtemp's 0700
        if folder.is_dir():
            _keep_others(folder, stage, set(files))
        for name, data in files.items():
            with open(stage / name, "wb") as fh:
                os.fchmod(fh.fileno(), _default_mode())
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
        _fsync_dir(stage)
        if not folder.exists():
            os.rename(stage, folder)
        elif not _exchange(stage, folder):
            old = Path(tempfile.mkdtemp(prefix=f".{folder.name}.{os.getpid()}.", suffix=_OLD_SUFFIX,
                                        dir=folder.parent))
            os.rmdir(old)
            os.rename(folder, old)
            try:
                os.rename(stage, folder)
            except BaseException:  # a Ctrl-C (or an error) between the renames: the old set goes back
                os.rename(old, folder)
                raise
            _remove(old)
        _fsync_dir(folder.parent)
    finally:
        if stage.exists():
            _remove(stage)  # after an exchange it holds the previous set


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
