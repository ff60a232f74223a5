"""The viewer's guidance: the display's range from its geometry, degrees, downloads, a folder of designs."""

from __future__ import annotations

import json
import math
import os
import sys

import numpy as np
import pytest

from passive3d.designfile import save_design
from passive3d.errors import ConfigError
from passive3d.geometry import prototype
from passive3d.viewer import (
    FolderApp,
    LiveRenderer,
    ViewerApp,
    check_range,
    degrees,
    list_designs,
    make_server,
    serve_in_thread,
)

sys.path.insert(0, os.path.dirname(__file__))
from test_viewer_server import TEST_GRID, _cli, get, plane_design  # noqa: E402

#: The prototype's Omega_M by the paper's own formula (Sec. 5, Appendix C): Omega_M = 2 S_M,
#: S_M = lambda / (4 pitch) at 633 nm and 8 um cells.
OMEGA_PROTOTYPE = 2 * 633e-9 / (4 * 8e-6)


@pytest.fixture(scope="module")
def design():
    return plane_design()


@pytest.fixture(scope="module")
def server(design):
    srv = make_server(ViewerApp(design, name="plane.npz", renderer=LiveRenderer(design, grid=TEST_GRID)), port=0)
    serve_in_thread(srv)
    yield srv
    srv.shutdown()
    srv.server_close()


def _range(server, query):
    st_, h, body = get(server, "/api/range.json?" + query)
    assert st_ == 200 and h["Content-Type"] == "application/json", body
    return json.loads(body)


def test_degrees_is_the_arctangent():
    assert degrees(1.0) == pytest.approx(45.0, abs=1e-12)
    assert degrees(-math.sqrt(3)) == pytest.approx(-60.0, abs=1e-12)
    # the paper's prototype: S_M = 0.02 is 1.13 deg, Omega_M = 2 S_M is 2.25 deg (Sec. 5)
    assert degrees(OMEGA_PROTOTYPE / 2) == pytest.approx(1.13, abs=0.01)
    assert degrees(OMEGA_PROTOTYPE) == pytest.approx(2.27, abs=0.02)


def test_the_threshold_is_the_designs_omega_m(server, design):
    assert design.geometry.angular_range == pytest.approx(OMEGA_PROTOTYPE, rel=1e-12)
    om = OMEGA_PROTOTYPE
    for key in ("lx", "ly", "vx", "vy"):
        inside = _range(server, f"{key}={om * (1 - 1e-5):.9f}")
        outside = _range(server, f"{key}={-om * (1 + 1e-5):.9f}")
        assert inside["ok"] and not inside["messages"], key
        assert not outside["ok"] and len(outside["messages"]) == 1, key
        assert "Omega_M = 0.0396 (2.27 deg)" in outside["messages"][0]
    assert _range(server, "vx=0.05")["view_outside"]
    # a design of another range moves the threshold with it
    wide = prototype(angular_range=0.1)
    assert check_range(wide, TEST_GRID, "collimated", (0.09, 0.0), (0.0, 0.0)).ok
    assert not check_range(wide, TEST_GRID, "collimated", (0.11, 0.0), (0.0, 0.0)).ok
    # the range is a square in tangents (per axis), as the design's front window (feasibility.reach_window)
    assert check_range(design.geometry, TEST_GRID, "collimated", (0.9 * om, 0.9 * om), (0.0, 0.0)).ok


