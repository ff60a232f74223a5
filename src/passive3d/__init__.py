"""passive3d: design and simulation of a passive light- and viewpoint-sensitive 3D display.

The display is two thin programmable optical layers (a transmissive lens
layer at z = 0 and a reflective layer at z = D) that together reproduce the
ray transfer of a virtual 3D surface (Levin, Maron, Yarom).
"""

from pathlib import Path

from . import jit

# before any kernel of the package is created: cached kernels are checked against all its sources
jit.register_package(Path(__file__).parent)

from .errors import Passive3DError  # noqa: E402
from .geometry import DisplayGeometry, prototype, synthetic  # noqa: E402
from .grid import Grid  # noqa: E402

__version__ = "0.1.0"
__all__ = ["DisplayGeometry", "Grid", "Passive3DError", "prototype", "synthetic", "__version__"]
