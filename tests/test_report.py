"""The HTML figure report: self-contained, honest about missing parts, numbers from physics."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from passive3d import report as report_mod
from passive3d.cli import main as cli_main
from passive3d.errors import ConfigError
from passive3d.geometry import prototype
from passive3d.report import SECTIONS, Section, build_report
from passive3d.viz import report_figures as rf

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
    index = build_report(out, only=QUICK, quick=True)
    return index, json.loads((out / "report.json").read_text())


def _numbers(meta, key):
    sec = meta["sections"][key]
    assert sec["status"] == "ok", sec
    return sec["numbers"]


def test_report_is_self_contained(quick_report):
    index, meta = quick_report
    page = index.read_text()
    srcs = re.findall(r'src="([^"]+)"', page)
    assert len(srcs) == len(QUICK) and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert "href=\"http" not in page and "<script" not in page  # nothing fetched from elsewhere
    for key in QUICK:
        assert (index.parent / f"{key}.png").stat().st_size > 5000
        assert f'id="{key}"' in page
    assert meta["profile"] == "quick"


def _interval(text: str) -> tuple[float, float]:
    m = re.match(r"\[([\d.]+) mm, ([\d.]+) mm\]", text)
    assert m, text
    return float(m.group(1)), float(m.group(2))


def test_claim2_numbers_match_the_paper(quick_report):
    index, meta = quick_report
    nums = _numbers(meta, "claim2")
    lo, hi = _interval(nums["prototype, mirror BRDF"])
    assert lo == pytest.approx(30.0, abs=PAPER_MM) and hi == pytest.approx(42.0, abs=PAPER_MM)
    lo, hi = _interval(nums["prototype, bumps of slope 0.01"])
    assert lo == pytest.approx(32.0, abs=PAPER_MM) and hi == pytest.approx(38.0, abs=PAPER_MM)
    # Fig. 6 statements (ERRATA 4): feasible at 0.4, infeasible at 0.3, feasible at 0.3 with glossy bumps
    flags = [re.search(r"plane at 1 cm (feasible|infeasible)", nums[k]).group(1)
             for k in ("Fig. 6: S_M = 0.4, S_BRDF = 0.2", "Fig. 6: S_M = 0.3, S_BRDF = 0.2",
                       "Fig. 6: S_M = 0.3, S_BRDF = 0.04")]
    assert flags == ["feasible", "infeasible", "feasible"]
    # and the same text reaches the page
    assert "prototype, mirror BRDF</td><td>[" in index.read_text()


def test_fig3_lens_signs_follow_claim1(quick_report):
    _, meta = quick_report
    nums = _numbers(meta, "fig3")
    D = prototype().layer_distance
    for name, c in (("bunny-front", 33e-3), ("bunny-behind", 37e-3)):
        p1 = float(re.search(r"p1 = ([+-][\d.]+)", nums[name]).group(1))
        assert p1 == pytest.approx((c - D) / (D * c), rel=1e-3)  # Eq. 5: p1 = (c - D)/(D c)
        assert "(feasible)" in nums[name]


def test_bas_relief_disparity_is_2c_omega_over_dot(quick_report):
    _, meta = quick_report
    text = _numbers(meta, "fig12")["bunny-front: disparity of the +-Omega_M views (dots)"]
    t, d, e = (float(v) for v in re.findall(r"[-\d.]+(?=,|$)", text.replace(" ", "")))
    g = prototype()
    expected = 2 * 33e-3 * g.angular_range / 80e-6  # a plane at c seen from ±Ω shifts by 2cΩ
    assert e == pytest.approx(expected, rel=1e-3)
    assert t == pytest.approx(expected, abs=DISPARITY_DOTS)
    assert d == pytest.approx(expected, abs=DISPARITY_DOTS)


def test_fig5_back_layer_slope_meets_eq8_to_one_dot(quick_report):
    _, meta = quick_report
    nums = _numbers(meta, "fig5")
    measured = float(nums["back layer max |slope| in its window"])
    eq8 = float(nums["Eq. 8 with ERRATA 3-4, |D-c|(D/c)W/(2D^2) + (c/D) S_BRDF"])
    one_dot = float(nums["one dot's ramp on the back layer, |p2| (D/c) dot"])
    # Eq. 8 bounds the slope; the worst bump edge sits at most one dot inside the window
    assert eq8 - one_dot - 0.01 <= measured <= eq8 + 1e-3
    assert float(nums["cropped max |slope|"].split()[0]) <= 0.2  # cropped to Ω_M (Fig. 5b)


def test_fig17_reports_tv_distances(quick_report):
    _, meta = quick_report
    nums = _numbers(meta, "fig17")
    tv = {k.split(":")[0]: float(v.split()[0]) for k, v in nums.items() if "TV distance" in k}
    assert tv["continuous"] < WAVE_CONTINUOUS_TV
    assert tv["continuous"] <= tv["8 um"] <= tv["24 um"]  # coarser pitches lose the lobe (Fig. 17c-e)


def test_missing_and_failing_sections_say_so(tmp_path, monkeypatch):
    def boom(ctx):
        raise RuntimeError("solver diverged")

    def absent(ctx):
        raise rf.Unavailable("needs passive3d.somewhere")

    secs = (Section("claim2", "Claim 2", rf.claim2_depths), Section("fig9", "Fig. 9", boom),
            Section("fig10", "Fig. 10", absent), Section("fig11", "Fig. 11", None, "not written yet"))
    monkeypatch.setattr(report_mod, "SECTIONS", secs)
    index = report_mod.build_report(tmp_path)
    page = index.read_text()
    meta = json.loads((tmp_path / "report.json").read_text())
    assert meta["sections"]["claim2"]["status"] == "ok"
    assert meta["sections"]["fig9"] == {"status": "failed", "reason": "RuntimeError: solver diverged"}
    assert meta["sections"]["fig10"]["status"] == "unavailable"
    assert meta["sections"]["fig11"]["reason"] == "not written yet"
    fig9 = re.search(r'<section id="fig9">(.*?)</section>', page).group(1)
    assert "failed to build" in fig9 and "solver diverged" in fig9
    assert "needs passive3d.somewhere" in re.search(r'<section id="fig10">(.*?)</section>', page).group(1)
    assert "1 of 4 sections built" in page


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


def test_every_section_builds_or_says_why():
    keys = [s.key for s in SECTIONS]
    assert len(set(keys)) == len(keys)
    for fig in ("fig3", "fig5", "fig6", "fig9", "fig10", "fig11", "fig12", "fig13", "fig14", "fig15",
                "fig16", "fig17"):
        assert fig in keys
    for s in SECTIONS:
        assert s.build is not None or s.missing, s.key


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
        assert rf.edge_position(x, prof, 1.0, 2.0, 39.0) == pytest.approx(edge, abs=EDGE_EXACT)
        assert rf.edge_position(x[::-1], prof[::-1], 1.0, 2.0, 39.0) == pytest.approx(edge, abs=EDGE_EXACT)
    assert np.isnan(rf.edge_position(x, np.ones(40), 1.0, 2.0, 39.0))  # no edge: said, not invented


def _ctx(tmp_path):
    return rf.Context(rf.PROFILES["quick"], tmp_path)


def test_wide_lobes_go_to_the_reference_and_match_the_closed_form(tmp_path):
    from passive3d import render
    from passive3d.design.basrelief import claim1
    from passive3d.geometry import synthetic
    from passive3d.scene.gallery import textured_plane

    beta = 0.2
    sc = textured_plane(15e-3, size=(1e-3, 1e-3), dot_size=0.1e-3, beta=beta)
    d = claim1(sc, synthetic())
    ctx = _ctx(tmp_path)
    cam = render.OrthographicCamera((0.0, 0.0))
    light = render.CollimatedLight((0.15, 0.06), angular_size=cam.acceptance)  # half-vector inside the lobe
    im = rf.render_image(d, light, cam, "target", ctx)
    assert ctx.render_log == [("reference", "wide lobes")]
    r = cam.radius
    assert float(im.values.mean()) == pytest.approx(np.pi * r * r / (16 * beta ** 2), rel=UNIFORM_LOBE_MEAN)
    # Claim 1's display copies Eq. (7)'s parabolas: the hit-plane estimator does not render it
    rf.render_image(d, light, cam, "display", ctx)
    assert ctx.render_log[-1] == ("reference", "wide lobes")
    assert "reference estimator" in rf.estimator_sentence(ctx.render_log)


def test_mirror_step_disparity_is_measurable_in_target_and_display(tmp_path):
    """Fig. 14: both borders of the mirror step move by 2 (c - f) Omega_M / dot between the views."""
    ctx = _ctx(tmp_path)
    d = rf.design_of(ctx, "step-edge-mirror")
    D = d.geometry.layer_distance
    pairs, _ = rf._parallax_pairs(d, ctx, D)
    assert {k for k, _ in ctx.render_log} == {"hitplane"}  # mirrors: the converged estimator
    assert "focus" in rf.estimator_sentence(ctx.render_log)
    lines = rf.step_edge_disparities(d, pairs, D)
    om, dot = d.geometry.angular_range, d.scene.dot_size
    for line, c in zip(lines, (32e-3, 38e-3)):  # near plane left of the step, far plane right of it
        nums = dict(re.findall(r"(expected|target|display) ([+-][\d.]+)", line))
        assert set(nums) == {"expected", "target", "display"}, line  # the display is measurable now
        exp = 2 * (c - D) * om / dot
        assert float(nums["expected"]) == pytest.approx(exp, abs=0.01)
        assert float(nums["target"]) == pytest.approx(exp, abs=STEP_TARGET_DOTS)
        # the display shifts the same way, by no more than the target (Eq. 12 averages the depths)
        assert 0 < float(nums["display"]) / exp <= 1.0 + STEP_TARGET_DOTS
