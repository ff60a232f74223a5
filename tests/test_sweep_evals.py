"""The heavy evaluations on Dask: a two-worker local cluster gives the serial numbers, exactly.

The real-depth evaluation and the wave judge (benchmarks/eval_real_depth.py,
benchmarks/judge_wave.py) on a tiny display, the report's sections, and
``passive3d animate --scheduler`` with its preview.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import io
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")

from passive3d.brdf import isotropic  # noqa: E402
from passive3d.cli import main  # noqa: E402
from passive3d.geometry import prototype  # noqa: E402
from passive3d.grid import Grid  # noqa: E402
from passive3d.report import run_report, write_report  # noqa: E402
from passive3d.scene import make_scene  # noqa: E402
from passive3d.sweep import dask_client  # noqa: E402

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"


def bench(name: str):
    """A benchmark script imported by its path (its functions go to the workers by value)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def tiny():
    """A 1 x 1.2 mm satin plane at 33 mm on a 200 x 240 prototype SLM (its frames encode)."""
    grid = Grid.centered((20, 24), 0.05e-3)
    scene = make_scene("tiny-plane", np.full(grid.shape, 33e-3), grid, np.zeros((10, 12), dtype=np.int16),
                       (isotropic(np.radians(0.3)),), 0.1e-3)
    return scene, dataclasses.replace(prototype(), slm_shape=(200, 240))


@pytest.fixture(scope="module")
def client():
    with dask_client(workers=2) as c:
        yield c


def _same(a, b, path="") -> None:
    """Equal nested results: arrays bit for bit (NaN where NaN), everything else ==."""
    if isinstance(a, dict):
        assert set(a) == set(b), path
        for k in a:
            _same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, (list, tuple)) and not isinstance(a, str):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{path}[{i}]")
    elif isinstance(a, np.ndarray):
        assert a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), path
    elif isinstance(a, float) and np.isnan(a):
        assert isinstance(b, float) and np.isnan(b), path
    else:
        assert a == b, path


def test_real_depth_units_on_dask_equal_serial(client):
    ev = bench("eval_real_depth")
    spec = tiny()
    units = [(spec, "claim1"), (spec, "algorithm1")]
    args = argparse.Namespace(quick=False, lights=1, views=1, wave_lights=1, wave_directions=2, lobe_rows=3)
    serial = ev.evaluate_all(units, args)
    on_dask = ev.evaluate_all(units, args, client)
    for s, d in zip(serial, on_dask):
        assert "error" not in s, s.get("error")
        assert s["rows"][0]["wave"] is not None  # the wave judge ran too
        s["res"].pop("design_s"), d["res"].pop("design_s")  # timings
        _same(s, d)
    # the table and results.json are written from these dicts: the same text
    assert json.dumps([o["res"] for o in serial]) == json.dumps([o["res"] for o in on_dask])


#: one realism variant (against the default frames) keeps the study phase short: the LED, its 5 lines 5 tasks
REALISM_LABELS = ("LED 20 nm (5 lines)",)


def _untimed_record(record: dict) -> dict:
    """The judge's record without its timings (each realism variant's ``seconds``)."""
    return {**record, "realism": [{k: v for k, v in r.items() if k != "seconds"} for r in record["realism"]]}


def test_wave_judge_end_to_end_on_dask_equals_serial(client, tmp_path, capsys):
    jw = bench("judge_wave")
    scene, geo = tiny()
    name = scene.name
    studies = {"kink_scenes": (name,), "moire_scenes": (name,), "realism_scene": name,
               "realism_labels": REALISM_LABELS}
    specs = {name: (scene, geo, "claim1")}
    serial, files = jw.judge(specs, 1, 1, None, **studies)
    on_dask, files_dask = jw.judge(specs, 1, 1, client, **studies)
    _same(_untimed_record(serial), _untimed_record(on_dask))
    # the tasks: 2 designs; per grid 3 lights (wave) + 9 pairs (rays), the scene and its kink variant;
    # study pairs: the moire check and the LED's 5 lines
    out = capsys.readouterr().out
    for done in ("2/2 scenes designed", "grid tasks 24/24", "study tasks 6/6"):
        assert out.count(done) == 2, done
    rows = serial["scenes"][name]["_rows"]
    assert len(rows) == 9 and all(r["wave"] is not None for r in rows)
    # the studies ran: the kink variant's grid, the moire check at 4x the directions, the default and the LED
    assert set(serial["kinks"][name]) == {"1.0", "0.0"} and serial["moire_check"][name]["directions"] == [1, 4]
    assert [r["variant"] for r in serial["realism"]] == [jw.DEFAULT_VARIANT, *REALISM_LABELS]
    jw.print_tables(serial["scenes"], serial["kinks"], serial["realism"])  # what main prints, from the record
    jw.print_checks(serial["moire_check"])
    # the file set: the same names; figures byte-equal; the images in the .npz files equal
    assert set(files) == set(files_dask) == {"judge.json", "realism.npz", f"{name}.npz", f"{name}.png",
                                             f"{name}-restore0.npz", f"{name}-restore0.png"}
    for f in files:
        if f.endswith(".png"):
            assert files[f] == files_dask[f], f
        elif f.endswith(".npz"):
            a, b = np.load(io.BytesIO(files[f])), np.load(io.BytesIO(files_dask[f]))
            assert set(a.files) == set(b.files) and all(np.array_equal(a[k], b[k]) for k in a.files), f
    # --replot judges the written images again (one more set, the .npz files kept): the same record
    jw.atomic_write_set(tmp_path, files)
    again, refiles = jw.judge(specs, 1, 1, None, replot=tmp_path, **studies)
    assert set(refiles) == {"judge.json", f"{name}.png", f"{name}-restore0.png"}
    assert json.loads(refiles["judge.json"])["scenes"] == json.loads(files["judge.json"])["scenes"]


