"""Scenes that move: keyframes, posed scenes, sequences equal to single-frame designs, the SLM set."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from passive3d.brdf import isotropic
from passive3d.cli import main
from passive3d.design import claim1
from passive3d.design import qp as q
from passive3d.design.algorithm1 import algorithm1
from passive3d.dynamic import (
    Motion,
    Pose,
    design_sequence,
    load_animated_scene,
    posed_scene,
    scene_sequence,
    sequence_files,
)
from passive3d.dynamic.stream import Claim1Stream
from passive3d.errors import ConfigError, SceneError
from passive3d.geometry import DisplayGeometry
from passive3d.grid import Grid
from passive3d.scene import gallery, make_scene
from passive3d.slm.frames import SlmSettings, encode_design

#: ADMM's objective agrees with the interior-point reference to 1e-4 relative (the bound the
#: QP tests hold every fast-path solution to: the solver stops at relative residual 3e-5).
OBJECTIVE_RTOL = 1e-4


def small_bunny():
    """The gallery rabbit on a prototype SLM cut to the cells it needs (660 x 900 of 8 um)."""
    scene, geom = gallery.load("bunny-front")
    return scene, dataclasses.replace(geom, slm_shape=(660, 900))


def test_keyframes_interpolate_in_closed_form():
    m = Motion(((0.0, Pose(0.0, 1.0, (0.0, 0.0))), (1.0, Pose(1e-3, 0.0, (2e-3, -1e-3)))))
    p = m.pose(0.25)
    assert p.depth_offset == pytest.approx(0.25e-3) and p.amplitude == pytest.approx(0.75)
    assert p.shift == pytest.approx((0.5e-3, -0.25e-3))
    smooth = dataclasses.replace(m, easing="smooth")
    # smoothstep 3t^2 - 2t^3 at t = 1/4: 5/32
    assert smooth.pose(0.25).amplitude == pytest.approx(1 - 5 / 32)
    assert [pp.amplitude for pp in m.poses(3)] == pytest.approx([1.0, 0.5, 0.0])
    with pytest.raises(ConfigError):
        Motion(((0.5, Pose()), (0.5, Pose())))


def test_poses_move_the_relief_exactly():
    scene, _ = gallery.load("bunny-front")
    assert np.array_equal(posed_scene(scene, Pose()).depth, scene.depth)
    ref = scene.depth.max()
    flat = posed_scene(scene, Pose(amplitude=0.0, depth_offset=0.5e-3))
    np.testing.assert_allclose(flat.depth, ref + 0.5e-3, rtol=0, atol=1e-15)
    half = posed_scene(scene, Pose(amplitude=0.5))
    np.testing.assert_allclose(half.depth - ref, 0.5 * (scene.depth - ref), atol=1e-15)
    # a shift of whole samples moves the samples (bilinear at the nodes is exact), border continued
    n = 8
    moved = posed_scene(scene, Pose(shift=(n * scene.grid.pitch[1], 0.0)))
    np.testing.assert_allclose(moved.depth[:, n:], scene.depth[:, :-n], atol=1e-15)
    np.testing.assert_allclose(moved.depth[:, :n], scene.depth[:, :1].repeat(n, 1), atol=1e-15)
    k = int(round(n * scene.grid.pitch[1] / scene.dot_size))
    if k:
        assert np.array_equal(moved.materials[:, k:], scene.materials[:, :-k])
    with pytest.raises(SceneError):
        posed_scene(scene, Pose(depth_offset=-1.0))


def test_claim1_sequence_frames_equal_single_frame_designs():
    scene, geom = small_bunny()
    m = Motion(((0.0, Pose(amplitude=0.3)), (1.0, Pose(0.2e-3, 1.0, (0.4e-3, 0.0)))))
    scenes = list(scene_sequence(scene, m, 3))
    for fd, s in zip(design_sequence(iter(scenes), geom, "claim1"), scenes):
        single = claim1(s, geom)
        assert np.array_equal(fd.design.front.height, single.front.height)
        assert np.array_equal(fd.design.back.height, single.back.height)


def test_stream_gives_the_grey_levels_of_claim1_and_encode_design():
    scene, geom = small_bunny()
    stream = Claim1Stream(geom)
    # shifts and amplitudes keep the base depth (tables reused); the offset moves it
    poses = [Pose(amplitude=0.4), Pose(amplitude=0.9, shift=(0.3e-3, -0.1e-3)), Pose(depth_offset=0.3e-3)]
    for i, pose in enumerate(poses):
        s = posed_scene(scene, pose, i)
        front, back = stream.frame(s)
        d = claim1(s, geom)
        ref = encode_design(d, SlmSettings.from_design(d))
        assert np.array_equal(front, ref[0].grey) and np.array_equal(back, ref[1].grey)


def step_scene(near, far, size=6e-3, dot=0.2e-3, ramp=1e-3, beta=0.05):
    grid = Grid.centered((int(size / dot) * 2,) * 2, dot / 2)
    X, _ = grid.mesh()
    t = np.clip((X + ramp / 2) / ramp, 0, 1)
    depth = near + (far - near) * t * t * (3 - 2 * t)
    return make_scene("step", depth, grid, None, (isotropic(beta),), dot)


def test_algorithm1_warm_frames_equal_single_frame_designs_to_solver_tolerance():
    geom = DisplayGeometry(layer_distance=20e-3, slm_shape=(160, 160), slm_pitch=50e-6,
                           angular_range=0.1, slope_bound_override=0.3)
    base = step_scene(14e-3, 18e-3)
    # a drift (base depth kept) then a depth step, each warm-started from the whole ADMM state
    m = Motion(((0.0, Pose()), (0.5, Pose(shift=(0.2e-3, 0.0))), (1.0, Pose(0.3e-3, 1.0, (0.2e-3, 0.0)))))
    scenes = list(scene_sequence(base, m, 3))
    shape = (40, 40)
    frames = list(design_sequence(scenes, geom, "algorithm1", front_shape=shape))
    assert [fd.warm for fd in frames] == [False, True, True]
    for fd, s in zip(frames, scenes):
        single = algorithm1(s, geom, front_shape=shape)
        ref = q.solve_piqp(q.build_problem(s, geom, q.front_grid_for(geom, s, shape)))
        for obj in (fd.front.objective, single.params["front"]["objective"]):
            assert abs(obj - ref.objective) <= OBJECTIVE_RTOL * abs(ref.objective)
        if not fd.warm:  # the cold frame is the single-frame design, bit for bit
            assert np.array_equal(fd.design.front.height, single.front.height)
            assert np.array_equal(fd.design.back.height, single.back.height)


def _drift_problems(shift, depth=0.0, shape=(40, 40)):
    """The front QPs of a step scene before and after a drift of ``shift`` (m) and a depth change."""
    geom = DisplayGeometry(layer_distance=20e-3, slm_shape=(160, 160), slm_pitch=50e-6,
                           angular_range=0.1, slope_bound_override=0.3)
    m = Motion(((0.0, Pose()), (1.0, Pose(depth, 1.0, (shift, 0.0)))))
    return [q.build_problem(s, geom, q.front_grid_for(geom, s, shape))
            for s in scene_sequence(step_scene(14e-3, 18e-3), m, 2)]


def test_warm_start_from_its_own_state_converges_at_the_first_check():
    prob, _ = _drift_problems(0.0)
    cold = q.solve_admm(prob)
    same = q.solve_admm(prob, warm=cold)
    heights = q.solve_admm(prob, warm=dataclasses.replace(cold, duals=None))
    ref = q.solve_piqp(prob)
    assert cold.converged and same.converged and heights.converged and not same.soft
    # the duals and penalty are the state: without them the heights of the optimum itself
    # cost about half a cold solve (the duals are rebuilt)
    assert same.iterations == q.CHECK_EVERY
    assert same.iterations * 10 <= min(cold.iterations, heights.iterations)
    assert abs(same.objective - ref.objective) <= OBJECTIVE_RTOL * abs(ref.objective)
    assert np.abs(same.height - cold.height).max() <= OBJECTIVE_RTOL * np.ptp(cold.height)


def test_small_drift_warm_starts_from_the_state_in_fewer_iterations():
    p0, p1 = _drift_problems(0.1e-3)  # half a dot of drift
    prev = q.solve_admm(p0)
    cold = q.solve_admm(p1)
    state = q.solve_admm(p1, warm=prev)
    heights = q.solve_admm(p1, warm=dataclasses.replace(prev, duals=None))
    ref = q.solve_piqp(p1)
    assert state.converged and state.iterations <= q.WARM_STATE_BUDGET  # no fallback needed
    assert 2 * state.iterations < heights.iterations < cold.iterations
    for sol in (state, heights, cold):
        assert abs(sol.objective - ref.objective) <= OBJECTIVE_RTOL * abs(ref.objective)


def test_a_far_off_state_falls_back_to_its_heights():
    p0, p1 = _drift_problems(0.0, depth=0.3e-3)  # a depth step: the carried state is far off
    prev = q.solve_admm(p0)
    state = q.solve_admm(p1, warm=prev)
    heights = q.solve_admm(p1, warm=dataclasses.replace(prev, duals=None))
    ref = q.solve_piqp(p1)
    assert state.converged and state.iterations <= heights.iterations + q.WARM_STATE_BUDGET
    assert abs(state.objective - ref.objective) <= OBJECTIVE_RTOL * abs(ref.objective)


def test_static_sequence_warm_frames_converge_at_the_first_check():
    geom = DisplayGeometry(layer_distance=20e-3, slm_shape=(160, 160), slm_pitch=50e-6,
                           angular_range=0.1, slope_bound_override=0.3)
    scene = step_scene(14e-3, 18e-3)
    shape = (40, 40)
    frames = list(design_sequence([scene] * 3, geom, "algorithm1", front_shape=shape, incremental=False))
    assert [fd.front.iterations for fd in frames[1:]] == [q.CHECK_EVERY] * 2
    ref = q.solve_piqp(q.build_problem(scene, geom, q.front_grid_for(geom, scene, shape)))
    for fd in frames:
        assert abs(fd.front.objective - ref.objective) <= OBJECTIVE_RTOL * abs(ref.objective)
        assert np.abs(fd.front.height - frames[0].front.height).max() <= OBJECTIVE_RTOL * np.ptp(ref.height)


def test_sequence_files_hold_every_frame_with_timing():
    scene, geom = small_bunny()
    m = Motion(((0.0, Pose(amplitude=0.5)), (1.0, Pose())))
    poses = m.poses(2)
    frames = list(design_sequence(scene_sequence(scene, m, 2), geom, "claim1"))
    files, index = sequence_files(frames, 60.0, poses=[p.to_json() for p in poses])
    assert index["frames"] == 2 and index["duration_s"] == pytest.approx(2 / 60)
    assert {"front_0000.png", "back_0001.png", "frame_0001.json", "front_phase.npy", "sequence.json"} <= set(files)
    side = json.loads(files["frame_0001.json"])
    assert side["time_s"] == pytest.approx(1 / 60) and side["duration_s"] == pytest.approx(1 / 60)
    assert side["pose"]["amplitude"] == 1.0 and side["slm"]["back"]["layer"] == "back"


def test_motion_table_of_a_scene_file(tmp_path):
    f = tmp_path / "m.toml"
    f.write_text('[motion]\nbase = "bunny-front"\neasing = "smooth"\n'
                 '[[motion.key]]\nat = 0.0\namplitude = 0.2\n'
                 '[[motion.key]]\nat = 1.0\nshift = ["1 mm", "0 mm"]\ndepth_offset = "0.2 mm"\n')
    scene, geom, motion = load_animated_scene(f)
    assert scene.name == "bas-relief-bunny" and motion.easing == "smooth"
    assert motion.pose(1.0) == Pose(0.2e-3, 1.0, (1e-3, 0.0))
    f.write_text('[motion]\nbase = "bunny-front"\n[[motion.key]]\nat = 0.0\nampl = 0.2\n')
    with pytest.raises(ConfigError, match="m.toml: motion.key\\[0\\].ampl: unknown key"):
        load_animated_scene(f)


def test_animate_writes_the_sequence_and_a_preview(tmp_path, capsys):
    f = tmp_path / "tiny.toml"
    f.write_text('[scene]\nname = "tiny"\ndot_size = "100 um"\nsize = ["1 mm", "1.2 mm"]\n'
                 '[depth]\nsource = "plane"\ndepth = "33 mm"\n[[brdf]]\nname = "satin"\nbeta = "0.3 deg"\n'
                 '[display]\npreset = "prototype"\nslm_shape = [200, 240]\n'
                 '[motion]\n[[motion.key]]\nat = 0.0\n[[motion.key]]\nat = 1.0\ndepth_offset = "0.2 mm"\n')
    out = tmp_path / "seq"
    assert main(["animate", str(f), "-o", str(out), "--frames", "2", "--fps", "30", "--preview", "gif"]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"front_0000.png", "back_0001.png", "sequence.json", "preview.gif"} <= names
    from PIL import Image

    with Image.open(out / "preview.gif") as im:
        assert im.n_frames == 2
    assert main(["animate", str(f), "-o", str(out), "--frames", "0"]) != 0
