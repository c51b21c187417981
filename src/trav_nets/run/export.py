"""What ``export.py`` does: checkpoint -> predictor.ts / predictor.pt2 with parity checks."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from hydra.utils import instantiate
from omegaconf import DictConfig

from trav_nets.export import export_predictor
from trav_nets.run.loading import load_run
from trav_nets.run.meta import build_meta


def export_checkpoint(cfg: DictConfig) -> dict[str, Any]:
    """Export ``cfg.ckpt_path`` (a checkpoint or a run directory) into ``cfg.out_dir``.

    The meta.json is built as at the end of training: the data config of the run says
    what the labels mean (the data module is only constructed, no data is read).
    """
    run = load_run(cfg.ckpt_path)
    data_meta = instantiate(run.config.data).predictor_meta()
    meta = build_meta(run.task, data_meta, run.metrics)
    meta["checkpoint"] = str(run.checkpoint)
    out_dir = Path(cfg.out_dir) if cfg.get("out_dir") else run.run_dir
    return export_predictor(
        run.task.build_predictor(json.dumps(meta)),
        out_dir,
        cfg.get("name", "predictor"),
        None,
        tuple(cfg.formats),
        float(cfg.tolerance),
    )
