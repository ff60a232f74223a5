"""SLM encoding: per-layer phases, wrapping, quantisation, LUTs, Nyquist maps and export (Secs. 5.2, C.2)."""

import io
import json
import math

import numpy as np
import pytest
from PIL import Image

from passive3d.brdf import mirror
from passive3d.design.core import Design, Layer
from passive3d.geometry import DisplayGeometry
from passive3d.grid import Grid
from passive3d.scene import make_scene
from passive3d.slm import (
    Lut,
    LutError,
    Orientation,
    SamplingError,
    SlmError,
    SlmSettings,
    encode_design,
    export_frames,
    format_lut,
    phase_per_height,
    quantise,
    read_lut,
    slope_limit,
    step_ratio,
    wrap,
    wrap_period,
)
from passive3d.slm.encoding import physical_height_factor, resample
from passive3d.slm.png import encode_png

LAM = 633e-9
PITCH = 8e-6
#: float round-off on phases of up to ~1e3 rad
PHASE_TOL = 1e-9


def make_design(front, back, shape=(60, 80), pitch=PITCH, window=None):
    """A design with layers given as functions of the grid mesh (m)."""
    g = Grid.centered(shape, pitch)
    X, Y = g.mesh()
    geom = DisplayGeometry(layer_distance=35e-3, slm_shape=shape, slm_pitch=pitch, wavelength=LAM)
    sg = Grid.centered((20, 20), 20e-6)
    scene = make_scene("plane", np.full(sg.shape, 33e-3), sg, None, [mirror()], 100e-6)
    w = window if window is not None else (X.min(), X.max(), Y.min(), Y.max())
    return Design(Layer(front(X, Y), g), Layer(back(X, Y), g), geom, scene, "test",
                  active_front=w, active_back=w)


def tilt(s):
    return lambda X, Y: s * X


# -- encoding per layer (ERRATA 7) ------------------------------------------

def test_phase_per_height_back_reflective_front_deflection():
    assert phase_per_height("back", LAM) == pytest.approx(4 * math.pi / LAM)
    assert phase_per_height("front", LAM) == pytest.approx(2 * math.pi / LAM)
    # transmissive front element of physical height h = z1/(η-1): φ = 2π(η-1)h/λ = 2π z1/λ
    eta, z1 = 1.5, 1e-6
    h = physical_height_factor("front", "transmissive", eta) * z1
    assert 2 * math.pi * (eta - 1) * h / LAM == pytest.approx(phase_per_height("front", LAM) * z1)
    # reflective front SLM of height z1/2: φ = 4π h/λ = 2π z1/λ, deflection 2∇h = ∇z1
    h = physical_height_factor("front", "reflective") * z1
    assert 4 * math.pi * h / LAM == pytest.approx(phase_per_height("front", LAM) * z1)
    with pytest.raises(SlmError):
        phase_per_height("middle", LAM)


def test_slope_limits_are_eq43_applied_to_each_layer():
    assert slope_limit("back", LAM, PITCH) == pytest.approx(LAM / (4 * PITCH))  # Eq. 43
    assert slope_limit("front", LAM, PITCH) == pytest.approx(LAM / (2 * PITCH))


@pytest.mark.parametrize("T, P", [(6 * math.pi, 6 * math.pi), (2 * math.pi, 2 * math.pi),
                                  (7 * math.pi, 6 * math.pi), (1.5 * math.pi, 1.5 * math.pi)])
def test_wrap_period(T, P):
    assert wrap_period(T) == pytest.approx(P)


@pytest.mark.parametrize("T", [0.0, -1.0, float("nan"), float("inf")])
def test_phase_range_must_be_positive(T):
    with pytest.raises(SlmError):
        wrap_period(T)
    with pytest.raises(SlmError):
        SlmSettings(wavelength=LAM, pitch=PITCH, phase_range=T)


def test_wrap_keeps_the_field():
    rng = np.random.default_rng(0)
    phase = rng.uniform(-500, 500, 10000)
    for P in (2 * math.pi, 6 * math.pi):
        w = wrap(phase, P)
        assert w.min() >= 0 and w.max() < P
        np.testing.assert_allclose(np.exp(1j * w), np.exp(1j * phase), atol=PHASE_TOL)


# -- quantisation and LUTs ----------------------------------------------------

def test_quantise_edges_level_255_is_last_nothing_wraps_to_zero():
    lut = Lut.for_range(6 * math.pi)
    q = lut.step
    assert q == pytest.approx(6 * math.pi / 256)
    P = 6 * math.pi
    w = np.array([0.0, 0.49 * q, 0.51 * q, 254.4 * q, 254.6 * q, 255.4 * q, 255.6 * q, P - 1e-12, P + 1.0])
    g = quantise(w, lut)
    assert g.dtype == np.uint8
    assert g.tolist() == [0, 0, 1, 254, 255, 255, 255, 255, 255]


