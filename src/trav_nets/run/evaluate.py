"""What ``evaluate.py`` does: reload a model, rebuild its test data, run its family's evaluation.

The model is a checkpoint (``ckpt_path``: the task is restored by :func:`load_run` and
tested by Lightning, so the metrics equal those of training) or an exported predictor
(``predictor_path``: metrics from its outputs). Its family picks the evaluation in
:data:`trav_nets.eval.EVALUATIONS`, which writes tables, figures and maps.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import lightning as L
from hydra.utils import get_class, instantiate
from omegaconf import DictConfig, OmegaConf

from trav_nets.atomic import write_json
from trav_nets.eval import EVALUATIONS
from trav_nets.export import PREDICTORS, load_predictor
from trav_nets.run.families import IncompatibleConfigError
from trav_nets.run.loading import load_run, run_config
from trav_nets.run.status import incomplete_reason

log = logging.getLogger(__name__)


@dataclass
class EvaluatedModel:
    """A model to evaluate, whichever file it came from."""

    kind: str  # "checkpoint" | "predictor"
    family: str
    name: str
    predict: Any  # (N, ...) inputs -> (N,) outputs
    run_config: DictConfig | None
    task: L.LightningModule | None = None
    meta: dict[str, Any] | None = None
    incomplete: str | None = None  # why the checkpoint's run did not complete, if it did not


def load_model(cfg: DictConfig) -> EvaluatedModel:
    """The checkpoint (``cfg.ckpt_path``) or predictor (``cfg.predictor_path``) to evaluate."""
    if cfg.get("ckpt_path") and cfg.get("predictor_path"):
        raise ValueError(
            f"evaluate.py: ckpt_path={cfg.ckpt_path} and predictor_path={cfg.predictor_path}: "
            "give one of them (a run's checkpoint or an exported predictor), not both"
        )
    if cfg.get("ckpt_path"):
        run = load_run(cfg.ckpt_path)
        return EvaluatedModel(
            "checkpoint",
            run.task.family,
            run.task.model_name,
            run.task.build_predictor(json.dumps(run.task.predictor_meta())),
            run.config,
            task=run.task,
            incomplete=incomplete_reason(run.run_dir),
        )
    if cfg.get("predictor_path"):
        path = Path(cfg.predictor_path)
        module, meta = load_predictor(path)
        family = PREDICTORS[meta["kind"]].family
        return EvaluatedModel(
            "predictor", family, meta.get("model") or "model", module, run_config(path), meta=meta
        )
    raise ValueError("evaluate.py: give ckpt_path=<.ckpt> or predictor_path=<.ts|.pt2>")


def _data_config(cfg: DictConfig, run_cfg: DictConfig | None) -> DictConfig | None:
    data = cfg.get("data") or (run_cfg.data if run_cfg is not None else None)
    if data is None:
        return None
    data = OmegaConf.create(OmegaConf.to_container(data, resolve=False))
    if cfg.get("recordings_dir"):
        data.recordings_dir = str(cfg.recordings_dir)
        data.test_all_recordings = True
    data.batch_size = int(cfg.get("batch_size", data.get("batch_size", 256)))
    return data


def _test_data(cfg: DictConfig, model: EvaluatedModel) -> L.LightningDataModule | None:
    """The set-up data module whose test split is evaluated (None: images only)."""
    test_split = cfg.get("test_split", "auto")
    if test_split == "auto":
        test_split = not (cfg.get("heightmap") or {}).get("path")
    if not test_split:
        return None
    data_cfg = _data_config(cfg, model.run_config)
    if data_cfg is None:
        raise ValueError(
            "evaluate.py: no data config (no training config.yaml found); pass data=... or "
            "recordings_dir="
        )
    family = getattr(get_class(data_cfg._target_), "family", "")
    if family != model.family:
        raise IncompatibleConfigError(
            f"evaluate.py: a {model.family!r} model cannot be evaluated on {family!r} data "
            f"({data_cfg._target_})"
        )
    run_cfg = model.run_config
    full = OmegaConf.merge(
        {"paths": run_cfg.paths if run_cfg is not None and "paths" in run_cfg else cfg.paths},
        {"data": data_cfg},
    )
    dm = instantiate(full.data)
    dm.prepare_data()
    dm.setup("test")
    return dm


def _checkpoint_metrics(task: L.LightningModule, dm: L.LightningDataModule) -> dict[str, float]:
    """The task's own test metrics, as logged in training."""
    trainer = L.Trainer(
        accelerator="cpu",
        devices=1,
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
    )
    trainer.test(task, datamodule=dm, verbose=False)
    return {k: float(v) for k, v in trainer.callback_metrics.items() if k.startswith("test/")}


def evaluate(cfg: DictConfig) -> dict[str, Any]:
    """Metrics, tables, figures and maps into ``cfg.paths.output_dir``; returns the metrics."""
    L.seed_everything(int(cfg.get("seed", 0)), workers=True)
    out = Path(cfg.paths.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    model = load_model(cfg)
    results: dict[str, Any] = {"source": str(cfg.get("ckpt_path") or cfg.get("predictor_path"))}
    if model.incomplete:
        log.warning("evaluating a checkpoint of an incomplete run: %s", model.incomplete)
        results["source_incomplete"] = model.incomplete
    dm = _test_data(cfg, model)
    if dm is not None and model.task is not None:
        results.update(_checkpoint_metrics(model.task, dm))
    evaluation = EVALUATIONS[model.family]
    results = evaluation(
        model.predict, dm, cfg, out, f"{model.name} [{model.kind}]", results, model.meta
    )
    write_json(out / "metrics.json", results)
    return results
