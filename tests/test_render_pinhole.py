"""Perspective (pinhole) cameras at a finite position: where a mirror's highlight appears, and the far limit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from passive3d.brdf import isotropic, mirror
from passive3d.grid import Grid
from passive3d.metrics import rel_l1
from passive3d.render import CollimatedLight, OrthographicCamera, PerspectiveCamera, PointLight, Sampling, image
from passive3d.scene import make_scene

DOT = 100e-6
#: Mirror depth behind the front plane (m).
MIRROR_DEPTH = 20e-3
#: The image of the spherical source through the camera's aperture is
#: symmetric about the reflection point up to its perspective distortion,
#: ~(R/d)^2 tan θ ~ 1e-7 m here; sampling a ~5-pixel blob with 2x2 positions
#: and 8x8 aperture points per pixel moves its centroid by a few hundredths
#: of a pixel. 0.1 pixel bounds both.
CENTROID_TOL_PX = 0.1
#: Beyond this many pixels from the predicted highlight the mirror sends no
#: light to the camera: the source's image (radius ~R/2 on the pixel plane)
#: blurred by the aperture (~a/2) spans ~3 pixels.
DARK_BEYOND_PX = 6.0


def flat(brdf, depth: float = MIRROR_DEPTH, n: tuple[int, int] = (80, 100)):
    g = Grid.centered(n, DOT)
    return make_scene("plane", np.full(g.shape, depth), g, None, (brdf,), DOT)


def mirror_highlight(cam, light, c: float) -> tuple[float, float]:
    """Where the reflection of ``light`` in the mirror z = c is seen from ``cam``, on the pixel plane z = 0.

    With heights measured from the mirror, ``H = c - z``, the point of the
    mirror where the angles of incidence and reflection agree is
    ``x_h = (x_c H_l + x_l H_c) / (H_l + H_c)`` (same for y); the camera's ray
    to it crosses z = 0 at ``x_c + (x_h - x_c) (-z_c) / H_c``.
    """
    (xc, yc, zc), (xl, yl, zl) = cam, light
    hc, hl = c - zc, c - zl
    xh = (xc * hl + xl * hc) / (hl + hc)
    yh = (yc * hl + yl * hc) / (hl + hc)
    return xc + (xh - xc) * (-zc) / hc, yc + (yh - yc) * (-zc) / hc


@pytest.mark.parametrize("optics", ["paraxial", "exact"])
def test_point_light_highlight_in_a_flat_mirror_sits_where_incidence_equals_reflection(optics):
    """Both optics: straight rays and a flat mirror are exact in tangent space too."""
    cam_pos, light_pos = (-4e-3, 2e-3, -100e-3), (6e-3, -3e-3, -60e-3)
    x0, y0 = mirror_highlight(cam_pos, light_pos, MIRROR_DEPTH)
    pix = Grid.centered((24, 32), DOT)
    im = image(flat(mirror()), PointLight(light_pos, radius=0.4e-3),
               PerspectiveCamera(cam_pos, aperture_radius=0.2e-3), side="target", grid=pix,
               sampling=Sampling(2, 8), optics=optics)
    v = im.values
    assert v.max() > 0.5  # the source's image covers whole pixels: a mirror returns its full radiance
    X, Y = pix.mesh()
    cx, cy = (v * X).sum() / v.sum(), (v * Y).sum() / v.sum()
    assert abs(cx - x0) / DOT < CENTROID_TOL_PX and abs(cy - y0) / DOT < CENTROID_TOL_PX, \
        ((cx - x0) / DOT, (cy - y0) / DOT)
    far = np.hypot(X - x0, Y - y0) > DARK_BEYOND_PX * DOT
    assert np.all(v[far] == 0.0) and np.all(im.lost == 0.0)


#: Far-field limit. At focus point x_f the pinhole collects the tangents
#: (c + a d - x_f) / Z: the telecentric camera's disc (radius a / Z, the
#: same acceptance) about the view tangent -x_f / Z instead of 0. The image
#: differs from the telecentric one to first order in the field's half
#: width over Z, so doubling Z halves the difference. The ratio is 1/2 up
#: to the next order and the estimator's own error, which differs between
#: the two cameras (other sample directions per pixel; ~0.5 % of a 2-7 %
#: difference here, ~0.1 of the ratio): 0.15 either way.
HALVING_TOL = 0.15
#: The level itself: at Z = 1 m over a 1.6 mm field on the rim of a glossy
#: lobe the difference is ~2 % (first order: field / Z against the lobe's
#: rim width); bounded at 3 %.
FAR_Z1_BOUND = 0.03


def test_perspective_camera_converges_to_the_telecentric_image_as_one_over_distance():
    """Glossy plane lit so the camera sits on the lobe's rim: the image depends on the view tangent."""
    sc = flat(isotropic(0.02), n=(30, 40))
    light = CollimatedLight((0.035, 0.0))  # h = 0.0175 on axis: inside the support's rim band
    pix = Grid.centered((4, 16), DOT)
    s = Sampling(2, 32)  # many camera directions: the rim is point-sampled along them
    acc = math.radians(1.0)
    ortho = image(sc, light, OrthographicCamera((0.0, 0.0), acc), side="target", grid=pix, sampling=s)
    diffs = []
    for z in (0.25, 0.5, 1.0):
        cam = PerspectiveCamera((0.0, 0.0, -z), aperture_radius=z * math.tan(acc / 2))
        diffs.append(rel_l1(image(sc, light, cam, side="target", grid=pix, sampling=s), ortho))
    ratios = np.array(diffs[1:]) / np.array(diffs[:-1])
    assert np.all(np.abs(ratios - 0.5) < HALVING_TOL), (diffs, ratios)
    assert diffs[-1] < FAR_Z1_BOUND, diffs
