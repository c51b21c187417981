"""Train a traversability model: ``python train.py model=... data=... [experiment=...]``.

Composes conf/train.yaml, fits, tests the best checkpoint on held-out maps, exports the
predictor and prints where everything went (last line: ``run directory: <path>``).
"""

import hydra
from omegaconf import DictConfig


@hydra.main(version_base="1.3", config_path="conf", config_name="train")
def main(cfg: DictConfig) -> None:
    from pathlib import Path

    from trav_nets.tasks.pipeline import print_summary, train

    results = train(cfg)
    print_summary(results, Path(cfg.paths.output_dir))


if __name__ == "__main__":
    main()
