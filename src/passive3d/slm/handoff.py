"""Hand-off to a real SLM's driver: the phase wrapped and signed as the driver is calibrated for.

passive3d's phase φ is the retardation of a layer, with the field behind it
u·exp(+iφ), so a phase rising along +x sends light toward +x (docs/slm.md).
Its own frames (``front.png``, ``back.png``) map grey levels to phase through
the LUT with the phase delay *rising* with the grey level (grey 0 → φ 0).

A panel's driver may be calibrated otherwise:

* **slmsuite** (0.5): ``SLM.set_phase(phase)`` takes radians of the same φ
  (slmsuite's field is also exp(+iφ)) and wraps them at 2π itself, then turns
  them into grey levels with the sign flipped ("increasing value ⇒ increasing
  voltage = decreasing phase delay in most SLMs"): phase 0 shows grey 255, a
  rising ramp falling grey. :func:`slmsuite_phase` returns the array
  ``set_phase`` takes; :func:`slmsuite_grey` the 8-bit levels slmsuite
  displays for it (the same array passed as integer data is shown as is).
* **holoeye**: 8-bit frames with 256 levels over 2π at the wavelength the
  panel is calibrated for, for the SDK's ``showData``, and radians in [0, 2π)
  for ``showPhasevalues``.
* **raw**: passive3d's own frames (the LUT over the phase range T, wrap at P).

For holoeye and raw frames the sign of phase against grey level is a choice
(``GREY_SIGNS``): ``rising`` (the phase delay grows with the grey level) or
``falling``. A wrong sign negates the design's phase on the panel, which
mirrors every slope of the layer; :func:`calibration_frame` shows which one a
panel has.
"""

from __future__ import annotations

import io
import json
import math

import numpy as np

from .errors import SlmError
from .frames import SlmFrame
from .lut import Lut, quantise
from .png import encode_png

#: Drivers a frame can be handed to.
DRIVERS = ("raw", "slmsuite", "holoeye")
#: How the phase delay follows the grey level: grows with it, or falls.
GREY_SIGNS = ("rising", "falling")
TWO_PI = 2.0 * math.pi


def _check(levels: int, sign: str) -> None:
    if isinstance(levels, bool) or not isinstance(levels, (int, np.integer)) or not 2 <= levels <= 256:
        raise SlmError(f"grey levels per 2pi must be an integer in [2, 256], got {levels!r}")
    if sign not in GREY_SIGNS:
        raise SlmError(f"grey sign must be one of {GREY_SIGNS}, got {sign!r}")


def grey_from_phase(phase: np.ndarray, levels: int = 256, sign: str = "rising") -> np.ndarray:
    """8-bit grey levels that show ``phase`` on a panel of ``levels`` levels per 2π.

    Parameters
    ----------
    phase : ndarray (rad)
        Any real phase; it is wrapped at 2π.
    levels : int
        Grey levels per 2π (256 for an 8-bit panel calibrated for 2π).
    sign : {"rising", "falling"}
        ``rising``: level q shows delay q·2π/levels (grey 0 → 0).
        ``falling``: level g shows delay (levels − 1 − g)·2π/levels (grey
        levels−1 → 0), slmsuite's rule.

    Returns
    -------
    ndarray of uint8, shape of ``phase``
        Round-to-nearest levels; the error is at most half a step, π/levels.
    """
    _check(levels, sign)
    q = np.rint(np.asarray(phase, dtype=np.float64) * (levels / TWO_PI)).astype(np.int64)
    g = np.mod(q if sign == "rising" else -q - 1, levels)
    return g.astype(np.uint8)


