"""Quick labelled pictures of the data types, for notebooks and the command line.

The paper's figures go through :mod:`passive3d.experiments` and
:mod:`passive3d.viz`; this module is what a :class:`~passive3d.scene.Scene`,
a :class:`~passive3d.design.Design` or a :class:`~passive3d.render.Image`
draws of itself (``plot()``, ``_repr_png_()``): panels over the sample grid
with axes in mm and labelled colourbars. Figures are
:class:`matplotlib.figure.Figure` objects made without pyplot, so nothing
is registered globally; :func:`passive3d.io.save_figure` writes them.
"""

from __future__ import annotations

import numpy as np

from .grid import Grid
from .io import figure_bytes

#: Width of one panel (inches) and the dots per inch of a notebook picture.
PANEL_INCHES = 3.6
NOTEBOOK_DPI = 80


def new_figure(panels: int, height: float = 3.2):
    """A pyplot-free figure with ``panels`` axes in a row.

    Parameters
    ----------
    panels : int
        Number of axes.
    height : float
        Figure height (inches).

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure.
    axes : list of matplotlib.axes.Axes
        Its axes, left to right.
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(PANEL_INCHES * panels, height), layout="constrained")
    axes = fig.subplots(1, panels, squeeze=False)[0]
    return fig, list(axes)


def mm_image(ax, values: np.ndarray, grid: Grid, label: str, title: str = "", cmap: str = "gray",
             vmin: float | None = None, vmax: float | None = None):
    """Show ``values`` over ``grid`` with axes in mm and a labelled colourbar.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    values : ndarray, grid.shape
        The samples.
    grid : Grid
        Their grid (m).
    label : str
        Colourbar label, with units.
    title : str
        Panel title.
    cmap : str
        Colour map.
    vmin, vmax : float, optional
        Colour range (default the values' range).

    Returns
    -------
    matplotlib.image.AxesImage
        The drawn image.
    """
    left, right, bottom, top = grid.extent
    finite = values[np.isfinite(values)]
    lo = float(finite.min()) if vmin is None and finite.size else vmin
    hi = float(finite.max()) if vmax is None and finite.size else vmax
    if lo is not None and hi is not None and hi <= lo:
        hi = lo + max(abs(lo), 1e-12)
    im = ax.imshow(values, cmap=cmap, vmin=lo, vmax=hi, interpolation="nearest",
                   extent=(left * 1e3, right * 1e3, bottom * 1e3, top * 1e3))
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    if title:
        ax.set_title(title, fontsize=9)
    ax.figure.colorbar(im, ax=ax, label=label, shrink=0.85)
    return im


def degrees(tangent: float) -> float:
    """A direction tangent in degrees.

    Parameters
    ----------
    tangent : float
        Direction tangent.

    Returns
    -------
    float
        ``atan(tangent)`` in degrees.
    """
    return float(np.degrees(np.arctan(tangent)))


def png(fig) -> bytes:
    """A figure as notebook PNG bytes (closed afterwards).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.

    Returns
    -------
    bytes
        PNG at :data:`NOTEBOOK_DPI`.
    """
    return figure_bytes(fig, "png", dpi=NOTEBOOK_DPI, close=False)
