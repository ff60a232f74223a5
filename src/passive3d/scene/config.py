"""Scene files: TOML with units, a strict schema and messages that say how to fix them.

The schema is documented in ``docs/scene-file.md``. Parsing has two stages:

1. :func:`parse_scene_config` checks a mapping (types, units, ranges,
   unknown keys) and returns a :class:`SceneSpec` of SI values. It touches no
   file but the TOML itself.
2. :func:`build_scene` runs the size guard from the spec's shapes (and
   file headers), then loads the sources and returns a :class:`LoadedScene`
   with the :class:`~passive3d.scene.Scene`, its display and a report.

Every problem raises :class:`~passive3d.errors.ConfigError` (schema) or
:class:`~passive3d.errors.SceneError` (content) whose message starts with the
file name and the key path, e.g. ``scene.toml: depth.range[0]: ...``.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from ..brdf import LOBES, Brdf
from ..errors import ConfigError, Passive3DError, SceneError
from ..geometry import DisplayGeometry, geometry_from_config
from ..grid import Grid
from . import checks
from .core import Scene, make_scene
from .guard import check_fits, estimate_memory
from .heightmap import (
    ARRAY_SUFFIXES,
    IMAGE_SUFFIXES,
    depth_from_range,
    depth_from_scale,
    height_file_shape,
    read_height_values,
    resample,
)
from .labels import image_mask, read_material_map, text_mask
from .mesh import MESH_SUFFIXES, VIEW_AXES, MeshPlacement, MeshReport, mesh_height_field, read_mesh
from .occlusion import OcclusionReport, occlusion_report

#: Plausible ranges; values outside are almost always a unit slip (mm vs m).
DOT_SIZE_RANGE = (1e-6, 10e-3)
SCENE_SIZE_RANGE = (1e-5, 1.0)
DEPTH_RANGE = (1e-4, 1.0)
SAMPLES_PER_DOT_RANGE = (1, 64)
MAX_BRDFS = 256
#: Largest scene file read (bytes): a scene file is a few kB of keys.
MAX_SCENE_FILE_BYTES = 1 << 20
#: Deepest nesting of tables and arrays in a scene file (the schema needs 3).
MAX_NESTING = 16
#: Pixel pitch of a height map (m): below any SLM cell to a 1 cm pixel.
PIXEL_PITCH_RANGE = (1e-7, 1e-2)
#: Mesh scale (m per mesh unit): 1 nm to 10 m per unit.
MESH_SCALE_RANGE = (1e-9, 10.0)
#: Offsets of label centres and image depth offsets from the axis / the front layer (m).
MAX_OFFSET = 1.0
#: Design methods a scene file may name (the registry of passive3d.design.methods, and "auto").
DESIGN_METHODS = ("auto", "claim1", "algorithm1", "refined")
DEPTH_SOURCES = ("plane", "steps", "image", "array", "mesh")
DESIGN_METHODS_HINT = ("claim1", "algorithm1")

_TOP_KEYS = ("scene", "depth", "brdf", "materials", "display", "design")
_SCENE_KEYS = ("name", "description", "dot_size", "samples_per_dot", "size")
_DEPTH_KEYS = {
    "plane": ("source", "depth", "smooth"),
    "steps": ("source", "depths", "axis", "smooth"),
    "image": ("source", "file", "range", "scale", "offset", "encoding", "value_range", "pixel_pitch", "smooth"),
    "array": ("source", "file", "range", "scale", "offset", "encoding", "value_range", "pixel_pitch", "smooth"),
    "mesh": ("source", "file", "toward_viewer", "scale", "near", "range", "holes", "background", "smooth"),
}
_BRDF_KEYS = ("name", "lobe", "beta", "beta_x", "beta_y")
_MATERIAL_KEYS = ("default", "map", "palette", "crop", "label")
_LABEL_KEYS = ("text", "image", "brdf", "center", "height", "width", "invert")
_DESIGN_KEYS = ("method",)


# -- a [near, far] depth pair -------------------------------------------------

def _depth_pair(value: Any, path: str) -> tuple[float, float]:
    items = checks.items(value, 2, path, '["33 mm", "35 mm"]')
    near = checks.length(items[0], f"{path}[0]", *DEPTH_RANGE, what="depth")
    far = checks.length(items[1], f"{path}[1]", *DEPTH_RANGE, what="depth")
    if near > far:
        raise checks.fail(path, f"near ({items[0]!r}) must not be farther than far ({items[1]!r}); "
                                "write [near, far]")
    return near, far


# -- the parsed spec -------------------------------------------------------------

@dataclass(frozen=True)
class DepthSpec:
    """A depth source with its SI parameters (see docs/scene-file.md, [depth])."""

    source: str
    options: dict = field(default_factory=dict)


@dataclass(frozen=True)
class LabelSpec:
    """A text or logo label painting one BRDF onto the material map."""

    brdf: str
    text: str | None = None
    image: Path | None = None
    center: tuple[float, float] = (0.0, 0.0)  # (x, y) in m
    height: float | None = None
    width: float | None = None
    invert: bool = False


@dataclass(frozen=True)
class SceneSpec:
    """A validated scene file, in SI units; no source has been loaded yet."""

    name: str
    description: str
    dot_size: float
    samples_per_dot: int
    size: tuple[float, float] | None
    depth: DepthSpec
    brdfs: tuple[Brdf, ...]
    default_brdf: str
    material_map: Path | None
    palette: tuple[str, ...] | None
    crop: bool
    labels: tuple[LabelSpec, ...]
    geometry: DisplayGeometry
    method: str | None
    source_file: str = "scene"


def _parse_depth(raw: Any, base: Path) -> DepthSpec:
    t = checks.table(raw, "depth")
    source = checks.choice(checks.require(t, "source", "depth", '"plane"'), DEPTH_SOURCES, "depth.source")
    checks.reject_unknown(t, _DEPTH_KEYS[source], "depth")
    o: dict[str, Any] = {}
    if source == "plane":
        o["depth"] = checks.length(checks.require(t, "depth", "depth", '"34 mm"'), "depth.depth", *DEPTH_RANGE, what="depth")
    elif source == "steps":
        items = checks.items(checks.require(t, "depths", "depth", '["33 mm", "37 mm"]'), None, "depth.depths",
                             '["33 mm", "37 mm"]')
        if not 1 <= len(items) <= 64:
            raise checks.fail("depth.depths", f"needs 1 to 64 depths, got {len(items)}")
        o["depths"] = tuple(checks.length(v, f"depth.depths[{i}]", *DEPTH_RANGE, what="depth")
                            for i, v in enumerate(items))
        o["axis"] = checks.choice(t.get("axis", "x"), ("x", "y"), "depth.axis")
    elif source in ("image", "array"):
        suffixes = IMAGE_SUFFIXES if source == "image" else ARRAY_SUFFIXES
        example = '"relief.png"' if source == "image" else '"relief.npy"'
        o["file"] = checks.file_path(checks.require(t, "file", "depth", example), "depth.file", base, suffixes)
        has_range = "range" in t
        has_scale = "scale" in t or "offset" in t
        if has_range == has_scale:
            raise ConfigError(
                "depth: give either range = [near, far] (values mapped linearly onto it) or "
                "scale and offset (depth = offset ± scale·value), not " + ("both" if has_range else "neither"))
        if has_range:
            o["range"] = _depth_pair(t["range"], "depth.range")
        else:
            if "scale" not in t or "offset" not in t:
                missing = "scale" if "scale" not in t else "offset"
                raise ConfigError(f"depth.{missing}: missing; scale and offset come together, "
                                  'e.g. scale = "1 um" and offset = "34 mm"')
            o["scale"] = checks.length(t["scale"], "depth.scale", -MAX_OFFSET, MAX_OFFSET, what="depth scale")
            o["offset"] = checks.length(t["offset"], "depth.offset", -MAX_OFFSET, MAX_OFFSET, what="depth offset")
        o["encoding"] = checks.choice(t.get("encoding", "height" if source == "image" else "depth"),
                                      ("height", "depth"), "depth.encoding")
        if "value_range" in t:
            vr = checks.items(t["value_range"], 2, "depth.value_range", "[0, 255]")
            lo, hi = checks.number(vr[0], "depth.value_range[0]"), checks.number(vr[1], "depth.value_range[1]")
            if not lo < hi:
                raise checks.fail("depth.value_range", f"needs lo < hi, got [{lo:g}, {hi:g}]")
            o["value_range"] = (lo, hi)
        if "pixel_pitch" in t:
            o["pixel_pitch"] = checks.length(t["pixel_pitch"], "depth.pixel_pitch", *PIXEL_PITCH_RANGE,
                                             what="pixel pitch")
    else:  # mesh
        o["file"] = checks.file_path(checks.require(t, "file", "depth", '"model.stl"'), "depth.file", base, MESH_SUFFIXES)
        o["toward_viewer"] = checks.choice(t.get("toward_viewer", "+z"), VIEW_AXES, "depth.toward_viewer")
        if "scale" in t:
            o["scale"] = checks.length(t["scale"], "depth.scale", *MESH_SCALE_RANGE, what="mesh scale")
        if ("near" in t) == ("range" in t):
            raise ConfigError('depth: a mesh needs either near = "33 mm" (true proportions) or '
                              'range = [near, far] (depth compressed onto it), not '
                              + ("both" if "near" in t else "neither"))
        if "near" in t:
            o["near"] = checks.length(t["near"], "depth.near", *DEPTH_RANGE, what="depth")
        else:
            o["range"] = _depth_pair(t["range"], "depth.range")
        o["holes"] = checks.choice(t.get("holes", "background"), ("background", "nearest"), "depth.holes")
        if "background" in t:
            o["background"] = checks.length(t["background"], "depth.background", *DEPTH_RANGE, what="depth")
    if "smooth" in t:
        s = checks.length(t["smooth"], "depth.smooth")
        if not 0 <= s <= SCENE_SIZE_RANGE[1]:
            raise checks.fail("depth.smooth", f"must be in [0, {SCENE_SIZE_RANGE[1] * 1e3:g} mm], got {t['smooth']!r}")
        o["smooth"] = s
    return DepthSpec(source, o)


def _parse_brdfs(raw: Any) -> tuple[Brdf, ...]:
    if isinstance(raw, dict):
        raise ConfigError("brdf: write each BRDF as its own [[brdf]] table (double brackets)")
    items = checks.items(raw, None, "brdf", "[[brdf]] tables")
    if not items:
        raise ConfigError('brdf: at least one [[brdf]] is needed, e.g. name = "mirror", beta = 0')
    if len(items) > MAX_BRDFS:
        raise checks.fail("brdf", f"at most {MAX_BRDFS} BRDFs, got {len(items)}")
    out: list[Brdf] = []
    seen: set[str] = set()
    for i, item in enumerate(items):
        p = f"brdf[{i}]"
        t = checks.table(item, p)
        checks.reject_unknown(t, _BRDF_KEYS, p)
        name = checks.name(checks.require(t, "name", p, '"glossy"'), f"{p}.name")
        if name in seen:
            raise checks.fail(f"{p}.name", f"{name!r} is used twice; BRDF names must be unique")
        seen.add(name)
        lobe = checks.choice(t.get("lobe", "uniform"), LOBES, f"{p}.lobe")
        if "beta" in t and ("beta_x" in t or "beta_y" in t):
            raise checks.fail(p, "give beta (isotropic) or beta_x/beta_y (anisotropic), not both")
        if "beta" in t:
            bx = by = checks.slope(t["beta"], f"{p}.beta")
        elif "beta_x" in t or "beta_y" in t:
            bx = checks.slope(t.get("beta_x", 0.0), f"{p}.beta_x")
            by = checks.slope(t.get("beta_y", 0.0), f"{p}.beta_y")
        else:
            raise ConfigError(f"{p}.beta: missing; add beta = 0.01 (slope half-width) or beta = 0 for a mirror")
        out.append(Brdf(name, bx, by, lobe))
    return tuple(out)


def _xy(value: Any, path: str) -> tuple[float, float]:
    items = checks.items(value, 2, path, '["0 mm", "1 mm"]')
    return (checks.length(items[0], f"{path}[0]", -MAX_OFFSET, MAX_OFFSET, what="label position"),
            checks.length(items[1], f"{path}[1]", -MAX_OFFSET, MAX_OFFSET, what="label position"))


def _parse_materials(raw: Any, brdfs: tuple[Brdf, ...], base: Path):
    names = tuple(b.name for b in brdfs)
    t = checks.table(raw, "materials")
    checks.reject_unknown(t, _MATERIAL_KEYS, "materials")
    default = checks.choice(t.get("default", names[0]), names, "materials.default")
    mmap = checks.file_path(t["map"], "materials.map", base, (".png",)) if "map" in t else None
    palette = None
    if "palette" in t:
        if mmap is None:
            raise ConfigError("materials.palette: only meaningful with materials.map; add map = \"materials.png\"")
        items = checks.items(t["palette"], None, "materials.palette", '["glossy", "mirror"]')
        if not items:
            raise checks.fail("materials.palette", "must list at least one BRDF name")
        palette = tuple(checks.choice(v, names, f"materials.palette[{i}]") for i, v in enumerate(items))
    crop = checks.boolean(t.get("crop", True), "materials.crop")
    labels: list[LabelSpec] = []
    raw_labels = t.get("label", [])
    if isinstance(raw_labels, dict):
        raise ConfigError("materials.label: write each label as its own [[materials.label]] table")
    for i, item in enumerate(checks.items(raw_labels, None, "materials.label", "[[materials.label]] tables")):
        p = f"materials.label[{i}]"
        lt = checks.table(item, p)
        checks.reject_unknown(lt, _LABEL_KEYS, p)
        if ("text" in lt) == ("image" in lt):
            raise ConfigError(f"{p}: give either text = \"ABC\" or image = \"logo.png\", "
                              + ("not both" if "text" in lt else "one is missing"))
        brdf = checks.choice(checks.require(lt, "brdf", p, '"mirror"'), names, f"{p}.brdf")
        center = _xy(lt["center"], f"{p}.center") if "center" in lt else (0.0, 0.0)
        if "text" in lt:
            text = checks.string(lt["text"], f"{p}.text")
            if not text.strip():
                raise checks.fail(f"{p}.text", "is empty")
            if len(text) > 200:
                raise checks.fail(f"{p}.text", f"is {len(text)} characters long; keep labels under 200")
            if "width" in lt or "invert" in lt:
                bad = "width" if "width" in lt else "invert"
                raise ConfigError(f"{p}.{bad}: applies to image labels only; size text with height")
            height = checks.length(checks.require(lt, "height", p, '"1 mm"'), f"{p}.height", *SCENE_SIZE_RANGE,
                                   what="label height")
            labels.append(LabelSpec(brdf, text=text, center=center, height=height))
        else:
            img = checks.file_path(lt["image"], f"{p}.image", base, (".png", ".tif", ".tiff", ".jpg", ".jpeg", ".bmp"))
            if "height" in lt:
                raise ConfigError(f"{p}.height: image labels are sized by width")
            width = checks.length(checks.require(lt, "width", p, '"2 mm"'), f"{p}.width", *SCENE_SIZE_RANGE,
                                  what="logo width")
            invert = checks.boolean(lt.get("invert", False), f"{p}.invert")
            labels.append(LabelSpec(brdf, image=img, center=center, width=width, invert=invert))
    return default, mmap, palette, crop, tuple(labels)


def parse_scene_config(cfg: Any, base_dir: str | Path = ".", source_file: str = "scene") -> SceneSpec:
    """Check a scene mapping (parsed TOML) and convert it to SI.

    Parameters
    ----------
    cfg : dict
        The parsed TOML document.
    base_dir : path
        Folder relative file names are resolved against (the scene file's).
    source_file : str
        Name used as the prefix of every message.

    Raises
    ------
    ConfigError
        Naming the key path and the fix, on any unknown key, missing key,
        wrong type, bad unit or implausible value.
    """
    try:
        return _parse(cfg, Path(base_dir), source_file)
    except Passive3DError as exc:
        raise type(exc)(f"{source_file}: {exc}") from None


def _parse(cfg: Any, base: Path, source_file: str) -> SceneSpec:
    if not isinstance(cfg, dict):
        raise ConfigError("the scene file must be a TOML document of tables")
    checks.reject_unknown(cfg, _TOP_KEYS, "")
    s = checks.table(checks.require(cfg, "scene", "(top level)", '[scene] with name and dot_size'), "scene")
    checks.reject_unknown(s, _SCENE_KEYS, "scene")
    name = checks.name(checks.require(s, "name", "scene", '"my-scene"'), "scene.name", max_len=128)
    description = checks.string(s.get("description", ""), "scene.description")
    if len(description) > 2000 or not description.isprintable():
        raise checks.fail("scene.description", "must be printable text of at most 2000 characters")
    dot = checks.length(checks.require(s, "dot_size", "scene", '"80 um"'), "scene.dot_size", *DOT_SIZE_RANGE,
                        what="dot size")
    spd = checks.integer(s.get("samples_per_dot", 4), *SAMPLES_PER_DOT_RANGE, "scene.samples_per_dot")
    size = None
    if "size" in s:
        items = checks.items(s["size"], 2, "scene.size", '["4.8 mm", "6.4 mm"]  # height, width')
        size = (checks.length(items[0], "scene.size[0]", *SCENE_SIZE_RANGE, what="scene size"),
                checks.length(items[1], "scene.size[1]", *SCENE_SIZE_RANGE, what="scene size"))
        for i, v in enumerate(size):
            if v < dot:
                raise checks.fail(f"scene.size[{i}]", f"{items[i]!r} is smaller than one dot ({s['dot_size']!r})")
    depth = _parse_depth(checks.require(cfg, "depth", "(top level)", '[depth] with source = "plane"'), base)
    if size is None and "pixel_pitch" not in depth.options:
        hint = " or depth.pixel_pitch" if depth.source in ("image", "array") else ""
        raise ConfigError(f'scene.size: missing; add size = ["4.8 mm", "6.4 mm"] (height, width){hint}')
    brdfs = _parse_brdfs(checks.require(cfg, "brdf", "(top level)", '[[brdf]] tables'))
    default, mmap, palette, crop, labels = _parse_materials(cfg.get("materials", {}), brdfs, base)
    display = cfg.get("display", {})
    if isinstance(display, dict) and "preset" in display:
        # geometry_from_config looks the preset up in a dict: make sure it is a string first
        checks.string(display["preset"], "display.preset")
    try:
        geometry = geometry_from_config(display, "display")
    except Passive3DError as exc:
        raise ConfigError(str(exc)) from None
    method = None
    if "design" in cfg:
        d = checks.table(cfg["design"], "design")
        checks.reject_unknown(d, _DESIGN_KEYS, "design")
        if "method" in d:
            method = checks.choice(d["method"], DESIGN_METHODS, "design.method")
    return SceneSpec(name, description, dot, spd, size, depth, brdfs, default, mmap, palette, crop,
                     labels, geometry, method, source_file)


def read_scene_file(path: str | Path) -> SceneSpec:
    """Read and check a TOML scene file (no source is loaded yet)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such scene file")
    try:
        size = path.stat().st_size
        if size > MAX_SCENE_FILE_BYTES:
            raise ConfigError(f"{path.name}: {size} bytes is not a scene file (at most {MAX_SCENE_FILE_BYTES} "
                              "bytes; put large data in the image, array or mesh files it names)")
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path.name}: not UTF-8 text (byte {exc.start}); save the scene file as UTF-8") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror})") from None
    depth = checks.bracket_depth(text)
    if depth > MAX_NESTING:
        raise ConfigError(f"{path.name}: tables and arrays nest {depth} deep; a scene file needs at most "
                          f"{MAX_NESTING}")
    try:
        cfg = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path.name}: not valid TOML: {str(exc)[:200]}") from None
    except RecursionError:
        raise ConfigError(f"{path.name}: tables and arrays nest too deep for a scene file") from None
    return parse_scene_config(cfg, path.parent, path.name)


