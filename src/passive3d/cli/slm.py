"""Commands of the SLM and wave stages: ``slm`` and ``figure wave``."""

from __future__ import annotations

import importlib.util
import math
import time
from pathlib import Path

import click

from ..designfile import load_design
from ..errors import Passive3DError
from ..slm import Lut, Orientation, SlmSettings, encode_design, export_frames, read_lut
from ..slm.errors import SlmError
from ..slm.frames import DEFAULT_MAX_ALIASED, file_digest
from ..slm.handoff import DRIVERS, GREY_SIGNS, calibration_frame, driver_files
from ..units import parse_angle, parse_length, parse_phase
from .paths import OUT_DIR, OUT_FILE


def _shape(text: str | None) -> tuple[int, int] | None:
    if text is None:
        return None
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise SlmError(f"--frame must be WIDTHxHEIGHT in cells, e.g. 1920x1080; got {text!r}") from None
    if w < 2 or h < 2:
        raise SlmError(f"--frame must be at least 2x2 cells, got {text!r}")
    return (h, w)


@click.command("slm")
@click.argument("design_file", metavar="DESIGN")
@click.option("-o", "--out", "out_dir", required=True, type=OUT_DIR,
              help="Output folder for the frames, phase maps, sidecars and Nyquist maps.")
@click.option("--wavelength", default=None, help="Illumination wavelength, e.g. 633nm (default: the design's).")
@click.option("--pitch", default=None, help="SLM cell pitch, e.g. 8um (default: the design's).")
@click.option("--phase-range", default=None,
              help="SLM phase range T at the wavelength, e.g. 6pi (default: the design's).")
@click.option("--lut", "lut_file", default=None, type=click.Path(dir_okay=False),
              help="Grey-to-phase table: 256 rows of phase (rad) or 'grey, phase'.")
@click.option("--levels-per-2pi", type=float, default=None,
              help="Linear table with this many grey levels per 2pi (default: 256 levels over T).")
@click.option("--frame", "frame", default=None, help="Frame size WIDTHxHEIGHT in cells (default: the design's SLM).")
@click.option("--flip-front", default="none", show_default=True, help="Mirror the front frame: none, x, y, xy.")
@click.option("--flip-back", default="none", show_default=True, help="Mirror the back frame: none, x, y, xy.")
@click.option("--front-realisation", type=click.Choice(["reflective", "transmissive"]), default="reflective",
              show_default=True, help="How the front layer is built (recorded physical height).")
@click.option("--max-aliased", type=float, default=DEFAULT_MAX_ALIASED, show_default=True,
              help="Largest fraction of active cells allowed above pi per cell (Eq. 43).")
@click.option("--layers", default="front,back", show_default=True, help="Which layers to export.")
@click.option("--for", "driver", type=click.Choice(DRIVERS), default="raw", show_default=True,
              help="Also write LAYER_DRIVER.png/.npy/.json for this driver: slmsuite (radians for "
                   "SLM.set_phase, wrapped at 2pi; slmsuite flips the sign to grey itself), holoeye "
                   "(2pi over --levels grey levels; radians for showPhasevalues), raw (the frames as above).")
@click.option("--grey-sign", type=click.Choice(GREY_SIGNS), default="rising", show_default=True,
              help="holoeye/raw: the panel's phase delay rises or falls with the grey level "
                   "(check with passive3d slm-calibration).")
@click.option("--levels", type=click.IntRange(2, 256), default=256, show_default=True,
              help="holoeye/slmsuite: grey levels per 2pi.")
def slm_cmd(design_file, out_dir, wavelength, pitch, phase_range, lut_file, levels_per_2pi, frame,
            flip_front, flip_back, front_realisation, max_aliased, layers, driver, grey_sign, levels):
    """Encode DESIGN's layers as 8-bit SLM frames (PNG, BMP), phase maps (.npy) and sidecars."""
    t0 = time.perf_counter()
    design = load_design(design_file)
    g = design.geometry
    lam = parse_length(wavelength) if wavelength is not None else g.wavelength
    p = parse_length(pitch) if pitch is not None else g.slm_pitch
    T = parse_phase(phase_range) if phase_range is not None else g.phase_range
    if lut_file is not None and levels_per_2pi is not None:
        raise SlmError("give either --lut or --levels-per-2pi, not both")
    lut = read_lut(lut_file) if lut_file is not None else Lut.for_range(T, levels_per_2pi) if T > 0 else None
    names = tuple(s.strip() for s in layers.split(",") if s.strip())
    settings = SlmSettings(
        wavelength=lam, pitch=p, phase_range=T, shape=_shape(frame) or g.slm_shape, lut=lut,
        orientation={"front": Orientation.parse(flip_front), "back": Orientation.parse(flip_back)},
        front_realisation=front_realisation, refractive_index=g.refractive_index,
        max_aliased_fraction=max_aliased)
    prov = {"design_file": Path(design_file).name, "design_sha256": file_digest(design_file)}
    if driver == "slmsuite" and grey_sign != "rising":
        raise SlmError("slmsuite sets the grey sign itself (phase 0 -> grey 255); leave --grey-sign out")
    frames = encode_design(design, settings, names, prov)
    extra = {}
    if driver != "raw" or grey_sign != "rising":
        for fr in frames:
            extra.update(driver_files(fr, driver, grey_sign, levels))
    written = export_frames(frames, out_dir, extra=extra)
    for fr in frames:
        ny = fr.nyquist
        click.echo(f"{fr.layer}: {fr.grey.shape[1]}x{fr.grey.shape[0]} cells, wrap {fr.encoded.period / math.pi:.4g} pi, "
                   f"grey {fr.sidecar['quantisation']['grey_min']}-{fr.sidecar['quantisation']['grey_max']}, "
                   f"max step {ny.max_ratio_active:.3g} pi in the active window "
                   f"({ny.aliased_fraction_active:.3%} above pi; whole frame {ny.aliased_fraction:.3%})")
    click.echo(f"wrote {len(written)} files to {out_dir} in {time.perf_counter() - t0:.2f} s")