def test_a_point_lights_outside_fraction_is_the_geometric_count(server):
    # the light at (H lx, 0, -H) reaches x on the front layer with tangent lx - x/H: the columns
    # inside are those with x in [H (lx - Om), H (lx + Om)], a band 2 H Om wide (Om H / pitch each side)
    om, h = OMEGA_PROTOTYPE, 0.1
    c = _range(server, "light=point&h_mm=100&lx=0.01")
    x, y = TEST_GRID.x, TEST_GRID.y
    cols = np.sum((x >= h * (0.01 - om)) & (x <= h * (0.01 + om)))
    rows = np.sum(np.abs(y) <= h * om)
    assert cols == pytest.approx(2 * h * om / TEST_GRID.pitch[1], abs=1.0)
    assert c["light_outside_fraction"] == pytest.approx(1 - cols * rows / TEST_GRID.nx / TEST_GRID.ny, abs=1e-12)
    assert c["light_tangents"][:2] == pytest.approx([0.01 - x.max() / h, 0.01 - x.min() / h], rel=1e-12)
    assert "% of the image is lit from beyond Omega_M" in c["messages"][0]
    # the page's "point light overhead" height: the lowest at which every pixel centre is inside
    reach = max(np.abs(x).max(), np.abs(y).max())
    assert _range(server, f"light=point&h_mm={reach / om * 1e3 * 1.001:.4f}")["ok"]
    assert not _range(server, f"light=point&h_mm={reach / om * 1e3 * 0.99:.4f}")["ok"]


def test_renders_say_the_range_in_their_headers(server):
    st_, h, _ = get(server, "/api/render.png?side=target&lx=0.06")
    assert st_ == 200 and h["X-Range"] == "outside" and "light beyond" in h["X-Range-Warning"]
    st_, h, _ = get(server, "/api/render.png?side=target&lx=0.01&vx=-0.01")
    assert st_ == 200 and h["X-Range"] == "ok" and h["X-Range-Warning"] == ""


def test_info_states_the_range_and_the_colour_scale(server, design):
    info = json.loads(get(server, "/api/info")[2])
    assert info["range"]["omega_m"] == design.geometry.angular_range
    assert info["range"]["omega_m_deg"] == pytest.approx(math.degrees(math.atan(OMEGA_PROTOTYPE)), rel=1e-12)
    assert info["range"]["slope_bound"] == pytest.approx(633e-9 / (4 * 8e-6), rel=1e-12)
    assert info["layer"]["size_m"] == pytest.approx([1080 * 8e-6, 1920 * 8e-6])
    assert len(info["slope_map"]["palette"]) == 17 and info["slope_map"]["over_colour"] == "#ffdd00"
    # each layer's map against its own bound: 2 S_M = lambda / (2 pitch) front (ERRATA 7), S_M back
    assert info["slope_map"]["bounds"]["front"] == pytest.approx(633e-9 / (2 * 8e-6), rel=1e-12)
    assert info["slope_map"]["bounds"]["back"] == pytest.approx(633e-9 / (4 * 8e-6), rel=1e-12)
    assert json.loads(get(server, "/api/designs")[2]) == {"designs": ["plane.npz"], "current": "plane.npz",
                                                          "switchable": False}


@pytest.mark.parametrize("query, word", [
    ("lx=abc", "'lx'"), ("h_mm=0&light=point", "'h_mm'"), ("side=target", "'side'"), ("vy=2", "'vy'"),
    ("design=a.npz", "'design'"),
])
def test_bad_range_queries_are_one_line_400s(server, query, word):
    st_, _, body = get(server, "/api/range.json?" + query)
    assert st_ == 400 and word.encode() in body and len(body.strip().splitlines()) == 1


def test_slm_frame_downloads_as_an_attachment(server):
    st_, h, body = get(server, "/api/frame.png?layer=back&download=1")
    if st_ == 409:  # the SLM stage refuses this design's frames: no attachment then
        assert "Content-Disposition" not in h
        return
    assert st_ == 200 and body[:8] == b"\x89PNG\r\n\x1a\n"
    assert h["Content-Disposition"] == 'attachment; filename="plane-back-slm.png"'
    assert "Content-Disposition" not in get(server, "/api/frame.png?layer=back")[1]
    assert get(server, "/api/frame.png?layer=back&download=yes")[0] == 400


# -- a folder of designs ---------------------------------------------------------------