# -- building --------------------------------------------------------------------

@dataclass(frozen=True)
class LoadedScene:
    """A built scene, the display it is meant for, and what loading found."""

    scene: Scene
    geometry: DisplayGeometry
    method: str | None
    notes: tuple[str, ...]
    occlusion: OcclusionReport | None = None
    mesh: MeshReport | None = None


def _shapes(spec: SceneSpec, source_shape: tuple[int, int] | None) -> tuple[tuple[float, float], tuple[int, int], tuple[int, int]]:
    """Physical size, dot-grid shape and target-grid shape of a spec."""
    size = spec.size
    if size is None:
        pitch = spec.depth.options["pixel_pitch"]
        assert source_shape is not None
        size = (source_shape[0] * pitch, source_shape[1] * pitch)
    dots = (max(1, int(round(size[0] / spec.dot_size))), max(1, int(round(size[1] / spec.dot_size))))
    target = (dots[0] * spec.samples_per_dot, dots[1] * spec.samples_per_dot)
    return size, dots, target


def _with_file(exc: Passive3DError, where: str) -> Passive3DError:
    return type(exc)(f"{where}: {exc}")


def build_scene(spec: SceneSpec, available_bytes: int | None = None) -> LoadedScene:
    """Load a spec's sources and build its :class:`Scene` (size guard first).

    Parameters
    ----------
    spec : SceneSpec
    available_bytes : int, optional
        Memory the guard compares against; default what the machine has free.
    """
    where = spec.source_file
    d = spec.depth
    source_shape = None
    if d.source in ("image", "array"):
        try:
            source_shape = height_file_shape(d.options["file"])
        except Passive3DError as exc:
            raise _with_file(exc, f"{where}: depth.file") from None
    size, dots, target = _shapes(spec, source_shape)
    if min(dots) < 1 or min(target) < 2:
        raise SceneError(f"{where}: scene.size gives a {target[0]}x{target[1]} grid; it needs at least 2x2 samples")
    estimate = estimate_memory(target, dots, spec.geometry.slm_shape, source_shape)
    check_fits(estimate, where, available_bytes)

    pitch = spec.dot_size / spec.samples_per_dot
    grid = Grid.centered(target, pitch)
    notes: list[str] = [f"target grid {target[0]}x{target[1]} samples at {pitch * 1e6:.4g} um, "
                        f"{dots[0]}x{dots[1]} dots of {spec.dot_size * 1e6:.4g} um "
                        f"({size[0] * 1e3:.4g} mm x {size[1] * 1e3:.4g} mm)"]
    mesh_report = None
    try:
        depth, mesh_report = _load_depth(spec, grid)
    except Passive3DError as exc:
        raise _with_file(exc, f"{where}: depth") from None
    if "smooth" in d.options and d.options["smooth"] > 0:
        depth = _smooth(depth, d.options["smooth"], pitch, size, where)
    lo, hi = DEPTH_RANGE
    if not (np.all(np.isfinite(depth)) and lo <= depth.min() and depth.max() <= hi):
        raise SceneError(f"{where}: depth: the depths span [{np.nanmin(depth) * 1e3:.4g} mm, "
                         f"{np.nanmax(depth) * 1e3:.4g} mm]; every depth must lie in [{lo * 1e3:g} mm, "
                         f"{hi * 1e3:g} mm] (check scale, offset, range or near)")
    if mesh_report is not None:
        notes.extend(mesh_report.lines())

    brdfs = spec.brdfs
    if spec.crop:
        om = spec.geometry.angular_range
        cropped = tuple(b.cropped(om) for b in brdfs)
        for b, c in zip(brdfs, cropped):
            if c != b:
                notes.append(f"BRDF {b.name!r} cropped to the visible half-vectors |h| <= {om:.4g} (Fig. 5b)")
        brdfs = cropped
    try:
        materials = _materials(spec, dots, size)
    except Passive3DError as exc:
        raise _with_file(exc, f"{where}: materials") from None
    try:
        scene = make_scene(spec.name, depth, grid, materials, brdfs, spec.dot_size, spec.description)
    except Passive3DError as exc:
        raise _with_file(exc, where) from None
    occ = occlusion_report(scene.depth, scene.grid, spec.geometry.angular_range)
    notes.append(occ.line())
    lh, lw = spec.geometry.layer_size
    if size[0] > lh or size[1] > lw:
        notes.append(f"warning: the scene ({size[0] * 1e3:.4g} x {size[1] * 1e3:.4g} mm) is larger than the "
                     f"display's layers ({lh * 1e3:.4g} x {lw * 1e3:.4g} mm)")
    return LoadedScene(scene, spec.geometry, spec.method, tuple(notes), occ, mesh_report)


