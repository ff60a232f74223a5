"""The viewer in a real browser (Debian's chromium driven by Playwright).

Under ``CI=true`` a missing browser fails the test; elsewhere it is skipped.
Set ``PASSIVE3D_SCREENSHOT_DIR`` to keep a copy of the screenshot.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from passive3d.brdf import mirror
from passive3d.design.basrelief import claim1
from passive3d.geometry import prototype
from passive3d.grid import Grid
from passive3d.scene import make_scene
from passive3d.viewer import LiveRenderer, ViewerApp, make_server, serve_in_thread

pytestmark = pytest.mark.browser

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run", "--disable-quic"]
DEPTH = 33e-3
DOT = 80e-6
#: Test images use 160 um pixels (96 x 54 over the prototype's layer) to keep
#: the suite fast; the benchmark runs the prototype's 192 x 108 dots.
PIXEL = 160e-6
#: The highlight is a disc ~25 dots wide located by its centroid; one pixel
#: covers rounding of the drag to whole screen pixels and the 8-bit image.
CENTROID_TOL_PX = 1.0
#: A collimated light seen in a flat mirror from the mirrored direction fills
#: the camera (radiance ratio 1 -> grey 255); away from it the mirror is black.
BRIGHT, DARK = 200, 30
#: Wait for a page's first images (milliseconds): they build the hit tables of a new design.
FIRST_LOAD_MS = 180_000

# Centroid (columns, rows) and mean grey of the bright pixels of an <img>, computed in the page.
CENTROID_JS = """(id) => {
  const img = document.getElementById(id);
  const c = document.createElement('canvas');
  c.width = img.naturalWidth; c.height = img.naturalHeight;
  const g = c.getContext('2d'); g.drawImage(img, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  let s = 0, sx = 0, sy = 0, grey = 0, n = 0;
  for (let y = 0; y < c.height; y++) for (let x = 0; x < c.width; x++) {
    const k = 4 * (y * c.width + x), v = d[k + 1];
    if (d[k] === d[k + 2]) { grey += v; n += 1; }   // untinted pixels (some ray alive)
    if (v > 128 && d[k] === d[k + 2]) { s += v; sx += v * x; sy += v * y; }
  }
  return {cx: s ? sx / s : null, cy: s ? sy / s : null, mean: n ? grey / n : 0, w: c.width, h: c.height};
}"""

#: Mean grey of image ``id`` over the pixels where image ``maskId`` is untinted (a ray of the
#: target alive: its footprint), so target and display are compared over the same pixels
#: (beyond the footprint the target's rays are lost, the display's are alive and dark).
MEAN_OVER_JS = """([id, maskId]) => {
  const read = (name) => {
    const img = document.getElementById(name);
    const c = document.createElement('canvas');
    c.width = img.naturalWidth; c.height = img.naturalHeight;
    const g = c.getContext('2d'); g.drawImage(img, 0, 0);
    return g.getImageData(0, 0, c.width, c.height).data;
  };
  const d = read(id), m = read(maskId);
  let grey = 0, n = 0;
  for (let k = 0; k < d.length; k += 4) if (m[k] === m[k + 2]) { grey += d[k + 1]; n += 1; }
  return n ? grey / n : 0;
}"""


def _bright_over_footprint(page):
    return {s: page.evaluate(MEAN_OVER_JS, [f"img-{s}", "img-target"]) for s in ("target", "display")}


def _browser_or_skip():
    if not Path(CHROMIUM).exists():
        msg = f"{CHROMIUM} not found (make test installs it via scripts/install-browser.sh)"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(msg)
        pytest.skip(msg)
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail("playwright is not installed")
        pytest.skip("playwright is not installed")
    return sync_playwright


@pytest.fixture(scope="module")
def server():
    grid = Grid.centered((600, 800), 8e-6)
    scene = make_scene("mirror-plane", np.full(grid.shape, DEPTH), grid, None, (mirror(),), DOT)
    design = claim1(scene, prototype())
    renderer = LiveRenderer(design, grid=Grid.centered((54, 96), PIXEL))
    srv = make_server(ViewerApp(design, name="mirror-plane", renderer=renderer), port=0)
    serve_in_thread(srv)
    yield srv
    srv.shutdown()
    srv.server_close()


@pytest.fixture(scope="module")
def page(server):
    sync_playwright = _browser_or_skip()
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        pg = browser.new_page(viewport={"width": 1300, "height": 1300})
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.goto(server.url)
        # the first fine images build both hit tables: minutes on a loaded shared machine
        pg.wait_for_function("window.viewer && window.viewer.seq > 0 && window.viewer.idle()", timeout=FIRST_LOAD_MS)
        yield pg
        assert not errors, errors
        browser.close()


def _idle(pg):
    pg.wait_for_function("window.viewer.idle() && window.viewer.drawnSeq.target === window.viewer.seq"
                         " && window.viewer.drawnSeq.display === window.viewer.seq", timeout=60000)


def _drag(pg, disc, dx_px, dy_px=0.0, steps=12):
    box = pg.locator(disc).bounding_box()
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    pg.mouse.move(cx, cy)
    pg.mouse.down()
    pg.mouse.move(cx + dx_px, cy + dy_px, steps=steps)
    pg.mouse.up()
    _idle(pg)


def test_point_light_highlight_follows_the_light(page, tmp_path):
    page.check('input[name="light"][value="point"]')
    _idle(page)
    before = {s: page.evaluate(CENTROID_JS, f"img-{s}") for s in ("target", "display")}
    for s in before:  # light straight above the centre: its mirror image is at the centre
        assert abs(before[s]["cx"] - (before[s]["w"] - 1) / 2) < CENTROID_TOL_PX
    _drag(page, "#disc-light", 30)
    state = page.evaluate("window.viewer.state")
    assert state["lx"] > 0.005 and state["ly"] == pytest.approx(0.0, abs=1e-12)
    # mirror plane, camera along the axis: the highlight sits under the light, x = H·l_x
    shift_px = state["h_mm"] * 1e-3 * state["lx"] / PIXEL
    for s in ("target", "display"):
        after = page.evaluate(CENTROID_JS, f"img-{s}")
        assert after["cx"] - before[s]["cx"] == pytest.approx(shift_px, abs=CENTROID_TOL_PX), s
        assert after["cy"] == pytest.approx(before[s]["cy"], abs=CENTROID_TOL_PX)
    shot = tmp_path / "viewer-point-light.png"
    page.screenshot(path=str(shot), full_page=True)
    assert shot.stat().st_size > 10_000
    keep = os.environ.get("PASSIVE3D_SCREENSHOT_DIR")
    if keep:
        shutil.copy(shot, Path(keep) / shot.name)


def test_collimated_light_is_seen_from_the_mirrored_direction(page, tmp_path):
    page.check('input[name="light"][value="collimated"]')
    _idle(page)
    _drag(page, "#disc-view", 0)  # viewpoint back to the axis
    _drag(page, "#disc-light", 40)  # light to +x: a flat mirror sends it to -x
    dark = {s: page.evaluate(CENTROID_JS, f"img-{s}")["mean"] for s in ("target", "display")}
    assert max(dark.values()) < DARK, dark
    _drag(page, "#disc-view", -40)  # viewpoint to the mirrored direction v = -l
    st = page.evaluate("window.viewer.state")
    assert st["vx"] == pytest.approx(-st["lx"], rel=1e-9)
    bright = _bright_over_footprint(page)
    assert min(bright.values()) > BRIGHT, bright
    page.screenshot(path=str(tmp_path / "viewer-mirrored.png"), full_page=True)
    keep = os.environ.get("PASSIVE3D_SCREENSHOT_DIR")
    if keep:
        shutil.copy(tmp_path / "viewer-mirrored.png", Path(keep) / "viewer-mirrored.png")


def _keep(shot: Path) -> None:
    keep = os.environ.get("PASSIVE3D_SCREENSHOT_DIR")
    if keep:
        shutil.copy(shot, Path(keep) / shot.name)


def _warning(pg) -> str | None:
    """The range warning's text, or None while it is hidden."""
    return pg.evaluate("(() => { const b = document.getElementById('range-warning');"
                       " return b.hidden ? null : b.textContent; })()")


def test_guidance_degrees_presets_range_warning_and_scale(page, server, tmp_path):
    om = server.app.design.geometry.angular_range
    page.click("#preset-headon")
    _idle(page)
    st = page.evaluate("window.viewer.state")
    assert (st["lx"], st["ly"], st["vx"], st["vy"], st["light"]) == (0, 0, 0, 0, "collimated")
    assert _warning(page) is None
    # arrow keys nudge by 0.1 Omega_M: 12 steps put the light at 1.2 Omega_M, beyond the range
    page.focus("#disc-light")
    for _ in range(12):
        page.keyboard.press("ArrowRight")
    _idle(page)
    st = page.evaluate("window.viewer.state")
    assert st["lx"] == pytest.approx(1.2 * om, rel=1e-9)
    text = _warning(page)
    assert text and "light beyond the display's angular range" in text and "Omega_M = 0.0396 (2.27 deg)" in text
    # the readout gives the tangent and its angle, atan(t) in degrees
    readout = page.text_content("#light-readout")
    assert f"+{st['lx']:.4f} (+{np.degrees(np.arctan(st['lx'])):.2f}°)" in readout, readout
    shot = tmp_path / "viewer-out-of-range.png"
    page.screenshot(path=str(shot), full_page=True)
    _keep(shot)
    # presets: grazing light (0.98 Omega_M along the light's azimuth) is back inside; the view mirrors it
    page.click("#preset-grazing")
    _idle(page)
    page.click("#preset-mirror")
    _idle(page)
    st = page.evaluate("window.viewer.state")
    assert st["lx"] == pytest.approx(0.98 * om, rel=1e-9) and st["vx"] == -st["lx"]
    assert _warning(page) is None
    bright = _bright_over_footprint(page)
    assert min(bright.values()) > BRIGHT, bright  # a mirror seen from the mirror direction
    # point light overhead: at the lowest height lighting every pixel centre from within Omega_M
    page.click("#preset-overhead")
    _idle(page)
    st = page.evaluate("window.viewer.state")
    grid = server.app.renderer.grid
    reach = max(np.abs(grid.x).max(), np.abs(grid.y).max())
    assert st["light"] == "point" and st["h_mm"] == pytest.approx(reach / om * 1e3, rel=2e-3)
    assert _warning(page) is None and page.evaluate("window.viewer.rangeState.check.ok")
    # scale bar: its length in screen pixels is its length in mm over the image's width in mm
    bar = page.evaluate("(() => { const e = document.getElementById('bar-display'); const i ="
                        " document.getElementById('img-display'); return {mm: +e.dataset.mm, px: +e.dataset.px,"
                        " w: i.clientWidth, text: e.textContent}; })()")
    assert bar["px"] == pytest.approx(bar["mm"] / (grid.size[1] * 1e3) * bar["w"], abs=0.01)
    assert bar["text"] == f"{bar['mm']:g} mm" and bar["px"] <= bar["w"] / 4
    assert "linear-gradient" in page.evaluate("getComputedStyle(document.getElementById('colourbar')).backgroundImage")
    assert "back layer: B = S_M = +0.0198 (+1.13°)" in page.text_content("#cb-bounds")
    assert "front layer: B = 2 S_M = +0.0396 (+2.27°)" in page.text_content("#cb-bounds")
    # downloads: the images on screen and the SLM frames
    dl = page.evaluate("(() => { const a = document.getElementById('dl-display'); return [a.href, a.download]; })()")
    assert dl[0].startswith("blob:") and dl[1].endswith(".png") and "display" in dl[1]
    frame = page.evaluate("""async () => { const a = document.getElementById('dl-frame-back');
        if (!a.href) return null; const r = await fetch(a.href);
        return [r.status, r.headers.get('Content-Disposition'), a.download]; }""")
    if frame is not None:
        assert frame[0] == 200 and frame[1].startswith("attachment") and frame[2] == "mirror-plane-back-slm.png"
    page.click("#preset-mirror")  # the view back on the axis, below the light: its highlight in the middle
    _idle(page)
    assert page.evaluate("window.viewer.state.vx") == 0 and _warning(page) is None
    shot = tmp_path / "viewer-guided.png"
    page.screenshot(path=str(shot), full_page=True)
    _keep(shot)


def test_the_address_restores_the_state(page):
    page.click("#preset-grazing")
    _idle(page)
    page.click("#preset-mirror")
    _idle(page)
    st = page.evaluate("window.viewer.state")
    url = page.url
    assert "#" in url and "lx=" in url and "light=collimated" in url
    other = page.context.browser.new_page(viewport={"width": 1300, "height": 1300})
    try:
        other.goto(url)
        other.wait_for_function("window.viewer && window.viewer.seq > 0 && window.viewer.idle()", timeout=60000)
        again = other.evaluate("window.viewer.state")
        for k in ("lx", "ly", "vx", "vy", "h_mm", "size_deg", "exposure"):
            assert again[k] == pytest.approx(st[k], abs=1e-6), k
        assert (again["light"], again["optics"]) == (st["light"], st["optics"])
        assert other.is_checked('input[name="light"][value="collimated"]')
    finally:
        other.close()


@pytest.fixture(scope="module")
def folder_server(tmp_path_factory):
    from passive3d.designfile import save_design
    from passive3d.viewer import FolderApp

    folder = tmp_path_factory.mktemp("designs")
    grid = Grid.centered((600, 800), 8e-6)
    for name, depth in (("near.npz", 33e-3), ("far.npz", 36e-3)):  # coarse SLMs keep the files small
        scene = make_scene(name[:-4], np.full(grid.shape, depth), grid, None, (mirror(),), DOT)
        save_design(claim1(scene, prototype(slm_shape=(270, 480), slm_pitch=32e-6)), folder / name)
    app = FolderApp(folder, renderer=lambda d: LiveRenderer(d, grid=Grid.centered((54, 96), PIXEL)))
    srv = make_server(app, port=0)
    serve_in_thread(srv)
    yield srv
    srv.shutdown()
    srv.server_close()


def test_a_folder_page_switches_designs_and_keeps_the_choice_in_its_address(page, folder_server):
    pg = page.context.browser.new_page(viewport={"width": 1300, "height": 1300})
    ready = "window.viewer && window.viewer.seq > 0 && window.viewer.idle() && window.viewer.info"
    try:
        pg.goto(folder_server.url)
        pg.wait_for_function(ready, timeout=FIRST_LOAD_MS)
        options = pg.evaluate("[...document.querySelectorAll('#design-select option')].map((o) => o.value)")
        assert options == ["far.npz", "near.npz"] and pg.is_visible("#design-select")
        assert pg.text_content("#design-name") == "far.npz"
        pg.select_option("#design-select", "near.npz")
        pg.wait_for_function("window.viewer.info.name === 'near.npz'", timeout=60000)
        _idle(pg)
        info = pg.evaluate("window.viewer.info")
        assert info["scene"]["depth_range_m"][0] == pytest.approx(33e-3)
        assert "design=near.npz" in pg.url
        url = pg.url
        pg.goto("about:blank")
        pg.goto(url)
        pg.wait_for_function(ready, timeout=FIRST_LOAD_MS)
        assert pg.evaluate("window.viewer.design") == "near.npz" and pg.text_content("#design-name") == "near.npz"
    finally:
        pg.close()
