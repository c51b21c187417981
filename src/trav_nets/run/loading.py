"""Reopening a run directory: its config, its task from a checkpoint, older layouts upgraded.

A run directory (written by :func:`trav_nets.run.train`) holds ``config.yaml`` (the
composed config), ``checkpoints/*.ckpt``, ``metrics.json`` and the exported predictors.
:func:`load_run` takes a checkpoint or the directory itself and returns the task ready to
evaluate or export, whichever trav_nets version wrote it: run directories of trav_nets
0.1.0 (``ClassicalTask`` / ``learner``, ``straight_runs``, ``val_maps``...) and of 0.2.0 (the
papers called ``seed000`` ... ``seed004``, the thesis's ``runs``, ``split=recordings``) are translated
by :func:`upgrade_run_config`, :func:`upgrade_hyper_parameters` and
:func:`_load_legacy_baseline`; checkpoints of a newer format
than this code reads fail with a message naming the version that wrote them.
"""

from __future__ import annotations

import io
import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import lightning as L
import torch
from hydra.utils import get_class
from omegaconf import DictConfig, OmegaConf, open_dict

from trav_nets import __version__
from trav_nets.tasks import CHECKPOINT_FORMAT, BaselineTask

log = logging.getLogger(__name__)

# trav_nets 0.1.0 names -> today's (docs/architecture.md, "one word per concept")
_LEGACY_TASKS = {"trav_nets.tasks.ClassicalTask": "trav_nets.tasks.BaselineTask"}
_LEGACY_MODEL_KEYS = {"learner": "baseline", "learner_kwargs": "baseline_kwargs"}
_LEGACY_DATA_KEYS = {
    "val_maps": "val_worlds",
    "test_maps": "test_worlds",
    "test_all_maps": "test_all_recordings",
}
_LEGACY_SIMULATE_KEYS = {"maps": "recordings"}
_LEGACY_DRIVER_KEYS = {
    "runs_per_recording": "segments_per_recording",
    "run_duration_s": "segment_duration_s",
}
_LEGACY_VALUES = {"simulator": "sim", "straight_runs": "straight_segments"}

# trav_nets 0.2.0 names (papers called "seed 000" ... "seed 004", the thesis's "runs") -> today's
_LEGACY_DATA_TARGETS = {
    "trav_nets.data_modules.Seed004RunsDataModule": "trav_nets.data_modules.MantaThesisDataModule"
}
_LEGACY_THESIS_DRIVER_KEYS = {"runs_per_recording": "trials_per_recording"}
_LEGACY_DRIVER_TYPES = {"seed004_runs": "manta_thesis_trials"}
_LEGACY_FEATURES = {"seed000": "sarvadevabhatla"}
_LEGACY_SPLITS = {"runs": "recordings"}


def upgrade_hyper_parameters(hp: dict[str, Any]) -> dict[str, Any]:
    """A checkpoint's task arguments in today's names (a copy): 0.2.0's feature names."""
    hp = dict(hp)
    if hp.get("features") in _LEGACY_FEATURES:
        hp["features"] = _LEGACY_FEATURES[hp["features"]]
    return hp


class RunLoadError(ValueError):
    """A checkpoint or run directory that cannot be loaded, with the reason."""


@dataclass
class LoadedRun:
    """A task restored from a run directory."""

    run_dir: Path
    config: DictConfig
    checkpoint: Path
    task: L.LightningModule

    @property
    def metrics(self) -> dict[str, Any]:
        """The run's metrics.json ({} when it has none yet)."""
        path = self.run_dir / "metrics.json"
        return json.loads(path.read_text()) if path.is_file() else {}


def _rename(node: DictConfig, names: dict[str, str]) -> None:
    for old, new in names.items():
        if old in node and new not in node:
            node[new] = node.pop(old)


def upgrade_run_config(cfg: DictConfig) -> DictConfig:
    """The config of an older run directory, in today's names (a copy; no-op when current)."""
    cfg = OmegaConf.create(OmegaConf.to_container(cfg, resolve=False))
    with open_dict(cfg):
        model = cfg.get("model")
        if model is not None:
            model["_target_"] = _LEGACY_TASKS.get(model.get("_target_"), model.get("_target_"))
            _rename(model, _LEGACY_MODEL_KEYS)
            if model.get("features") in _LEGACY_FEATURES:
                model["features"] = _LEGACY_FEATURES[model.features]
        data = cfg.get("data")
        if data is not None:
            _upgrade_data(data)
    return cfg


