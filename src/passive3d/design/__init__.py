"""Display designs: the two layers that reproduce a target scene's ray transfer.

* :mod:`.core` — :class:`Design` (front and back :class:`Layer` on their grids)
* :mod:`.basrelief` — the closed-form Claim 1 design (:func:`claim1`)
* :mod:`.feasibility` — Claim 2 depth intervals and the slope report of a design
* :mod:`.qp` — the front-layer QP of Algorithm 1 and its solvers
* :mod:`.backlayer` (with :mod:`.backlayer_kernels`, :mod:`.poisson`) — the back layer from a solved front layer (:class:`BackLayerCache`: a sequence's previous frame)
* :mod:`.algorithm1` — Algorithm 1 (:func:`algorithm1`, :func:`assemble_design`)
* :mod:`.refine` — the traced-focus refinement (:func:`refined`)
* :mod:`.parallax` — the 2x2 parallax matrix of every target point (:func:`parallax_matrices`)
* :mod:`.methods` — the registry of design methods by name (:data:`METHODS`, :func:`get_method`)
"""

from .algorithm1 import algorithm1, assemble_design
from .backlayer import BackLayer, BackLayerCache, design_back_layer
from .basrelief import claim1
from .core import Design, Layer
from .feasibility import DepthInterval, SlopeReport, depth_interval, slope_report
from .methods import METHODS, get_method
from .parallax import Parallax, parallax_matrices
from .refine import refined

__all__ = [
    "METHODS", "BackLayer", "BackLayerCache", "DepthInterval", "Design", "Layer", "Parallax", "SlopeReport", "algorithm1", "assemble_design",
    "claim1", "depth_interval", "design_back_layer", "get_method", "parallax_matrices", "refined", "slope_report",
]
