"""Output paths of the commands, checked when the command line is parsed (before any work)."""

from __future__ import annotations

from pathlib import Path

import click

from ..io import check_output


class OutputPath(click.ParamType):
    """A click type for a file or folder a command will write: :func:`passive3d.io.check_output` at parse time.

    A path that cannot be written (a file where a folder is needed, a folder
    where a file is, no permission) fails as one line naming the option,
    before the command renders or designs anything.

    Parameters
    ----------
    kind : {"file", "folder"}
        Whether the value names one file or a folder of outputs.
    path_type : type, optional
        ``Path`` to hand the command a :class:`pathlib.Path`; default ``str``.
    """

    def __init__(self, kind: str = "file", path_type: type = str) -> None:
        self.kind = kind
        self.path_type = path_type
        self.name = "file" if kind == "file" else "directory"

    def convert(self, value, param, ctx):
        """The checked path (raises :class:`passive3d.errors.OutputPathError`, one line, if unwritable)."""
        what = param.opts[-1] if param is not None and param.param_type_name == "option" else (
            param.human_readable_name if param is not None else "output")
        check_output(value, self.kind, what=what)
        return self.path_type(value) if self.path_type is Path else str(value)


#: The type of ``-o FILE`` options.
OUT_FILE = OutputPath("file")
#: The type of ``-o DIR`` options.
OUT_DIR = OutputPath("folder")
