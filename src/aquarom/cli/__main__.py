"""``python -m aquarom.cli ...``: the same as the ``aquarom`` console script."""

from __future__ import annotations

import sys

from . import main

sys.exit(main())
