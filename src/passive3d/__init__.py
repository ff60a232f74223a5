"""passive3d: design and simulation of a passive light- and viewpoint-sensitive 3D display.

The display is two thin programmable optical layers (a transmissive lens
layer at z = 0 and a reflective layer at z = D) that together reproduce the
ray transfer of a virtual 3D surface (Levin, Maron, Yarom).
"""

__version__ = "0.1.0"
__all__ = ["DisplayGeometry", "Grid", "Passive3DError", "prototype", "synthetic", "__version__"]

#: Names loaded on first use (PEP 562), so ``import passive3d`` (and the command
#: line's start) does not wait for numpy.
#: Nothing is imported here at all: the command line's Ctrl-C handler is installed
#: by ``passive3d.__main__`` right after this package body runs.
_LAZY = {"DisplayGeometry": "geometry", "prototype": "geometry", "synthetic": "geometry", "Grid": "grid",
         "Passive3DError": "errors"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'passive3d' has no attribute {name!r}")
