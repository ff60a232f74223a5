"""The HTML figure report: self-contained, honest about failures, numbers from the experiments' physics."""

from __future__ import annotations

import html
import json
import re

import numpy as np
import pytest

from passive3d import report as report_mod
from passive3d.cli import main as cli_main
from passive3d.errors import ConfigError
from passive3d.experiments.context import PROFILES, Context, design_of
from passive3d.experiments.parallax import edge_position, parallax_pairs, step_edge_disparities
from passive3d.experiments.rendering import render
from passive3d.geometry import prototype
from passive3d.report import SECTIONS, Section, build_report
from passive3d.viz.presenters.common import estimator_sentence
from passive3d.viz.presenters.parallax import border_text

#: The paper states Claim 2's prototype range to the millimetre (Sec. 6.2).
PAPER_MM = 1.0
#: Disparity is read by cross-correlation with a parabolic sub-pixel peak on
#: dot-sized pixels; half a dot is well inside one pixel and far below the
#: ~33-dot shift being measured.
DISPARITY_DOTS = 0.5
#: The TV distance of the continuous surface's wave lightfield to geometric
#: optics: the paper calls it "relatively consistent"; diffraction at 160 um
#: dots under a 1 deg source moves under 15 % of the light.
WAVE_CONTINUOUS_TV = 0.15

QUICK = ("fig3", "claim2", "fig5", "fig12", "fig17")


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    run = report_mod.run_report(QUICK, quick=True)
    index = report_mod.write_report(out, run)
    return index, json.loads((out / "report.json").read_text()), run


def _result(run, key):
    o = run[key]
    assert o.status == "ok", o.reason
    return o.result


def test_report_is_self_contained(quick_report):
    index, meta, _ = quick_report
    page = index.read_text()
    srcs = re.findall(r'src="([^"]+)"', page)
    assert len(srcs) == len(QUICK) and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert "href=\"http" not in page and "<script" not in page  # nothing fetched from elsewhere
    for key in QUICK:
        assert (index.parent / f"{key}.png").stat().st_size > 5000
        assert f'id="{key}"' in page
    assert meta["profile"] == "quick"


def test_report_json_holds_the_presented_numbers_and_captions(quick_report):
    _, meta, run = quick_report
    for key in QUICK:
        fig = run[key].figure
        assert meta["sections"][key]["numbers"] == {str(k): str(v) for k, v in fig.numbers.items()}
        assert meta["sections"][key]["caption"] == fig.caption


def test_claim2_numbers_match_the_paper(quick_report):
    index, _, run = quick_report
    res = _result(run, "claim2")
    mirror, bumps = res.prototype
    assert mirror.interval.lo * 1e3 == pytest.approx(30.0, abs=PAPER_MM)
    assert mirror.interval.hi * 1e3 == pytest.approx(42.0, abs=PAPER_MM)
    assert bumps.interval.lo * 1e3 == pytest.approx(32.0, abs=PAPER_MM)
    assert bumps.interval.hi * 1e3 == pytest.approx(38.0, abs=PAPER_MM)
    # Fig. 6 statements (ERRATA 4): feasible at 0.4, infeasible at 0.3, feasible at 0.3 with glossy bumps
    assert [(c.slope_bound, c.brdf_slope) for c in res.fig6] == [(0.4, 0.2), (0.3, 0.2), (0.3, 0.04)]
    assert [c.feasible for c in res.fig6] == [True, False, True]
    # and the same interval reaches the page
    assert f"prototype, mirror BRDF</td><td>{html.escape(str(mirror.interval))}</td>" in index.read_text()


def test_fig3_lens_signs_follow_claim1(quick_report):
    _, _, run = quick_report
    res = _result(run, "fig3")
    D = prototype().layer_distance
    assert [r.name for r in res.layers] == ["bunny-front", "bunny-behind"]
    for r, c in zip(res.layers, (33e-3, 37e-3)):
        assert r.p1 == pytest.approx((c - D) / (D * c), rel=1e-3)  # Eq. 5: p1 = (c - D)/(D c)
        assert r.feasible


def test_fig3_table_is_written_from_its_numbers(quick_report):
    _, _, run = quick_report
    res, fig = _result(run, "fig3"), run["fig3"].figure
    for r in res.layers:
        text = fig.numbers[r.name]
        assert f"p1 = {r.p1:+.3f} 1/m ({'positive' if r.p1 > 0 else 'negative'} lens)" in text
        assert f"back {r.back_max:.4f} vs S_M {r.slope_bound:.4f} (feasible)" in text


