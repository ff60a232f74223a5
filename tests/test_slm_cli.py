"""The ``passive3d slm`` command: frames on disk, and clear errors with no partial output."""

import json

import numpy as np
import pytest
from PIL import Image
from test_slm import make_design, tilt

from passive3d.cli import main
from passive3d.designfile import save_design


@pytest.fixture
def design_file(tmp_path):
    d = make_design(lambda X, Y: -10 * (X ** 2 + Y ** 2), tilt(0.012))
    return save_design(d, tmp_path / "d.npz")


def test_slm_command_writes_frames(design_file, tmp_path, capsys):
    out = tmp_path / "frames"
    rc = main(["slm", str(design_file), "-o", str(out), "--wavelength", "633nm", "--pitch", "8um",
               "--phase-range", "6pi", "--flip-back", "y"])
    assert rc == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(f"{l}{s}" for l in ("front", "back")
                           for s in (".png", ".bmp", ".npy", ".json", "_nyquist.png"))
    assert np.asarray(Image.open(out / "back.png")).shape == (60, 80)
    meta = json.loads((out / "back.json").read_text())
    assert meta["orientation"]["flip_y"] is True and len(meta["design"]["design_sha256"]) == 64
    assert "back:" in capsys.readouterr().out


@pytest.mark.parametrize("args, match", [
    (["--pitch", "16um"], "cannot sample"),
    (["--phase-range", "0pi"], "phase range"),
    (["--phase-range", "-2pi"], "phase range"),
    (["--flip-front", "q"], "flip"),
    (["--lut", "MISSING"], "LUT"),
])
def test_slm_command_bad_input(design_file, tmp_path, capsys, args, match):
    out = tmp_path / "frames"
    args = [a.replace("MISSING", str(tmp_path / "nope.csv")) for a in args]
    rc = main(["slm", str(design_file), "-o", str(out), *args])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("error:") and match in err and "Traceback" not in err
    assert not out.exists()


def test_slm_command_bad_lut_shape(design_file, tmp_path, capsys):
    lut = tmp_path / "lut.txt"
    lut.write_text("\n".join(str(0.02 * i) for i in range(100)))
    rc = main(["slm", str(design_file), "-o", str(tmp_path / "o"), "--lut", str(lut)])
    assert rc == 2 and "exactly 256" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
