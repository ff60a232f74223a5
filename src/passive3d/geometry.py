"""The display model: two thin layers a distance D apart, realised on SLMs.

The front layer is the plane z = 0, the back (reflective) layer the plane
z = D; z points into the display. The slope bound of an SLM of pitch
``Δo`` at wavelength ``λ`` is ``S_M = λ / (4 Δo)`` (paper Eq. 19 / 43).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .errors import ConfigError
from .grid import Grid
from .units import parse_length, parse_phase, parse_slope


def nyquist_slope_bound(wavelength: float, pitch: float) -> float:
    """Largest surface slope a reflective SLM can show, ``λ / (4 Δo)`` (Eq. 19, 43).

    Parameters
    ----------
    wavelength : float
        Wavelength λ in metres.
    pitch : float
        SLM cell pitch Δo in metres.
    """
    return wavelength / (4.0 * pitch)


#: Physical ranges of the display parameters, ``name: (lo, hi, unit for messages, scale)``.
#: Wavelengths from the near UV to the near IR, where phase SLMs work; cell pitches
#: from 0.1 um (below any SLM, room for convergence studies) to 1 mm; layer
#: distances from 0.1 mm to 1 m; Omega_M up to 0.5 (26.6 deg), beyond which the
#: paraxial model the designs rest on is off by more than ~10 % (tan^2); a phase
#: range up to 32 pi (SLMs reach 2-10 pi); eta of real lens materials.
RANGES: dict[str, tuple[float, float, str, float]] = {
    "layer_distance": (1e-4, 1.0, "mm", 1e3),
    "slm_pitch": (1e-7, 1e-3, "um", 1e6),
    "wavelength": (200e-9, 2e-6, "nm", 1e9),
    "phase_range": (1e-3, 32 * math.pi, "rad", 1.0),
    "angular_range": (1e-4, 0.5, "", 1.0),
    "slope_bound_override": (1e-5, 1.0, "", 1.0),
    "refractive_index": (1.0, 4.0, "", 1.0),
}
#: Most SLM cells per axis (a 16384 x 16384 float64 layer is 2 GiB).
MAX_SLM_CELLS = 16384


def _check_range(name: str, value) -> None:
    lo, hi, unit, scale = RANGES[name]
    key = "slope_bound" if name == "slope_bound_override" else name
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"display.{key} must be a finite number, got {value!r}")
    if not (lo <= value <= hi) or (name == "refractive_index" and value == lo):
        u = f" {unit}" if unit else ""
        opener = "(" if name == "refractive_index" else "["
        raise ConfigError(f"display.{key} = {value * scale:.4g}{u} is outside the physical range "
                          f"{opener}{lo * scale:.4g}, {hi * scale:.4g}]{u}")


@dataclass(frozen=True)
class DisplayGeometry:
    """Physical description of the two-layer display.

    Parameters
    ----------
    layer_distance : float
        D, distance between front and back layer (m).
    slm_shape : (ny, nx)
        Number of SLM cells of each layer.
    slm_pitch : float
        Δo, SLM cell pitch (m). The layer size is ``slm_shape * slm_pitch``.
    wavelength : float
        Design wavelength λ (m).
    phase_range : float
        T, the SLM's maximal phase retardation at λ (rad).
    angular_range : float
        Ω_M: lighting and viewing tangents are assumed in ``[-Ω_M, Ω_M]``.
    slope_bound_override : float or None
        If given, the slope bound S_M used instead of ``λ/(4Δo)``.
    refractive_index : float
        η of the front layer for exact (non-paraxial) tracing; the paraxial
        model folds (η - 1) into the front-layer profile.
    """

    layer_distance: float
    slm_shape: tuple[int, int] = (1080, 1920)
    slm_pitch: float = 8e-6
    wavelength: float = 633e-9
    phase_range: float = 6 * math.pi
    angular_range: float = 0.04
    slope_bound_override: float | None = None
    refractive_index: float = 1.5

    def __post_init__(self) -> None:
        shape = self.slm_shape
        if (not isinstance(shape, (tuple, list)) or len(shape) != 2
                or not all(isinstance(n, (int, np.integer)) and not isinstance(n, bool) for n in shape)):
            raise ConfigError(f"display.slm_shape must be two integers (ny, nx), got {shape!r}")
        object.__setattr__(self, "slm_shape", (int(shape[0]), int(shape[1])))
        if not (2 <= min(self.slm_shape) and max(self.slm_shape) <= MAX_SLM_CELLS):
            raise ConfigError(f"display.slm_shape must be 2 to {MAX_SLM_CELLS} cells per axis, "
                              f"got {self.slm_shape}")
        for name in ("layer_distance", "slm_pitch", "wavelength", "phase_range", "angular_range",
                     "refractive_index"):
            _check_range(name, getattr(self, name))
        if self.slope_bound_override is not None:
            _check_range("slope_bound_override", self.slope_bound_override)

    @property
    def slope_bound(self) -> float:
        """S_M: the bound on |slope| of each layer (Eq. 19 unless overridden)."""
        if self.slope_bound_override is not None:
            return float(self.slope_bound_override)
        return nyquist_slope_bound(self.wavelength, self.slm_pitch)

    @property
    def front_slope_bound(self) -> float:
        """The front layer's bound on |slope|: ``2 S_M`` (``λ/(2Δo)`` unless overridden).

        The front frame shows the deflection profile as ``φ = 2π z1/λ``, half the
        phase per unit of height of the back layer's ``4π z2/λ`` (ERRATA 7), so the
        same cells show twice the slope before a step between neighbours reaches
        π (Eq. 43). With ``slope_bound_override`` the override stands for the back
        layer's S_M and the front's bound is twice it.
        """
        return 2.0 * self.slope_bound

    @property
    def layer_size(self) -> tuple[float, float]:
        """Physical ``(height, width)`` of each layer in metres."""
        return (self.slm_shape[0] * self.slm_pitch, self.slm_shape[1] * self.slm_pitch)

    def slm_grid(self) -> Grid:
        """The SLM cell grid of a layer, centred on the optical axis."""
        return Grid.centered(self.slm_shape, self.slm_pitch)

    def with_(self, **changes) -> "DisplayGeometry":
        """A copy with some fields changed."""
        return replace(self, **changes)

    def to_json(self) -> dict:
        """The geometry as a JSON-ready dict (SI values; keys name their units)."""
        return {
            "layer_distance_m": self.layer_distance,
            "slm_shape": list(self.slm_shape),
            "slm_pitch_m": self.slm_pitch,
            "wavelength_m": self.wavelength,
            "phase_range_rad": self.phase_range,
            "angular_range": self.angular_range,
            "slope_bound": self.slope_bound,
            "slope_bound_override": self.slope_bound_override,
            "refractive_index": self.refractive_index,
        }

    @classmethod
    def from_json(cls, d: dict) -> "DisplayGeometry":
        """The geometry of a dict written by :meth:`to_json` (older files: η defaults to 1.5)."""
        return cls(
            layer_distance=float(d["layer_distance_m"]),
            slm_shape=tuple(d["slm_shape"]),
            slm_pitch=float(d["slm_pitch_m"]),
            wavelength=float(d["wavelength_m"]),
            phase_range=float(d["phase_range_rad"]),
            angular_range=float(d["angular_range"]),
            slope_bound_override=d.get("slope_bound_override"),
            refractive_index=float(d.get("refractive_index", 1.5)),
        )


_CONFIG_KEYS = {
    "layer_distance": parse_length,
    "slm_pitch": parse_length,
    "wavelength": parse_length,
    "phase_range": parse_phase,
    "angular_range": parse_slope,
    "slope_bound": parse_slope,
    "slm_shape": None,
    "refractive_index": None,
    "preset": None,
}


def prototype(**overrides) -> DisplayGeometry:
    """The paper's prototype (Secs. 5, 6.2): D = 35 mm, 1920x1080 PLUTO SLMs, 8 um, 633 nm.

    Ω_M = 2 S_M (``0.04``), phase range 6π; S_M is ``λ/(4Δo) ≈ 0.0198``.

    Parameters
    ----------
    **overrides
        Fields of :class:`DisplayGeometry` to change (SI units), e.g.
        ``layer_distance=20e-3``.

    Returns
    -------
    DisplayGeometry
        The prototype's geometry with the overrides applied.
    """
    base = DisplayGeometry(
        layer_distance=35e-3,
        slm_shape=(1080, 1920),
        slm_pitch=8e-6,
        wavelength=633e-9,
        phase_range=6 * math.pi,
        angular_range=2 * nyquist_slope_bound(633e-9, 8e-6),
    )
    return replace(base, **overrides)


def synthetic(**overrides) -> DisplayGeometry:
    """The synthetic setup of Sec. 6.1 / Fig. 6: Ω_M = 0.2, S_M = 0.25, D = 2 cm.

    The layers are 20 mm x 20 mm of 2000 x 2000 cells at 10 um, so a
    0.1 mm dot spans 10 x 10 cells (13 x 13 for its image on the back layer
    at 15 mm), the prototype's ratio (80 um dots on 8 um cells). The paper
    gives no pitch: an SLM reaching S_M = 0.25 would need cells of about
    λ/(4 S_M) = 0.6 um; the cells here are coarser for speed. Measured on a
    matte plane at 15 mm (β = 0.2, tests/test_backlayer.py): with 20 um cells
    the display's in-range lobe is 1.4-2.2x too dense (bright), with 10 um
    cells within 7 % of the target's.

    Parameters
    ----------
    **overrides
        Fields of :class:`DisplayGeometry` to change (SI units).

    Returns
    -------
    DisplayGeometry
        The synthetic geometry with the overrides applied.
    """
    base = DisplayGeometry(
        layer_distance=20e-3,
        slm_shape=(2000, 2000),
        slm_pitch=10e-6,
        wavelength=633e-9,
        phase_range=2 * math.pi,
        angular_range=0.2,
        slope_bound_override=0.25,
    )
    return replace(base, **overrides)


PRESETS = {"prototype": prototype, "synthetic": synthetic}


def geometry_from_config(cfg: dict, where: str = "display") -> DisplayGeometry:
    """Build a :class:`DisplayGeometry` from a config mapping with unit strings.

    Unknown keys are rejected; every value is parsed with its unit. A
    ``preset`` key (``"prototype"`` or ``"synthetic"``) starts from that setup.
    """
    if not isinstance(cfg, dict):
        raise ConfigError(f"{where} must be a table of keys, got {type(cfg).__name__}")
    unknown = sorted(set(cfg) - set(_CONFIG_KEYS))
    if unknown:
        raise ConfigError(
            f"unknown key(s) {', '.join(where + '.' + k for k in unknown)}; "
            f"allowed: {', '.join(sorted(_CONFIG_KEYS))}"
        )
    preset = cfg.get("preset", "prototype")
    if not isinstance(preset, str) or preset not in PRESETS:
        raise ConfigError(f"{where}.preset must be one of {sorted(PRESETS)}, got {preset!r}")
    kwargs: dict = {}
    for key, value in cfg.items():
        if key == "preset":
            continue
        try:
            if key == "slm_shape":
                if (
                    not isinstance(value, (list, tuple))
                    or len(value) != 2
                    or not all(isinstance(v, int) and not isinstance(v, bool) and v >= 2 for v in value)
                ):
                    raise ConfigError("must be [ny, nx] with integers >= 2")
                kwargs["slm_shape"] = (value[0], value[1])
            elif key == "refractive_index":
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise ConfigError("must be a number > 1")
                kwargs["refractive_index"] = float(value)
            elif key == "slope_bound":
                kwargs["slope_bound_override"] = _CONFIG_KEYS[key](value)
            else:
                kwargs[key] = _CONFIG_KEYS[key](value)
        except ConfigError as exc:
            raise ConfigError(f"{where}.{key}: {exc}") from None
        except Exception as exc:  # UnitError and friends
            raise ConfigError(f"{where}.{key}: {exc}") from None
    try:
        return PRESETS[preset](**kwargs)
    except ConfigError as exc:
        msg = str(exc)
        raise ConfigError(msg if msg.startswith(where) else f"{where}: {msg}") from None
