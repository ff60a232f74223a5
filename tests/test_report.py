"""The HTML figure report: self-contained, honest about missing parts, numbers from physics."""

from __future__ import annotations

import json
import re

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
