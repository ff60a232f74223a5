"""The ``scene`` commands as a new user runs them."""

from __future__ import annotations

from pathlib import Path

from PIL import Image

from passive3d.cli import main
from passive3d.scene.gallery import GALLERY

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

HAND_WRITTEN = """
[scene]
name = "first-try"
dot_size = "100 um"
size = ["2 mm", "3 mm"]

[depth]
source = "plane"
depth = "35.5 mm"

[[brdf]]
name = "satin"
beta = "0.3 deg"
"""


def test_list_shows_every_scene_on_one_line(capsys):
    assert main(["scene", "list"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == len(GALLERY)
    for name, line in zip(GALLERY, lines):
        assert line.startswith(name)


def test_validate_and_show_a_hand_written_file(tmp_path, capsys):
    f = tmp_path / "first.toml"
    f.write_text(HAND_WRITTEN)
    assert main(["scene", "validate", str(f)]) == 0
    out = capsys.readouterr().out
    assert "is valid" in out and "verdict: FEASIBLE" in out
    png = tmp_path / "p.png"
    assert main(["scene", "show", str(f), "-o", str(png), "--no-design"]) == 0
    with Image.open(png) as img:
        assert img.size[0] > 800


def test_show_a_gallery_scene_for_another_display(tmp_path, capsys):
    png = tmp_path / "g.png"
    assert main(["scene", "show", "planes-fig6-15mm", "-o", str(png), "--display", "synthetic",
                 "--no-design"]) == 0
    assert png.is_file()


def test_a_typo_is_one_line_and_no_file(tmp_path, capsys):
    f = tmp_path / "typo.toml"
    f.write_text(HAND_WRITTEN.replace("dot_size", "dotsize"))
    png = tmp_path / "p.png"
    assert main(["scene", "show", str(f), "-o", str(png)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert "typo.toml: scene.dotsize: unknown key; did you mean 'dot_size'?" in err
    assert not png.exists() and list(tmp_path.glob(".*")) == []
    assert main(["scene", "validate", "no-such-scene"]) == 2


def test_python_dash_m_runs_the_same_cli():
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "passive3d", "scene", "list"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0 and "bunny-front" in r.stdout
    r = subprocess.run([sys.executable, "-m", "passive3d", "render", "no-such-design", "-o", "x.png"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.startswith("error:")


def test_validate_exits_1_on_an_infeasible_verdict(tmp_path, capsys):
    """A valid plane 5 mm deep on the prototype (D = 35 mm): its front layer would need slope
    W/2 (1/c - 1/D) = 0.26, thirteen times S_M (Claim 2), so the verdict and the exit code say no."""
    from passive3d.design.feasibility import front_slope_needed
    from passive3d.geometry import prototype

    f = tmp_path / "near.toml"
    f.write_text(HAND_WRITTEN.replace('depth = "35.5 mm"', 'depth = "5 mm"'))
    assert front_slope_needed(5e-3, prototype().layer_distance, 3e-3) > prototype().slope_bound
    assert main(["scene", "validate", str(f)]) == 1
    assert "NOT FEASIBLE" in capsys.readouterr().out
    f.write_text(HAND_WRITTEN)
    assert main(["scene", "validate", str(f)]) == 0


def test_validate_help_states_the_exit_codes(capsys):
    assert main(["scene", "validate", "--help"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "1 when it is valid but NOT FEASIBLE" in out and "2 when it is not valid" in out
