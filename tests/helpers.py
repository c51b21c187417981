"""Shared test helpers (imported by tests as ``helpers``; fixtures live in conftest.py)."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import torch
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from lightning.pytorch.callbacks import Callback
from omegaconf import DictConfig, open_dict

from trav_nets.configs import load_group

ROOT = Path(__file__).resolve().parents[1]
CONF_DIR = ROOT / "conf"
SHARED = ROOT.parent / "shared"
DATA = Path(__file__).resolve().parent / "data"

DATA_CONFIGS = sorted(p.stem for p in (CONF_DIR / "data").glob("*.yaml"))
MODEL_CONFIGS = sorted(p.stem for p in (CONF_DIR / "model").glob("*.yaml"))
EXPERIMENTS = sorted(p.stem for p in (CONF_DIR / "experiment").glob("*.yaml"))


def compose_config(
    config_name: str, overrides: list[str] | None = None, output_dir: Path | None = None
) -> DictConfig:
    """Compose ``conf/<config_name>.yaml`` like the CLI would, with ``paths`` set to ``output_dir``.

    ``paths.output_dir`` (normally the Hydra run directory) and ``paths.root_dir`` point
    into ``output_dir`` so nothing is written outside the test's tmp_path.
    """
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            cfg = compose(config_name=config_name, overrides=list(overrides or []))
    finally:
        GlobalHydra.instance().clear()
    if output_dir is not None:
        with open_dict(cfg):
            cfg.paths.root_dir = str(output_dir)
            cfg.paths.output_dir = str(output_dir / "run")
    return cfg


# tiny heightmap data: 4 recordings of 4 m x 4 m worlds at 4 cm, 24-cell patches (0.96 m)
TINY_RECORDINGS = 4


def tiny_world(size_m: float = 4.0, resolution_m: float = 0.04) -> dict[str, Any]:
    """conf/world/heightmap_steps.yaml, smaller and coarser (heightmap_mix packs so much
    relief into 4 m that some worlds give no traversable label at all)."""
    world = load_group("world", "heightmap_steps")
    world["size_m"] = [size_m, size_m]
    world["resolution_m"] = resolution_m
    world["texture_resolution_m"] = resolution_m
    return world


def straight_segments_driver(**overrides: Any) -> dict[str, Any]:
    """conf/driver/straight_segments.yaml with ``overrides``."""
    driver = load_group("driver", "straight_segments")
    driver.update(overrides)
    return driver


TINY_TRAINER = ["trainer.enable_progress_bar=false", "trainer.enable_model_summary=false"]

TINY_DATA_OVERRIDES = [
    "data.source=kinematic",
    "data.patch_size=24",
    "data.patch_resolution_m=0.04",
    "data.val_worlds=1",
    "data.test_worlds=1",
    "data.batch_size=64",
    *TINY_TRAINER,
]

#: per family: a function (inputs (N, ...)) -> random targets the family's task trains on.
#: A new family adds its entry here; the registry tests fail until it does.
#: A family whose batches carry several targets returns a tuple, the class labels last.
FAMILY_TARGETS = {
    "heightmap": lambda x, g: (torch.rand(x.shape[0], generator=g) < 0.5).float(),
    "proprio": lambda x, g: torch.randint(0, 3, (x.shape[0],), generator=g),
    # (vibration cost, terrain class): the patch tasks' batches are (patches, cost, class)
    "terrain_image": lambda x, g: (
        torch.randn(x.shape[0], generator=g),
        torch.randint(0, 3, (x.shape[0],), generator=g),
    ),
}

#: per family: metrics one of which every train.py run writes to metrics.json (a patch
#: classifier has no cost, a cost regressor without class labels no accuracy)
FAMILY_TEST_METRIC = {
    "heightmap": ("test/auc",),
    "proprio": ("test/auc",),
    "terrain_image": ("test/rmse", "test/acc"),
}


def _terrain_image_reference(task: Any, frames: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """The patch net's own dense outputs at its cells: softmax of the logits and the cost in
    its units (N, K | 1, ceil(H / 8), ceil(W / 8)), computed without the predictor."""
    from trav_nets.nets.patch_cnn import normalise_rgb

    logits, z = task.net(normalise_rgb(frames))
    return torch.softmax(logits, dim=1), task._cost_units(z)


#: per family whose predictor output is not ``task.predict_proba(x)``: (the reference of the
#: task, the same quantity read from the predictor's output). The dense terrain_image
#: predictor puts cell (u, v) of its maps at pixel (8 u, 8 v) of the frame.
PREDICTOR_VIEWS: dict[str, tuple[Callable, Callable]] = {
    "terrain_image": (
        _terrain_image_reference,
        lambda out: (out[0][:, :, ::8, ::8], out[1][:, :, ::8, ::8]),
    ),
}

#: per family: constructor arguments a net task needs without a data module (the proprio
#: tasks learn their layout from the data; these give one matching FAMILY_TARGETS' classes)
FAMILY_TASK_KWARGS: dict[str, dict[str, Any]] = {
    "terrain_image": {
        "classes": ["grass", "gravel", "road"],
        "patch_px": 64,
        "patch_m": 0.3,
        "cost": "amplitude_distance",
        "cost_unit": "m/s^2",
        "speed_normalisation": None,
        "learn_classes": True,
        "cost_mean": 0.0,
        "cost_std": 1.0,
    },
    "proprio": {
        "classes": ["asphalt", "grass", "gravel"],
        "channels": ["imu.ax", "imu.ay", "imu.az", "imu.wx", "imu.wy", "imu.wz"],
        "units": ["m/s^2", "m/s^2", "m/s^2", "rad/s", "rad/s", "rad/s"],
        "rate_hz": 100.0,
        "window_samples": 100,
    },
}


class ParameterRecorder(Callback):
    """A test callback (``+callbacks.rec._target_=helpers.ParameterRecorder``): the task's
    parameters after every training step, in :attr:`steps` (the class's, so that a test can
    read them after ``train`` instantiated the callback from its config)."""

    steps: ClassVar[list[dict[str, torch.Tensor]]] = []

    def __init__(self) -> None:
        ParameterRecorder.steps.clear()

    def on_train_batch_end(self, trainer: Any, pl_module: Any, *args: Any) -> None:
        self.steps.append({k: p.detach().clone() for k, p in pl_module.named_parameters()})


class StopAfterEpochs(Callback):
    """A test callback: stops the fit after ``epochs`` epochs, as an interruption would,
    without changing the trainer's settings (``trainer.max_steps`` would change the
    learning-rate schedule, which spans the run's planned steps)."""

    def __init__(self, epochs: int) -> None:
        self.epochs = int(epochs)

    def on_train_epoch_end(self, trainer: Any, pl_module: Any) -> None:
        if trainer.current_epoch + 1 >= self.epochs:
            trainer.should_stop = True


def wait_for_last_checkpoint(proc: Any, root: Path, min_epoch: int, timeout_s: float = 300) -> Path:
    """The first ``root/runs/train/*/checkpoints/last.ckpt`` of epoch >= ``min_epoch`` that
    the training ``proc`` (a ``subprocess.Popen``) writes; fails if it ends before."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        found = list(root.glob("runs/train/*/checkpoints/last.ckpt"))
        if found and torch.load(found[0], weights_only=False)["epoch"] >= min_epoch:
            return found[0]
        time.sleep(0.02)
    raise AssertionError(f"the training ended (or {timeout_s} s passed) before a checkpoint")


def file_states(root: Path) -> dict[str, tuple[int, int]]:
    """(size, mtime_ns) of every file under ``root``, by relative path: what a test compares
    before and after a command that must write nothing there."""
    return {
        str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in root.rglob("*")
        if p.is_file()
    }
