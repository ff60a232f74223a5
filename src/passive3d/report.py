"""A self-contained static HTML report of the paper's figures from the built-in scenes.

:func:`build_report` runs every section of :data:`SECTIONS`; each section's
figure is embedded in ``index.html`` (base64 PNG) and also written beside it
as ``<key>.png``, with its caption and measured numbers; ``report.json``
holds the same numbers for machines. A section whose part of passive3d is
missing, or whose computation fails, shows a note saying so in its place;
the other sections are unaffected. Every file is written atomically.
"""

from __future__ import annotations

import base64
import html
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from . import __version__
from .io import atomic_write_bytes, figure_bytes
from .errors import ConfigError
from .viz import report_figures as rf


@dataclass(frozen=True)
class Section:
    """One figure of the paper: its id, title, and the builder that reproduces it."""

    key: str
    title: str
    build: Callable[[rf.Context], rf.Figure] | None
    missing: str = ""


SECTIONS: tuple[Section, ...] = (
    Section("fig3", "Fig. 3 - Claim 1 layers for a bas-relief rabbit", rf.fig3_claim1),
    Section("claim2", "Sec. 6.2 - feasible depths (Claim 2)", rf.claim2_depths),
    Section("fig5", "Fig. 5 - slopes of a target with bumps, cropped, and on the back layer", rf.fig5_slopes),
    Section("fig6", "Fig. 6 - flatland lightfields of planes under the slope bound", rf.fig6_lightfields),
    Section("fig9", "Fig. 9 - disparity of synthetic surfaces (Algorithm 1)", rf.fig9_parallax),
    Section("fig10", "Fig. 10 - collimated light from varying angles (synthetic)", rf.fig10_collimated),
    Section("fig11", "Fig. 11 - point light at varying heights (synthetic)", rf.fig11_point_light),
    Section("fig12", "Fig. 12 - bas-relief rabbits under moving light", rf.fig12_rendering),
    Section("fig13", "Fig. 13 - step edge with anisotropic BRDFs", rf.fig13_anisotropic),
    Section("fig14", "Fig. 14 - mirror step edge: view sweep and parallax", rf.fig14_step_mirror),
    Section("fig15", "Fig. 15 - character on a stage under a grid of lights", rf.fig15_lighting_grid),
    Section("fig16", "Fig. 16 - paraxial vs exact ray tracing", rf.fig16_paraxial),
    Section("fig17", "Fig. 17 - geometric vs wave optics", rf.fig17_wave),
)

#: Figure resolution of the embedded PNGs (dots per inch).
DPI = 90


def _png(fig) -> bytes:
    return figure_bytes(fig, "png", dpi=DPI)


_CSS = """body{font-family:system-ui,sans-serif;max-width:1150px;margin:1rem auto;padding:0 1rem;color:#222;line-height:1.4}
figure{margin:0 0 .5rem}img{max-width:100%;border:1px solid #ddd}figcaption{font-size:.92rem;color:#333;margin:.3rem 0}
table{border-collapse:collapse;font-size:.86rem;margin:.4rem 0 1.6rem;width:100%}td{border:1px solid #ddd;padding:.2rem .5rem;vertical-align:top}
td:first-child{width:32%;color:#444}.note{background:#fff4f0;border-left:4px solid #c64;padding:.5rem .8rem;margin:.5rem 0 1.5rem}
h2{border-top:1px solid #ccc;padding-top:.8rem}nav ol{columns:2;font-size:.92rem}.meta{color:#555;font-size:.9rem}"""


def _section_html(sec: Section, body: str) -> str:
    return f'<section id="{sec.key}"><h2>{html.escape(sec.title)}</h2>{body}</section>'


def _note(text: str) -> str:
    return f'<p class="note">{html.escape(text)}</p>'


