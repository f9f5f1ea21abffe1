"""``python -m goalmap``: the command line (:mod:`goalmap.cli`)."""

import sys

from goalmap.cli import main

sys.exit(main())