@click.command("slm-calibration")
@click.option("-o", "--output", type=OUT_FILE, required=True, help="PNG of the calibration frame.")
@click.option("--frame", "frame", default="1920x1080", show_default=True, help="Frame size WIDTHxHEIGHT in cells.")
@click.option("--period", type=click.IntRange(2, None), default=8, show_default=True,
              help="Grating period in cells.")
@click.option("--grey-sign", type=click.Choice(GREY_SIGNS), default="rising", show_default=True,
              help="Encode for a panel whose phase delay rises or falls with the grey level.")
@click.option("--levels", type=click.IntRange(2, 256), default=256, show_default=True,
              help="Grey levels per 2pi.")
def calibration_cmd(output, frame, period, grey_sign, levels):
    """A blazed grating toward +x (columns) with a marked corner at pixel (0, 0), to show on a panel."""
    from ..io import atomic_write_bytes
    from ..slm.png import encode_png

    grey = calibration_frame(_shape(frame), period=period, levels=levels, sign=grey_sign)
    atomic_write_bytes(output, encode_png(grey))
    other = "falling" if grey_sign == "rising" else "rising"
    click.echo(f"wrote {output}: {grey.shape[1]}x{grey.shape[0]} cells, period {period} cells, {levels} levels per 2pi, "
               f"encoded for a {grey_sign} panel")
    click.echo("  on the panel: the first order goes toward +x (increasing columns) if the panel is "
               f"{grey_sign}, toward -x if it is {other}; the flat corner mark (a square with a bar along "
               "row 0) stays in the zero order at pixel (0, 0)")


@click.command("wave")
@click.option("-o", "--out", "out_dir", required=True, type=OUT_DIR,
              help="Output folder for fig17.png, wave_chromatic.png and fig17.json.")
@click.option("--pitches", default="1um,8um,24um", show_default=True, help="SLM pitches to compare.")
@click.option("--delta-a", default="1deg", show_default=True, help="Angular resolution of the source.")
@click.option("--phase-range", default="6pi", show_default=True, help="SLM phase range T at 633 nm.")
@click.option("--dpi", type=int, default=110, show_default=True)
def wave_cmd(out_dir, pitches, delta_a, phase_range, dpi):
    """Geometric vs wave optics of a quadratic surface (paper figure 17) and chromatic lobes of wrapping."""
    from ..viz.wave_figures import write_wave_figures
    from ..wave.fig17 import Fig17Setup

    try:
        ps = tuple(parse_length(s.strip()) for s in pitches.split(",") if s.strip())
    except Passive3DError as exc:
        raise SlmError(f"--pitches: {exc}") from None
    setup = Fig17Setup(delta_a=parse_angle(delta_a), phase_range=parse_phase(phase_range), pitches=ps)
    summary = write_wave_figures(setup, Path(out_dir), dpi=dpi)
    for k, v in summary["tv_distance"].items():
        click.echo(f"{k:>12}: TV distance to geometric optics {v:.3f}, stray light {summary['stray_fraction'][k]:.3f}")
    click.echo(f"wrote {', '.join(summary['files'])} to {out_dir}")


def _figure_group():
    """The ``figure`` group of ``passive3d.cli.figure`` if that module exists, else None."""
    if importlib.util.find_spec(f"{__package__}.figure") is None:
        return None
    from . import figure as figure_module

    return getattr(figure_module, "figure", None)


_group = _figure_group()
if _group is not None:
    _group.add_command(wave_cmd)
    COMMANDS = [slm_cmd, calibration_cmd]
else:
    figure_wave_cmd = click.Command("figure-wave", callback=wave_cmd.callback, params=wave_cmd.params,
                                    help=wave_cmd.help)
    COMMANDS = [slm_cmd, calibration_cmd, figure_wave_cmd]
