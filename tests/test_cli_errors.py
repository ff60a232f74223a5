"""A new user's mistakes end in one line that names the value and the fix, before any work."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import click
import pytest

from passive3d.cli import main
from passive3d.cli import render as render_cli
from passive3d.cli.group import get_cli
from passive3d.cli.paths import OutputPath
from passive3d.errors import ConfigError, OutputPathError
from passive3d.io import atomic_write_bytes, atomic_write_set, check_output

ROOT = Path(__file__).resolve().parents[1]


def _one_line_error(capsys, *needles: str) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err, err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, err
    return err


# --- output paths, checked before the work -------------------------------------------------


@pytest.fixture
def a_file(tmp_path: Path) -> Path:
    f = tmp_path / "README.md"
    f.write_text("not a folder\n")
    return f


def test_render_into_a_file_fails_before_rendering(a_file, monkeypatch, capsys):
    calls = []
    monkeypatch.setattr(render_cli, "image", lambda *a, **k: calls.append(a))
    monkeypatch.setattr(render_cli, "load_design_or_gallery", lambda *a, **k: calls.append(a))
    assert main(["render", "bunny-front", "-o", str(a_file / "x.png")]) == 2
    _one_line_error(capsys, "--output", "README.md", "is a file")
    assert calls == []  # nothing loaded, nothing rendered


def _writing_commands(f: Path, d: Path) -> dict[str, list[str]]:
    """Every command that writes, with its output pointed at a path that cannot be written."""
    return {
        "render": ["render", "bunny-front", "-o", str(f / "x.png")],
        "render into a folder": ["render", "bunny-front", "-o", str(d)],
        "design": ["design", "bunny-front", "-o", str(f / "designs")],
        "demo": ["demo", "-o", str(f)],
        "slm": ["slm", "no-such-design.npz", "-o", str(f)],
        "report": ["report", str(f / "report")],
        "scene show": ["scene", "show", "bunny-front", "-o", str(f / "p.png")],
        "figure parallax": ["figure", "parallax", "bunny-front", "-o", str(f)],
        "figure lighting-grid": ["figure", "lighting-grid", "bunny-front", "-o", str(f / "figs")],
        "figure point-source": ["figure", "point-source", "bunny-front", "-o", str(f)],
        "figure view-sweep": ["figure", "view-sweep", "bunny-front", "-o", str(f)],
        "figure lightfield": ["figure", "lightfield", "bunny-front", "-o", str(f)],
        "figure paraxial-vs-exact": ["figure", "paraxial-vs-exact", "-o", str(f)],
        "figure wave": ["figure", "wave", "-o", str(f)],
    }


@pytest.mark.parametrize("case", list(_writing_commands(Path("f"), Path("d"))))
def test_every_writing_command_checks_its_output_first(case, a_file, tmp_path, capsys):
    argv = _writing_commands(a_file, tmp_path)[case]
    assert main(argv) == 2
    _one_line_error(capsys, "README.md" if "folder" not in case else str(tmp_path))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["README.md"]  # nothing written beside it


def test_every_output_option_of_the_cli_is_checked():
    """No command writes through an unchecked path option (a new command must use cli.paths)."""
    unchecked = []

    def walk(cmd: click.Command, name: str) -> None:
        if isinstance(cmd, click.Group):
            for sub, c in cmd.commands.items():
                walk(c, f"{name} {sub}")
            return
        for p in cmd.params:
            writes = ("-o" in getattr(p, "opts", ())) or p.name in ("outdir", "out", "out_dir", "output")
            if writes and not isinstance(p.type, OutputPath):
                unchecked.append(f"{name} {p.name}")

    walk(get_cli(), "passive3d")
    assert unchecked == []


def test_check_output_cases(tmp_path):
    f = tmp_path / "file.txt"
    f.write_text("x")
    assert check_output(tmp_path / "new" / "deeper" / "x.png") == tmp_path / "new" / "deeper" / "x.png"
    assert check_output(f) == f  # an existing file is replaced
    assert check_output(tmp_path, kind="folder") == tmp_path
    with pytest.raises(OutputPathError, match="is a folder"):
        check_output(tmp_path)
    with pytest.raises(OutputPathError, match="is a file, not a folder"):
        check_output(f, kind="folder")
    with pytest.raises(OutputPathError, match="so no folder can be made there"):
        check_output(f / "a" / "b.png")
    with pytest.raises(OutputPathError, match="so no folder can be made there"):
        atomic_write_bytes(f / "x.bin", b"data")
    with pytest.raises(OutputPathError, match="is a file, not a folder"):
        atomic_write_set(f, {"a.bin": b"data"})
    assert f.read_text() == "x"


# --- missing extras name the extra to install -------------------------------------------------


def test_missing_ffmpeg_names_the_video_extra_before_rendering(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # as if not installed
    out = tmp_path / "figs"
    assert main(["figure", "point-source", "bunny-front", "-o", str(out)]) == 2
    _one_line_error(capsys, "imageio-ffmpeg", "pip install 'passive3d[video]'")
    assert not out.exists()  # failed before the renders: no PNG, no GIF


def test_missing_ffmpeg_in_the_library_call_is_the_same_line(tmp_path, monkeypatch):
    import numpy as np

    from passive3d.viz.render_figures import save_video

    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    with pytest.raises(ConfigError, match=re.escape("pip install 'passive3d[video]'")):
        save_video([np.zeros((4, 4))], tmp_path / "v.mp4")
    assert not (tmp_path / "v.mp4").exists()


def test_missing_trimesh_names_the_scenes_extra(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "trimesh", None)  # as if not installed
    assert main(["scene", "validate", str(ROOT / "examples" / "ziggurat.toml")]) == 2
    _one_line_error(capsys, "trimesh", "pip install 'passive3d[scenes]'")


# --- values without units --------------------------------------------------------------------


@pytest.mark.parametrize("spec, named", [
    ("point:0,0,50mm", "X = '0' and Y = '0' have no unit"),
    ("point:0mm,0,-50mm", "Y = '0' has no unit"),
    ("point:0mm,0mm,-50mm,3", "R = '3' has no unit"),
    ("area:0mm,0mm,-50", "Z = '-50' has no unit"),
    ("collimated:0.01,0,1", "SIZE = '1' has no unit; write it with one, e.g. '1deg'"),
])
def test_a_light_value_without_unit_is_named(spec, named, tmp_path, capsys):
    with pytest.raises(ConfigError, match=re.escape(named)):
        render_cli.parse_light(spec)
    assert main(["render", "bunny-front", "--light", spec, "-o", str(tmp_path / "x.png")]) == 2
    _one_line_error(capsys, named, spec)


@pytest.mark.parametrize("spec, named", [
    ("persp:0mm,0,-50mm", "Y = '0' has no unit"),
    ("ortho:0,0,2", "ACCEPTANCE = '2' has no unit"),
])
def test_a_camera_value_without_unit_is_named(spec, named):
    with pytest.raises(ConfigError, match=re.escape(named)):
        render_cli.parse_camera(spec)


def test_lights_and_cameras_with_units_still_parse():
    light = render_cli.parse_light("point:1mm,-2mm,-50mm,3mm")
    assert light.position == pytest.approx((1e-3, -2e-3, -50e-3)) and light.radius == pytest.approx(3e-3)
    assert render_cli.parse_light("collimated:0.01,0,1deg") is not None
    assert render_cli.parse_camera("persp:0mm,0mm,-50mm") is not None
    assert render_cli.parse_camera("ortho:0.01,0") is not None


# --- the docs name commands that exist ---------------------------------------------------------


def _doc_commands() -> list[tuple[str, str]]:
    """``passive3d WORD [WORD]`` in the README's and docs' code (spans, fenced or indented blocks)."""
    found = []
    for md in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        text = md.read_text()
        code = re.findall(r"`([^`\n]+)`", text)
        code += [ln for ln in text.splitlines() if ln.startswith(("    ", "$ "))]
        for block in re.findall(r"```[a-z]*\n(.*?)```", text, flags=re.S):
            code += block.splitlines()
        for snippet in code:
            for m in re.finditer(r"(?:^|[\s$(])passive3d ((?:[a-z][\w-]*)(?: [a-z{][\w,{}-]*)?)", snippet):
                found.append((md.name, m.group(1)))
    return found


def test_the_docs_name_only_commands_that_exist():
    cli = get_cli()
    stale = []
    for page, words in _doc_commands():
        first, _, second = words.partition(" ")
        cmd = cli.commands.get(first)
        if cmd is None:
            stale.append(f"{page}: passive3d {words}")
            continue
        if isinstance(cmd, click.Group) and second:
            subs = second.strip("{}").split(",")
            if any(s not in cmd.commands for s in subs):
                stale.append(f"{page}: passive3d {words}")
    assert len(_doc_commands()) > 20
    assert stale == []
