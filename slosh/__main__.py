"""``python -m slosh``: the command-line interface (see :mod:`slosh.cli`)."""

import sys

from slosh.cli import main

sys.exit(main())
