"""A self-contained static HTML report of the paper's figures from the built-in scenes.

:func:`build_report` runs every section of :data:`SECTIONS`; each section's
figure is embedded in ``index.html`` (base64 PNG) and also written beside it,
with its caption and measured numbers. Sections whose parts of passive3d are
missing in this build are listed with the reason instead of failing the report.
"""

from __future__ import annotations

import base64
import html
import io
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from . import __version__
from .designfile import atomic_write_bytes
from .errors import ConfigError
from .viz import report_figures as rf


@dataclass(frozen=True)
class Section:
    """One figure of the paper: its id, title, and the builder that reproduces it."""

    key: str
    title: str
    build: Callable[[dict], "rf.Figure"] | None
    missing: str = ""


SECTIONS: tuple[Section, ...] = (
    Section("fig3", "Fig. 3 - Claim 1 layers for a bas-relief rabbit", rf.fig3_claim1),
    Section("claim2", "Figs. 5-6 and Sec. 6.2 - feasible depths (Claim 2)", rf.claim2_depths),
    Section("fig6", "Fig. 6 - flatland lightfields of planes under the slope bound", None,
            "lightfield figure builder not written yet (the depth numbers are in the Claim 2 section)"),
    Section("fig9", "Fig. 9 - disparity of synthetic surfaces (Algorithm 1)", None,
            "needs the global design's figure functions (design/algorithm1 landed without a report figure)"),
    Section("fig10", "Fig. 10 - collimated light from varying angles (synthetic)", None,
            "needs synthetic gallery scenes designed by Algorithm 1"),
    Section("fig11", "Fig. 11 - point light at varying heights (synthetic)", None,
            "needs synthetic gallery scenes designed by Algorithm 1"),
    Section("fig12", "Fig. 12 - bas-relief rabbit under moving light", rf.fig12_rendering),
    Section("fig13", "Figs. 13-15 - step edge and anisotropic BRDFs", None,
            "needs the step-edge and logo scenes in the gallery"),
    Section("fig16", "Fig. 16 - SLM phase implementation", None, "figure builder not written yet"),
    Section("fig17", "Fig. 17 - geometric vs wave optics", rf.fig17_wave),
)


def _png(fig) -> bytes:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return buf.getvalue()


_CSS = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:1rem auto;padding:0 1rem;color:#222}
figure{margin:0 0 .5rem}img{max-width:100%;border:1px solid #ddd}figcaption{font-size:.92rem;color:#333}
table{border-collapse:collapse;font-size:.88rem;margin:.4rem 0 1.6rem}td{border:1px solid #ddd;padding:.2rem .5rem;vertical-align:top}
.na{color:#955}h2{border-top:1px solid #ccc;padding-top:.8rem}"""


def build_report(outdir: str | Path, only: tuple[str, ...] | None = None) -> Path:
    """Build the report into ``outdir``; returns the path of ``index.html``.

    Parameters
    ----------
    outdir : path
        Output folder (created). ``index.html`` is self-contained; each
        figure is also written as ``<key>.png``.
    only : tuple of str, optional
        Section keys to run (default all).
    """
    outdir = Path(outdir)
    if outdir.exists() and not outdir.is_dir():
        raise ConfigError(f"{outdir} exists and is not a folder")
    keys = {s.key for s in SECTIONS}
    if only:
        bad = sorted(set(only) - keys)
        if bad:
            raise ConfigError(f"unknown report section(s) {', '.join(bad)}; available: {', '.join(sorted(keys))}")
    cache: dict = {}
    parts, missing = [], []
    t_all = time.perf_counter()
    for sec in SECTIONS:
        if only and sec.key not in only:
            continue
        if sec.build is None:
            missing.append((sec, sec.missing))
            continue
        t0 = time.perf_counter()
        try:
            f = sec.build(cache)
        except rf.Unavailable as exc:
            missing.append((sec, str(exc)))
            continue
        png = _png(f.fig)
        atomic_write_bytes(outdir / f"{sec.key}.png", png)
        rows = "".join(f"<tr><td>{html.escape(str(k))}</td><td>{html.escape(str(v))}</td></tr>"
                       for k, v in f.numbers.items())
        rows += f"<tr><td>section time</td><td>{time.perf_counter() - t0:.1f} s</td></tr>"
        parts.append(f'<h2 id="{sec.key}">{html.escape(sec.title)}</h2><figure>'
                     f'<img alt="{html.escape(sec.title)}" src="data:image/png;base64,{base64.b64encode(png).decode()}">'
                     f"<figcaption>{html.escape(f.caption)}</figcaption></figure><table>{rows}</table>")
    na = "".join(f'<li class="na"><b>{html.escape(s.title)}</b>: {html.escape(r)}</li>' for s, r in missing)
    page = (f"<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>passive3d report</title>"
            f"<style>{_CSS}</style></head><body><h1>passive3d: the paper's figures from the built-in scenes</h1>"
            f"<p>passive3d {__version__}; built in {time.perf_counter() - t_all:.0f} s. Numbers are measured "
            f"by this build, not copied from the paper.</p>{''.join(parts)}"
            f"<h2>Not available in this build</h2><ul>{na or '<li>none</li>'}</ul></body></html>")
    index = outdir / "index.html"
    atomic_write_bytes(index, page.encode())
    return index
