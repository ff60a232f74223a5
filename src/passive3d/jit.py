"""Compiled-kernel infrastructure: compile options, a cache that is never stale, kernel templates.

Every numba kernel of the package is compiled with :data:`KERNEL_OPTIONS`
(on-disk cache on, so a fresh process loads kernels instead of compiling
them; ``fastmath`` off, so compiled and vectorised paths agree to round-off).

Cache freshness. numba checks a cached kernel against the source file that
*defines* it, and nothing else. A kernel that calls a compiled function
from another file, or reads a constant of another module (numba freezes
globals at compile time), keeps serving the machine code built from the old
callee after that other file is edited. :class:`PackageCacheLocator` fixes
this for the files of a registered package (this one registers itself
below): their source stamp is a digest of every Python
source of the package, so an edit anywhere recompiles the package's kernels
on their next use, and nothing built from older sources is ever loaded.
Importing this module registers the package; numba picks a kernel's
locator when the kernel is created, so every module that defines kernels
imports this one first (it compiles them with :data:`KERNEL_OPTIONS`).

Templates. :func:`specialise` compiles one Python function once per set of
callees, with some of its global names bound to other compiled functions:
the render kernels are one pixel walk specialised per ray trace.
"""

from __future__ import annotations

import hashlib
import types
from functools import lru_cache
from pathlib import Path
from typing import Callable

import numba as nb
from numba.core import caching

#: Options of every compiled kernel (see the module docstring).
KERNEL_OPTIONS = {"cache": True, "fastmath": False}


@lru_cache(maxsize=None)
def package_digest(root: str) -> str:
    """SHA-256 of every ``*.py`` file under ``root`` (relative paths and contents, sorted).

    Parameters
    ----------
    root : str
        A package directory.

    Returns
    -------
    str
        Hex digest; computed once per process and root.
    """
    h = hashlib.sha256()
    base = Path(root)
    for path in sorted(base.rglob("*.py")):
        h.update(path.relative_to(base).as_posix().encode() + b"\0")
        h.update(path.read_bytes() + b"\0")
    return h.hexdigest()


class PackageCacheLocator(caching._CacheLocator):
    """numba cache locator for a package's kernels: a digest of all its sources as source stamp.

    :func:`register_package` makes one subclass per package directory
    (``root``). The cache directory is the one numba's own locators would
    choose (the ``NUMBA_CACHE_DIR`` tree, else ``__pycache__`` beside the
    source, else the user-wide cache); only the freshness test changes.
    """

    root: str = ""

    def __init__(self, inner: caching._CacheLocator) -> None:
        self._inner = inner

    def ensure_cache_path(self) -> None:
        """Create the cache directory (numba's own locator's)."""
        self._inner.ensure_cache_path()

    def get_cache_path(self) -> str:
        """The cache directory numba's own locator chose."""
        return self._inner.get_cache_path()

    def get_source_stamp(self) -> str:
        """The freshness stamp of every cached kernel: the digest of the package's sources."""
        return package_digest(self.root)

    def get_disambiguator(self) -> str:
        """The file-name disambiguator of numba's own locator."""
        return self._inner.get_disambiguator()

    @classmethod
    def from_function(cls, py_func, py_file):
        """A locator for a kernel defined under ``root`` (wrapping numba's first usable one), else None."""
        if not cls.root or not Path(py_file).resolve().is_relative_to(cls.root):
            return None
        for other in _locator_classes():
            if issubclass(other, PackageCacheLocator):
                continue
            inner = other.from_function(py_func, py_file)
            if inner is not None:
                return cls(inner)
        return None


def _locator_classes() -> list:
    """The list of numba's cache locator classes, tried in order for every new cached kernel."""
    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
    return impl._locator_classes


def register_package(root: str | Path) -> None:
    """Serve the kernels defined under ``root`` through a :class:`PackageCacheLocator` (idempotent).

    Must run before the package's first kernel is decorated (numba picks a
    kernel's locator when the kernel is created).

    Parameters
    ----------
    root : str or Path
        The package directory.
    """
    root = str(Path(root).resolve())
    classes = _locator_classes()
    if any(getattr(c, "root", None) == root for c in classes):
        return
    classes.insert(0, type("PackageCacheLocator", (PackageCacheLocator,), {"root": root}))


def specialise(template: Callable, name: str, *, parallel: bool = False, nrt: bool = True,
               **callees) -> Callable:
    """Compile ``template`` with the global names in ``callees`` bound to the given objects.

    numba resolves a kernel's callees statically from its globals, so one
    Python function compiled against different globals gives independent,
    cacheable kernels (a function passed as an *argument* would defeat
    numba's cache). The other globals are those of the template's module
    when this is called: call it after the template's callees are defined.

    Parameters
    ----------
    template : function
        Plain Python function written in numba's subset.
    name : str
        Name of the kernel (its cache files are named after it; unique per module).
    parallel : bool
        Compile with ``parallel=True`` (``nb.prange`` loops run on all cores).
    nrt : bool
        ``False``: compile without numba's reference counting, for a
        template that allocates nothing. A template that passes a tuple of
        arrays on with ``f(*args)`` inside a loop otherwise increments and
        decrements every array's count on every iteration (15-20 % of a
        paraxial ray trace).
    **callees
        Global name -> compiled function (or constant) for this kernel.

    Returns
    -------
    numba dispatcher
        Compiled with :data:`KERNEL_OPTIONS`.
    """
    scope = dict(template.__globals__)
    scope.update(callees)
    fn = types.FunctionType(template.__code__, scope, name, template.__defaults__, template.__closure__)
    fn.__qualname__ = name
    fn.__module__ = template.__module__
    fn.__doc__ = template.__doc__
    options = dict(KERNEL_OPTIONS) if nrt else dict(KERNEL_OPTIONS, _nrt=False)
    return nb.njit(parallel=parallel, **options)(fn)


# passive3d's own kernels: registered on import, before any module of the package creates one
register_package(Path(__file__).parent)