def phase_from_grey(grey: np.ndarray, levels: int = 256, sign: str = "rising") -> np.ndarray:
    """The phase (rad, in [0, 2π)) a panel shows for ``grey``: the inverse of :func:`grey_from_phase`.

    Parameters
    ----------
    grey : ndarray of int
        Grey levels in ``[0, levels)``.
    levels : int
        Grey levels per 2π.
    sign : {"rising", "falling"}
        As in :func:`grey_from_phase`.

    Returns
    -------
    ndarray of float64, shape of ``grey``
    """
    _check(levels, sign)
    g = np.asarray(grey, dtype=np.int64)
    q = g if sign == "rising" else levels - 1 - g
    return np.mod(q * (TWO_PI / levels), TWO_PI)


def slmsuite_phase(frame: SlmFrame) -> np.ndarray:
    """What slmsuite's ``SLM.set_phase`` takes for ``frame``: its phase in radians, wrapped at 2π.

    Parameters
    ----------
    frame : SlmFrame
        An encoded layer (flips already applied, as its grey frame).

    Returns
    -------
    ndarray of float32, shape frame.grey.shape
        φ mod 2π (the design's sign: slmsuite's phase is the same retardation
        as passive3d's and it does the flip to grey levels itself). Not
        quantised: slmsuite rounds to its own levels.
    """
    return np.mod(frame.wrapped.astype(np.float64), TWO_PI).astype(np.float32)


def slmsuite_grey(phase: np.ndarray, levels: int = 256) -> np.ndarray:
    """The grey levels slmsuite 0.5 displays for ``set_phase(phase)`` (linear, phase_scaling 1, no LUT).

    Parameters
    ----------
    phase : ndarray (rad)
        As passed to ``set_phase``.
    levels : int
        The SLM's levels (``bitresolution``, 256 for 8 bits).

    Returns
    -------
    ndarray of uint8
        ``(rint(−phase·levels/2π) − 1) mod levels``: phase 0 → 255.
    """
    return grey_from_phase(phase, levels, "falling")


def driver_frame(frame: SlmFrame, driver: str, sign: str = "rising", levels: int = 256
                 ) -> tuple[np.ndarray, np.ndarray, dict]:
    """Grey levels, radians and the stated convention of ``frame`` for ``driver``.

    Parameters
    ----------
    frame : SlmFrame
        An encoded layer.
    driver : {"raw", "slmsuite", "holoeye"}
        Which driver the files are for.
    sign : {"rising", "falling"}
        raw and holoeye: how the panel's phase delay follows the grey level.
        slmsuite fixes its own (falling); another value is refused.
    levels : int
        holoeye: grey levels per 2π.

    Returns
    -------
    grey : ndarray of uint8
        The frame the driver displays.
    phase : ndarray of float32 (rad)
        The radians the driver takes (raw: wrapped at P in [0, P); slmsuite
        and holoeye: wrapped at 2π).
    convention : dict
        Driver, wrap period, levels, sign, field convention, orientation, and
        how to call the driver.
    """
    if driver not in DRIVERS:
        raise SlmError(f"driver must be one of {DRIVERS}, got {driver!r}")
    _check(levels, sign)
    orient = frame.sidecar["orientation"]
    common = {"field": "u * exp(+i phase): a phase rising along +x sends light toward +x",
              "orientation": orient}
    if driver == "slmsuite":
        if sign != "rising":
            raise SlmError("slmsuite sets the grey sign itself (phase 0 -> grey 255); leave --grey-sign out")
        phase = slmsuite_phase(frame)
        return slmsuite_grey(phase, levels), phase, {
            "driver": "slmsuite", "wrap_period_rad": TWO_PI, "levels_per_2pi": levels,
            "grey_sign": "falling (slmsuite: phase 0 -> grey levels-1, a rising phase ramp -> falling grey)",
            "use": "slm.set_phase(np.load(NPY)) on an SLM with phase_scaling 1 (wav_um == wav_design_um) "
                   "and no gamma; or slm.set_phase(PNG as uint8), shown as is", **common}
    if driver == "holoeye":
        phase = slmsuite_phase(frame)
        return grey_from_phase(phase, levels, sign), phase, {
            "driver": "holoeye", "wrap_period_rad": TWO_PI, "levels_per_2pi": levels, "grey_sign": sign,
            "use": "showData(PNG) on a panel calibrated for 2pi over 256 levels at this wavelength; "
                   "showPhasevalues(NPY) with the phase unit 2pi", **common}
    period = float(frame.encoded.period)
    if sign == "rising":
        grey, phase = frame.grey, frame.wrapped.astype(np.float32)
    else:  # the panel shows delay -LUT(g): encode -phase through the same table
        table = frame.sidecar["lut"]
        lut = Lut(np.asarray(table["phases_rad"]), table["source"], table.get("step_rad"))
        phase = np.mod(-frame.wrapped.astype(np.float64), period).astype(np.float32)
        grey = quantise(phase, lut)
    return grey, phase, {
        "driver": "raw", "wrap_period_rad": period, "grey_sign": sign,
        "lut": "the frame's LUT (see the layer's sidecar)",
        "use": "the 8-bit frame as is; the radians wrapped at the phase range's period P"
               + ("; the phase is negated (the panel's delay falls with the grey level)" if sign == "falling"
                  else ""), **common}


