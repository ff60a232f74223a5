"""Dynamic content: scenes that move, designed frame by frame into SLM frame sequences.

* :mod:`.motion` — keyframed poses (:class:`Pose`, :class:`Motion`), the
  generator of a sequence's scenes (:func:`scene_sequence`), the ``[motion]``
  table of scene files (:func:`load_animated_scene`)
* :mod:`.sequence` — frames designed warm-started from the previous one
  (:func:`design_sequence`), their SLM file set (:func:`sequence_files`)
* :mod:`.stream` — the real-time Claim 1 path: grey levels of both layers
  in one fused pass per layer (:class:`Claim1Stream`)
* :mod:`.preview` — the labelled preview video under a moving light
"""

from .motion import Motion, Pose, load_animated_scene, parse_motion, posed_scene, scene_sequence
from .sequence import FrameDesign, design_frame, design_sequence, sequence_files

__all__ = [
    "FrameDesign", "Motion", "Pose", "design_frame", "design_sequence", "load_animated_scene",
    "parse_motion", "posed_scene", "scene_sequence", "sequence_files",
]
