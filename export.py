"""Export a checkpoint as a self-contained predictor: ``python export.py ckpt_path=...``.

Writes <name>.ts (TorchScript) and <name>.pt2 (torch.export), each with meta.json inside,
after checking that they reproduce the eager model (max abs difference <= tolerance).
"""

import sys

from trav_nets.cli import main

if __name__ == "__main__":
    sys.exit(main(["export", *sys.argv[1:]], prog="export.py"))
