"""Run ``aquarom swimmer ...`` in a subprocess (for the kill -9 tests)."""

import sys

from aquarom.cli import main

sys.exit(main(["swimmer", *sys.argv[1:]]))
