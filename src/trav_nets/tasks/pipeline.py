"""What ``train.py`` does, as a function of its composed config (testable without a CLI)."""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path
from typing import Any

import lightning as L
import torch
from hydra.utils import instantiate
from lightning.pytorch.callbacks import ModelCheckpoint
from lightning.pytorch.loggers import TensorBoardLogger
from lightning.pytorch.utilities import rank_zero_only
from omegaconf import DictConfig, OmegaConf

from trav_nets.atomic import write_json
from trav_nets.export import export_predictor, predictor_meta

log = logging.getLogger(__name__)


def _instantiate_group(cfg: DictConfig | None) -> list[Any]:
    if not cfg:
        return []
    return [instantiate(c) for c in cfg.values() if c is not None and "_target_" in c]


def _flat(d: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(_flat(v, f"{prefix}{k}/" if prefix or k else ""))
        return out
    key = prefix.rstrip("/")
    out[key] = d if isinstance(d, (int, float, str, bool)) else str(d)
    return out


def label_meta(cfg: DictConfig) -> dict[str, Any]:
    """Meta fields describing the training labels (what the predictor's output means)."""
    data = OmegaConf.to_container(cfg.data, resolve=True)
    labels = dict(data.get("labels") or {})
    driver = dict((data.get("simulate") or {}).get("driver") or {})
    speed = float(driver.get("speed_m_s", 0.15))
    window = float(labels.get("window_s", 0.75))
    from trav_nets.labels.advancement import PAPER_PROGRESS_RATIO, progress_threshold_m

    thr = labels.get("threshold_m")
    if thr is None:
        thr = progress_threshold_m(
            speed, window, float(labels.get("progress_ratio", PAPER_PROGRESS_RATIO))
        )
    return {
        "labels": {
            "window_s": window,
            "threshold_m": float(thr),
            "speed_m_s": speed,
            "definition": "advancement",
        },
        "robot": (data.get("simulate") or {}).get("robot", "unknown"),
        "training_source": data.get("source", "unknown"),
    }


def build_meta(
    cfg: DictConfig, task: L.LightningModule, metrics: dict[str, float]
) -> dict[str, Any]:
    p = task.build_predictor()
    extra = label_meta(cfg)
    extra.update(task.predictor_meta())
    extra["test_metrics"] = {k: v for k, v in metrics.items() if k.startswith("test/")}
    return predictor_meta(p.patch_size, p.resolution_m, p.stride, extra)


def export_task(
    task: L.LightningModule,
    out_dir: Path,
    meta: dict[str, Any],
    examples: torch.Tensor | None,
    formats: list[str],
    tolerance: float,
) -> dict[str, Any]:
    predictor = task.build_predictor(json.dumps(meta))
    return export_predictor(predictor, out_dir, "predictor", examples, tuple(formats), tolerance)


def train(cfg: DictConfig) -> dict[str, Any]:
    """Fit, test the best checkpoint, export; returns the content of metrics.json."""
    L.seed_everything(int(cfg.seed), workers=True)
    run_dir = Path(cfg.paths.output_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    OmegaConf.save(cfg, run_dir / "config.yaml", resolve=True)

    log.info("data: %s", cfg.data._target_)
    datamodule: L.LightningDataModule = instantiate(cfg.data)
    log.info("model: %s", cfg.model._target_)
    task: L.LightningModule = instantiate(cfg.model)
    callbacks = _instantiate_group(cfg.get("callbacks"))
    loggers = _instantiate_group(cfg.get("logger"))
    trainer: L.Trainer = instantiate(cfg.trainer, callbacks=callbacks, logger=loggers or False)

    trainer.fit(task, datamodule=datamodule, ckpt_path=cfg.get("ckpt_path"), weights_only=False)
    # the monitored checkpoint if one was saved (e.g. not with a constant val/auc), else the latest
    ckpts = [c for c in callbacks if isinstance(c, ModelCheckpoint)]
    monitored = [c.best_model_path for c in ckpts if c.monitor and c.best_model_path]
    latest = [c.best_model_path or c.last_model_path for c in ckpts if not c.monitor]
    best = (monitored + [p for p in latest if p] + [None])[0]
    results: dict[str, Any] = {}
    if cfg.get("test", True):
        trainer.test(task, datamodule=datamodule, ckpt_path=best, weights_only=False)
        results.update(
            {k: float(v) for k, v in trainer.callback_metrics.items() if k.startswith("test/")}
        )
    results["trainer/global_step"] = int(trainer.global_step)
    results["trainer/epochs"] = int(trainer.current_epoch)
    results["best_checkpoint"] = best
    if hasattr(datamodule, "summary"):
        results["data"] = datamodule.summary()

    export_cfg = cfg.get("export") or {}
    if export_cfg.get("enabled", True) and trainer.is_global_zero:
        examples = None
        ds = getattr(datamodule, "datasets", {}).get("test")
        if ds is not None and len(ds) >= 2:
            examples = ds.__getitems__(list(range(min(64, len(ds)))))[0]
        meta = build_meta(cfg, task, results)
        report = export_task(
            task,
            run_dir,
            meta,
            examples,
            list(export_cfg.get("formats", ["ts", "pt2"])),
            float(export_cfg.get("tolerance", 1e-4)),
        )
        results["export"] = report

    for lg in trainer.loggers:
        if isinstance(lg, TensorBoardLogger):
            hp = _flat(OmegaConf.to_container(cfg.model, resolve=True), "model/")
            hp.update(_flat(OmegaConf.to_container(cfg.data, resolve=True), "data/"))
            final = {
                f"hp/{k}": v
                for k, v in results.items()
                if k.startswith("test/") and math.isfinite(v)
            }
            lg.log_hyperparams(hp, metrics=final or {"hp/none": 0.0})
            lg.finalize("success")
    if trainer.is_global_zero:
        write_json(run_dir / "metrics.json", results)
    return results


def print_summary(results: dict[str, Any], run_dir: Path) -> None:
    """What a user wants to read at the end of ``train.py``; the last line names the run directory.

    Printed by the global-zero process only (DDP runs one process per device).
    """
    if rank_zero_only.rank != 0:
        return
    tests = {k: v for k, v in results.items() if k.startswith("test/")}
    if tests:
        print("test metrics (held-out maps):")
        for k, v in sorted(tests.items()):
            print(f"  {k:12s} {v:.4f}")
    for fmt, path in results.get("export", {}).get("paths", {}).items():
        d = results["export"]["max_abs_diff"].get(fmt)
        print(
            f"exported {fmt}: {path}"
            + (f" (max abs diff to eager {d:.2g})" if d is not None else "")
        )
    print(f"TensorBoard: tensorboard --logdir {run_dir / 'tensorboard'}")
    print(f"run directory: {run_dir}")
