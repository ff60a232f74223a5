"""Hand-off to real SLM drivers: wrap, levels and the sign of phase against grey level."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from PIL import Image
from test_slm import make_design, tilt

from passive3d.cli import main
from passive3d.designfile import save_design
from passive3d.slm import SlmSettings, encode_design
from passive3d.slm.errors import SlmError
from passive3d.slm.handoff import (
    calibration_frame,
    driver_frame,
    grey_from_phase,
    phase_from_grey,
    slmsuite_grey,
    slmsuite_phase,
)

TWO_PI = 2 * math.pi


def _circ(a, b, period=TWO_PI):
    """Largest circular distance between two phase arrays (rad)."""
    d = np.mod(np.asarray(a, float) - np.asarray(b, float) + period / 2, period) - period / 2
    return float(np.max(np.abs(d)))


@pytest.fixture(scope="module")
def frames():
    # a tilted back mirror (phase rising along +x) and a lens
    d = make_design(lambda X, Y: -10 * (X ** 2 + Y ** 2), tilt(0.012))
    s = SlmSettings.from_design(d, phase_range=6 * math.pi)
    return {f.layer: f for f in encode_design(d, s)}


@pytest.mark.parametrize("sign", ["rising", "falling"])
@pytest.mark.parametrize("levels", [256, 200, 16])
def test_grey_levels_show_the_phase_within_half_a_step(sign, levels):
    phase = np.random.default_rng(1).uniform(-20, 20, (50, 40))
    grey = grey_from_phase(phase, levels, sign)
    assert grey.dtype == np.uint8 and grey.max() < levels
    assert _circ(phase_from_grey(grey, levels, sign), phase) <= math.pi / levels + 1e-9


def test_the_two_signs_are_mirror_images_of_the_levels():
    k = np.arange(256)
    phase = k * TWO_PI / 256
    assert np.array_equal(grey_from_phase(phase, 256, "rising"), k)
    assert np.array_equal(grey_from_phase(phase, 256, "falling"), 255 - k)


def test_slmsuite_rule_as_documented():
    """slmsuite 0.5: phase 0 shows grey 255, a rising ramp falling grey (SLM.set_phase's docstring)."""
    assert slmsuite_grey(np.zeros((2, 2))).tolist() == [[255, 255], [255, 255]]
    ramp = np.linspace(0, TWO_PI, 256, endpoint=False)[None, :]
    g = slmsuite_grey(ramp)[0].astype(int)
    assert np.all(np.diff(g) == -1) and g[0] == 255 and g[-1] == 0


def test_slmsuite_handoff_is_the_design_phase_at_2pi(frames):
    f = frames["back"]
    phase = slmsuite_phase(f)
    assert phase.dtype == np.float32 and phase.shape == f.grey.shape
    assert phase.min() >= 0 and phase.max() < TWO_PI
    # the design's continuous phase, in the frame's orientation (no flips here), modulo 2π
    assert _circ(phase, f.encoded.phase) < 1e-4
    # its phase rises along +x like the design's (tilt 0.012 on the back layer), not negated
    row = np.unwrap(phase[30].astype(float))
    assert np.polyfit(np.arange(row.size), row, 1)[0] > 0


@pytest.mark.parametrize("driver", ["holoeye", "raw"])
@pytest.mark.parametrize("sign", ["rising", "falling"])
def test_a_panel_of_that_sign_shows_the_design_phase(frames, driver, sign):
    f = frames["back"]
    grey, phase, conv = driver_frame(f, driver, sign)
    assert conv["grey_sign"] == sign and conv["driver"] == driver
    if driver == "holoeye":
        shown = phase_from_grey(grey, 256, sign)
        tol, period = math.pi / 256, TWO_PI
    else:  # the frame's LUT: delay LUT(g) on a rising panel, -LUT(g) on a falling one
        lut = np.asarray(f.sidecar["lut"]["phases_rad"])
        shown = lut[grey] * (1 if sign == "rising" else -1)
        tol, period = f.sidecar["lut"]["step_rad"] / 2, f.encoded.period
    assert _circ(shown, f.encoded.phase, period) <= tol + 1e-6


def test_slmsuite_refuses_a_sign_of_its_own(frames):
    with pytest.raises(SlmError, match="slmsuite sets the grey sign itself"):
        driver_frame(frames["back"], "slmsuite", "falling")


@pytest.mark.parametrize("sign, first_order", [("rising", +1), ("falling", -1)])
def test_calibration_grating_sends_the_first_order_toward_plus_x(sign, first_order):
    """A blazed grating of period p cells diffracts into the order at +1/p cycles per cell (closed form).

    The frame is encoded for a rising panel; a panel of each sign shows the phase
    phase_from_grey(frame, sign): the rising panel sends the light to +x, the falling one to −x.
    """
    period = 8
    grey = calibration_frame((64, 256), period=period, sign="rising", mark=16)
    assert grey[0, 0] == grey[0, 20] == grey[10, 10]  # the flat corner mark and its bar along row 0
    field = np.exp(1j * phase_from_grey(grey[40], 256, sign))
    spectrum = np.abs(np.fft.fft(field)) ** 2
    freq = np.fft.fftfreq(field.size)
    peak = freq[np.argmax(spectrum)]
    assert peak == pytest.approx(first_order / period)
    assert spectrum.max() / spectrum.sum() > 0.95  # a blaze: (almost) all light in that order


def test_slm_command_writes_the_driver_files(tmp_path, capsys):
    d = make_design(lambda X, Y: -10 * (X ** 2 + Y ** 2), tilt(0.012))
    design = save_design(d, tmp_path / "d.npz")
    out = tmp_path / "frames"
    assert main(["slm", str(design), "-o", str(out), "--phase-range", "6pi", "--for", "slmsuite"]) == 0
    phase = np.load(out / "back_slmsuite.npy")
    assert phase.max() < TWO_PI
    assert np.array_equal(np.asarray(Image.open(out / "back_slmsuite.png")), slmsuite_grey(phase))
    conv = json.loads((out / "back_slmsuite.json").read_text())
    assert conv["wrap_period_rad"] == pytest.approx(TWO_PI) and conv["grey_sign"].startswith("falling")
    assert (out / "back.png").exists()  # the raw frames as before
    assert main(["slm", str(design), "-o", str(out), "--for", "slmsuite", "--grey-sign", "falling"]) == 2
    assert "slmsuite sets the grey sign itself" in capsys.readouterr().err
    png = tmp_path / "cal.png"
    assert main(["slm-calibration", "-o", str(png), "--frame", "64x32", "--period", "4"]) == 0
    assert np.asarray(Image.open(png)).shape == (32, 64)


def test_against_slmsuite_simulated_slm(frames):
    """slmsuite's own simulated SLM: what it displays for our hand-off reconstructs the design's phase."""
    slms = pytest.importorskip("slmsuite.hardware.slms.simulated")
    f = frames["back"]
    ny, nx = f.grey.shape
    slm = slms.SimulatedSLM((nx, ny), pitch_um=(8, 8))
    assert slm.phase_scaling == 1
    phase = slmsuite_phase(f)
    slm.set_phase(phase, phase_correct=False)
    shown = np.asarray(slm.display)
    assert np.array_equal(shown, slmsuite_grey(phase))  # our emulation is slmsuite's rule, level for level
    # the phase slmsuite's convention reconstructs from its grey levels equals the design's, sign included
    realised = phase_from_grey(shown, 256, "falling")
    assert _circ(realised, f.encoded.phase) <= math.pi / 256 + 1e-6
    if hasattr(slm, "get_realized_phase"):
        assert _circ(np.asarray(slm.get_realized_phase()), f.encoded.phase) <= math.pi / 256 + 1e-5
