"""``python -m stereomatch``: the command line (:mod:`stereomatch.cli`)."""

import sys

from .cli import main

sys.exit(main())
