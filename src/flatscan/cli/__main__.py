"""``python -m flatscan.cli``."""

import sys

from flatscan.cli import main

sys.exit(main())
