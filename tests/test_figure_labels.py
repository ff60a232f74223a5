"""Every figure the demo, ``passive3d figure`` and the report draw is labelled (a structural check).

Each figure-making function of :mod:`passive3d.viz` is called on small inputs of the
real types (designs of a small plane, images and lightfields of a few pixels) and the
matplotlib Figure it returns, or hands to :func:`passive3d.io.save_figure`, is walked:

* the figure has a suptitle (or, with a single panel, that panel's title);
* every axes showing an image has an x and a y label; an image strip drawn
  without axes (a mosaic of tiles) has a title and a scale bar instead;
* every colour bar has a label;
* every axes with more than one line has a legend (scale-bar lines excepted).

The numbers in the inputs are placeholders: what is checked is the labelling,
not the physics (the experiments' tests check that).
"""

from __future__ import annotations

import dataclasses

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from passive3d import io as p3io  # noqa: E402
from passive3d.brdf import Brdf, mirror  # noqa: E402
from passive3d.design.basrelief import claim1  # noqa: E402
from passive3d.design.feasibility import DepthInterval, slope_report  # noqa: E402
from passive3d.design.refine import Disparity  # noqa: E402
from passive3d.experiments import claims, lightfields, lighting, parallax, wave  # noqa: E402
from passive3d.geometry import DisplayGeometry  # noqa: E402
from passive3d.grid import Grid  # noqa: E402
from passive3d.lightfield import Lightfield  # noqa: E402
from passive3d.render import CollimatedLight, OrthographicCamera, Sampling  # noqa: E402
from passive3d.render.core import Image  # noqa: E402
from passive3d.scene import make_scene  # noqa: E402
from passive3d.slm import SlmSettings, encode_design  # noqa: E402
from passive3d.viz import design_figures, global_figures, scene_figures, slm_figures, wave_figures  # noqa: E402
from passive3d.viz.presenters import claims as p_claims  # noqa: E402
from passive3d.viz.presenters import lightfields as p_lightfields  # noqa: E402
from passive3d.viz.presenters import lighting as p_lighting  # noqa: E402
from passive3d.viz.presenters import parallax as p_parallax  # noqa: E402
from passive3d.viz.presenters import wave as p_wave  # noqa: E402
from passive3d.viz.render_figures import SCALE_BAR, plot_image  # noqa: E402
from passive3d.wave import fig17  # noqa: E402


def _text(t) -> str:
    return t.get_text().strip() if t is not None else ""


def label_problems(fig) -> list[str]:
    """What a figure lacks of the labelling rules of this module's docstring (empty: none)."""
    problems = []
    cbars = [a for a in fig.axes if getattr(a, "_colorbar", None) is not None]
    panels = [a for a in fig.axes if a not in cbars and a.get_visible()]
    shown = [a for a in panels if a.axison or a.images or a.lines or a.collections or a.patches]
    if not _text(fig._suptitle) and not (len(shown) == 1 and shown[0].get_title().strip()):
        problems.append("figure has no suptitle")
    for a in cbars:
        lab = a.get_ylabel() if a._colorbar.orientation == "vertical" else a.get_xlabel()
        if not lab.strip():
            problems.append("a colour bar has no label")
    for k, a in enumerate(panels):
        name = f"axes {k} {a.get_title()[:40]!r}"
        if a.images:
            if a.axison:
                if not a.get_xlabel().strip() or not a.get_ylabel().strip():
                    problems.append(f"{name}: image without x and y labels")
            else:
                if not a.get_title().strip():
                    problems.append(f"{name}: image without axes has no title")
                if not any(line.get_gid() == SCALE_BAR for line in a.lines):
                    problems.append(f"{name}: image without axes has no scale bar")
        lines = [line for line in a.lines if line.get_visible() and line.get_gid() != SCALE_BAR]
        if len(lines) > 1 and a.get_legend() is None:
            problems.append(f"{name}: {len(lines)} lines and no legend")
    return problems


# -- small inputs of the real types ------------------------------------------------------------------------

D = 35e-3
GEOM = DisplayGeometry(layer_distance=D, slm_shape=(60, 80), slm_pitch=40e-6, angular_range=0.04)


def _design(c=33e-3):
    g = Grid.centered((40, 50), 40e-6)
    X, Y = g.mesh()
    depth = c - 2e-6 * np.exp(-(X ** 2 + Y ** 2) / (0.4e-3) ** 2)
    brdfs = [mirror(), Brdf("glossy", 0.007, 0.007, "uniform")]
    mats = (np.indices((8, 10)).sum(axis=0) % 2).astype(np.int16)
    scene = make_scene("plane", depth, g, mats, brdfs, 200e-6)
    return claim1(scene, GEOM)


