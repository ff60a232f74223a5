"""Target scenes: the :class:`Scene` type, the built-in gallery and loaders."""

from .core import Scene, TargetSurface, make_scene, target_height, target_surface

__all__ = ["Scene", "TargetSurface", "make_scene", "target_height", "target_surface"]
