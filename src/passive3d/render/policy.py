"""Which pixel estimator renders an image: the rule behind ``render.image(..., estimator="auto")``.

The converged hit-plane estimator (:mod:`passive3d.render.hitplane`, run by
:func:`passive3d.render.hitimage.hitplane_image`) where it applies and is
validated, else the sampled reference at the caller's sampling:

1. a camera other than a telecentric one with a positive acceptance
   (a :class:`PerspectiveCamera`, a pinhole acceptance) -> reference;
2. exact optics -> reference (the hit-plane estimator is paraxial);
3. the target of a scene with wide lobes (largest micro-bump slope at least
   :data:`WIDE_LOBE_SLOPE`) -> reference;
4. a display the hit-plane estimator refuses
   (:func:`passive3d.render.hitplane.supported`: wide lobes on Eq. (7)'s
   parabolic bumps) -> reference;
5. otherwise -> hit plane, with a focus other than z = 0 emulated by moving
   the pixel grid (:mod:`passive3d.render.hitimage`).

:func:`choose_estimator` is that rule and nothing else; the estimators
themselves sit in :data:`passive3d.render.image.ESTIMATORS`.
"""

from __future__ import annotations

from dataclasses import replace

from ..design.core import Design
from ..errors import ConfigError
from ..scene import Scene
from .cameras import Camera, OrthographicCamera
from .core import OPTICS, resolve
from .hitplane import supported

#: Scenes whose bumps are at least this steep (S_BRDF; the synthetic scenes'
#: matte dots, β = Ω_M = 0.2, and glossy ones, 0.05) have their *targets*
#: rendered by the reference: on a uniform β = 0.2 lobe (a 1 mm plane at
#: 15 mm, light (0.15, 0.06), camera on the axis) the hit-plane estimator's
#: mean is 15 % below the closed form π r² / (16 β²), the reference's at
#: Sampling(4, 2) within 10 % (tests/test_report.py). Their displays are left
#: to :func:`passive3d.render.hitplane.supported` (folded bumps: hit plane;
#: parabolic bumps: reference). Narrow lobes agree (bunny, step logos,
#: character: 1-3 % rel. L1 where lit).
WIDE_LOBE_SLOPE = 0.05

#: Reasons :func:`choose_estimator` gives (``Image.meta["estimator_reason"]``);
#: a camera of another kind is named by its class.
REASON_ZERO_ACCEPTANCE = "zero acceptance"
REASON_EXACT = "exact optics"
REASON_WIDE = "wide lobes"
REASON_TELECENTRIC = "telecentric, paraxial"
REASON_FOCUS = "focus emulated"
#: Reason recorded when the caller named the estimator.
REASON_REQUESTED = "requested"


def choose_estimator(obj: Scene | Design, camera: Camera, optics: str = "paraxial",
                     side: str = "display") -> tuple[str, str]:
    """The estimator ``render.image(..., estimator="auto")`` uses, and why (see the module's rule).

    Parameters
    ----------
    obj : Scene or Design
        What is rendered (a bare scene: target only).
    camera : OrthographicCamera or PerspectiveCamera
    optics : {"paraxial", "exact"}
    side : {"target", "display"}

    Returns
    -------
    (str, str)
        ``("hitplane" | "reference", reason)``; the reason is one of the
        ``REASON_*`` strings or the camera's class name.

    Raises
    ------
    ConfigError
        An unknown side or optics, or a display asked of a bare scene.
    """
    scene, _ = resolve(obj, side)
    if optics not in OPTICS:
        raise ConfigError(f"optics must be one of {OPTICS}, got {optics!r}")
    if not isinstance(camera, OrthographicCamera):
        return "reference", type(camera).__name__
    if camera.acceptance <= 0.0:
        return "reference", REASON_ZERO_ACCEPTANCE
    if optics != "paraxial":
        return "reference", REASON_EXACT
    if side == "target" and scene.max_bump_slope() >= WIDE_LOBE_SLOPE:
        return "reference", REASON_WIDE
    if not supported(replace(camera, focus_depth=0.0), optics, obj, side):
        return "reference", REASON_WIDE
    return "hitplane", REASON_FOCUS if camera.focus_depth != 0.0 else REASON_TELECENTRIC
