"""``python -m plaid``: the ``plaid`` command."""

import sys

from plaid.cli import main

if __name__ == "__main__":
    sys.exit(main())
