"""Allow ``python -m activeseat``."""

import sys

from activeseat.cli import main

sys.exit(main())
