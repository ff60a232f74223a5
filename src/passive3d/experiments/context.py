"""What the figure experiments share: sampling settings, the designs and hit tables made so far.

An experiment (a function of this package) computes the numbers and images
of one figure of the paper; it takes a :class:`Context` and returns a frozen
dataclass. The report builds its context from a :class:`Profile` (how much
work to spend), ``passive3d figure`` from the command's sampling.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from ..design.core import Design
from ..design.methods import METHODS
from ..render import HitCache, HitSampling, Sampling
from ..scene import gallery

#: Estimator policies of :func:`passive3d.experiments.rendering.render`: ``"auto"`` picks the
#: hit-plane estimator where it applies, ``"reference"`` always renders with the sampled reference.
ESTIMATORS = ("auto", "reference")


@dataclass(frozen=True)
class Profile:
    """How much work the report spends.

    Parameters
    ----------
    name : str
    hit_per_dot : int or None
        Hit samples per dot of the hit-plane estimator (None: the renderer's
        default), which makes every telecentric paraxial image (Figs. 9-15).
    reference_sampling : (n_pos, n_dir)
        Sampling of the reference estimator where the hit-plane estimator is
        not used (targets of wide lobes and displays of wide lobes with
        parabolic bumps, :data:`passive3d.render.policy.WIDE_LOBE_SLOPE`;
        cameras it does not cover). (4, 2) costs ~0.1 s per 400 pixels; on the
        synthetic step's matte/glossy checker it is 9-19 % rel. L1 per pixel
        from Sampling(8, 16), with the mean within 3 % (measured).
    n_lights : int
        Lights per axis of the lighting grids (Figs. 10, 15).
    n_views : int
        Viewpoints of the view sweep (Fig. 14).
    heights : tuple of float
        Point-light heights (m) of Fig. 11.
    admm_tol : float
        Relative ADMM tolerance of Algorithm 1's front-layer QP.
    synthetic_scenes : tuple of str
        Gallery scenes with real depth used by Figs. 9-11.
    lightfield_rays : int
        Entering rays per x bin of the flatland lightfields (Fig. 6).
    fig17_dots : int
        Dots of the Fig. 17 surface.
    fig16_depths : tuple of float
        Plane depths of Fig. 16 as fractions of the layer distance D.
    fig16_angles_deg : tuple of float
        Light angles (deg) of Fig. 16 (the first is the untilted case).
    wave_directions : int
        Plane waves sampling the light's disc in the wave-optics judge of a
        display (the wave-display section).
    """

    name: str
    hit_per_dot: int | None
    reference_sampling: tuple[int, int]
    n_lights: int
    n_views: int
    heights: tuple[float, ...]
    admm_tol: float
    synthetic_scenes: tuple[str, ...]
    lightfield_rays: int
    fig17_dots: int
    fig16_depths: tuple[float, ...] = (0.95, 0.75, 0.5)
    fig16_angles_deg: tuple[float, ...] = (0.0, 10.0, 20.0, 30.0)
    wave_directions: int = 16


PROFILES: dict[str, Profile] = {
    "full": Profile("full", None, (4, 2), 5, 5, (5e-3, 10e-3, 20e-3, 40e-3), 1e-4,
                    ("synthetic-step", "synthetic-relief"), 2000, 12),
    "quick": Profile("quick", None, (4, 2), 3, 3, (5e-3, 20e-3), 1e-3, ("synthetic-step",), 400, 6,
                     (0.95, 0.5), (0.0, 30.0), wave_directions=4),
}


@dataclass
class Context:
    """Render settings of every experiment and the designs and hit tables made so far.

    Parameters
    ----------
    sampling : Sampling
        The reference estimator's sampling (cameras and lobes the hit-plane
        estimator does not cover, and every image under ``estimator="reference"``).
    hit_sampling : HitSampling
        Hit samples per dot of the hit-plane estimator.
    estimator : {"auto", "reference"}
        ``"auto"``: the hit-plane estimator where it applies, else the
        reference; ``"reference"``: the reference everywhere.
    admm_tol : float or None
        Relative ADMM tolerance of Algorithm 1 in :func:`design_of` (None: the method's default).
    designs, design_seconds, hits, render_log
        Caches and logs filled by the experiments (gallery designs by name and
        their design time in s; the hit tables, a :class:`passive3d.render.HitCache`
        covering each design's angular range; ``(estimator, reason)`` per image).
    """

    sampling: Sampling = field(default_factory=lambda: Sampling(4, 2))
    hit_sampling: HitSampling = field(default_factory=HitSampling)
    estimator: str = "auto"
    admm_tol: float | None = None
    designs: dict = field(default_factory=dict)
    design_seconds: dict = field(default_factory=dict)
    hits: HitCache = field(default_factory=lambda: HitCache(cover="range"))
    render_log: list = field(default_factory=list)

    @classmethod
    def from_profile(cls, profile: Profile) -> "Context":
        """The report's context: the hit-plane estimator where it applies, the profile's samplings.

        Parameters
        ----------
        profile : Profile

        Returns
        -------
        Context
        """
        return cls(Sampling(*profile.reference_sampling), HitSampling(profile.hit_per_dot), "auto",
                   profile.admm_tol)

    @classmethod
    def reference(cls, sampling: Sampling | None = None) -> "Context":
        """A context rendering every image with the reference estimator at ``sampling``.

        Parameters
        ----------
        sampling : Sampling, optional
            Samples per pixel (default: the renderer's default ``Sampling()``).

        Returns
        -------
        Context
        """
        return cls(sampling=sampling or Sampling(), estimator="reference")

    def method_options(self, method: str) -> dict:
        """Keyword options of the design ``method`` under this context (Algorithm 1's ADMM tolerance)."""
        return {"tol": self.admm_tol} if method == "algorithm1" and self.admm_tol is not None else {}


def design_of(ctx: Context, name: str) -> Design:
    """The gallery scene ``name`` designed by its gallery method (cached in ``ctx``).

    Parameters
    ----------
    ctx : Context
    name : str
        A key of :data:`passive3d.scene.gallery.GALLERY`.

    Returns
    -------
    Design
        Its design time (s) is recorded in ``ctx.design_seconds[name]``.
    """
    if name in ctx.designs:
        return ctx.designs[name]
    entry = gallery.GALLERY[name]
    scene, geo = gallery.load(name)
    t0 = time.perf_counter()
    design = METHODS[entry.method](scene, geo, **ctx.method_options(entry.method))
    ctx.design_seconds[name] = time.perf_counter() - t0
    ctx.designs[name] = design
    return design
