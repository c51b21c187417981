"""Generate simulated recordings:
python simulate.py world=park robot=pioneer3at recordings=8 out=data/sim/park

A user error (a bad argument, an unknown key, an output folder holding recordings of another
config) is one line ``simulate.py: <message>`` on stderr and exit status 2."""

import sys

from trav_nets.cli import main

if __name__ == "__main__":
    sys.exit(main(["simulate", *sys.argv[1:]], prog="simulate.py"))
