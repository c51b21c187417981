"""Evaluate a checkpoint or an exported predictor: ``python evaluate.py ckpt_path=... | predictor_path=...``.

Writes metrics.json, table.md/json (seed 004's Table 5), ROC/confusion/patch figures and
oriented traversability maps into its run directory. ``heightmap=<png>`` is shorthand for
``heightmap.path=<png>``.
"""

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from trav_nets.configs import reject_added_keys
from trav_nets.entry import report_errors
from trav_nets.run import evaluate


def _shorthand(argv: list[str]) -> list[str]:
    return [
        ("heightmap.path=" + a.split("=", 1)[1]) if a.startswith("heightmap=") else a for a in argv
    ]


CONF_DIR = Path(__file__).resolve().parent / "conf"


@hydra.main(version_base="1.3", config_path="conf", config_name="evaluate")
def main(cfg: DictConfig) -> None:
    with report_errors("evaluate.py"):
        reject_added_keys(HydraConfig.get().overrides.task, CONF_DIR, "evaluate")
        results = evaluate(cfg)
        tests = {k: v for k, v in results.items() if k.startswith("test/")}
        for k, v in sorted(tests.items()):
            print(f"  {k:12s} {v:.4f}")
        print(f"run directory: {cfg.paths.output_dir}")


if __name__ == "__main__":
    sys.argv = _shorthand(sys.argv)
    main()