def _upgrade_data(data: DictConfig) -> None:
    """A run config's ``data`` in today's names, in place."""
    _rename(data, _LEGACY_DATA_KEYS)
    data["_target_"] = _LEGACY_DATA_TARGETS.get(data.get("_target_"), data.get("_target_"))
    if "source" in data:  # data configs without a source (proprio) get none
        data["source"] = _LEGACY_VALUES.get(data.source, data.source)
    if data.get("split") in _LEGACY_SPLITS:
        data["split"] = _LEGACY_SPLITS[data.split]
    sim = data.get("simulate")
    if sim:
        _rename(sim, _LEGACY_SIMULATE_KEYS)
        driver = sim.get("driver")
        if driver and driver.get("type") == "straight_runs":  # 0.1.0's only driver name
            _rename(driver, _LEGACY_DRIVER_KEYS)
            driver["type"] = _LEGACY_VALUES[driver["type"]]
        if driver and driver.get("type") in _LEGACY_DRIVER_TYPES:
            _rename(driver, _LEGACY_THESIS_DRIVER_KEYS)
            driver["type"] = _LEGACY_DRIVER_TYPES[driver["type"]]
    labels = data.get("labels")
    if labels and labels.get("drivers"):
        names = {**_LEGACY_VALUES, **_LEGACY_DRIVER_TYPES}
        labels["drivers"] = [names.get(d, d) for d in labels.drivers]


def run_config(path: Path) -> DictConfig | None:
    """The (upgraded) config.yaml of the run directory holding ``path``, if any."""
    for d in (path, path.parent, path.parent.parent):
        if (d / "config.yaml").is_file():
            return upgrade_run_config(OmegaConf.load(d / "config.yaml"))
    return None


def _find_checkpoint(run_dir: Path) -> Path:
    """The checkpoint a run tested and exported (metrics.json), else its best or last one."""
    metrics = run_dir / "metrics.json"
    if metrics.is_file():
        best = json.loads(metrics.read_text()).get("best_checkpoint")
        if best:
            local = run_dir / "checkpoints" / Path(best).name
            if local.is_file():
                return local
    ckpts = sorted(
        c for c in (run_dir / "checkpoints").glob("*.ckpt") if not c.name.startswith(".tmp-")
    )
    ordered = [c for c in ckpts if c.name.startswith("best")] + [
        c for c in ckpts if not c.name.startswith("best")
    ]
    if not ordered:
        raise FileNotFoundError(f"{run_dir}: no checkpoints/*.ckpt in this run directory")
    return ordered[0]


def _read_checkpoint(path: Path) -> dict[str, Any]:
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:  # torch's zip reader names neither the file nor the problem
        raise RunLoadError(
            f"ckpt_path={path}: not a readable checkpoint (truncated, or not written by "
            f"torch.save): {str(e).splitlines()[0][:200]}"
        ) from e
    if not isinstance(ckpt, dict) or "state_dict" not in ckpt:
        raise RunLoadError(f"ckpt_path={path}: not a Lightning checkpoint (no state_dict)")
    written = ckpt.get("trav_nets", {})
    fmt = int(written.get("checkpoint_format", 0))
    if fmt > CHECKPOINT_FORMAT:
        raise RunLoadError(
            f"ckpt_path={path}: checkpoint format {fmt} was written by trav_nets "
            f"{written.get('version', '?')}; this trav_nets {__version__} reads up to format "
            f"{CHECKPOINT_FORMAT}: upgrade trav_nets"
        )
    return ckpt


def _load_legacy_baseline(ckpt: dict[str, Any]) -> BaselineTask:
    """A trav_nets 0.1.0 ``ClassicalTask`` checkpoint (learner stored as file bytes)."""
    hp = dict(ckpt["hyper_parameters"])
    for old, new in _LEGACY_MODEL_KEYS.items():
        if old in hp:
            hp[new] = hp.pop(old)
    task = BaselineTask(**hp)
    blob = ckpt.get("learner_bytes")
    if blob is not None:
        payload = torch.load(io.BytesIO(blob.numpy().tobytes()), weights_only=True)
        task.set_extra_state(payload)
    return task


def load_task(path: Path, cfg: DictConfig) -> L.LightningModule:
    """The task of checkpoint ``path`` whose run config is ``cfg`` (upgraded), in eval mode."""
    ckpt = _read_checkpoint(path)
    cls = get_class(cfg.model._target_)
    if issubclass(cls, BaselineTask) and "learner" in ckpt.get("hyper_parameters", {}):
        task = _load_legacy_baseline(ckpt)
    else:
        task = cls(**upgrade_hyper_parameters(ckpt["hyper_parameters"]))
        task.load_state_dict(ckpt["state_dict"])
    return task.eval()


def load_run(path: str | Path) -> LoadedRun:
    """Restore the task of a checkpoint, or of a run directory's tested checkpoint.

    Args:
        path: a ``.ckpt`` file inside ``<run>/checkpoints/``, or the run directory.

    Raises:
        FileNotFoundError: no such file, or no config.yaml / checkpoint in the run.
        RunLoadError: an unreadable checkpoint, or one newer than this code.
    """
    path = Path(path)
    if path.is_dir():
        run_dir, ckpt = path, _find_checkpoint(path)
    elif path.is_file():
        run_dir, ckpt = path.parent.parent, path
    else:
        raise FileNotFoundError(f"ckpt_path={path}: no such checkpoint or run directory")
    cfg = run_config(run_dir) if (run_dir / "config.yaml").is_file() else None
    if cfg is None:
        raise FileNotFoundError(
            f"ckpt_path={ckpt}: no config.yaml of its run directory in {run_dir} "
            "(checkpoints live in <run directory>/checkpoints/)"
        )
    return LoadedRun(run_dir=run_dir, config=cfg, checkpoint=ckpt, task=load_task(ckpt, cfg))