def test_bas_relief_disparity_is_2c_omega_over_dot(quick_report):
    _, _, run = quick_report
    par = _result(run, "fig12").parallax
    g = prototype()
    expected = 2 * 33e-3 * g.angular_range / 80e-6  # a plane at c seen from ±Ω shifts by 2cΩ
    assert par.expected == pytest.approx(expected, rel=1e-3)
    assert par.target == pytest.approx(expected, abs=DISPARITY_DOTS)
    assert par.display == pytest.approx(expected, abs=DISPARITY_DOTS)


def test_fig5_back_layer_slope_meets_eq8_to_one_dot(quick_report):
    _, _, run = quick_report
    r = _result(run, "fig5")
    # Eq. 8 bounds the slope; the worst bump edge sits at most one dot inside the window
    assert r.expected - r.one_dot - 0.01 <= r.measured <= r.expected + 1e-3
    assert float(np.abs(r.cropped).max()) <= 0.2  # cropped to Ω_M (Fig. 5b)


def test_fig17_reports_tv_distances(quick_report):
    _, _, run = quick_report
    tv = _result(run, "fig17").result.distance
    assert tv["continuous"] < WAVE_CONTINUOUS_TV
    assert tv["continuous"] <= tv["8 um"] <= tv["24 um"]  # coarser pitches lose the lobe (Fig. 17c-e)


def test_fig17_caption_is_written_from_its_setup(quick_report):
    _, _, run = quick_report
    res, fig = _result(run, "fig17"), run["fig17"].figure
    s = res.setup
    assert s.n_dots == PROFILES["quick"].fig17_dots
    assert f"(beta = {s.beta:g}) per {s.dot * 1e6:g} um dot" in fig.caption
    assert f"{s.wavelength * 1e9:g} nm" in fig.caption
    for k, v in res.result.distance.items():
        assert fig.numbers[f"{k}: TV distance to geometric optics"].startswith(f"{v:.3f} (stray light ")


def test_failing_sections_say_so(tmp_path, monkeypatch):
    def boom(ctx, profile, progress=None):
        raise RuntimeError("solver diverged")

    def bad_caption(result):
        raise ValueError("no caption")

    claim2 = next(s for s in SECTIONS if s.key == "claim2")
    secs = (claim2, Section("fig9", "Fig. 9", boom, claim2.present),
            Section("fig10", "Fig. 10", claim2.run, bad_caption))
    monkeypatch.setattr(report_mod, "SECTIONS", secs)
    index = report_mod.build_report(tmp_path)
    page = index.read_text()
    meta = json.loads((tmp_path / "report.json").read_text())
    assert meta["sections"]["claim2"]["status"] == "ok"
    assert meta["sections"]["fig9"] == {"status": "failed", "reason": "RuntimeError: solver diverged"}
    assert meta["sections"]["fig10"] == {"status": "failed", "reason": "ValueError: no caption"}
    fig9 = re.search(r'<section id="fig9">(.*?)</section>', page).group(1)
    assert "failed to build" in fig9 and "solver diverged" in fig9
    assert "1 of 3 sections built" in page


def test_unknown_section_and_file_target_are_errors(tmp_path):
    with pytest.raises(ConfigError, match="unknown report section"):
        build_report(tmp_path, only=("fig99",))
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ConfigError, match="not a folder"):
        build_report(f)


def test_cli_reports_bad_input_in_one_line(tmp_path, capsys):
    rc = cli_main(["report", str(tmp_path / "r"), "--only", "fig99"])
    err = capsys.readouterr().err
    assert rc != 0
    assert "unknown report section" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_every_figure_has_a_section():
    keys = [s.key for s in SECTIONS]
    assert len(set(keys)) == len(keys)
    for fig in ("fig3", "fig5", "fig6", "fig9", "fig10", "fig11", "fig12", "fig13", "fig14", "fig15",
                "fig16", "fig17"):
        assert fig in keys
    for s in SECTIONS:
        assert callable(s.run) and callable(s.present), s.key


# ---------------------------------------------------------------------------
# rendered sections: which estimator, and the measurements the figures report

