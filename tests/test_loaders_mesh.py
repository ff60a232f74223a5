"""Mesh rasterisation against analytic heights, and what it reports at holes and overhangs."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from passive3d.errors import SceneError
from passive3d.grid import Grid
from passive3d.scene.mesh import MeshPlacement, mesh_height_field, orient_mesh, rasterize_mesh, read_mesh
from passive3d.scene.occlusion import occlusion_report

#: Planar facets are interpolated exactly; only round-off remains (relative).
PLANAR_RTOL = 1e-12


def _max_circumradius(mesh: trimesh.Trimesh) -> float:
    tri = mesh.vertices[mesh.faces]
    a = np.linalg.norm(tri[:, 1] - tri[:, 2], axis=1)
    b = np.linalg.norm(tri[:, 0] - tri[:, 2], axis=1)
    c = np.linalg.norm(tri[:, 0] - tri[:, 1], axis=1)
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    return float(np.max(a * b * c / (4 * area)))


def test_sphere_cap_rasterises_to_the_analytic_height():
    R, z0 = 1.0, 5.0
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=R)
    grid = Grid.centered((101, 101), 0.025)
    raster = rasterize_mesh(orient_mesh(sphere.vertices, "+z") + [0, 0, z0], sphere.faces, grid)
    X, Y = grid.mesh()
    r = np.hypot(X, Y)
    inside = r < 0.8 * R
    exact = z0 - np.sqrt(R * R - np.minimum(r, R) ** 2)
    # An inscribed facet lies inside the sphere by at most the sagitta of its
    # circumcircle, R - sqrt(R^2 - rho^2); along the axis that gap grows by
    # 1/cos(theta) of the surface tilt, at most 1/0.6 for r < 0.8 R.
    rho = _max_circumradius(sphere)
    bound = (R - np.sqrt(R * R - rho * rho)) / 0.6
    err = np.abs(raster.depth - exact)[inside]
    assert err.max() <= bound
    assert err.max() > 0.05 * bound  # the bound is not vacuous
    # a closed sphere is entered once per ray: no overhangs, no back faces
    assert raster.overhangs.sum() == 0 and raster.backface.sum() == 0
    # holes exactly outside the silhouette (faceting shrinks it by < rho^2/R)
    assert np.all(raster.holes[r > R])
    assert not np.any(raster.holes[r < R - rho])


def test_step_of_two_boxes_is_exact():
    low = trimesh.creation.box(extents=(1.0, 2.0, 0.5))
    low.apply_translation((-0.5, 0.0, 0.25))         # top at z = 0.5
    high = trimesh.creation.box(extents=(1.0, 2.0, 1.25))
    high.apply_translation((0.5, 0.0, 0.625))         # top at z = 1.25
    mesh = trimesh.util.concatenate([low, high])
    grid = Grid.centered((40, 40), 0.05)              # sample centres avoid x = 0
    z0 = 10.0
    raster = rasterize_mesh(orient_mesh(mesh.vertices, "+z") + [0, 0, z0], mesh.faces, grid)
    X, _ = grid.mesh()
    expect = np.where(X < 0, z0 - 0.5, z0 - 1.25)
    np.testing.assert_allclose(raster.depth, expect, rtol=PLANAR_RTOL)
    assert raster.overhangs.sum() == 0


def test_step_mesh_via_placement_and_its_occlusion():
    """A sharp step of Δz hides a strip Ω_M·Δz wide behind its top edge (Sec. 2 (iii))."""
    low = trimesh.creation.box(extents=(1.0, 1.0, 0.2))
    low.apply_translation((-0.5, 0, 0.1))
    high = trimesh.creation.box(extents=(1.0, 1.0, 0.4))
    high.apply_translation((0.5, 0, 0.2))
    mesh = trimesh.util.concatenate([low, high])
    grid = Grid.centered((20, 200), 0.01e-3)  # 2 mm wide, 10 um pitch
    depth, report = mesh_height_field(mesh.vertices, mesh.faces, grid,
                                      MeshPlacement("+z", scale=1e-3, near=30e-3))
    dz = 0.2e-3
    np.testing.assert_allclose(depth[:, grid.x < 0], 30e-3 + dz, rtol=PLANAR_RTOL)
    np.testing.assert_allclose(depth[:, grid.x > 0], 30e-3, rtol=PLANAR_RTOL)
    assert report.holes == 0 and report.overhangs == 0
    omega = 0.05
    occ = occlusion_report(depth, grid, omega)
    hidden_cols = occ.hidden.any(axis=0)
    # hidden: samples on the low plane within Ω_M Δz = 10 um of the step, one column
    expect_cols = (grid.x < 0) & (grid.x > -omega * dz - 1e-12)
    assert np.array_equal(hidden_cols, expect_cols)
    assert "hidden" in occ.line()


def test_overhang_and_interior_holes_are_reported():
    torus = trimesh.creation.torus(1.0, 0.3)
    grid = Grid.centered((81, 81), 0.04)
    edge_on = rasterize_mesh(orient_mesh(torus.vertices, "+y") + [0, 0, 5], torus.faces, grid)
    # seen edge-on, the ring's near arc hides the far arc: two entries per ray there
    X, Y = grid.mesh()
    assert edge_on.overhangs[np.abs(X) < 0.6].any()
    flat = rasterize_mesh(orient_mesh(torus.vertices, "+z") + [0, 0, 5], torus.faces, grid)
    assert flat.overhangs.sum() == 0
    r = np.hypot(X, Y)
    inner = flat.interior_holes()
    assert np.all(inner[r < 0.69]) and not np.any(inner[r > 0.71])


def test_open_mesh_seen_from_behind_reports_back_faces():
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    keep = np.all(sphere.vertices[sphere.faces][:, :, 2] > 0.5, axis=1)   # an open cap
    cap = trimesh.Trimesh(sphere.vertices, sphere.faces[keep], process=False)
    grid = Grid.centered((31, 31), 0.05)
    front = rasterize_mesh(orient_mesh(cap.vertices, "+z") + [0, 0, 5], cap.faces, grid)
    back = rasterize_mesh(orient_mesh(cap.vertices, "-z") + [0, 0, 5], cap.faces, grid)
    assert front.backface.sum() == 0
    assert back.backface.sum() == np.isfinite(back.depth).sum() > 0


def test_read_mesh_roundtrip_and_errors(tmp_path):
    sphere = trimesh.creation.icosphere(subdivisions=2)
    for ext in ("stl", "obj", "ply"):
        p = tmp_path / f"s.{ext}"
        sphere.export(p)
        v, f = read_mesh(p)
        assert f.shape[1] == 3 and len(f) == len(sphere.faces)
    bad = tmp_path / "bad.stl"
    bad.write_bytes(b"solid x\nfacet nonsense\n")
    with pytest.raises(SceneError, match="bad.stl"):
        read_mesh(bad)
    other = tmp_path / "m.fbx"
    other.write_bytes(b"x")
    with pytest.raises(SceneError, match="unsupported"):
        read_mesh(other)
