"""``python -m passive3d ...``: the same command line as the ``passive3d`` script."""

import sys

from .cli import main

sys.exit(main())
