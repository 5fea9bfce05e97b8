"""``python -m grader``: the same as the ``grader`` command."""

import sys

from .cli import command

__all__ = []

if __name__ == "__main__":
    sys.exit(command())
