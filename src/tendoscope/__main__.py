"""``python -m tendoscope``: the same as the ``tendoscope`` command (see :mod:`tendoscope.cli`)."""

import sys

from .cli import main

sys.exit(main())
