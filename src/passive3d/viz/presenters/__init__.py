"""Presenters of the paper's figures: the matplotlib figure and a caption written from an experiment's numbers.

Each ``present_*`` function takes the frozen dataclass an experiment of
:mod:`passive3d.experiments` returned and gives a :class:`Figure` (figure,
caption, numbers as the report's table shows them); each ``write_*``
function writes the files of a ``passive3d figure`` subcommand through
:func:`passive3d.io.save_figure` and returns its JSON summary.
"""

from .common import Figure, estimator_sentence

__all__ = ["Figure", "estimator_sentence"]
