"""The HTML figure report: self-contained, honest about missing sections, numbers from physics."""

from __future__ import annotations

import re

import pytest

from passive3d.errors import ConfigError
from passive3d.report import SECTIONS, build_report

#: The paper states Claim 2's prototype range to the millimetre (Sec. 6.2).
PAPER_MM = 1.0


@pytest.fixture(scope="module")
def claim2_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    return build_report(out, only=("claim2", "fig6"))


def test_report_is_self_contained(claim2_report):
    page = claim2_report.read_text()
    srcs = re.findall(r'src="([^"]+)"', page)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert (claim2_report.parent / "claim2.png").stat().st_size > 5000
    assert "Not available in this build" in page and "Fig. 6" in page  # an unbuilt section says so


def _interval(page: str, label: str) -> tuple[float, float]:
    m = re.search(re.escape(label) + r"</td><td>\[([\d.]+) mm, ([\d.]+) mm\]", page)
    assert m, label
    return float(m.group(1)), float(m.group(2))


def test_claim2_numbers_match_the_paper(claim2_report):
    page = claim2_report.read_text()
    lo, hi = _interval(page, "prototype, mirror BRDF")
    assert lo == pytest.approx(30.0, abs=PAPER_MM) and hi == pytest.approx(42.0, abs=PAPER_MM)
    lo, hi = _interval(page, "prototype, bumps of slope 0.01")
    assert lo == pytest.approx(32.0, abs=PAPER_MM) and hi == pytest.approx(38.0, abs=PAPER_MM)
    # Fig. 6 statements (ERRATA 4): feasible at 0.4, infeasible at 0.3, feasible at 0.3 with glossy bumps
    assert "S_M = 0.4, S_BRDF = 0.2</td><td>[" in page
    flags = re.findall(r"plane at 1 cm (feasible|infeasible)", page)
    assert flags == ["feasible", "infeasible", "feasible"]


def test_unknown_section_and_file_target_are_errors(tmp_path):
    with pytest.raises(ConfigError, match="unknown report section"):
        build_report(tmp_path, only=("fig99",))
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ConfigError, match="not a folder"):
        build_report(f)


def test_every_section_builds_or_says_why():
    for s in SECTIONS:
        assert s.build is not None or s.missing, s.key
