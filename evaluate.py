"""Evaluate a checkpoint or an exported predictor: ``python evaluate.py ckpt_path=... | predictor_path=...``.

Writes metrics.json, table.md/json (seed 004's Table 5), ROC/confusion/patch figures and
oriented traversability maps into its run directory. ``heightmap=<png>`` is shorthand for
``heightmap.path=<png>``.
"""

import sys

import hydra
from omegaconf import DictConfig

from trav_nets.run import evaluate
from trav_nets.run.cli import report_errors


def _shorthand(argv: list[str]) -> list[str]:
    return [
        ("heightmap.path=" + a.split("=", 1)[1]) if a.startswith("heightmap=") else a for a in argv
    ]


@hydra.main(version_base="1.3", config_path="conf", config_name="evaluate")
def main(cfg: DictConfig) -> None:
    with report_errors("evaluate.py"):
        results = evaluate(cfg)
        tests = {k: v for k, v in results.items() if k.startswith("test/")}
        for k, v in sorted(tests.items()):
            print(f"  {k:12s} {v:.4f}")
        print(f"run directory: {cfg.paths.output_dir}")


if __name__ == "__main__":
    sys.argv = _shorthand(sys.argv)
    main()
