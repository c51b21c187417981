"""What ``export.py`` does: checkpoint -> predictor.ts / predictor.pt2 with parity checks."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from hydra.utils import instantiate
from omegaconf import DictConfig

from trav_nets.export import export_predictor
from trav_nets.export.exporter import check_formats
from trav_nets.export.frame_scales import factors_argument
from trav_nets.run.loading import load_run
from trav_nets.run.meta import build_meta


def export_checkpoint(cfg: DictConfig) -> dict[str, Any]:
    """Export ``cfg.ckpt_path`` (a checkpoint or a run directory) into ``cfg.out_dir``.

    The meta.json is built as at the end of training: the data config of the run says
    what the labels mean (the data module is only constructed, no data is read).
    ``cfg.frame_factors`` (a terrain_image model): the dense predictor distance-matched to
    the camera of ``cfg.frame_calibration`` (default: the run's recordings), written as
    ``frame_predictor`` unless ``cfg.name`` says otherwise.
    """
    check_formats(cfg.formats, "export.py formats")
    factors = cfg.get("frame_factors")
    factors = None if factors is None else factors_argument(factors, "export.py frame_factors")
    if factors is None and cfg.get("frame_calibration"):
        raise ValueError(
            f"export.py frame_calibration={cfg.frame_calibration}: a calibration is only read "
            "for a distance-matched predictor; give frame_factors=[1,2,3] too"
        )
    run = load_run(cfg.ckpt_path)
    data = instantiate(run.config.data)
    predictor = run.task.build_predictor()
    name = cfg.get("name") or ("frame_predictor" if factors else "predictor")
    if factors:
        if not hasattr(predictor, "matched_to"):
            raise ValueError(
                f"export.py frame_factors={factors}: only a terrain_image model's dense "
                f"predictor reads frames distance-matched; {cfg.ckpt_path} is a "
                f"{type(predictor).__name__}"
            )
        calibration, label = cfg.get("frame_calibration"), "export.py frame_calibration"
        if not calibration:  # the camera of the run's own recordings
            calibration, label = data.recordings_dir, "data.recordings_dir"
        predictor = predictor.matched_to(calibration, factors, label)
    meta = build_meta(run.task, data.predictor_meta(), run.metrics, predictor)
    meta["checkpoint"] = str(run.checkpoint)
    predictor.meta_json = json.dumps(meta)
    out_dir = Path(cfg.out_dir) if cfg.get("out_dir") else run.run_dir
    return export_predictor(
        predictor, out_dir, name, None, tuple(cfg.formats), float(cfg.tolerance)
    )
