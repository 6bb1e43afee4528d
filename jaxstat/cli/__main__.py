"""``python -m jaxstat.cli``: the ``jaxstat`` command."""

import sys

from . import main

sys.exit(main())
