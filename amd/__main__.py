"""``python -m amd``: see :mod:`amd.cli`."""

import sys

from .cli import main

sys.exit(main())