@pytest.fixture(scope="module")
def design():
    return _design()


def _image(k=0, shape=(6, 8), view=0.0, side="target"):
    g = Grid.centered(shape, 100e-6)
    rng = np.random.default_rng(k)
    v = rng.uniform(0, 1, shape)
    z = np.zeros(shape)
    return Image(v, g, z, z, side, "paraxial", CollimatedLight((0.0, 0.0)), OrthographicCamera((view, 0.0)),
                 Sampling(1, 1))


def _pair():
    return (_image(1, view=-0.04), _image(2, view=0.04))


def _lf(k=0, n_a=12, n_x=10):
    v = np.random.default_rng(k).uniform(0, 1, (n_a, n_x))
    return Lightfield(v, np.linspace(-1e-3, 1e-3, n_x + 1), np.linspace(-0.2, 0.2, n_a + 1))


IV = DepthInterval(30e-3, 40e-3, "front", "back")
RENDERERS = (("hitplane", ""),)


def _sweep(n=3):
    views = np.linspace(-0.04, 0.04, n)
    return parallax.ViewSweep(views, tuple(_image(k, view=v) for k, v in enumerate(views)),
                              tuple(_image(k + 9, view=v, side="display") for k, v in enumerate(views)),
                              (0.1,) * n, 1.0)


def _lighting_grid(n=2, sampled=False):
    lights = np.stack(np.meshgrid(np.linspace(-0.02, 0.02, n), np.linspace(-0.02, 0.02, n)), axis=-1)
    blk = tuple(tuple(_image(i * n + j) for j in range(n)) for i in range(n))
    fe = lighting.FrameError(1.0, 1.0, 0.1, 0.1, 0.1 if sampled else None)
    return lighting.LightingGrid(lights, blk, blk, blk if sampled else None, (fe,) * (n * n), 1.0, RENDERERS)


@pytest.fixture(scope="module")
def fig17_result():
    setup = fig17.Fig17Setup(n_dots=2, dx=4e-6, pitches=(8e-6,), n_alpha=21)
    return setup, fig17.run(setup, workers=1, fine_per_dot=2)


# -- the figure makers --------------------------------------------------------------------------------------

