"""``python -m rasmc``: the same as the ``rasmc`` command."""

import sys

from rasmc.cli import main

sys.exit(main())