def test_quantise_round_to_nearest_random():
    rng = np.random.default_rng(2)
    lut = Lut.for_range(2 * math.pi)  # Holoeye: 256 levels per 2π
    w = rng.uniform(0, 2 * math.pi * 255 / 256, 100000)
    g = quantise(w, lut)
    assert np.abs(lut.phases[g] - w).max() <= 0.5 * lut.step + 1e-12


def test_levels_per_2pi_and_lut_that_does_not_cover_the_period():
    lut = Lut.for_range(2 * math.pi, levels_per_2pi=128)
    assert lut.step == pytest.approx(2 * math.pi / 128)
    d = make_design(tilt(0.001), tilt(0.001))
    # 256 levels of 2π/16 reach 32π: fine for a 6π range; 2π/512 steps reach only π
    s = SlmSettings(wavelength=LAM, pitch=PITCH, phase_range=6 * math.pi, shape=(60, 80),
                    lut=Lut.for_range(2 * math.pi, levels_per_2pi=512))
    with pytest.raises(SlmError, match="LUT reaches"):
        encode_design(d, s)


def test_nonlinear_lut_round_trip(tmp_path):
    phases = 6 * math.pi * (np.arange(256) / 255.0) ** 1.3  # a gamma-like calibration
    lut = Lut(phases, "cal")
    path = tmp_path / "lut.csv"
    path.write_text(format_lut(lut))
    back = read_lut(path)
    np.testing.assert_array_equal(back.phases, lut.phases)
    assert np.array_equal(quantise(back.phases, back), np.arange(256))
    # one-column files too
    p1 = tmp_path / "one.txt"
    p1.write_text("\n".join(repr(float(v)) for v in phases) + "\n")
    np.testing.assert_array_equal(read_lut(p1).phases, lut.phases)


@pytest.mark.parametrize("text, match", [
    ("\n".join(str(i * 0.01) for i in range(255)), "exactly 256"),
    ("\n".join(str(i * 0.01 if i != 100 else 0.0) for i in range(256)), "non-decreasing"),
    ("\n".join("nan" if i == 3 else str(i * 0.01) for i in range(256)), "finite"),
    ("\n".join(f"{255 - i}, {i * 0.01}" for i in range(256)), "grey levels 0..255"),
    ("\n".join("0.5" for i in range(256)), "spans no phase"),
    ("a,b\n", "not a number"),
])
def test_bad_lut_files(tmp_path, text, match):
    p = tmp_path / "bad.txt"
    p.write_text(text)
    with pytest.raises(LutError, match=match):
        read_lut(p)


def test_missing_lut_file(tmp_path):
    with pytest.raises(LutError, match="no such"):
        read_lut(tmp_path / "none.csv")


# -- Nyquist (Eq. 43) -----------------------------------------------------------

@pytest.mark.parametrize("layer, factor", [("back", 4), ("front", 2)])
def test_step_ratio_of_a_tilt_is_slope_over_limit(layer, factor):
    s = 0.013
    d = make_design(tilt(s), tilt(s))
    st = SlmSettings(wavelength=LAM, pitch=PITCH, phase_range=6 * math.pi, shape=(60, 80),
                     max_aliased_fraction=1.0)
    fr = {f.layer: f for f in encode_design(d, st)}[layer]
    expected = factor * math.pi * s * PITCH / LAM / math.pi  # |Δφ| per cell / π
    np.testing.assert_allclose(fr.nyquist.ratio, expected, rtol=1e-6)
    assert expected == pytest.approx(s / slope_limit(layer, LAM, PITCH))


def test_nyquist_flags_only_cells_beyond_the_bound():
    S = LAM / (4 * PITCH)
    g = Grid.centered((40, 60), PITCH)
    X, _ = g.mesh()
    # slope 0.9 S for x < 0, 1.1 S for x > 0
    z = np.where(X < 0, 0.9 * S * X, 1.1 * S * X)
    r = step_ratio(phase_per_height("back", LAM) * z)
    assert np.all(r[:, g.x < -PITCH] < 1) and np.all(r[:, g.x > PITCH] > 1)


def test_coarse_pitch_cannot_sample_design(tmp_path):
    d = make_design(tilt(0.0), tilt(0.015))  # back slope 0.015 < λ/(4·8um) = 0.0198
    out = tmp_path / "out"
    st = SlmSettings(wavelength=LAM, pitch=16e-6, phase_range=6 * math.pi, shape=(30, 40))
    with pytest.raises(SamplingError, match="cannot sample"):
        export_frames(encode_design(d, st), out)
    assert not out.exists()


def test_frame_must_cover_the_active_window(tmp_path):
    d = make_design(tilt(0.0), tilt(0.001))
    st = SlmSettings(wavelength=LAM, pitch=PITCH, phase_range=6 * math.pi, shape=(30, 40))
    with pytest.raises(SamplingError, match="does not cover"):
        encode_design(d, st)


