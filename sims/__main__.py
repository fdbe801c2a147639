"""``python -m sims`` does what the ``drake-lipm`` command does."""

import sys

from sims.cli import main

sys.exit(main())