def build_report(outdir: str | Path, only: tuple[str, ...] | None = None, quick: bool = False,
                 progress: Callable[[str], None] | None = None) -> Path:
    """Build the report into ``outdir``; returns the path of ``index.html``.

    Parameters
    ----------
    outdir : path
        Output folder (created). ``index.html`` is self-contained; each
        figure is also written as ``<key>.png`` and the numbers as ``report.json``.
    only : tuple of str, optional
        Section keys to run (default all).
    quick : bool
        Use the reduced sampling profile (:data:`passive3d.viz.report_figures.PROFILES` ``"quick"``):
        fewer rays, lights, views and scenes, for tests and previews.
    progress : callable(str), optional
        Called with each section's key before it runs.
    """
    outdir = Path(outdir)
    if outdir.exists() and not outdir.is_dir():
        raise ConfigError(f"{outdir} exists and is not a folder")
    keys = [s.key for s in SECTIONS]
    if only:
        bad = sorted(set(only) - set(keys))
        if bad:
            raise ConfigError(f"unknown report section(s) {', '.join(bad)}; available: {', '.join(keys)}")
    outdir.mkdir(parents=True, exist_ok=True)
    profile = rf.PROFILES["quick" if quick else "full"]
    ctx = rf.Context(profile, outdir)
    parts, summary, toc = [], {}, []
    t_all = time.perf_counter()
    for sec in SECTIONS:
        if only and sec.key not in only:
            continue
        toc.append(f'<li><a href="#{sec.key}">{html.escape(sec.title)}</a></li>')
        if progress is not None:
            progress(sec.key)
        if sec.build is None:
            parts.append(_section_html(sec, _note(f"Not available in this build: {sec.missing}")))
            summary[sec.key] = {"status": "unavailable", "reason": sec.missing}
            continue
        t0 = time.perf_counter()
        try:
            f = sec.build(ctx)
            png = f.png if f.png is not None else _png(f.fig)
        except rf.Unavailable as exc:
            parts.append(_section_html(sec, _note(f"Not available in this build: {exc}")))
            summary[sec.key] = {"status": "unavailable", "reason": str(exc)}
            continue
        except Exception as exc:  # one failing section must not take the report down
            import matplotlib.pyplot as plt

            plt.close("all")
            msg = f"{type(exc).__name__}: {exc}"
            parts.append(_section_html(sec, _note(f"This section failed to build in this run ({msg}). "
                                                  "The other sections are unaffected.")))
            summary[sec.key] = {"status": "failed", "reason": msg}
            continue
        secs = time.perf_counter() - t0
        atomic_write_bytes(outdir / f"{sec.key}.png", png)
        rows = "".join(f"<tr><td>{html.escape(str(k))}</td><td>{html.escape(str(v))}</td></tr>"
                       for k, v in f.numbers.items())
        rows += f"<tr><td>section time</td><td>{secs:.1f} s</td></tr>"
        b64 = base64.b64encode(png).decode()
        parts.append(_section_html(
            sec, f'<figure><img alt="{html.escape(sec.title)}" src="data:image/png;base64,{b64}">'
                 f"<figcaption>{html.escape(f.caption)}</figcaption></figure><table>{rows}</table>"))
        summary[sec.key] = {"status": "ok", "seconds": secs, "numbers": {str(k): str(v) for k, v in f.numbers.items()},
                            "caption": f.caption}
    total = time.perf_counter() - t_all
    n_pos, n_dir = profile.reference_sampling
    absent = [s for s, v in summary.items() if v["status"] != "ok"]
    page = (f"<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"><title>passive3d report</title>"
            f"<style>{_CSS}</style></head><body><h1>passive3d: the paper's figures from the built-in scenes</h1>"
            f"<p class=\"meta\">passive3d {html.escape(__version__)}; profile <b>{profile.name}</b> "
            f"(telecentric paraxial images by the converged hit-plane estimator, others by the reference at "
            f"{n_pos}x{n_pos} positions x {n_dir}x{n_dir} directions per dot; Algorithm 1 ADMM tolerance "
            f"{profile.admm_tol:g}); "
            f"built in {total:.0f} s. All numbers are measured by this build, not copied from the paper; "
            f"timings were taken on whatever machine built the report and include other load on it. "
            f"{len(summary) - len(absent)} of {len(summary)} sections built"
            f"{'; see the notes in ' + ', '.join(absent) if absent else ''}.</p>"
            f"<nav><ol>{''.join(toc)}</ol></nav>{''.join(parts)}</body></html>")
    meta = {"version": __version__, "profile": profile.name, "seconds": total, "sections": summary}
    atomic_write_bytes(outdir / "report.json", (json.dumps(meta, indent=1) + "\n").encode())
    index = outdir / "index.html"
    atomic_write_bytes(index, page.encode())
    return index
