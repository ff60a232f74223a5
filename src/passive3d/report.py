"""A self-contained static HTML report of the paper's figures from the built-in scenes.

Every section of :data:`SECTIONS` is an experiment of
:mod:`passive3d.experiments` (the numbers and images) and a presenter of
:mod:`passive3d.viz.presenters` (the figure and its caption).
:func:`run_report` computes them; :func:`write_report` embeds each figure in
``index.html`` (base64 PNG) and writes it beside it as ``<key>.png``, with
its caption and measured numbers; ``report.json`` holds the same numbers for
machines. A section whose computation fails shows a note saying so in its
place; the other sections are unaffected. The files are written as one
set (:func:`passive3d.io.atomic_write_set`): a reader sees the old report or
the new one, never a mix.

With a Dask client (``passive3d report --workers N`` or ``--scheduler
ADDR``), every section is one task (:func:`section_task`, through
:func:`passive3d.sweep.run_tasks`): a worker builds its own
:class:`~passive3d.experiments.context.Context` from the profile, runs the
experiment and the presenter, and sends back the result, the caption, the
numbers and the PNG (not the matplotlib figure). Sections then share no
design cache, so a design two sections use is made twice; the numbers are
the serial run's, the timings apart.
"""

from __future__ import annotations

import base64
import html
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from . import __version__  # noqa: E402
from .errors import ConfigError  # noqa: E402
from .experiments import claims, lightfields, lighting, parallax, wave  # noqa: E402
from .experiments.context import PROFILES, Context, Profile  # noqa: E402
from .geometry import synthetic  # noqa: E402
from .io import atomic_write_set, figure_bytes  # noqa: E402
from .progress import Progress, Steps  # noqa: E402
from .sweep import run_tasks  # noqa: E402
from .viz.presenters import claims as p_claims  # noqa: E402
from .viz.presenters import lightfields as p_lightfields  # noqa: E402
from .viz.presenters import lighting as p_lighting  # noqa: E402
from .viz.presenters import parallax as p_parallax  # noqa: E402
from .viz.presenters import wave as p_wave  # noqa: E402
from .viz.presenters.common import Figure  # noqa: E402


@dataclass(frozen=True)
class Section:
    """One figure of the paper: its id, title, experiment ``run(ctx, profile, progress)`` and ``present(result)``.

    ``progress`` is the experiment's own ``progress(done, total)`` callback
    (:mod:`passive3d.progress`; None: nothing reported), handed to its loop
    where it has one.
    """

    key: str
    title: str
    run: Callable[[Context, Profile, Progress | None], object]
    present: Callable[[object], Figure]


def _fig16(ctx: Context, p: Profile, progress: Progress | None = None) -> lightfields.ParaxialVsExact:
    geo = synthetic()
    D = geo.layer_distance
    return lightfields.paraxial_vs_exact(geo, tuple(f * D for f in p.fig16_depths), p.fig16_angles_deg,
                                         progress=progress)


