"""Progress reports: one ``progress(done, total)`` protocol, monotone, ending at the total; bars only on a terminal."""

from __future__ import annotations

import numpy as np
import pytest

from passive3d.brdf import isotropic
from passive3d.cli import main
from passive3d.design.refine import refined
from passive3d.experiments.context import PROFILES
from passive3d.geometry import DisplayGeometry
from passive3d.grid import Grid
from passive3d.progress import Steps, span
from passive3d.report import run_report
from passive3d.scene import make_scene


def _recorder():
    calls: list[tuple[int, int]] = []
    return calls, lambda done, total: calls.append((done, total))


def _assert_protocol(calls, total=None):
    """Monotone ``done``, never beyond ``total``, a fixed total, last ``(total, total)``."""
    assert calls, "no progress reported"
    totals = {t for _, t in calls}
    assert len(totals) == 1, totals
    (t,) = totals
    if total is not None:
        assert t == total
    done = [d for d, _ in calls]
    assert all(0 <= d <= t for d in done)
    assert all(b >= a for a, b in zip(done, done[1:])), done
    assert calls[0][0] == 0 and calls[-1] == (t, t)


def test_steps_and_span_report_monotone_counts():
    calls, cb = _recorder()
    steps = Steps(cb, 10)
    inner = span(cb, 2, 6, 10)
    steps.advance(2)
    for k in range(4):
        inner(k, 3)  # a nested loop of 3 steps standing for 6 of the caller's
    steps.advance(6)
    steps.advance(5)  # clipped to the total
    steps.finish()  # already there: not told twice
    assert calls == [(0, 10), (2, 10), (2, 10), (4, 10), (6, 10), (8, 10), (8, 10), (10, 10)]
    _assert_protocol(calls, 10)
    quiet = Steps(None, 3)
    quiet.advance()
    assert quiet.done == 1 and span(None, 0, 1, 1) is None


def test_refined_design_reports_its_iterations():
    geo = DisplayGeometry(layer_distance=20e-3, slm_shape=(160, 160), slm_pitch=50e-6, angular_range=0.1,
                          slope_bound_override=0.3)
    grid = Grid.centered((80, 80), 0.1e-3)
    X, _ = grid.mesh()
    t = np.clip((X + 0.3e-3) / 0.6e-3, 0, 1)
    depth = 12e-3 + 6e-3 * t * t * (3 - 2 * t)
    scene = make_scene("step", depth, grid, None, (isotropic(0.05),), 0.2e-3)
    calls, cb = _recorder()
    d = refined(scene, geo, front_shape=(20, 20), iterations=3, progress=cb)
    # the Algorithm 1 start, three iterations (an early stop jumps), the back layer
    _assert_protocol(calls, 3 + 2)
    assert d.params["refine"]["iterations"] <= 3
    plain = refined(scene, geo, front_shape=(20, 20), iterations=3)
    np.testing.assert_array_equal(plain.front.height, d.front.height)  # told, never asked


def test_report_reports_sections_and_their_loops():
    outer, on_outer = _recorder()
    inner: dict[str, list] = {}

    def on_section(key):
        inner[key], cb = _recorder()
        return cb

    run = run_report(("claim2", "fig16"), quick=True, progress=on_outer, on_section=on_section)
    assert all(o.status == "ok" for o in run.outcomes), [o.reason for o in run.outcomes]
    _assert_protocol(outer, 2)
    assert list(inner) == ["claim2", "fig16"]
    assert inner["claim2"] == []  # a section without a loop tells nothing
    profile = PROFILES["quick"]
    # Fig. 16's cases: each depth at 0 deg, the first depth at every further angle
    _assert_protocol(inner["fig16"], len(profile.fig16_depths) + len(profile.fig16_angles_deg) - 1)


RENDER = ["render", "bunny-behind", "--side", "target", "--estimator", "reference", "--samples", "1", "2", "--raw"]


def test_cli_draws_no_bar_unless_stderr_is_a_terminal(tmp_path, capsys):
    assert main([*RENDER, "-o", str(tmp_path / "a.png")]) == 0
    quiet = capsys.readouterr()
    assert quiet.err == ""  # captured stderr is not a terminal: no bar, nothing at all
    assert "row" not in quiet.out and "\r" not in quiet.out
    # the same command asked for bars draws one (on stderr, never on stdout)
    assert main(["--progress", *RENDER, "-o", str(tmp_path / "b.png")]) == 0
    drawn = capsys.readouterr()
    assert "target:" in drawn.err and "/60 [" in drawn.err
    assert "\r" not in drawn.out and drawn.out.startswith('{"output"')


@pytest.mark.parametrize("flag", ["--no-progress"])
def test_no_progress_wins_over_a_terminal(tmp_path, capsys, monkeypatch, flag):
    import sys

    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    assert main([flag, *RENDER, "-o", str(tmp_path / "c.png")]) == 0
    assert capsys.readouterr().err == ""
