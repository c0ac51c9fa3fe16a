"""``python -m busopt ...``: the same command line as the ``busopt`` executable."""

import sys

from .cli import main

sys.exit(main())
