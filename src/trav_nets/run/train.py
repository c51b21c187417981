"""What ``train.py`` does, as a function of its composed config (testable without a CLI).

One path for every model family: check that ``model=`` and ``data=`` agree, build the data
module, task, callbacks, loggers and trainer, fit (nets by ``trainer.fit``, baselines by
their one-pass ``fit_baseline``), test the best checkpoint, export the predictor, and write
``metrics.json``. The run directory's layout is described in docs/training.md.
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path
from typing import Any

import lightning as L
from hydra.utils import instantiate
from lightning.pytorch.callbacks import ModelCheckpoint
from lightning.pytorch.loggers import TensorBoardLogger
from lightning.pytorch.utilities import rank_zero_only
from omegaconf import DictConfig, ListConfig, OmegaConf, open_dict
from omegaconf.errors import InterpolationResolutionError

from trav_nets.atomic import write_json
from trav_nets.export import export_predictor
from trav_nets.export.exporter import check_formats
from trav_nets.export.frame_scales import factors_argument
from trav_nets.run.families import check_compatible
from trav_nets.run.loading import load_task, upgrade_run_config
from trav_nets.run.meta import build_meta
from trav_nets.run.status import incomplete_until_done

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


def _best_checkpoint(callbacks: list[Any]) -> str | None:
    """The monitored checkpoint if one was saved (not with a constant val/auc), else the latest."""
    ckpts = [c for c in callbacks if isinstance(c, ModelCheckpoint)]
    monitored = [c.best_model_path for c in ckpts if c.monitor and c.best_model_path]
    latest = [c.best_model_path or c.last_model_path for c in ckpts if not c.monitor]
    return ([*monitored, *(p for p in latest if p)] or [None])[0]


def _baseline_batches(trainer: L.Trainer, datamodule: L.LightningDataModule) -> Any:
    """The training batches a baseline is fitted on, honouring the debug limits."""
    loader = datamodule.train_dataloader()
    limit = trainer.overfit_batches or trainer.limit_train_batches
    if trainer.fast_dev_run:
        limit = int(trainer.fast_dev_run)
    n = int(round(limit * len(loader))) if isinstance(limit, float) else int(limit)
    for i, batch in enumerate(loader):
        if i >= max(n, 1):
            break
        yield batch


def fit_baseline(
    task: L.LightningModule, trainer: L.Trainer, datamodule: L.LightningDataModule, run_dir: Path
) -> tuple[str, dict[str, float]]:
    """Fit a baseline in one pass, validate it and save its checkpoint; (path, train metrics)."""
    datamodule.prepare_data()
    datamodule.setup("fit")
    train_metrics = task.fit_baseline(_baseline_batches(trainer, datamodule), datamodule)
    log.info("baseline %s fitted: %s", task.model_name, train_metrics)
    trainer.validate(task, datamodule=datamodule, verbose=False)
    dirs = [Path(c.dirpath) for c in trainer.callbacks if isinstance(c, ModelCheckpoint)]
    path = (dirs[0] if dirs else run_dir / "checkpoints") / "baseline.ckpt"
    trainer.save_checkpoint(path)
    return str(path), train_metrics


def _fit(
    cfg: DictConfig,
    task: L.LightningModule,
    trainer: L.Trainer,
    datamodule: L.LightningDataModule,
    callbacks: list[Any],
) -> tuple[str | None, dict[str, Any]]:
    run_dir = Path(cfg.paths.output_dir)
    if task.fitted_by_trainer:
        trainer.fit(task, datamodule=datamodule, ckpt_path=cfg.get("ckpt_path"), weights_only=False)
        return _best_checkpoint(callbacks), {}
    if cfg.get("ckpt_path"):  # a fitted baseline has nothing left to resume: reuse it
        task.load_state_dict(load_task(Path(cfg.ckpt_path), cfg).state_dict())
        trainer.validate(task, datamodule=datamodule, verbose=False)
        return str(cfg.ckpt_path), {}
    return fit_baseline(task, trainer, datamodule, run_dir)


def _export(
    cfg: DictConfig,
    task: L.LightningModule,
    datamodule: L.LightningDataModule,
    results: dict[str, Any],
) -> dict[str, Any]:
    export_cfg = cfg.get("export") or {}
    meta = build_meta(task, datamodule.predictor_meta(), results)
    return export_predictor(
        task.build_predictor(json.dumps(meta)),
        Path(cfg.paths.output_dir),
        "predictor",
        datamodule.example_inputs("test"),
        tuple(export_cfg.get("formats", ["ts", "pt2"])),
        float(export_cfg.get("tolerance", 1e-4)),
    )


def _frame_factors(cfg: DictConfig, task: L.LightningModule) -> list[float] | None:
    """``export.frame_factors`` checked before training: a list of factors >= 1, for a
    model whose dense predictor reads frames (None: no distance-matched export)."""
    factors = (cfg.get("export") or {}).get("frame_factors")
    if factors is None:
        return None
    factors = factors_argument(factors, "export.frame_factors")
    if getattr(task, "family", None) != "terrain_image" or not getattr(task, "exportable", True):
        raise ValueError(
            f"export.frame_factors={factors}: only a terrain_image net's dense predictor reads "
            f"frames distance-matched, not {cfg.model._target_}"
        )
    return factors


def _export_frames(
    cfg: DictConfig,
    task: L.LightningModule,
    datamodule: L.LightningDataModule,
    results: dict[str, Any],
    factors: list[float],
) -> dict[str, Any]:
    """``frame_predictor.{ts,pt2}``: the dense predictor distance-matched to the camera of
    the training recordings (``export.frame_factors``)."""
    export_cfg = cfg.get("export") or {}
    matched = task.build_predictor().matched_to(
        datamodule.recordings_dir, factors, "data.recordings_dir"
    )
    matched.meta_json = json.dumps(build_meta(task, datamodule.predictor_meta(), results, matched))
    return export_predictor(
        matched,
        Path(cfg.paths.output_dir),
        "frame_predictor",
        None,
        tuple(export_cfg.get("formats", ["ts", "pt2"])),
        float(export_cfg.get("tolerance", 1e-4)),
    )


def _log_hparams(cfg: DictConfig, trainer: L.Trainer, results: dict[str, Any]) -> None:
    for lg in trainer.loggers:
        if isinstance(lg, TensorBoardLogger):
            hp = _flat(OmegaConf.to_container(cfg.model, resolve=True), "model/")
            hp.update(_flat(OmegaConf.to_container(cfg.data, resolve=True), "data/"))
            final = {
                f"hp/{k}": v
                for k, v in results.items()
                if k.startswith("test/") and isinstance(v, float) and math.isfinite(v)
            }
            lg.log_hyperparams(hp, metrics=final or {"hp/none": 0.0})
            lg.finalize("success")


def resumed_run_dir(ckpt_path: str | Path) -> Path:
    """The run directory a checkpoint belongs to (``<run>/checkpoints/<name>.ckpt``)."""
    ckpt = Path(ckpt_path)
    if not ckpt.is_file():
        raise FileNotFoundError(f"ckpt_path={ckpt}: no such checkpoint")
    run_dir = ckpt.parent.parent
    if ckpt.parent.name != "checkpoints" or not (run_dir / "config.yaml").is_file():
        raise FileNotFoundError(
            f"ckpt_path={ckpt}: resuming continues a run directory, but this checkpoint is not "
            "in <run directory>/checkpoints/ next to its config.yaml"
        )
    return run_dir


#: what a resumed run shares with the run it continues: another value is another model
RESUME_IDENTITY = (
    "data._target_",
    "data.target",
    "model._target_",
    "model.net",
    "model.net_kwargs",
    "model.baseline",
    "model.baseline_kwargs",
)


def _value(cfg: DictConfig, key: str) -> Any:
    """``cfg``'s value at ``key``, resolved where it can be (``${hydra:...}`` cannot be outside
    a running job: that part is compared unresolved)."""
    try:
        v = OmegaConf.select(cfg, key, default=None)
        return (
            OmegaConf.to_container(v, resolve=True) if isinstance(v, DictConfig | ListConfig) else v
        )
    except (InterpolationResolutionError, ValueError):
        v = OmegaConf.select(cfg, key, default=None, throw_on_resolution_failure=False)
        return (
            OmegaConf.to_container(v, resolve=False)
            if isinstance(v, DictConfig | ListConfig)
            else v
        )


def check_resume(run_dir: Path, now: DictConfig) -> list[str]:
    """Refuse to resume ``run_dir`` with another model or data family; the other keys that
    changed (``data``, ``model``, ``trainer``, ``seed``), which are warned about.

    Raises:
        ValueError: naming the run, each key of :data:`RESUME_IDENTITY` that differs (run ->
            now), and what to do instead. Nothing is written before.
    """
    before = upgrade_run_config(OmegaConf.load(run_dir / "config.yaml"))
    differ = [k for k in RESUME_IDENTITY if _value(before, k) != _value(now, k)]
    if differ:
        lines = "; ".join(f"{k}: {_value(before, k)!r} -> {_value(now, k)!r}" for k in differ)
        raise ValueError(
            f"ckpt_path: resuming continues the run {run_dir}, but this command trains another "
            f"model or on another family's data ({lines}); start a new run (without "
            "ckpt_path), or resume with the run's own model= and data="
        )
    return [k for k in ("data", "model", "trainer", "seed") if _value(before, k) != _value(now, k)]


def _prepare_run_dir(cfg: DictConfig) -> Path:
    """The run directory: a new one, or the resumed checkpoint's own (so that the best
    checkpoint so far, the loggers and the exports continue where they stopped)."""
    if cfg.get("ckpt_path"):
        run_dir = resumed_run_dir(cfg.ckpt_path)
        with open_dict(cfg):
            cfg.paths.output_dir = str(run_dir)
        changed = check_resume(run_dir, OmegaConf.create(OmegaConf.to_container(cfg, resolve=True)))
        if changed:
            log.warning("resuming %s with a changed config: %s", run_dir, ", ".join(changed))
        log.info("resuming the run directory %s", run_dir)
        return run_dir
    run_dir = Path(cfg.paths.output_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    OmegaConf.save(cfg, run_dir / "config.yaml", resolve=True)
    return run_dir


def check_trainer_config(trainer: DictConfig) -> None:
    """Epoch and step limits that give the learning-rate schedule a length."""
    epochs, steps = trainer.get("max_epochs"), trainer.get("max_steps", -1)
    steps = -1 if steps is None else int(steps)
    if epochs is None or int(epochs) == -1:
        if steps < 1:
            raise ValueError(
                f"trainer.max_epochs={epochs}: training without an epoch limit needs "
                "trainer.max_steps >= 1 (the learning-rate schedule spans the run)"
            )
    elif int(epochs) < 1:
        raise ValueError(f"trainer.max_epochs={epochs}: expected a number of epochs >= 1")


def train(cfg: DictConfig) -> dict[str, Any]:
    """Fit, test the best checkpoint, export; returns the content of metrics.json."""
    check_compatible(cfg)
    check_trainer_config(cfg.trainer)
    if cfg.export.enabled:  # refused now, not after the training
        check_formats(cfg.export.formats, "export.formats")
    L.seed_everything(int(cfg.seed), workers=True)
    run_dir = _prepare_run_dir(cfg)
    trainers: list[L.Trainer] = []
    with incomplete_until_done(run_dir, trainers):
        return _train_in(cfg, run_dir, trainers)


def _train_in(cfg: DictConfig, run_dir: Path, trainers: list[L.Trainer]) -> dict[str, Any]:
    """:func:`train` once its run directory is ready; the trainer goes into ``trainers``."""
    log.info("data: %s", cfg.data._target_)
    datamodule: L.LightningDataModule = instantiate(cfg.data)
    log.info("model: %s", cfg.model._target_)
    task: L.LightningModule = instantiate(cfg.model)
    frame_factors = _frame_factors(cfg, task)
    callbacks = _instantiate_group(cfg.get("callbacks"))
    loggers = _instantiate_group(cfg.get("logger"))
    trainer: L.Trainer = instantiate(cfg.trainer, callbacks=callbacks, logger=loggers or False)
    trainers.append(trainer)

    best, results = _fit(cfg, task, trainer, datamodule, callbacks)
    if cfg.get("test", True):
        trainer.test(task, datamodule=datamodule, ckpt_path=best, weights_only=False)
        results.update(
            {k: float(v) for k, v in trainer.callback_metrics.items() if k.startswith("test/")}
        )
    results["trainer/global_step"] = int(trainer.global_step)
    results["trainer/epochs"] = int(trainer.current_epoch)
    results["best_checkpoint"] = best
    results["data"] = datamodule.summary()

    if not getattr(task, "exportable", True):
        results["export"] = {"skipped": f"{task.model_name} is not exported (see its task)"}
        log.info("export: %s", results["export"]["skipped"])
    elif (cfg.get("export") or {}).get("enabled", True) and trainer.is_global_zero:
        results["export"] = _export(cfg, task, datamodule, results)
    _log_hparams(cfg, trainer, results)
    if trainer.is_global_zero:
        write_json(run_dir / "metrics.json", results)
    if frame_factors is not None and "paths" in results.get("export", {}):
        # after metrics.json: a camera problem found now leaves the run's results written
        frames = _export_frames(cfg, task, datamodule, results, frame_factors)
        for key in ("paths", "max_abs_diff", "skipped"):
            results["export"][key].update(
                {f"frame_predictor {k}": v for k, v in frames[key].items()}
            )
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
        protocol = results.get("data", {}).get("protocol")
        held_out = {
            "windows": "held-out windows (split=windows)",
            "partitions": "held-out partitions (split=partitions)",
        }.get(protocol, "held-out recordings")
        print(f"test metrics ({held_out}):")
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
