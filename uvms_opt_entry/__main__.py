"""``python -m uvms_opt_entry``: the ``uvms-opt`` console script."""

import sys

from . import main

sys.exit(main())
