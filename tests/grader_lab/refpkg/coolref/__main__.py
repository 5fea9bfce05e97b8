"""``python -m coolref``: a stand-in for a package's command line, which exits when imported."""

import sys

sys.exit("coolref has no command line")
