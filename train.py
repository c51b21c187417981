"""Train a traversability model: ``python train.py model=... data=... [experiment=...]``.

Composes conf/train.yaml, fits, tests the best checkpoint on held-out recordings, exports the
predictor and prints where everything went (last line: ``run directory: <path>``).
"""

import sys

from trav_nets.cli import main

if __name__ == "__main__":
    sys.exit(main(["train", *sys.argv[1:]], prog="train.py"))
