"""Train a traversability model: ``python train.py model=... data=... [experiment=...]``.

Composes conf/train.yaml, fits, tests the best checkpoint on held-out recordings, exports the
predictor and prints where everything went (last line: ``run directory: <path>``).
"""

from pathlib import Path

import hydra
from omegaconf import DictConfig

from trav_nets.run import print_summary, train


@hydra.main(version_base="1.3", config_path="conf", config_name="train")
def main(cfg: DictConfig) -> None:
    results = train(cfg)
    print_summary(results, Path(cfg.paths.output_dir))


if __name__ == "__main__":
    main()
