"""The wave estimator through ``render.image`` and ``passive3d render --optics wave``."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from PIL import Image as PILImage
from test_wave_display import plane_design

from passive3d.brdf import isotropic
from passive3d.cli import main
from passive3d.cli.render import wave_settings
from passive3d.designfile import save_design
from passive3d.errors import ConfigError
from passive3d.render import AreaLight, CollimatedLight, OrthographicCamera, PerspectiveCamera, choose_estimator, image
from passive3d.render.image import ESTIMATORS
from passive3d.wave import SlmRealism, WaveSettings, display_image, n_members

LIGHT = CollimatedLight((0.004, 0.0), math.radians(0.5))
CAMERA = OrthographicCamera((-0.004, 0.0))
SETTINGS = WaveSettings(n_directions=4)


@pytest.fixture(scope="module")
def design():
    return plane_design(brdfs=(isotropic(0.006),))


def test_wave_estimator_is_the_display_simulator(design):
    calls = []
    im = image(design, LIGHT, CAMERA, estimator="wave", wave=SETTINGS, progress=lambda done, total: calls.append((done, total)))
    ref = display_image(design, LIGHT, CAMERA, settings=SETTINGS)
    np.testing.assert_array_equal(im.values, ref.values)
    assert im.grid == ref.grid == design.scene.dot_grid
    assert im.optics == "wave" and im.side == "display"
    assert im.meta["estimator"] == "wave" and im.meta["estimator_reason"] == "requested"
    energy = im.meta["wave"]["energy"]
    assert abs(energy["outgoing"] + sum(energy["lost"].values()) - 1) < 1e-5
    assert len(energy["pupil"]) == 1 and 0 < energy["pupil"][0] <= energy["outgoing"]
    assert im.meta["wave"]["plan"]["oversample"] >= 1
    # one report before the first member, then one per member: monotone, ending at n_members
    assert calls == [(k, 4) for k in range(5)] and n_members(SETTINGS) == 4
    assert "wave" in ESTIMATORS


def test_auto_never_picks_wave(design):
    for cam in (CAMERA, PerspectiveCamera((0.0, 0.0, -0.3)), OrthographicCamera((0.0, 0.0), 0.0)):
        for side in ("display", "target"):
            assert choose_estimator(design, cam, "paraxial", side)[0] != "wave"


@pytest.mark.parametrize("kw, match", [
    ({"side": "target"}, "display only"),
    ({"camera": PerspectiveCamera((0.0, 0.0, -0.3))}, "telecentric"),
    ({"camera": OrthographicCamera((0.0, 0.0), 0.0)}, "telecentric"),
    ({"light": AreaLight((0.0, 0.0, -0.3), 0.01)}, "collimated and point"),
    ({"wave": "fast"}, "WaveSettings"),
])
def test_wave_estimator_refuses_in_one_line(design, kw, match):
    args = {"light": LIGHT, "camera": CAMERA, "side": "display", "wave": SETTINGS, **kw}
    with pytest.raises(ConfigError, match=match) as exc:
        image(design, args["light"], args["camera"], side=args["side"], estimator="wave", wave=args["wave"])
    assert "\n" not in str(exc.value)


def test_wave_settings_from_options(design):
    st = wave_settings(design, "led", "design", "2um", 0.9, 8)
    assert st.phases == "design" and st.n_directions == 8
    assert st.realism == SlmRealism(fill_factor=0.9, fringing=2e-6)
    assert len(st.wavelengths) == 11 and abs(st.wavelengths[5] - design.geometry.wavelength) < 1e-15
    assert wave_settings(design).wavelengths is None
    assert len(wave_settings(design, "white").wavelengths) == 31
    with pytest.raises(ConfigError, match="fringing"):
        wave_settings(design, fringing="2 parsecs")
    with pytest.raises(ConfigError, match="fill"):
        wave_settings(design, fill_factor=1.5)


def test_render_command_writes_the_wave_image(design, tmp_path, capsys):
    path = save_design(design, tmp_path / "d.npz")
    out = tmp_path / "wave.png"
    rc = main(["render", str(path), "--optics", "wave", "--side", "display", "--light", "collimated:0.004,0,0.5deg",
               "--camera", "ortho:-0.004,0", "--directions", "4", "--raw", "-o", str(out)])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["estimator"] == "wave"
    ref = display_image(design, LIGHT, CAMERA, settings=SETTINGS)
    png = np.asarray(PILImage.open(out))
    assert png.shape == ref.values.shape
    expect = (np.clip(ref.values / ref.values.max(), 0, 1) * 255).round().astype(np.uint8)
    # the file reloads the design; the same phases give the same image to float round-off
    assert np.abs(png.astype(int) - expect).max() <= 1
    assert abs(summary["display"]["mean"] - ref.values.mean()) < 1e-6 * ref.values.mean()
    assert summary["display"]["wave"]["energy"]["residual"] < 1e-5


def test_render_command_wave_beside_a_geometric_target(design, tmp_path, capsys):
    path = save_design(design, tmp_path / "d.npz")
    out = tmp_path / "both.png"
    assert main(["render", str(path), "--optics", "wave", "--light", "collimated:0.004,0,0.5deg",
                 "--camera", "ortho:-0.004,0", "--directions", "2", "--raw", "-o", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["estimator"]["display"] == "wave" and summary["estimator"]["target"] != "wave"
    n = design.scene.dot_grid.shape
    assert np.asarray(PILImage.open(out)).shape == (n[0], 2 * n[1])


def test_render_command_refuses_a_wave_target(design, tmp_path, capsys):
    path = save_design(design, tmp_path / "d.npz")
    rc = main(["render", str(path), "--optics", "wave", "--side", "target", "-o", str(tmp_path / "t.png")])
    assert rc != 0
    assert "display" in capsys.readouterr().err
    assert not (tmp_path / "t.png").exists()


def test_report_section_judges_bunny_front_in_wave_optics():
    from passive3d.experiments.context import PROFILES, Context
    from passive3d.report import SECTIONS, run_section

    sec = next(s for s in SECTIONS if s.key == "wave-display")
    profile = PROFILES["quick"]
    out = run_section(sec, Context.from_profile(profile), profile)
    assert out.status == "ok", out.reason
    res = out.result
    assert res.wave.meta["estimator"] == "wave" and res.geometric.meta["estimator"] != "wave"
    assert res.view == (-res.light[0], -res.light[1]) and res.n_directions == profile.wave_directions
    assert ("wave", f"{profile.wave_directions} directions") in res.renderers
    e = res.energy
    assert abs(e["outgoing"] + sum(e["lost"].values()) - 1) < 1e-5 and 0 < e["pupil"][0] < e["outgoing"]
    # a lit mirror pair: both displays resemble the target to well under its own brightness
    assert 0 < res.errors["geometric"] < 0.5 and 0 < res.errors["wave"] < 1.0
    assert "wave estimator" in out.figure.caption and len(out.png) > 5000
