"""Train a traversability model: ``python train.py model=... data=... [experiment=...]``.

Composes conf/train.yaml, fits, tests the best checkpoint on held-out recordings, exports the
predictor and prints where everything went (last line: ``run directory: <path>``).
"""

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from trav_nets.configs import reject_added_keys
from trav_nets.entry import report_errors
from trav_nets.run import print_summary, resumed_run_dir, train


def _resume_in_place(argv: list[str]) -> list[str]:
    """``ckpt_path=<run>/checkpoints/last.ckpt`` continues in ``<run>`` (not a new directory)."""
    ckpts = [a.split("=", 1)[1] for a in argv if a.startswith("ckpt_path=")]
    if not ckpts or not ckpts[-1] or ckpts[-1] == "null":
        return argv
    return [*argv, f"hydra.run.dir={resumed_run_dir(ckpts[-1])}"]


CONF_DIR = Path(__file__).resolve().parent / "conf"


@hydra.main(version_base="1.3", config_path="conf", config_name="train")
def main(cfg: DictConfig) -> None:
    with report_errors("train.py"):
        reject_added_keys(HydraConfig.get().overrides.task, CONF_DIR, "train")
        results = train(cfg)
        print_summary(results, Path(cfg.paths.output_dir))


if __name__ == "__main__":
    with report_errors("train.py"):
        sys.argv = _resume_in_place(sys.argv)
    main()
