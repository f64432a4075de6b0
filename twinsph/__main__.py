"""`python -m twinsph`: the same command line as `twinsph`."""

import sys

from .cli import main

sys.exit(main())