def test_resampling_a_finer_design_grid():
    # a quadratic sampled at 2 um, shown at 8 um: bilinear error ≤ |z''| h²/8 per axis
    c = 50.0  # 1/m
    fine = Grid.centered((240, 320), 2e-6)
    X, Y = fine.mesh()
    z = 0.5 * c * (X ** 2 + Y ** 2)
    frame = Grid.centered((50, 70), PITCH)
    zr, outside = resample(z, fine, frame)
    FX, FY = frame.mesh()
    assert outside == 0.0
    np.testing.assert_allclose(zr, 0.5 * c * (FX ** 2 + FY ** 2), atol=2 * c * (2e-6) ** 2 / 8 + 1e-18)


def test_fast_kernels_equal_reference_path():
    rng = np.random.default_rng(5)
    bumps = rng.normal(0, 0.3e-6, (60, 80))
    d = make_design(lambda X, Y: -20 * (X ** 2 + Y ** 2), lambda X, Y: 30 * X ** 2 + bumps)
    st = SlmSettings(wavelength=LAM, pitch=PITCH, phase_range=6 * math.pi, shape=(60, 80),
                     max_aliased_fraction=1.0)
    for a, b in zip(encode_design(d, st, fast=True), encode_design(d, st, fast=False)):
        np.testing.assert_array_equal(a.grey, b.grey)
        np.testing.assert_allclose(a.wrapped, b.wrapped, atol=1e-5)
        np.testing.assert_allclose(a.nyquist.ratio, b.nyquist.ratio, rtol=1e-5, atol=1e-6)
        assert a.sidecar["quantisation"]["max_error_rad"] == pytest.approx(
            b.sidecar["quantisation"]["max_error_rad"], rel=1e-9)


# -- export ---------------------------------------------------------------------

def test_export_files_sizes_sidecar_and_orientation(tmp_path):
    d = make_design(lambda X, Y: -10 * (X ** 2 + Y ** 2), tilt(0.005))
    st = SlmSettings(wavelength=LAM, pitch=PITCH, phase_range=6 * math.pi, shape=(60, 80),
                     orientation={"back": Orientation.parse("x")})
    frames = encode_design(d, st, provenance={"design_file": "t.npz"})
    export_frames(frames, tmp_path)
    for fr in frames:
        png = np.asarray(Image.open(tmp_path / f"{fr.layer}.png"))
        bmp = Image.open(tmp_path / f"{fr.layer}.bmp")
        assert png.shape == (60, 80) and png.dtype == np.uint8 and bmp.size == (80, 60) and bmp.mode == "L"
        np.testing.assert_array_equal(png, np.asarray(bmp))
        np.testing.assert_array_equal(png, fr.grey)
        npy = np.load(tmp_path / f"{fr.layer}.npy")
        assert npy.dtype == np.float32 and npy.shape == (60, 80)
        # the grey frame is the npy phase quantised by the sidecar's LUT
        meta = json.loads((tmp_path / f"{fr.layer}.json").read_text())
        lut = np.array(meta["lut"]["phases_rad"])
        err = np.abs(lut[png] - npy)
        err = np.minimum(err, meta["wrap_period_rad"] - err)
        assert err.max() <= meta["quantisation"]["max_error_rad"] + 1e-6
        assert meta["wavelength_m"] == LAM and meta["pitch_m"] == PITCH
        assert meta["frame"]["width"] == 80 and meta["design"]["design_file"] == "t.npz"
    back = {f.layer: f for f in frames}["back"]
    meta = json.loads((tmp_path / "back.json").read_text())
    assert meta["orientation"]["flip_x"] is True
    assert meta["encoding"]["phase"] == "phi = 4 pi z2 / lambda"
    # +x tilt: unflipped phase rises with the column index; flip_x mirrors it
    unflipped = back.encoded.wrapped
    assert np.all(np.diff(unflipped[:, :5], axis=1) > 0)
    np.testing.assert_array_equal(back.wrapped, unflipped[:, ::-1])


def test_orientation_parse():
    assert Orientation.parse("xy") == Orientation(True, True)
    with pytest.raises(SlmError):
        Orientation.parse("z")


def test_png_writer_round_trips():
    rng = np.random.default_rng(7)
    for a in (rng.integers(0, 256, (13, 17), dtype=np.uint8), rng.integers(0, 256, (5, 9, 3), dtype=np.uint8)):
        np.testing.assert_array_equal(np.asarray(Image.open(io.BytesIO(encode_png(a)))), a)
    pal = rng.integers(0, 256, (256, 3), dtype=np.uint8)
    idx = rng.integers(0, 256, (6, 8), dtype=np.uint8)
    im = Image.open(io.BytesIO(encode_png(idx, palette=pal)))
    np.testing.assert_array_equal(np.asarray(im.convert("RGB")), pal[idx])
