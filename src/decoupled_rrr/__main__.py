"""``python -m decoupled_rrr ARGS`` runs the command line as ``decoupled-rrr ARGS`` does."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
