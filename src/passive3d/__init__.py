"""passive3d: design and simulation of a passive light- and viewpoint-sensitive 3D display.

The display is two thin programmable optical layers (a transmissive lens
layer at z = 0 and a reflective layer at z = D) that together reproduce the
ray transfer of a virtual 3D surface (Levin, Maron, Yarom).
"""

from .errors import Passive3DError
from .geometry import DisplayGeometry, prototype, synthetic
from .grid import Grid

__version__ = "0.1.0"
__all__ = ["DisplayGeometry", "Grid", "Passive3DError", "prototype", "synthetic", "__version__"]