#: Most multiply-adds the depth smoothing may take (about 5 s on one core).
MAX_SMOOTH_OPS = 5e9


def _smooth(depth: np.ndarray, width: float, pitch: float, size: tuple[float, float], where: str) -> np.ndarray:
    """Gaussian smoothing of ``depth`` by ``width`` (m), its cost estimated and bounded first."""
    if width > max(size):
        raise SceneError(f"{where}: depth.smooth = {width * 1e3:.4g} mm is wider than the scene "
                         f"({max(size) * 1e3:.4g} mm); use a plane instead")
    sigma = width / pitch
    ops = 2.0 * depth.size * (8.0 * sigma + 1.0)  # two separable passes of a 4-sigma kernel
    if ops > MAX_SMOOTH_OPS:
        raise SceneError(f"{where}: depth.smooth = {width * 1e3:.4g} mm needs about {ops:.2g} operations "
                         f"(> {MAX_SMOOTH_OPS:.0e}); smooth less or use fewer samples_per_dot")
    return ndimage.gaussian_filter(depth, sigma, mode="nearest")


def _load_depth(spec: SceneSpec, grid: Grid) -> tuple[np.ndarray, MeshReport | None]:
    o = spec.depth.options
    src = spec.depth.source
    if src == "plane":
        return np.full(grid.shape, o["depth"]), None
    if src == "steps":
        n = len(o["depths"])
        axis_len = grid.nx if o["axis"] == "x" else grid.ny
        band = np.minimum((np.arange(axis_len) * n) // axis_len, n - 1)
        prof = np.asarray(o["depths"])[band]
        if o["axis"] == "x":
            return np.broadcast_to(prof[None, :], grid.shape).copy(), None
        return np.broadcast_to(prof[:, None], grid.shape).copy(), None
    if src in ("image", "array"):
        values = read_height_values(o["file"])
        if "range" in o:
            depth = depth_from_range(values, *o["range"], encoding=o["encoding"],
                                             value_range=o.get("value_range"))
        else:
            depth = depth_from_scale(values, o["scale"], o["offset"], encoding=o["encoding"])
        depth = resample(depth, grid.shape)
        if not np.all(np.isfinite(depth)):
            raise SceneError("the mapped depths are not finite; check scale and offset")
        if np.any(depth <= 0):
            raise SceneError(f"the mapped depths reach {depth.min() * 1e3:.4g} mm; every depth must be > 0 "
                             "(behind the front layer); check scale, offset and encoding")
        return depth, None
    vertices, faces = read_mesh(o["file"])
    placement = MeshPlacement(o["toward_viewer"], o.get("scale"), o.get("near"), o.get("range"))
    return mesh_height_field(vertices, faces, grid, placement, o.get("background"), o["holes"])


def _materials(spec: SceneSpec, dots: tuple[int, int], size: tuple[float, float]) -> np.ndarray:
    names = [b.name for b in spec.brdfs]
    mats = np.full(dots, names.index(spec.default_brdf), dtype=np.int16)
    if spec.material_map is not None:
        raw = read_material_map(spec.material_map)
        palette = spec.palette or tuple(names)
        if raw.max() >= len(palette):
            raise SceneError(
                f"map {spec.material_map.name!r} uses index {int(raw.max())} but the palette has "
                f"{len(palette)} entr{'y' if len(palette) == 1 else 'ies'} ({', '.join(palette)}); "
                "add BRDF names to materials.palette")
        lut = np.array([names.index(p) for p in palette], dtype=np.int16)
        mats = lut[resample(raw, dots, order=0)]
    for i, lab in enumerate(spec.labels):
        # centre (x, y) in m -> (row, col) in dots; the scene is centred on the axis
        row = lab.center[1] / spec.dot_size + (dots[0] - 1) / 2
        col = lab.center[0] / spec.dot_size + (dots[1] - 1) / 2
        if lab.text is not None:
            mask = text_mask(lab.text, dots, (row, col), lab.height / spec.dot_size)
        else:
            mask = image_mask(lab.image, dots, (row, col), lab.width / spec.dot_size, lab.invert)
        if not mask.any():
            raise SceneError(f"label[{i}] covers no dot; make it larger than a dot or move it into the scene")
        mats[mask] = names.index(lab.brdf)
    return mats


def open_scene_file(path: str | Path, available_bytes: int | None = None) -> LoadedScene:
    """Read, check and build a TOML scene file, with the loading report."""
    return build_scene(read_scene_file(path), available_bytes)


def load_scene_file(path: str | Path, available_bytes: int | None = None) -> tuple[Scene, DisplayGeometry]:
    """Read, check and build a TOML scene file: ``(scene, display geometry)``."""
    loaded = open_scene_file(path, available_bytes)
    return loaded.scene, loaded.geometry