SECTIONS: tuple[Section, ...] = (
    Section("fig3", "Fig. 3 - Claim 1 layers for a bas-relief rabbit",
            lambda ctx, p, progress=None: claims.claim1_layers(ctx), p_claims.present_claim1),
    Section("claim2", "Sec. 6.2 - feasible depths (Claim 2)",
            lambda ctx, p, progress=None: claims.claim2_depths(ctx), p_claims.present_claim2),
    Section("fig5", "Fig. 5 - slopes of a target with bumps, cropped, and on the back layer",
            lambda ctx, p, progress=None: claims.bump_slopes(ctx), p_claims.present_bump_slopes),
    Section("fig6", "Fig. 6 - flatland lightfields of planes under the slope bound",
            lambda ctx, p, progress=None: lightfields.plane_lightfields(ctx, p.lightfield_rays, progress),
            p_lightfields.present_plane_lightfields),
    Section("fig9", "Fig. 9 - disparity of synthetic surfaces (Algorithm 1)",
            lambda ctx, p, progress=None: parallax.surface_parallax(ctx, p.synthetic_scenes, progress),
            p_parallax.present_surface_parallax),
    Section("fig10", "Fig. 10 - collimated light from varying angles (synthetic)",
            lambda ctx, p, progress=None: lighting.collimated_sweep(ctx, p.synthetic_scenes, p.n_lights, progress),
            p_lighting.present_collimated_sweep),
    Section("fig11", "Fig. 11 - point light at varying heights (synthetic)",
            lambda ctx, p, progress=None: lighting.synthetic_point_source(ctx, p.synthetic_scenes[0], p.heights,
                                                                          progress),
            p_lighting.present_point_source),
    Section("fig12", "Fig. 12 - bas-relief rabbits under moving light",
            lambda ctx, p, progress=None: lighting.rabbit_lights(ctx, progress=progress),
            p_lighting.present_rabbit_lights),
    Section("fig13", "Fig. 13 - step edge with anisotropic BRDFs",
            lambda ctx, p, progress=None: lighting.anisotropic_lights(ctx, progress=progress),
            p_lighting.present_anisotropic_lights),
    Section("fig14", "Fig. 14 - mirror step edge: view sweep and parallax",
            lambda ctx, p, progress=None: parallax.step_parallax(ctx, p.n_views, progress=progress),
            p_parallax.present_step_parallax),
    Section("fig15", "Fig. 15 - character on a stage under a grid of lights",
            lambda ctx, p, progress=None: lighting.character_lighting_grid(ctx, p.n_lights, progress=progress),
            p_lighting.present_lighting_grid),
    Section("fig16", "Fig. 16 - paraxial vs exact ray tracing", _fig16, p_lightfields.present_paraxial_vs_exact),
    Section("fig17", "Fig. 17 - geometric vs wave optics",
            lambda ctx, p, progress=None: wave.wave_study(ctx, p.fig17_dots), p_wave.present_wave_study),
    Section("wave-display", "The whole display in wave optics: bunny-front against its target",
            lambda ctx, p, progress=None: wave.display_judge(ctx, "bunny-front", p.wave_directions,
                                                             progress=progress),
            p_wave.present_display_judge),
)

#: Figure resolution of the embedded PNGs (dots per inch).
DPI = 90


@dataclass(frozen=True)
class Outcome:
    """One section's run: ``status`` "ok" (with the experiment's result, figure and PNG) or "failed"."""

    section: Section
    status: str
    seconds: float = 0.0
    result: object = None
    figure: Figure | None = None
    png: bytes | None = None
    reason: str = ""


@dataclass(frozen=True)
class ReportRun:
    """The sections run by :func:`run_report`, under ``profile``, and the seconds they took."""

    profile: Profile
    outcomes: tuple[Outcome, ...]
    seconds: float

    def __getitem__(self, key: str) -> Outcome:
        return next(o for o in self.outcomes if o.section.key == key)


def _check_keys(only) -> None:
    keys = [s.key for s in SECTIONS]
    bad = sorted(set(only or ()) - set(keys))
    if bad:
        raise ConfigError(f"unknown report section(s) {', '.join(bad)}; available: {', '.join(keys)}")


def run_section(sec: Section, ctx: Context, profile: Profile, progress: Progress | None = None) -> Outcome:
    """Run one section's experiment and presenter; a failure is recorded, not raised.

    Parameters
    ----------
    sec : Section
    ctx : Context
        Shared by every section (designs and hit tables are reused).
    profile : Profile
    progress : callable(done, total), optional
        The experiment's loop (:class:`Section`; :mod:`passive3d.progress`).

    Returns
    -------
    Outcome
    """
    t0 = time.perf_counter()
    try:
        result = sec.run(ctx, profile, progress)
        fig = sec.present(result)
        png = figure_bytes(fig.fig, "png", dpi=DPI)
    except Exception as exc:  # one failing section must not take the report down
        plt.close("all")
        return Outcome(sec, "failed", reason=f"{type(exc).__name__}: {exc}")
    return Outcome(sec, "ok", time.perf_counter() - t0, result, fig, png)


