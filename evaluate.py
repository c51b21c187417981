"""Evaluate a checkpoint or an exported predictor: ``python evaluate.py ckpt_path=... | predictor_path=...``.

Writes metrics.json, table.md/json (the Manta thesis's Table 5), ROC/confusion/patch figures and
oriented traversability maps into its run directory. ``heightmap=<png>`` is shorthand for
``heightmap.path=<png>``.
"""

import sys

from trav_nets.cli import main

if __name__ == "__main__":
    sys.exit(main(["evaluate", *sys.argv[1:]], prog="evaluate.py"))
