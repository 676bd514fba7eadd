"""``python -m tvsmc.cli ...``: the same as the ``tvsmc`` command."""

import sys

from . import main

sys.exit(main())