def section_task(key: str, quick: bool = False) -> dict:
    """One section run in a fresh context, as a picklable record (a Dask task of :func:`run_report`).

    Parameters
    ----------
    key : str
        The section's key in :data:`SECTIONS`.
    quick : bool
        The profile (see :func:`run_report`).

    Returns
    -------
    dict
        ``status``, ``seconds``, ``result``, ``caption``, ``numbers``,
        ``png`` and ``reason`` of its :class:`Outcome` (no matplotlib figure).
    """
    profile = PROFILES["quick" if quick else "full"]
    sec = next(s for s in SECTIONS if s.key == key)
    o = run_section(sec, Context.from_profile(profile), profile)
    return {"status": o.status, "seconds": o.seconds, "result": o.result, "png": o.png, "reason": o.reason,
            "caption": o.figure.caption if o.figure else None, "numbers": o.figure.numbers if o.figure else None}


def _outcome(sec: Section, rec: dict) -> Outcome:
    fig = Figure(None, rec["caption"], rec["numbers"]) if rec["status"] == "ok" else None
    return Outcome(sec, rec["status"], rec["seconds"], rec["result"], fig, rec["png"], rec["reason"])


def run_report(only: tuple[str, ...] | None = None, quick: bool = False,
               progress: Progress | None = None,
               on_section: Callable[[str], Progress | None] | None = None,
               client: object | None = None) -> ReportRun:
    """Compute the report's sections (no files written).

    Parameters
    ----------
    only : tuple of str, optional
        Section keys to run (default all).
    quick : bool
        Use the reduced sampling profile (:data:`passive3d.experiments.context.PROFILES` ``"quick"``):
        fewer rays, lights, views and scenes, for tests and previews.
    progress : callable(done, total), optional
        Told the sections done of those run (:mod:`passive3d.progress`).
    on_section : callable(str) -> progress or None, optional
        Called with each section's key before it runs; what it returns is
        that section's own ``progress(done, total)`` (its inner loop).
    client : distributed.Client, optional
        Run every section as a Dask task (:func:`section_task`); their
        outcomes carry no matplotlib figure (``figure.fig`` is None), and
        ``on_section`` is not called (the sections' loops run on the workers).

    Returns
    -------
    ReportRun
    """
    _check_keys(only)
    profile = PROFILES["quick" if quick else "full"]
    sections = [sec for sec in SECTIONS if not only or sec.key in only]
    t_all = time.perf_counter()
    if client is not None:
        keys = [sec.key for sec in sections]
        recs = run_tasks(section_task, keys, client, progress=progress, common={"quick": quick})
        outcomes = [_outcome(sec, rec) for sec, rec in zip(sections, recs)]
        return ReportRun(profile, tuple(outcomes), time.perf_counter() - t_all)
    ctx = Context.from_profile(profile)
    steps = Steps(progress, len(sections))
    outcomes = []
    for sec in sections:
        inner = on_section(sec.key) if on_section is not None else None
        outcomes.append(run_section(sec, ctx, profile, inner))
        steps.advance()
    return ReportRun(profile, tuple(outcomes), time.perf_counter() - t_all)


_CSS = """body{font-family:system-ui,sans-serif;max-width:1150px;margin:1rem auto;padding:0 1rem;color:#222;line-height:1.4}
figure{margin:0 0 .5rem}img{max-width:100%;border:1px solid #ddd}figcaption{font-size:.92rem;color:#333;margin:.3rem 0}
table{border-collapse:collapse;font-size:.86rem;margin:.4rem 0 1.6rem;width:100%}td{border:1px solid #ddd;padding:.2rem .5rem;vertical-align:top}
td:first-child{width:32%;color:#444}.note{background:#fff4f0;border-left:4px solid #c64;padding:.5rem .8rem;margin:.5rem 0 1.5rem}
h2{border-top:1px solid #ccc;padding-top:.8rem}nav ol{columns:2;font-size:.92rem}.meta{color:#555;font-size:.9rem}"""


def _section_html(o: Outcome) -> str:
    sec = o.section
    if o.status != "ok":
        note = f"This section failed to build in this run ({o.reason}). The other sections are unaffected."
        body = f'<p class="note">{html.escape(note)}</p>'
    else:
        f = o.figure
        rows = "".join(f"<tr><td>{html.escape(str(k))}</td><td>{html.escape(str(v))}</td></tr>"
                       for k, v in f.numbers.items())
        rows += f"<tr><td>section time</td><td>{o.seconds:.1f} s</td></tr>"
        b64 = base64.b64encode(o.png).decode()
        body = (f'<figure><img alt="{html.escape(sec.title)}" src="data:image/png;base64,{b64}">'
                f"<figcaption>{html.escape(f.caption)}</figcaption></figure><table>{rows}</table>")
    return f'<section id="{sec.key}"><h2>{html.escape(sec.title)}</h2>{body}</section>'