#: A uniform lobe of half-width beta under a collimated light and a telecentric camera of the same
#: radius r is pi r^2 / (16 beta^2) inside its support (docs/rendering.md); the reference at the
#: report's Sampling(4, 2) is 9-19 % per pixel from Sampling(8, 16) but its mean over 100 dots
#: is within ~3 %: 10 % leaves room for the dot-edge error without accepting a dark lobe.
UNIFORM_LOBE_MEAN = 0.10
#: Edges located at half their plateau by linear interpolation: exact for a linear ramp.
EDGE_EXACT = 1e-9
#: The mirror step's borders in the target: half-plateau crossings on dot-sized pixels of an image
#: blurred symmetrically by the camera disc; a tenth of a dot is far below the 3-dot shift.
STEP_TARGET_DOTS = 0.1


def test_edge_position_is_exact_on_a_linear_ramp():
    x = np.arange(40) * 1.0
    for edge in (12.3, 17.75):
        prof = np.clip((edge + 2.0 - x) / 4.0, 0.0, 1.0)  # plateau 1 left of the edge, ramp 4 wide, 1/2 at edge
        assert edge_position(x, prof, 1.0, 2.0, 39.0) == pytest.approx(edge, abs=EDGE_EXACT)
        assert edge_position(x[::-1], prof[::-1], 1.0, 2.0, 39.0) == pytest.approx(edge, abs=EDGE_EXACT)
    assert np.isnan(edge_position(x, np.ones(40), 1.0, 2.0, 39.0))  # no edge: said, not invented


def _ctx():
    return Context.from_profile(PROFILES["quick"])


def test_wide_lobes_go_to_the_reference_and_match_the_closed_form():
    from passive3d.design.basrelief import claim1
    from passive3d.geometry import synthetic
    from passive3d.render import CollimatedLight, OrthographicCamera
    from passive3d.scene.gallery import textured_plane

    beta = 0.2
    sc = textured_plane(15e-3, size=(1e-3, 1e-3), dot_size=0.1e-3, beta=beta)
    d = claim1(sc, synthetic(), bump_profile="parabola")
    ctx = _ctx()
    cam = OrthographicCamera((0.0, 0.0))
    light = CollimatedLight((0.15, 0.06), angular_size=cam.acceptance)  # half-vector inside the lobe
    im = render(d, light, cam, "target", ctx)
    assert ctx.render_log == [("reference", "wide lobes")]
    r = cam.radius
    assert float(im.values.mean()) == pytest.approx(np.pi * r * r / (16 * beta ** 2), rel=UNIFORM_LOBE_MEAN)
    # a display of Eq. (7)'s parabolas copied as they are: the hit-plane estimator does not render it
    render(d, light, cam, "display", ctx)
    assert ctx.render_log[-1] == ("reference", "wide lobes")
    assert "reference estimator" in estimator_sentence(ctx.render_log)


def test_mirror_step_disparity_is_measurable_in_target_and_display():
    """Fig. 14: both borders of the mirror step move by 2 (c - f) Omega_M / dot between the views."""
    ctx = _ctx()
    d = design_of(ctx, "step-edge-mirror")
    D = d.geometry.layer_distance
    pairs, _ = parallax_pairs(d, ctx, D)
    assert {k for k, _ in ctx.render_log} == {"hitplane"}  # mirrors: the converged estimator
    assert "focus" in estimator_sentence(ctx.render_log)
    borders = step_edge_disparities(d, pairs, D)
    om, dot = d.geometry.angular_range, d.scene.dot_size
    assert [b.name for b in borders] == ["near border", "far border"]
    for b, c in zip(borders, (32e-3, 38e-3)):  # near plane left of the step, far plane right of it
        assert np.isfinite(b.target) and np.isfinite(b.display), b  # the display is measurable now
        exp = 2 * (c - D) * om / dot
        assert b.expected == pytest.approx(exp, abs=0.01)
        assert b.target == pytest.approx(exp, abs=STEP_TARGET_DOTS)
        # the display shifts the same way, by no more than the target (Eq. 12 averages the depths)
        assert 0 < b.display / exp <= 1.0 + STEP_TARGET_DOTS
        assert f"expected {b.expected:+.2f}, target {b.target:+.2f}, display {b.display:+.2f}" in border_text(b)
