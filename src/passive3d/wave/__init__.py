"""Wave optics of SLM phase patterns (paper Appendix C).

* :mod:`.farfield` — coherent far-field reflectance (Eqs. 39-40)
* :mod:`.coherence` — partially coherent reflectance, coherence length (Eqs. 41-42), polychromatic sums
* :mod:`.lightfield` — flatland wave and geometric lightfields (:class:`passive3d.lightfield.Lightfield`,
  ``values[α, x]``) and their distance
* :mod:`.spectra` — illumination spectra (a 20 nm LED, white light)
* :mod:`.fig17` — the geometric-vs-wave study of Fig. 17
* :mod:`.display` — the whole two-layer display from its SLM frames: camera images
  (:func:`display_image`), with :mod:`.plan` (settings, sampling, padding, memory),
  :mod:`.layers` (phases per cell, SLM realism), :mod:`.sources` (lights, cameras,
  partial coherence), :mod:`.propagate` (band-limited angular spectrum), :mod:`.camera`
  (pupil and pixels) and :mod:`.outgoing` (outgoing field, lightfield of a row)
"""

from ..lightfield import Lightfield
from .coherence import (
    box_average,
    coherence_length,
    local_spectra_average,
    partially_coherent_1d,
    partially_coherent_2d,
    polychromatic_1d,
)
from .display import Energy, WaveImage, display_image, display_images, display_line_sums, n_members, sum_line_sums
from .farfield import WaveError, angle_axis, far_field_1d, far_field_2d, modulation
from .layers import LayerPhases, SlmRealism, phases_from_design, phases_from_frames, phases_from_grey
from .lightfield import geometric_lightfield_1d, lightfield_distance, stray_fraction, wave_lightfield_1d
from .outgoing import OutgoingField, display_lightfield, outgoing_field
from .plan import WavePlan, WaveSettings, make_plan

__all__ = [
    "Energy", "LayerPhases", "OutgoingField", "SlmRealism", "WaveImage", "WavePlan",
    "WaveSettings", "display_image", "display_images", "display_line_sums", "display_lightfield", "make_plan",
    "n_members", "outgoing_field", "sum_line_sums", "phases_from_design", "phases_from_frames", "phases_from_grey",
    "Lightfield", "WaveError", "angle_axis", "box_average", "coherence_length", "far_field_1d",
    "far_field_2d", "geometric_lightfield_1d", "lightfield_distance", "local_spectra_average",
    "modulation", "partially_coherent_1d", "partially_coherent_2d", "polychromatic_1d",
    "stray_fraction", "wave_lightfield_1d",
]