def _summary(o: Outcome) -> dict:
    if o.status != "ok":
        return {"status": o.status, "reason": o.reason}
    return {"status": "ok", "seconds": o.seconds,
            "numbers": {str(k): str(v) for k, v in o.figure.numbers.items()}, "caption": o.figure.caption}


def _page(run: ReportRun) -> str:
    profile = run.profile
    n_pos, n_dir = profile.reference_sampling
    absent = [o.section.key for o in run.outcomes if o.status != "ok"]
    toc = "".join(f'<li><a href="#{o.section.key}">{html.escape(o.section.title)}</a></li>' for o in run.outcomes)
    n = len(run.outcomes)
    return (f"<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"><title>passive3d report</title>"
            f"<style>{_CSS}</style></head><body><h1>passive3d: the paper's figures from the built-in scenes</h1>"
            f"<p class=\"meta\">passive3d {html.escape(__version__)}; profile <b>{profile.name}</b> "
            f"(telecentric paraxial images by the converged hit-plane estimator, others by the reference at "
            f"{n_pos}x{n_pos} positions x {n_dir}x{n_dir} directions per dot; Algorithm 1 ADMM tolerance "
            f"{profile.admm_tol:g}); "
            f"built in {run.seconds:.0f} s. All numbers are measured by this build, not copied from the paper; "
            f"timings were taken on whatever machine built the report and include other load on it. "
            f"{n - len(absent)} of {n} sections built"
            f"{'; see the notes in ' + ', '.join(absent) if absent else ''}.</p>"
            f"<nav><ol>{toc}</ol></nav>{''.join(_section_html(o) for o in run.outcomes)}</body></html>")


def write_report(outdir: str | Path, run: ReportRun) -> Path:
    """Write ``index.html``, one ``<key>.png`` per built section and ``report.json`` into ``outdir``.

    Parameters
    ----------
    outdir : path
        Output folder (created).
    run : ReportRun
        From :func:`run_report`.

    Returns
    -------
    Path
        Of ``index.html``.
    """
    outdir = Path(outdir)
    files = {f"{o.section.key}.png": o.png for o in run.outcomes if o.status == "ok"}
    meta = {"version": __version__, "profile": run.profile.name, "seconds": run.seconds,
            "sections": {o.section.key: _summary(o) for o in run.outcomes}}
    files["report.json"] = (json.dumps(meta, indent=1) + "\n").encode()
    files["index.html"] = _page(run).encode()
    atomic_write_set(outdir, files)
    return outdir / "index.html"


def build_report(outdir: str | Path, only: tuple[str, ...] | None = None, quick: bool = False,
                 progress: Progress | None = None,
                 on_section: Callable[[str], Progress | None] | None = None,
                 client: object | None = None) -> Path:
    """Build the report into ``outdir``; returns the path of ``index.html``.

    Parameters
    ----------
    outdir : path
        Output folder (created). ``index.html`` is self-contained; each
        figure is also written as ``<key>.png`` and the numbers as ``report.json``.
    only : tuple of str, optional
        Section keys to run (default all).
    quick : bool
        Use the reduced sampling profile (see :func:`run_report`).
    progress : callable(done, total), optional
        Told the sections done (:func:`run_report`).
    on_section : callable(str) -> progress or None, optional
        Called with each section's key before it runs; returns its inner loop's callback (:func:`run_report`).
    client : distributed.Client, optional
        Run the sections as Dask tasks (see :func:`run_report`).

    Returns
    -------
    Path
    """
    outdir = Path(outdir)
    if outdir.exists() and not outdir.is_dir():
        raise ConfigError(f"{outdir} exists and is not a folder")
    _check_keys(only)
    outdir.mkdir(parents=True, exist_ok=True)
    return write_report(outdir, run_report(only, quick, progress, on_section, client))