def test_a_spectrum_summed_from_its_lines_is_the_one_call_image():
    from passive3d.wave import display_line_sums, make_plan, sum_line_sums
    from passive3d.wave.display import resolve_inputs
    from passive3d.wave.sources import pupil_of

    # two lines far apart: the whole spectrum's plan takes its oversampling from the shorter and its padding
    # from the longer, so each line's task must propagate in that plan, not in a plan of its own
    jw = bench("judge_wave")
    scene, geo = tiny()
    design = jw.designed((scene, geo, "claim1"))
    om = geo.angular_range
    light, cams = jw.CollimatedLight((0.0, 0.2 * om)), [jw.OrthographicCamera((0.0, -0.2 * om)),
                                                        jw.OrthographicCamera((-0.3 * om, -0.2 * om))]
    settings = jw.WaveSettings(n_directions=1, wavelengths=(geo.wavelength, 1.3 * geo.wavelength), weights=(1.0, 0.6))
    whole = jw.display_images(design, light, cams, settings=settings)
    _, phases, source = resolve_inputs(design, light, None, settings)
    alone = make_plan(phases, geo.layer_distance, source, tuple(map(pupil_of, cams)),
                         dataclasses.replace(settings, wavelengths=settings.wavelengths[1:], weights=(1.0,)))
    assert (alone.oversample, alone.shape) != (whole[0].plan.oversample, whole[0].plan.shape)
    lines = [display_line_sums(design, light, cams, k, settings=settings) for k in range(jw.n_lines(settings))]
    assert all(q == whole[0].plan.oversample for _, q in lines)
    for i, (cam, im) in enumerate(zip(cams, whole)):
        assert np.array_equal(sum_line_sums([sums[i] for sums, _ in lines], cam), im.values)


def untimed(text: str) -> str:
    """A section's text with its timings ("1.2 s") masked: they differ between any two runs."""
    return re.sub(r"\d+(\.\d+)? s\b", "<t> s", str(text))


def test_report_sections_on_dask_equal_serial(client, tmp_path):
    keys = ("claim2", "fig16")
    serial = run_report(keys, quick=True)
    seen = []
    on_dask = run_report(keys, quick=True, client=client, progress=lambda done, total: seen.append((done, total)))
    assert seen[-1] == (2, 2)
    for k in keys:
        s, d = serial[k], on_dask[k]
        assert s.status == d.status == "ok", (s.reason, d.reason)
        assert set(d.figure.numbers) == set(s.figure.numbers)
        assert {k: untimed(v) for k, v in d.figure.numbers.items()} == {k: untimed(v) for k, v in s.figure.numbers.items()}
        assert untimed(d.figure.caption) == untimed(s.figure.caption)
        assert d.png[:8] == b"\x89PNG\r\n\x1a\n"
    write_report(tmp_path, on_dask)
    meta = json.loads((tmp_path / "report.json").read_text())
    assert set(meta["sections"]) == set(keys) and (tmp_path / "index.html").exists()


def _tiny_motion(tmp_path) -> str:
    """The tiny satin plane as a scene file, moving 0.2 mm in depth over the sequence."""
    f = tmp_path / "tiny.toml"
    f.write_text('[scene]\nname = "tiny"\ndot_size = "100 um"\nsize = ["1 mm", "1.2 mm"]\n'
                 '[depth]\nsource = "plane"\ndepth = "33 mm"\n[[brdf]]\nname = "satin"\nbeta = "0.3 deg"\n'
                 '[display]\npreset = "prototype"\nslm_shape = [200, 240]\n'
                 '[motion]\n[[motion.key]]\nat = 0.0\n[[motion.key]]\nat = 1.0\ndepth_offset = "0.2 mm"\n')
    return str(f)


def _animate_both(tmp_path, client, *options) -> tuple[dict, dict]:
    """``passive3d animate`` serially and on Dask: each output folder's files (name: bytes)."""
    common = [_tiny_motion(tmp_path), "--frames", "3", "--fps", "30", "--preview", "gif", *options]
    assert main(["animate", *common, "-o", str(tmp_path / "serial")]) == 0
    assert main(["animate", *common, "-o", str(tmp_path / "dask"), "--scheduler", client.scheduler.address]) == 0
    ser = {p.name: p.read_bytes() for p in (tmp_path / "serial").iterdir()}
    par = {p.name: p.read_bytes() for p in (tmp_path / "dask").iterdir()}
    assert set(ser) == set(par) and "preview.gif" in ser
    for name in ser:
        if name.endswith((".png", ".gif", ".npy")):  # the sidecars and the index hold timings
            assert ser[name] == par[name], name
    return ser, par


def test_animate_on_dask_renders_the_serial_preview(client, tmp_path):
    _animate_both(tmp_path, client, "--method", "claim1")


def test_animate_algorithm1_on_dask_is_warm_started_as_the_serial_command(client, tmp_path, capsys):
    ser, par = _animate_both(tmp_path, client, "--method", "algorithm1")
    for files in (ser, par):  # frames 1 and 2 start from the previous frame's front solution
        assert [f["warm_start"] for f in json.loads(files["sequence.json"])["entries"]] == [False, True, True]
    assert "designed here in order" in capsys.readouterr().out  # and the command says why
