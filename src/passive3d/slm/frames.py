"""SLM frames of a design: encode both layers, quantise, orient, and export files.

Each SLM gets, in one output folder:

* ``<layer>.png`` and ``<layer>.bmp``: 8-bit grey frames of exactly the SLM's
  size (what Holoeye's SDK and slmsuite accept as uint8 data);
* ``<layer>.npy``: the wrapped phase in radians, float32, ``[0, P)``, in the
  same orientation (for drivers that take radians and quantise themselves);
* ``<layer>.json``: the sidecar (wavelength, pitch, phase range, wrap period,
  encoding, LUT, orientation, Nyquist report, design provenance);
* ``<layer>_nyquist.png``: the Nyquist map (grey: phase step per cell up to π;
  red: cells whose step exceeds π).

Orientation: unflipped, frame row 0 holds the design's smallest y and column
0 its smallest x (the design's own ``[row, col] = [y, x]`` order). A beam
splitter or a reflective SLM seen in a mirror shows a flipped image; ``flip_x``
mirrors the columns, ``flip_y`` the rows, both applied to every file.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from PIL import Image

from .. import __version__
from ..design.core import Design
from ..io import atomic_write_set
from .encoding import (
    FRONT_REALISATIONS,
    LAYERS,
    EncodedLayer,
    phase_per_height,
    physical_height_factor,
    resample,
    slm_grid,
    wrap,
    wrap_period,
)
from .errors import SamplingError, SlmError
from .kernels import step_ratio_scaled, wrap_quantise_linear
from .lut import Lut, quantise
from .nyquist import NyquistReport, report_from_ratio, step_ratio
from .png import encode_png

SIDECAR_SCHEMA = "passive3d.slm-frame"
SIDECAR_VERSION = 1
#: default largest fraction of active-window cells allowed above the Nyquist bound
DEFAULT_MAX_ALIASED = 0.01


@dataclass(frozen=True)
class Orientation:
    """How a frame is mirrored before it is sent to the SLM.

    Parameters
    ----------
    flip_x : bool
        Mirror the columns (column 0 then shows the design's largest x).
    flip_y : bool
        Mirror the rows (row 0 then shows the design's largest y).
    """

    flip_x: bool = False
    flip_y: bool = False

    @classmethod
    def parse(cls, text: str) -> "Orientation":
        """``"none"``, ``"x"``, ``"y"`` or ``"xy"`` (mirror columns, rows, or both)."""
        t = str(text).strip().lower()
        if t not in ("none", "x", "y", "xy", "yx"):
            raise SlmError(f"flip must be one of none, x, y, xy; got {text!r}")
        return cls("x" in t, "y" in t)

    def apply(self, a: np.ndarray) -> np.ndarray:
        """The 2D array ``a`` mirrored as the SLM shows it (C-contiguous)."""
        if self.flip_y:
            a = a[::-1, :]
        if self.flip_x:
            a = a[:, ::-1]
        return np.ascontiguousarray(a)

    def to_json(self, frame) -> dict:
        """The orientation as a sidecar entry: the flips and the design coordinates of row 0 and column 0 of ``frame``."""
        y0 = frame.y[-1] if self.flip_y else frame.y[0]
        x0 = frame.x[-1] if self.flip_x else frame.x[0]
        return {
            "flip_x": self.flip_x,
            "flip_y": self.flip_y,
            "row_0_y_m": float(y0),
            "col_0_x_m": float(x0),
            "rows": "design y decreasing" if self.flip_y else "design y increasing",
            "columns": "design x decreasing" if self.flip_x else "design x increasing",
        }


@dataclass(frozen=True)
class SlmSettings:
    """The SLM both layers are shown on.

    Parameters
    ----------
    wavelength : float
        Illumination wavelength λ (m).
    pitch : float
        Cell pitch Δo (m).
    phase_range : float
        T, the SLM's phase range at λ (rad).
    shape : (ny, nx)
        Cells per frame.
    lut : Lut, optional
        Grey-to-phase table; default linear over ``[0, T)``.
    orientation : dict layer -> Orientation
        Flips per layer (missing layers are not flipped).
    front_realisation : {"reflective", "transmissive"}
        How the front layer is built (affects only the physical height recorded).
    refractive_index : float
        η of a transmissive front element.
    max_aliased_fraction : float
        Largest fraction of active-window cells allowed above the Nyquist bound;
        more raises :class:`SamplingError`.
    """

    wavelength: float
    pitch: float
    phase_range: float
    shape: tuple[int, int] = (1080, 1920)
    lut: Lut | None = None
    orientation: dict = field(default_factory=dict)
    front_realisation: str = "reflective"
    refractive_index: float = 1.5
    max_aliased_fraction: float = DEFAULT_MAX_ALIASED

    def __post_init__(self) -> None:
        for name in ("wavelength", "pitch", "phase_range"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise SlmError(f"{name.replace('_', ' ')} must be positive and finite, got {v!r}")
        if self.front_realisation not in FRONT_REALISATIONS:
            raise SlmError(f"front realisation must be one of {FRONT_REALISATIONS}")
        if not (0.0 <= self.max_aliased_fraction <= 1.0):
            raise SlmError("max aliased fraction must be in [0, 1]")
        lut = self.lut if self.lut is not None else Lut.for_range(self.phase_range)
        object.__setattr__(self, "lut", lut)
        object.__setattr__(self, "shape", (int(self.shape[0]), int(self.shape[1])))
        unknown = set(self.orientation) - set(LAYERS)
        if unknown:
            raise SlmError(f"orientation for unknown layer(s) {sorted(unknown)}")

    @classmethod
    def from_design(cls, design: Design, **overrides) -> "SlmSettings":
        """Settings of the design's own display (its wavelength, pitch, phase range, frame size)."""
        g = design.geometry
        base = dict(wavelength=g.wavelength, pitch=g.slm_pitch, phase_range=g.phase_range,
                    shape=g.slm_shape, refractive_index=g.refractive_index)
        base.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**base)


@dataclass(frozen=True)
class SlmFrame:
    """One SLM's frame: grey levels, wrapped phase, Nyquist report and sidecar.

    Parameters
    ----------
    layer : {"front", "back"}
        Which layer the frame shows.
    grey : ndarray of uint8, shape settings.shape
        Grey levels sent to the SLM, oriented as it shows them.
    wrapped : ndarray of float32, shape settings.shape
        Wrapped phase (rad) in ``[0, P)``, oriented as ``grey``.
    encoded : EncodedLayer
        The layer on the SLM cells in design orientation.
    nyquist : NyquistReport
        The per-cell sampling check (design orientation).
    sidecar : dict
        The JSON sidecar: settings, encoding, LUT, quantisation, orientation,
        Nyquist report and the design's provenance.
    """

    layer: str
    grey: np.ndarray
    wrapped: np.ndarray
    encoded: EncodedLayer
    nyquist: NyquistReport
    sidecar: dict


def _check_lut_covers(lut: Lut, period: float) -> None:
    # the last level must come within one table step of the wrap period
    if lut.span < period - lut.max_step * (1 + 1e-9):
        raise SlmError(
            f"the LUT reaches {lut.span:.6g} rad but phases are wrapped modulo {period:.6g} rad; "
            f"give a phase range the LUT covers (<= {lut.span + lut.max_step:.6g} rad)")
    if period / lut.max_step > 4 * 256 and lut.step is not None:
        raise SlmError("phase step per level is far below the wrap period's needs")


def _circular_error(shown: np.ndarray, wanted: np.ndarray, period: float) -> float:
    """Largest |shown - wanted| modulo ``period`` (rad)."""
    d = shown - wanted
    d -= period * np.rint(d * (1.0 / period))
    return float(np.max(np.abs(d))) if d.size else 0.0


def _wrap_quantise(z: np.ndarray, k: float, period: float, lut: Lut, fast: bool
                   ) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """Wrapped phase (rad, float32), grey levels, largest quantisation error (rad) and the Nyquist ratio of ``k·z``.

    ``fast`` uses the fused kernels for linear tables; identical to the
    numpy reference path (tested).
    """
    if lut.step is not None and fast:
        wrapped, grey, qerr = wrap_quantise_linear(z, k, period, lut.step)
        ratio = step_ratio_scaled(z, k / math.pi)
    else:
        wrapped64 = wrap(k * z, period)
        grey = quantise(wrapped64, lut)
        qerr = _circular_error(lut.phases[grey], wrapped64, period)
        ratio = step_ratio(k * z)
        wrapped = wrapped64.astype(np.float32)
    return wrapped, grey, qerr, ratio


def _check_sampling(report: NyquistReport, layer: str, settings: SlmSettings) -> None:
    """Refuse a frame whose active cells step by more than π too often (:class:`SamplingError`)."""
    if report.aliased_fraction_active > settings.max_aliased_fraction:
        raise SamplingError(
            f"{layer} layer: {report.aliased_fraction_active:.1%} of the active cells step by more than "
            f"pi per cell (largest {report.max_ratio_active:.3g} pi) at pitch {settings.pitch * 1e6:.4g} um "
            f"and {settings.wavelength * 1e9:.4g} nm: this pitch cannot sample the design "
            f"(slope limit {report.slope_limit:.4g}, Eq. 43); allowed fraction "
            f"{settings.max_aliased_fraction:.1%}")


def encode_design_layer(design: Design, layer: str, settings: SlmSettings,
                        provenance: dict | None = None, fast: bool = True) -> SlmFrame:
    """Encode one layer of ``design`` for ``settings``'s SLM (no files written).

    Parameters
    ----------
    design : Design
        The design whose layer is encoded.
    layer : {"front", "back"}
        Which layer.
    settings : SlmSettings
        The SLM it is shown on.
    provenance : dict, optional
        Extra entries for the sidecar's ``"design"`` section (e.g. the design file's digest).
    fast : bool
        Use the fused kernels for linear tables (same result as the numpy
        reference path).

    Returns
    -------
    SlmFrame
        The frame, its report and its sidecar.

    Raises
    ------
    SamplingError
        If the frame misses the active window or more than
        ``settings.max_aliased_fraction`` of the active cells exceed π per cell.
    SlmError
        If the LUT does not cover the wrap period.
    """
    lay = design.front if layer == "front" else design.back
    window = design.active_front if layer == "front" else design.active_back
    frame = slm_grid(settings.shape, settings.pitch)
    lut = settings.lut
    k = phase_per_height(layer, settings.wavelength)
    period = wrap_period(settings.phase_range)
    _check_lut_covers(lut, period)
    z, outside = resample(lay.height, lay.grid, frame, window, lay.cuts)
    wrapped, grey, qerr, ratio = _wrap_quantise(z, k, period, lut, fast)
    enc = EncodedLayer(layer, z, k, wrapped, period, frame, outside)
    report = report_from_ratio(ratio, frame, layer, settings.wavelength, window)
    _check_sampling(report, layer, settings)
    orient = settings.orientation.get(layer, Orientation())
    sidecar = {
        "schema": SIDECAR_SCHEMA,
        "schema_version": SIDECAR_VERSION,
        "layer": layer,
        "files": {"png": f"{layer}.png", "bmp": f"{layer}.bmp", "npy": f"{layer}.npy",
                  "nyquist_map": f"{layer}_nyquist.png"},
        "frame": {"width": settings.shape[1], "height": settings.shape[0], "dtype": "uint8",
                  "grid": frame.to_json()},
        "wavelength_m": settings.wavelength,
        "pitch_m": settings.pitch,
        "phase_range_rad": settings.phase_range,
        "wrap_period_rad": period,
        "wrap_exact_at_wavelength": bool(abs(period / (2 * math.pi) - round(period / (2 * math.pi))) < 1e-9),
        "encoding": {
            "phase": "phi = 4 pi z2 / lambda" if layer == "back" else "phi = 2 pi z1 / lambda",
            "phase_per_model_height_rad_per_m": phase_per_height(layer, settings.wavelength),
            "model_height": ("mirror height z2" if layer == "back" else
                             "deflection profile z1 (rays deflect by its slope at each crossing, (eta-1) folded in)"),
            "front_realisation": settings.front_realisation if layer == "front" else None,
            "physical_height_per_model_height": physical_height_factor(
                layer, settings.front_realisation, settings.refractive_index),
            "sign": "phase is retardation; field behind the layer is u * exp(+i phi)",
            "npy": "wrapped phase (rad, float32) in [0, wrap_period), same orientation as the images",
        },
        "lut": lut.to_json(),
        "quantisation": {"rounding": "nearest level, clamped to [0, 255]",
                         "max_error_rad": qerr,
                         "grey_min": int(grey.min()), "grey_max": int(grey.max())},
        "orientation": orient.to_json(frame),
        "resampled": {"outside_design_fraction": enc.outside_fraction,
                      "design_grid": lay.grid.to_json()},
        "nyquist": report.to_json(),
        "nyquist_map_legend": NYQUIST_LEGEND,
        "design": {"method": design.method, "params": design.params,
                   "scene": design.scene.name,
                   "active_window_m": list(window) if window else None,
                   "provenance": design.provenance, **(provenance or {})},
        "passive3d_version": __version__,
    }
    return SlmFrame(layer, orient.apply(grey), orient.apply(wrapped), enc, report, sidecar)


def encode_design(design: Design, settings: SlmSettings, layers: tuple[str, ...] = LAYERS,
                  provenance: dict | None = None, fast: bool = True) -> list[SlmFrame]:
    """Encode the chosen layers of ``design`` (see :func:`encode_design_layer`).

    Parameters
    ----------
    design : Design
        The design.
    settings : SlmSettings
        The SLM both layers are shown on.
    layers : tuple of {"front", "back"}
        The layers to encode, in order.
    provenance : dict, optional
        Extra entries for every sidecar's ``"design"`` section.
    fast : bool
        Use the fused kernels for linear tables.

    Returns
    -------
    list of SlmFrame
        One frame per entry of ``layers``.

    Raises
    ------
    SlmError
        For an unknown layer name (and as :func:`encode_design_layer`).
    """
    for layer in layers:
        if layer not in LAYERS:
            raise SlmError(f"unknown layer {layer!r}; choose from {LAYERS}")
    return [encode_design_layer(design, layer, settings, provenance, fast) for layer in layers]


def nyquist_map_indexed(ratio: np.ndarray) -> np.ndarray:
    """The Nyquist map as palette indices: ``254·min(r, 1)`` (grey ramp), 255 where ``r > 1``."""
    g = (np.minimum(ratio, 1.0) * 254.0).astype(np.uint8)
    g[ratio > 1.0] = 255
    return g


#: palette of the Nyquist map: a grey ramp for steps up to pi, red for aliased cells
NYQUIST_PALETTE = np.concatenate(
    [np.repeat(np.round(np.linspace(0, 255, 255)).astype(np.uint8)[:, None], 3, axis=1),
     np.array([[255, 0, 0]], dtype=np.uint8)])
#: the Nyquist map's legend (its pixels are data, one per SLM cell: the legend rides in the sidecar and in
#: the PNG's tEXt chunks; ``passive3d figure nyquist`` draws the labelled figure)
NYQUIST_LEGEND = ("one pixel per SLM cell, in the frame's orientation: the cell's largest phase step to an edge "
                  "neighbour, in units of pi (Eq. 43), as a grey ramp from black (0) to white (pi); red: above "
                  "pi (aliased, the pitch cannot sample it)")


def frame_files(frame: SlmFrame) -> dict[str, bytes]:
    """The bytes of every file of one SLM frame, by file name."""
    names = frame.sidecar["files"]
    img = Image.fromarray(frame.grey)
    bmp = io.BytesIO()
    img.save(bmp, format="BMP")
    npy = io.BytesIO()
    np.save(npy, frame.wrapped, allow_pickle=False)
    orient = Orientation(frame.sidecar["orientation"]["flip_x"], frame.sidecar["orientation"]["flip_y"])
    return {
        names["png"]: encode_png(frame.grey),
        names["bmp"]: bmp.getvalue(),
        names["npy"]: npy.getvalue(),
        names["nyquist_map"]: encode_png(nyquist_map_indexed(orient.apply(frame.nyquist.ratio)),
                                         palette=NYQUIST_PALETTE,
                                         text={"Title": f"Nyquist map of the {frame.layer} SLM frame",
                                               "Description": NYQUIST_LEGEND}),
        f"{frame.layer}.json": (json.dumps(frame.sidecar, indent=1) + "\n").encode(),
    }


def write_files(outdir: str | os.PathLike, files: dict[str, bytes]) -> list[Path]:
    """Write all ``files`` into ``outdir`` as one set (:func:`passive3d.io.atomic_write_set`).

    An interrupted or killed run leaves the previous complete set or the new
    complete set in ``outdir``, never a mix and never nothing; other files in
    ``outdir`` are kept.
    """
    outdir = Path(outdir)
    if outdir.exists() and not outdir.is_dir():
        raise SlmError(f"{outdir} exists and is not a folder")
    return atomic_write_set(outdir, files)


def export_frames(frames: list[SlmFrame], outdir: str | os.PathLike, threads: int = 2,
                  extra: dict[str, bytes] | None = None) -> list[Path]:
    """Write every file of ``frames`` into ``outdir`` (all encoded before the first write).

    Parameters
    ----------
    frames : list of SlmFrame
        The frames to write.
    outdir : str or PathLike
        Folder to write into (created if missing); other files there are kept.
    threads : int
        Threads that encode the frames' files (zlib and numpy release the GIL).
    extra : dict of str to bytes, optional
        More files written in the same set (a driver's hand-off files).

    Returns
    -------
    list of Path
        The files written.
    """
    files: dict[str, bytes] = {}
    if threads > 1 and len(frames) > 1:
        with ThreadPoolExecutor(max_workers=threads) as pool:
            for d in pool.map(frame_files, frames):
                files.update(d)
    else:
        for fr in frames:
            files.update(frame_files(fr))
    files.update(extra or {})
    return write_files(outdir, files)


def file_digest(path: str | os.PathLike) -> str:
    """SHA-256 of a file (design provenance in sidecars)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