@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    root = tmp_path_factory.mktemp("designs")
    d = root / "designs"
    d.mkdir()
    save_design(plane_design((270, 480), 32e-6), d / "plane-a.npz")
    save_design(plane_design((270, 480), 32e-6), d / "plane_b.npz")
    (d / "notes.txt").write_text("not a design")
    (d / ".hidden.npz").write_bytes(b"x")
    (d / "sub.npz").mkdir()
    (root / "outside.npz").write_bytes(b"secret")
    (d / "link.npz").symlink_to(root / "outside.npz")
    (d / "zz-broken.npz").write_bytes(b"not a zip")
    return d


@pytest.fixture(scope="module")
def folder_server(folder):
    srv = make_server(FolderApp(folder, renderer=lambda des: LiveRenderer(des, grid=TEST_GRID)), port=0)
    serve_in_thread(srv)
    yield srv
    srv.shutdown()
    srv.server_close()


def test_a_folder_lists_only_its_plain_design_files(folder, folder_server, tmp_path):
    assert list_designs(folder) == ["plane-a.npz", "plane_b.npz", "zz-broken.npz"]
    listing = json.loads(get(folder_server, "/api/designs")[2])
    assert listing["designs"] == ["plane-a.npz", "plane_b.npz", "zz-broken.npz"] and listing["switchable"]
    assert listing["current"] == "plane-a.npz"
    with pytest.raises(ConfigError, match="no design files"):
        FolderApp(tmp_path)


def test_the_design_parameter_switches_designs(folder_server):
    for name in ("plane-a.npz", "plane_b.npz", "plane-a.npz"):
        info = json.loads(get(folder_server, f"/api/info?design={name}")[2])
        assert info["name"] == name
    assert json.loads(get(folder_server, "/api/info")[2])["name"] == "plane-a.npz"
    st_, h, _ = get(folder_server, "/api/render.png?side=target&lx=0.05&design=plane_b.npz")
    assert st_ == 200 and h["X-Range"] == "outside"
    assert _range(folder_server, "design=plane_b.npz&lx=0.01")["ok"]
    st_, h, _ = get(folder_server, "/api/frame.png?layer=front&download=1&design=plane_b.npz")
    if st_ == 200:
        assert 'filename="plane_b-front-slm.png"' in h["Content-Disposition"]


@pytest.mark.parametrize("value", [
    "../outside.npz", "%2e%2e%2foutside.npz", "..%2Foutside.npz", "%2Fetc%2Fpasswd", "link.npz", "sub.npz",
    ".hidden.npz", "notes.txt", "missing.npz", "", "plane-a.npz%00", "plane-a.npz%2F", "%C0%AE%C0%AE",
    "plane-a.npz&design=plane_b.npz", "a" * 200 + ".npz", "%ff",
])
def test_bad_design_names_are_one_line_400s(folder_server, value):
    st_, h, body = get(folder_server, f"/api/info?design={value}")
    assert st_ == 400, body
    assert h["Content-Type"].startswith("text/plain") and len(body.strip().splitlines()) == 1
    assert b"Traceback" not in body and b"secret" not in body
    assert folder_server.app.errors_5xx == 0


def test_a_broken_file_is_a_one_line_400_and_the_page_still_loads(folder_server):
    st_, _, body = get(folder_server, "/api/info?design=zz-broken.npz")
    assert st_ == 400 and body.startswith(b"bad request: ") and len(body.strip().splitlines()) == 1
    assert get(folder_server, "/")[0] == 200 and get(folder_server, "/static/viewer.js")[0] == 200
    assert get(folder_server, "/?design=zz-broken.npz")[0] == 400  # naming it still loads it
    assert folder_server.app.errors_5xx == 0


def test_cli_view_of_an_empty_folder_is_one_line_error(tmp_path):
    proc = _cli("view", str(tmp_path))
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert err.startswith("error:") and "no design files" in err and len(err.strip().splitlines()) == 1
