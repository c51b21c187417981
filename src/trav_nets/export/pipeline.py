"""What ``export.py`` does: checkpoint -> predictor.ts / predictor.pt2 with parity checks."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from hydra.utils import get_class
from omegaconf import DictConfig, OmegaConf

from trav_nets.export.exporter import export_predictor


def export_checkpoint(cfg: DictConfig) -> dict[str, Any]:
    ckpt = Path(cfg.ckpt_path)
    if not ckpt.is_file():
        raise FileNotFoundError(f"ckpt_path={ckpt}: no such checkpoint")
    run_dir = ckpt.parent.parent
    if not (run_dir / "config.yaml").is_file():
        raise FileNotFoundError(
            f"ckpt_path={ckpt}: no config.yaml of its training run in {run_dir}"
        )
    run_cfg = OmegaConf.load(run_dir / "config.yaml")
    task = get_class(run_cfg.model._target_).load_from_checkpoint(
        ckpt, map_location="cpu", weights_only=False
    )
    from trav_nets.tasks.pipeline import build_meta

    metrics = {}
    if (run_dir / "metrics.json").is_file():
        metrics = {
            k: v
            for k, v in json.loads((run_dir / "metrics.json").read_text()).items()
            if k.startswith("test/")
        }
    meta = build_meta(run_cfg, task, metrics)
    meta["checkpoint"] = str(ckpt)
    predictor = task.build_predictor(json.dumps(meta))
    out_dir = Path(cfg.out_dir) if cfg.get("out_dir") else run_dir
    return export_predictor(
        predictor,
        out_dir,
        cfg.get("name", "predictor"),
        None,
        tuple(cfg.formats),
        float(cfg.tolerance),
    )
