"""SLM encoding: design layers to the phase patterns a phase-only SLM shows (Secs. 5.2, C.2).

* :mod:`.encoding` — per-layer phase (``4π z2/λ`` back, ``2π z1/λ`` front), resampling, wrapping
* :mod:`.lut` — grey-to-phase tables and round-to-nearest quantisation
* :mod:`.nyquist` — the per-cell sampling limit (Eq. 43) and its map
* :mod:`.frames` — both layers of a design to frames, sidecars and files
* :mod:`.handoff` — a frame for a driver (slmsuite, Holoeye, raw): wrap, levels, grey sign; the calibration frame
"""

from .encoding import encode_layer, phase_per_height, wrap, wrap_period
from .errors import LutError, SamplingError, SlmError
from .frames import Orientation, SlmFrame, SlmSettings, encode_design, encode_design_layer, export_frames
from .handoff import (
    DRIVERS,
    GREY_SIGNS,
    calibration_frame,
    driver_files,
    driver_frame,
    grey_from_phase,
    phase_from_grey,
    slmsuite_grey,
    slmsuite_phase,
)
from .lut import Lut, format_lut, quantise, read_lut
from .nyquist import NyquistReport, nyquist_report, slope_limit, step_ratio

__all__ = [
    "DRIVERS", "GREY_SIGNS", "calibration_frame", "driver_files", "driver_frame", "grey_from_phase",
    "phase_from_grey", "slmsuite_grey", "slmsuite_phase",
    "Lut", "LutError", "NyquistReport", "Orientation", "SamplingError", "SlmError", "SlmFrame",
    "SlmSettings", "encode_design", "encode_design_layer", "encode_layer", "export_frames",
    "format_lut", "nyquist_report", "phase_per_height", "quantise", "read_lut", "slope_limit",
    "step_ratio", "wrap", "wrap_period",
]
