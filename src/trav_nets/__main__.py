"""``python -m trav_nets <command>``: the same entry as the ``trav-nets`` console script
(:func:`trav_nets.cli.main`)."""

import sys

from trav_nets.cli import main

if __name__ == "__main__":
    sys.exit(main())