def _presented(design, fig17_result):
    """``(name, callable returning a Figure)`` of every presenter of the report."""
    setup, f17 = fig17_result
    layer = claims.LayerSlopes("front", design, 33e-3, -1.0, 1.0, 0.01, 0.01, 0.02, True, 0.1)
    c2 = claims.Claim2Depths((claims.DepthCase("mirror", D, 5e-3, 0.02, 0.0, IV, None, None),),
                             (claims.DepthCase("fig6", 2e-2, 1e-2, 0.4, 0.2, IV, 1e-2, True),),
                             np.linspace(28e-3, 42e-3, 20), np.linspace(0, 0.05, 20),
                             {0.0: np.linspace(0, 0.05, 20), 0.01: np.linspace(0.01, 0.06, 20)}, D, 5e-3, 0.02)
    x = np.linspace(-5e-3, 5e-3, 50)
    bumps = claims.BumpSlopes(x, np.sin(x * 1e4), np.sin(x * 1e4) * 0.5, x, np.cos(x * 1e4) * 0.3, 12e-3, 0.3,
                              0.2, 0.3, 2e-2, 0.3, 0.3, 0.01)
    targets = (lightfields.PlaneTarget(0, 1e-2, _lf(0), 1e-2), lightfields.PlaneTarget(1, 1.5e-2, _lf(1), 1.5e-2))
    pcase = [lightfields.PlaneCase(r, f"S_M = {s}", "plane", m, s, 0.2, 1e-2, 2e-2, IV, True, True, 0.1, 0.1,
                                   _lf(2), _lf(3), 1e-2, 1e-2, 0.1, 0.1)
             for r, s, m in ((0, 0.4, "claim1"), (0, 0.3, "algorithm1"), (0, 0.3, "claim1"), (1, 0.4, "claim1"),
                             (1, 0.3, "claim1"))]
    div = {"paraxial_rms_dalpha": 0.0, "exact_rms_dalpha": 0.0, "paraxial_rms_dx_um": 0.0, "exact_rms_dx_um": 0.0}
    optics = lightfields.ParaxialVsExact(tuple(lightfields.OpticsCase(f"c = {k}", 1e-2, 0.0, _lf(k), _lf(k + 1),
                                                                      _lf(k + 2), _lf(k + 3), div)
                                               for k in range(2)), 1.0)
    region = parallax.RegionDisparity("step", 15e-3, 1.0, 1.0, 0.5, True, True, 5.0)
    surf = parallax.SurfaceParallax((parallax.SceneParallax("synthetic-step", 17e-3,
                                                            {"target": _pair(), "display": _pair()}, (region,)),),
                                    1.0, {"synthetic-step": 1.0}, 1e-3, (), RENDERERS)
    border = parallax.BorderDisparity("left", 32e-3, 3.0, 3.0, 2.0)
    step = parallax.StepParallax("step-edge-mirror", _sweep(), {"target": _pair(), "display": _pair()}, (border,),
                                 D, 1.0, {"step-edge-mirror": 1.0}, 1e-3, (), RENDERERS)
    lights = ((-0.02, 0.0), (0.0, 0.0), (0.02, 0.0))
    row = lighting.LightRow("synthetic-step", lights, tuple(_image(k) for k in range(3)),
                            tuple(_image(k + 3) for k in range(3)), (0.1,) * 3, (1.0,) * 3)
    sweep = lighting.CollimatedSweep((row, row), 1.0, (), RENDERERS)
    point = lighting.PointSource("synthetic-step", (5e-3, 1e-2), (_image(0), _image(1)), (_image(2), _image(3)),
                                 (0.1, 0.1), (0.1, 0.1), (1.0, 1.0), 1.0, (), RENDERERS)
    par = parallax.Parallax({"target": _pair(), "display": _pair()}, 1.0, 1.0, 1.0, 1.0)
    rabbits = lighting.RabbitLights(("bunny-front", "bunny-glossy"), lights[:2],
                                    ((_image(0), _image(1)), (_image(2), _image(3))),
                                    ((_image(4), _image(5)), (_image(6), _image(7))), ((0.1, 0.1), (0.1, 0.1)), par,
                                    1.0, RENDERERS)
    aniso = lighting.AnisotropicLights("step-edge-logos", 0.01, 0.002, 0.01, lights[:2], (_image(0), _image(1)),
                                       (_image(2), _image(3)), ((0.1, 0.2),) * 2, ((0.1, 0.2),) * 2, (0.1, 0.1), 1.0,
                                       {"step-edge-logos": 1.0}, 1e-3, (), RENDERERS)
    energy = {"outgoing": 0.9, "pupil": (0.8, 0.0), "lost": {"outside the SLMs": 0.1}}
    plan = {"window_shape": (8, 8), "sample_pitch_m": 4e-6, "oversample": 2}
    judge = wave.DisplayJudge("bunny-front", (0.0, 0.0), (0.0, 0.0), _image(0), _image(1), _image(2),
                              {"geometric": 0.1, "wave": 0.2, "wave_vs_geometric": 0.1},
                              {"geometric": 1.0, "wave": 1.0}, energy, plan, 16, 1.0, (("wave", "16"),))
    return [
        ("fig3", lambda: p_claims.present_claim1(claims.Claim1Layers((layer, layer), 5e-3, 0.007, IV))),
        ("claim2", lambda: p_claims.present_claim2(c2)),
        ("fig5", lambda: p_claims.present_bump_slopes(bumps)),
        ("fig6", lambda: p_lightfields.present_plane_lightfields(lightfields.PlaneLightfields(targets, tuple(pcase)))),
        ("fig9", lambda: p_parallax.present_surface_parallax(surf)),
        ("fig10", lambda: p_lighting.present_collimated_sweep(sweep)),
        ("fig11", lambda: p_lighting.present_point_source(point)),
        ("fig12", lambda: p_lighting.present_rabbit_lights(rabbits)),
        ("fig13", lambda: p_lighting.present_anisotropic_lights(aniso)),
        ("fig14", lambda: p_parallax.present_step_parallax(step)),
        ("fig15", lambda: p_lighting.present_lighting_grid(_lighting_grid())),
        ("fig16", lambda: p_lightfields.present_paraxial_vs_exact(optics)),
        ("fig17", lambda: p_wave.present_wave_study(wave.WaveStudy(f17, 1.0))),
        ("wave-display", lambda: p_wave.present_display_judge(judge)),
    ], {"parallax": par, "sweep": _sweep(), "optics": optics, "point": point}


