"""``python -m tendoscope``: the same as the ``tendoscope`` command (see :mod:`tendoscope.cli`)."""

import sys

from tendoscope.cli import main

sys.exit(main())