def driver_files(frame: SlmFrame, driver: str, sign: str = "rising", levels: int = 256) -> dict[str, bytes]:
    """The files of ``frame`` for ``driver``: ``<layer>_<driver>.png``, ``.npy`` and ``.json``.

    Parameters
    ----------
    frame : SlmFrame
    driver : {"raw", "slmsuite", "holoeye"}
    sign : {"rising", "falling"}
    levels : int
        As in :func:`driver_frame`.

    Returns
    -------
    dict of str to bytes
        File names and contents (for :func:`passive3d.io.atomic_write_set`).
    """
    grey, phase, convention = driver_frame(frame, driver, sign, levels)
    stem = f"{frame.layer}_{driver}"
    npy = io.BytesIO()
    np.save(npy, phase, allow_pickle=False)
    convention = {**convention, "layer": frame.layer, "files": {"png": f"{stem}.png", "npy": f"{stem}.npy"}}
    return {f"{stem}.png": encode_png(grey), f"{stem}.npy": npy.getvalue(),
            f"{stem}.json": (json.dumps(convention, indent=1, default=str) + "\n").encode()}


def calibration_frame(shape: tuple[int, int] = (1080, 1920), period: int = 8, levels: int = 256,
                      sign: str = "rising", mark: int = 96) -> np.ndarray:
    """A blazed grating toward +x (increasing columns) with a marked corner at pixel (0, 0).

    On a panel whose phase delay rises with the grey level, the first order goes
    toward +x (the column index's direction); on a falling panel toward −x.
    The corner mark (a flat square at row 0, column 0 with a bar along row 0,
    twice as long, flat too) stays in the zero order, so the camera image shows
    which way the frame's rows and columns run and whether the optics flip it.

    Parameters
    ----------
    shape : (ny, nx)
        Frame size in cells.
    period : int
        Grating period in cells (the first order leaves at λ/(period·pitch)).
    levels : int
        Grey levels per 2π.
    sign : {"rising", "falling"}
        The panel's sign (as in :func:`grey_from_phase`).
    mark : int
        Side of the corner square in cells.

    Returns
    -------
    ndarray of uint8, shape ``shape``
    """
    ny, nx = int(shape[0]), int(shape[1])
    if ny < 2 or nx < 2:
        raise SlmError(f"the calibration frame needs at least 2x2 cells, got {shape!r}")
    if isinstance(period, bool) or not isinstance(period, (int, np.integer)) or period < 2:
        raise SlmError(f"grating period must be an integer number of cells >= 2, got {period!r}")
    phase = np.broadcast_to(TWO_PI * np.arange(nx) / period, (ny, nx)).copy()
    m = max(1, min(int(mark), ny, nx))
    phase[:m, :m] = 0.0
    phase[: max(1, m // 4), : min(nx, 2 * m)] = 0.0
    return grey_from_phase(phase, levels, sign)