@pytest.fixture(scope="module")
def inputs(design, fig17_result):
    return _presented(design, fig17_result)


def _check(fig):
    problems = label_problems(fig)
    plt.close(fig)
    assert not problems, problems


REPORT = ("fig3", "claim2", "fig5", "fig6", "fig9", "fig10", "fig11", "fig12", "fig13", "fig14", "fig15", "fig16",
          "fig17", "wave-display")


def test_every_report_section_is_walked(inputs):
    from passive3d.report import SECTIONS

    assert tuple(s.key for s in SECTIONS) == REPORT == tuple(k for k, _ in inputs[0])


@pytest.mark.parametrize("key", REPORT)
def test_report_figures_are_labelled(inputs, key):
    present = dict(inputs[0])[key]
    _check(present().fig)


def _saved(monkeypatch, write, tmp_path):
    """The Figures a ``write_*`` function hands to :func:`passive3d.io.save_figure` / ``figure_bytes``."""
    figs = []
    orig = p3io.figure_bytes

    def keep(fig, fmt="png", dpi=None, tight=False, close=True):
        figs.append(fig)
        return orig(fig, fmt, 20, tight, close)  # drawn (layout errors surface), at a low resolution

    monkeypatch.setattr(p3io, "figure_bytes", keep)
    write(tmp_path)
    assert figs
    return figs


def test_figure_subcommands_write_labelled_figures(design, inputs, fig17_result, monkeypatch, tmp_path):
    extra = inputs[1]
    pairs = (lightfields.LightfieldPair(0.0, _lf(0), _lf(1), 0.1), lightfields.LightfieldPair(0.05, _lf(2), _lf(3), 0.1))
    setup, _ = fig17_result
    writers = {
        "parallax": lambda out: p_parallax.write_parallax(extra["parallax"], out),
        "view-sweep": lambda out: p_parallax.write_view_sweep(extra["sweep"], out),
        "lightfield": lambda out: p_lightfields.write_lightfield_pairs(pairs, out),
        "paraxial-vs-exact": lambda out: p_lightfields.write_paraxial_vs_exact(extra["optics"], out),
        "point-source": lambda out: p_lighting.write_point_source(extra["point"], out, videos=()),
        "lighting-grid": lambda out: p_lighting.write_lighting_grid(_lighting_grid(sampled=True), out, videos=()),
        "wave": lambda out: wave_figures.write_wave_figures(dataclasses.replace(setup), out, dpi=40),
        "nyquist": lambda out: slm_figures.write_nyquist(
            encode_design(design, SlmSettings.from_design(design, max_aliased_fraction=1.0)), out, 0.01, "plane"),
    }
    bad = {}
    for name, write in writers.items():
        out = tmp_path / name
        out.mkdir()
        for fig in _saved(monkeypatch, write, out):
            problems = label_problems(fig)
            if problems:
                bad[name] = problems
        plt.close("all")
    assert not bad, bad


def test_demo_and_scene_figures_are_labelled(design):
    d2 = _design(37e-3)
    _check(design_figures.plot_fig3([design, d2], ["front (c < D)", "behind (c > D)"])[0])
    _check(design_figures.plot_slope_maps(design, slope_report(design), "plane")[0])
    verdict = scene_figures.scene_verdict(design.scene, GEOM, design=False)
    _check(scene_figures.plot_scene_preview(design.scene, GEOM, verdict, ["a note"])[0])
    _check(plot_image(_image(0), title="one image")[0])


def test_global_design_figures_are_labelled(design):
    left, right = np.ones((6, 8)), np.zeros((6, 8))
    _check(global_figures.plot_views({"target": (left, right), "display": (right, left)}, design)[0])
    z = np.repeat([15e-3, 20e-3], 10)
    r = Disparity(np.arange(20) * 1e-4, np.zeros(20), z, 2 * z * 0.2, 2 * z * 0.1)
    _check(global_figures.plot_disparity({"Algorithm 1": r}, 1e-4)[0])


def test_the_checker_finds_what_is_missing():
    fig, axes = plt.subplots(1, 2)
    im = axes[0].imshow(np.zeros((3, 3)))
    fig.colorbar(im, ax=axes[0])
    axes[1].plot([0, 1])
    axes[1].plot([1, 0])
    problems = label_problems(fig)
    plt.close(fig)
    assert len(problems) == 4, problems
