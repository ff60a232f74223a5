"""The accepted physical ranges in docs/scene-file.md and the README are the code's constants.

The table between the ``<!-- ranges:begin -->`` and ``<!-- ranges:end -->`` markers of each
document is generated from ``geometry.RANGES``, ``geometry.MAX_SLM_CELLS`` and the constants of
``scene.config``, ``scene.checks``, ``scene.files`` and ``scene.labels``; this test fails when
they drift apart. ``python tests/test_docs_ranges.py`` rewrites both tables.
"""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path

import pytest

from passive3d import geometry
from passive3d.scene import checks, config, files, labels

ROOT = Path(__file__).resolve().parents[1]
DOCS = (ROOT / "docs" / "scene-file.md", ROOT / "README.md")
BEGIN, END = "<!-- ranges:begin -->", "<!-- ranges:end -->"


def _length(v: float) -> str:
    """A length in the unit that reads best (nm, um, mm or m)."""
    if v == 0:
        return "0"
    a = abs(v)
    for unit, scale in (("m", 1.0), ("mm", 1e-3), ("um", 1e-6), ("nm", 1e-9)):
        if a >= scale:
            return f"{v / scale:g} {unit}"
    return f"{v:g} m"


def _span(lo: float, hi: float, length: bool = True, open_lo: bool = False, open_hi: bool = False) -> str:
    f = _length if length else (lambda v: f"{v:g}")
    return f"{'(' if open_lo else '['}{f(lo)}, {f(hi)}{')' if open_hi else ']'}"


def ranges_table() -> str:
    """The markdown table of every accepted range, from the code's constants."""
    R = geometry.RANGES
    deg = math.degrees(math.atan(checks.LOBE_SLOPE_MAX))
    rows = [
        ("`scene.dot_size`", _span(*config.DOT_SIZE_RANGE)),
        ("`scene.size` (each axis), label `height` / `width`", _span(*config.SCENE_SIZE_RANGE)),
        ("`scene.samples_per_dot`", f"integer {_span(*config.SAMPLES_PER_DOT_RANGE, length=False)}"),
        ("every depth (`depth`, `depths`, `near`, `range`, `background`, and the depths an image or "
         "mesh gives)", _span(*config.DEPTH_RANGE)),
        ("image `scale`, `offset`; label `center` (each axis)", _span(-config.MAX_OFFSET, config.MAX_OFFSET)),
        ("`depth.pixel_pitch`", _span(*config.PIXEL_PITCH_RANGE)),
        ("mesh `scale` (per mesh unit)", _span(*config.MESH_SCALE_RANGE)),
        ("`depth.smooth`", f"{_span(0.0, config.SCENE_SIZE_RANGE[1])}, at most {config.MAX_SMOOTH_OPS:.0e} "
                           "filter operations"),
        ("BRDF `beta`, `beta_x`, `beta_y`", f"slope [0, {checks.LOBE_SLOPE_MAX:g}) or angle [0 deg, {deg:g} deg)"),
        ("BRDFs per file", f"at most {config.MAX_BRDFS}"),
        ("images (height maps, material maps, logos)", f"at most {files.MAX_IMAGE_PIXELS:,} pixels"),
        ("a rendered label or logo", f"at most {labels.MAX_LABEL_PIXELS:,} pixels"),
        ("the scene file", f"at most {config.MAX_SCENE_FILE_BYTES:,} bytes, nesting depth {config.MAX_NESTING}"),
    ]
    for key, (lo, hi, unit, scale) in R.items():
        name = "slope_bound" if key == "slope_bound_override" else key
        u = f" {unit}" if unit else ""
        span = f"{'(' if key == 'refractive_index' else '['}{lo * scale:.4g}, {hi * scale:.4g}]{u}"
        if key == "angular_range":
            span += " (a tangent; angles are converted)"
        rows.append((f"`display.{name}`", span))
    rows.append(("`display.slm_shape` (each axis)", f"integer [2, {geometry.MAX_SLM_CELLS}]"))
    lines = ["| key | accepted range |", "|---|---|"] + [f"| {k} | {v} |" for k, v in rows]
    return "\n".join(lines)


def _section(text: str) -> str | None:
    m = re.search(re.escape(BEGIN) + r"\n(.*?)" + re.escape(END), text, re.S)
    return m.group(1).rstrip("\n") if m else None


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_docs_list_the_ranges_the_code_checks(doc):
    have = _section(doc.read_text())
    assert have is not None, f"{doc.name} has no {BEGIN} ... {END} table"
    assert have == ranges_table(), f"{doc.name}: the ranges table drifted; run python tests/test_docs_ranges.py"


@pytest.mark.parametrize("key, value, word", [
    ("layer_distance", "2 m", "layer_distance"), ("wavelength", "3 um", "wavelength"),
    ("slm_pitch", "2 mm", "slm_pitch"), ("refractive_index", 1.0, "refractive_index"),
])
def test_a_value_just_outside_a_listed_range_is_refused_with_it(key, value, word):
    # the table is the check: the message names the key and prints the same range
    from passive3d.errors import ConfigError
    from passive3d.geometry import geometry_from_config
    with pytest.raises(ConfigError, match=word) as exc:
        geometry_from_config({key: value})
    lo, hi, unit, scale = geometry.RANGES[key]
    assert f"{hi * scale:.4g}" in str(exc.value)


def main() -> None:
    table = ranges_table()
    for doc in DOCS:
        text = doc.read_text()
        if _section(text) is None:
            sys.exit(f"{doc}: add the {BEGIN} / {END} markers first")
        doc.write_text(re.sub(re.escape(BEGIN) + r"\n.*?" + re.escape(END),
                              lambda m: f"{BEGIN}\n{table}\n{END}", text, flags=re.S))
        print(f"wrote the ranges table of {doc.name}")


if __name__ == "__main__":
    main()
