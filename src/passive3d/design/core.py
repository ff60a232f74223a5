"""The :class:`Design`: both display layers on their grids, with what they were made for."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ..errors import ConfigError
from ..geometry import DisplayGeometry
from ..grid import Grid, gradient
from ..pictures import mm_image, new_figure, png
from ..scene import Scene

#: Layouts of the back layer's micro-bumps: ``"parabola"`` copies the target's own
#: bump profile (a slope jump at every dot edge), ``"folded"`` the display's folded
#: profile with the same slope distribution (:func:`passive3d.brdf.display_bump_slope_1d`).
BUMP_PROFILES = ("parabola", "folded")

BumpProfile = Literal["parabola", "folded"]


@dataclass(frozen=True)
class Layer:
    """One display layer: a height field (m) sampled on its grid.

    For the front layer the height is the *deflection profile* z1 of the
    paper: a ray is deflected by its slope at each crossing, with (η - 1)
    folded in. The SLM stage converts it to a physical height or phase.

    Parameters
    ----------
    height : ndarray, shape grid.shape
        Height (front: deflection profile z1; back: z2) at each sample (m).
    grid : Grid
        Where the samples sit on the layer (m).
    cuts : (cut_x, cut_y) or None
        A *torn* layer (front only, an option of the refinement): boolean
        masks of the edges the height may jump across, ``cut_x`` shape
        (ny, nx-1) between columns, ``cut_y`` (ny-1, nx) between rows (either
        None). A phase-only SLM shows the height modulo one wave anyway, so a
        jump is showable; every slope of the layer is read one-sided at a cut
        (:meth:`slopes`, :func:`passive3d.grid.gradient`), never across it.
        ``None``: a smooth layer.

    Raises
    ------
    ConfigError
        If a cut mask does not have its edge shape.
    """

    height: np.ndarray
    grid: Grid
    cuts: tuple[np.ndarray | None, np.ndarray | None] | None = None

    def __post_init__(self) -> None:
        if self.cuts is None:
            return
        ny, nx = np.shape(self.height)
        try:
            cut_x, cut_y = self.cuts
        except (TypeError, ValueError):
            raise ConfigError(f"layer cuts must be a pair (cut_x, cut_y), got {self.cuts!r}") from None
        out = []
        for name, cut, shape in (("cut_x", cut_x, (ny, nx - 1)), ("cut_y", cut_y, (ny - 1, nx))):
            if cut is not None:
                cut = np.asarray(cut, dtype=bool)
                if cut.shape != shape:
                    raise ConfigError(f"layer {name} must have shape {shape} (edges of a {ny}x{nx} layer), "
                                      f"got {cut.shape}")
            out.append(cut)
        object.__setattr__(self, "cuts", None if all(c is None or not c.any() for c in out) else tuple(out))

    def slopes(self) -> tuple[np.ndarray, np.ndarray]:
        """The layer's slopes, one-sided at its cuts: the one place a layer's slopes are read.

        Returns
        -------
        sx, sy : ndarray, grid.shape
            ``dz/dx`` and ``dz/dy`` (dimensionless), second-order differences
            (:func:`passive3d.grid.gradient` with the layer's cuts).
        """
        return gradient(self.height, self.grid, self.cuts)


@dataclass(frozen=True)
class Design:
    """A two-layer display design.

    Parameters
    ----------
    front, back : Layer
        The front (lens) layer at z = 0 and the back (mirror) layer at z = D.
    geometry : DisplayGeometry
        The display it was designed for.
    scene : Scene
        The target it reproduces.
    method : str
        How it was made (``"claim1"``, ``"algorithm1"``, ...).
    params : dict
        Method parameters and reports, JSON-able provenance (e.g. ``"c_m"``,
        ``"t1"``, ``"back"``); code that needs a value reads the typed fields
        below instead.
    active_front, active_back : (x_min, x_max, y_min, y_max)
        The windows of each layer that must reproduce the target (m): the
        target's footprint at z = 0 and its image on the back layer.
    provenance : dict
        Version, time, command, timings.
    base_depth : float or None
        Depth c (m, > 0) of the plane the layers image onto each other
        (Claim 1, Eq. 5): a back-layer point x shows the target at
        ``f(x) = (c/D) x + c t1`` (Eq. 33). ``None`` when the layers are not
        related by one plane (Algorithm 1).
    shift : (t1x, t1y)
        The lens shift t1 of Eq. (3) that goes with ``base_depth``
        (dimensionless tangents); ``(0, 0)`` without a base plane.
    bump_profile : {"parabola", "folded"} or None
        Layout of the micro-bumps on the back layer (:data:`BUMP_PROFILES`);
        ``None`` when not known (a hand-made design).

    Raises
    ------
    ConfigError
        If ``base_depth`` is not a positive finite depth, ``shift`` not two
        finite tangents or ``bump_profile`` not one of :data:`BUMP_PROFILES`.
    """

    front: Layer
    back: Layer
    geometry: DisplayGeometry
    scene: Scene
    method: str
    params: dict = field(default_factory=dict)
    active_front: tuple[float, float, float, float] | None = None
    active_back: tuple[float, float, float, float] | None = None
    provenance: dict = field(default_factory=dict)
    base_depth: float | None = None
    shift: tuple[float, float] = (0.0, 0.0)
    bump_profile: BumpProfile | None = None

    def __post_init__(self) -> None:
        c = self.base_depth
        if c is not None and not (isinstance(c, (int, float)) and math.isfinite(c) and c > 0):
            raise ConfigError(f"design base_depth must be a positive depth in metres or None, got {c!r}")
        try:
            t1 = tuple(float(v) for v in self.shift)
        except (TypeError, ValueError):
            t1 = ()
        if len(t1) != 2 or not all(math.isfinite(v) for v in t1):
            raise ConfigError(f"design shift must be two finite tangents (t1x, t1y), got {self.shift!r}")
        object.__setattr__(self, "shift", t1)
        if self.bump_profile is not None and self.bump_profile not in BUMP_PROFILES:
            raise ConfigError(f"design bump_profile must be one of {BUMP_PROFILES} or None, got {self.bump_profile!r}")

    def __repr__(self) -> str:
        """One line: method, scene, both layers' grids and height ranges, design time."""
        def layer(name, lay):
            ny, nx = lay.height.shape
            return (f"{name} {nx}x{ny} at {lay.grid.pitch[1] * 1e6:.0f} um, "
                    f"height span {float(np.ptp(lay.height)) * 1e6:.2f} um")
        secs = self.provenance.get("design_seconds")
        took = f", designed in {secs:.2f} s" if isinstance(secs, (int, float)) else ""
        return (f"Design({self.method}, scene {self.scene.name!r}, {layer('front', self.front)}; "
                f"{layer('back', self.back)}; D {self.geometry.layer_distance * 1e3:.1f} mm{took})")

    def plot(self):
        """A labelled figure: the front and back layers' heights (um) over their grids.

        Returns
        -------
        matplotlib.figure.Figure
            The figure (pyplot-free; :func:`passive3d.io.save_figure` writes it).
        """
        fig, (a, b) = new_figure(2)
        mm_image(a, self.front.height * 1e6, self.front.grid, "height (um)",
                 f"front layer ({self.method})", cmap="viridis")
        mm_image(b, self.back.height * 1e6, self.back.grid, "height (um)", "back layer",
                 cmap="viridis")
        fig.suptitle(f"design of {self.scene.name}: D = {self.geometry.layer_distance * 1e3:.1f} mm",
                     fontsize=9)
        return fig

    def _repr_png_(self) -> bytes:
        """The notebook picture: :meth:`plot` as PNG."""
        return png(self.plot())
