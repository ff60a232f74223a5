"""Ray optics of targets and displays.

* :mod:`.matrices` — the ray-transfer matrices of Appendix A (lenses, mirrors, free space, the display)
* :mod:`.paraxial` — vectorised paraxial tracing through a target height field and a display's two sampled layers
* :mod:`.exact` — exact 3D tracing (reflection, refraction with the layer's index)
"""

from .exact import ExactTrace, trace_display_exact, trace_target_exact
from .paraxial import DisplayTrace, Rays, SampledSurface, TargetTrace, sampled_surface, trace_display, trace_target

__all__ = [
    "DisplayTrace", "ExactTrace", "Rays", "SampledSurface", "TargetTrace", "sampled_surface", "trace_display",
    "trace_display_exact", "trace_target", "trace_target_exact",
]
