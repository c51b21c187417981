"""Export a checkpoint as a self-contained predictor: ``python export.py ckpt_path=...``.

Writes <name>.ts (TorchScript) and <name>.pt2 (torch.export), each with meta.json inside,
after checking that they reproduce the eager model (max abs difference <= tolerance).
"""

from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from trav_nets.configs import reject_added_keys
from trav_nets.entry import report_errors
from trav_nets.run import export_checkpoint

CONF_DIR = Path(__file__).resolve().parent / "conf"


@hydra.main(version_base="1.3", config_path="conf", config_name="export")
def main(cfg: DictConfig) -> None:
    with report_errors("export.py"):
        reject_added_keys(HydraConfig.get().overrides.task, CONF_DIR, "export")
        report = export_checkpoint(cfg)
        for fmt, path in report["paths"].items():
            d = report["max_abs_diff"].get(fmt)
            print(f"{fmt}: {path}" + (f" (max abs diff to eager {d:.2g})" if d is not None else ""))
        for fmt, why in report["skipped"].items():
            print(f"{fmt}: not written ({why})")


if __name__ == "__main__":
    main()
