"""LightningModules for binary traversability of heightmap patches.

Both tasks take primitive arguments (so ``load_from_checkpoint(path)`` needs no Hydra),
log the same metrics per split (``train/``, ``val/``, ``test/`` + ``loss``, ``auc``,
``acc``, ``f1``, ``ap``) and build the same exported predictor
(:class:`trav_nets.export.predictor.HeightmapPatchPredictor`):

* :class:`HeightmapTraversabilityTask` trains a net from :data:`trav_nets.nets.NETS`
  with class-balanced BCE and left-right flip augmentation (a symmetric robot crosses a
  patch and its mirror image alike).
* :class:`ClassicalTask` fits a :mod:`trav_nets.baselines` learner once on the whole
  training split, on features computed in torch (seed 004's six statistics).
"""

from __future__ import annotations

import math
import os
import tempfile
from typing import Any

import lightning as L
import torch
import torch.nn.functional as F
from torchmetrics import MetricCollection
from torchmetrics.classification import (
    BinaryAccuracy,
    BinaryAUROC,
    BinaryAveragePrecision,
    BinaryF1Score,
)

from trav_nets import baselines
from trav_nets.eval.metrics import BinaryBalancedAccuracy
from trav_nets.export.predictor import (
    CNNScorer,
    HeightmapPatchPredictor,
    LinearProbability,
    StatsScorer,
)
from trav_nets.features.heightmap import centre_heights, heightmap_stats
from trav_nets.nets import NETS

SPLITS = ("train", "val", "test")


def _metrics() -> MetricCollection:
    return MetricCollection(
        {
            "auc": BinaryAUROC(),
            "acc": BinaryAccuracy(),
            "bacc": BinaryBalancedAccuracy(),
            "f1": BinaryF1Score(),
            "ap": BinaryAveragePrecision(),
        }
    )


class _BinaryTask(L.LightningModule):
    """Metrics, step logic and prediction bookkeeping shared by the tasks."""

    def __init__(self) -> None:
        super().__init__()
        base = _metrics()
        self.train_metrics = MetricCollection({"acc": BinaryAccuracy()}, prefix="train/")
        self.val_metrics = base.clone(prefix="val/")
        self.test_metrics = base.clone(prefix="test/")
        # predictions of the last val/test epoch, read by callbacks and evaluate.py
        self.outputs: dict[str, list[tuple[torch.Tensor, torch.Tensor]]] = {"val": [], "test": []}

    # subclasses provide probabilities and a loss
    def predict_proba(self, heights: torch.Tensor) -> torch.Tensor:  # pragma: no cover
        raise NotImplementedError

    def _eval_step(self, batch: Any, split: str) -> None:
        x, y = batch
        p = self.predict_proba(x)
        loss = F.binary_cross_entropy(p.clamp(1e-7, 1 - 1e-7), y)
        metrics = self.val_metrics if split == "val" else self.test_metrics
        metrics.update(p, y.long())
        self.log(f"{split}/loss", loss, on_epoch=True, prog_bar=split == "val", batch_size=len(y))
        self.outputs[split].append((p.detach().cpu(), y.detach().cpu()))

    def _eval_epoch_end(self, split: str) -> None:
        metrics = self.val_metrics if split == "val" else self.test_metrics
        self.log_dict(metrics.compute(), prog_bar=split == "val")
        metrics.reset()

    def on_validation_epoch_start(self) -> None:
        self.outputs["val"] = []

    def on_test_epoch_start(self) -> None:
        self.outputs["test"] = []

    def validation_step(self, batch: Any, batch_idx: int) -> None:
        self._eval_step(batch, "val")

    def test_step(self, batch: Any, batch_idx: int) -> None:
        self._eval_step(batch, "test")

    def on_validation_epoch_end(self) -> None:
        self._eval_epoch_end("val")

    def on_test_epoch_end(self) -> None:
        self._eval_epoch_end("test")

    def predictions(self, split: str) -> tuple[torch.Tensor, torch.Tensor]:
        """(probabilities (N,), labels (N,)) of the last epoch of ``split``."""
        if not self.outputs[split]:
            return torch.zeros(0), torch.zeros(0)
        p, y = zip(*self.outputs[split])
        return torch.cat(p), torch.cat(y)

    def predictor_meta(self) -> dict[str, Any]:
        """Fields of meta.json that the task knows (the exporter adds the rest)."""
        return {
            "model": self.hparams.get("net", self.hparams.get("learner")),
            "hparams": {
                k: v
                for k, v in self.hparams.items()
                if isinstance(v, (int, float, str, bool, type(None)))
            },
        }


class HeightmapTraversabilityTask(_BinaryTask):
    """A heightmap-patch net trained for binary traversability.

    Args:
        net: name in :data:`trav_nets.nets.NETS`.
        net_kwargs: arguments of the net (besides ``patch_size``).
        patch_size: S, cells per patch side.
        resolution_m: patch cell size, metres (kept for the exported predictor).
        lr, weight_decay: AdamW settings; the learning rate follows a cosine schedule over
            the trainer's estimated steps.
        pos_weight: BCE weight of positives: "auto" (negatives / positives of the training
            split, read from the data module), a number, or None.
        flip_augment: mirror patches left-right at random during training.
        noise_augment_m: during training, add Gaussian height noise with a standard
            deviation drawn per patch in [0, noise_augment_m] (real elevation maps are
            noisy and quantised: 8-bit maps of a 3 m range step by 1.2 cm); 0 disables.
    """

    def __init__(
        self,
        net: str = "heightmap_cnn",
        net_kwargs: dict[str, Any] | None = None,
        patch_size: int = 60,
        resolution_m: float = 0.02,
        lr: float = 2e-3,
        weight_decay: float = 1e-4,
        pos_weight: float | str | None = "auto",
        flip_augment: bool = True,
        noise_augment_m: float = 0.0,
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        if net not in NETS:
            raise ValueError(f"model.net={net!r}: expected one of {sorted(NETS)}")
        self.net = NETS[net](patch_size=patch_size, **dict(net_kwargs or {}))
        self.register_buffer("pos_weight_value", torch.tensor(1.0))

    def on_fit_start(self) -> None:
        pw = self.hparams.pos_weight
        if pw == "auto":
            dm = getattr(self.trainer, "datamodule", None)
            pw = getattr(dm, "pos_weight", 1.0) if dm is not None else 1.0
        self.pos_weight_value.fill_(1.0 if pw is None else float(pw))

    def forward(self, heights: torch.Tensor) -> torch.Tensor:
        """Logits (N,) of (N, 1, S, S) patches (centred here)."""
        return self.net(heights - centre_heights(heights))

    def predict_proba(self, heights: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(self(heights))

    def training_step(self, batch: Any, batch_idx: int) -> torch.Tensor:
        x, y = batch
        if self.hparams.flip_augment:
            flip = torch.rand(x.shape[0], device=x.device) < 0.5
            x = torch.where(flip[:, None, None, None], x.flip(2), x)
        if self.hparams.noise_augment_m > 0:
            sigma = torch.rand(x.shape[0], 1, 1, 1, device=x.device) * self.hparams.noise_augment_m
            x = x + sigma * torch.randn_like(x)
        logits = self(x)
        loss = F.binary_cross_entropy_with_logits(logits, y, pos_weight=self.pos_weight_value)
        self.train_metrics.update(torch.sigmoid(logits.detach()), y.long())
        self.log("train/loss", loss, on_step=True, on_epoch=True, prog_bar=True, batch_size=len(y))
        return loss

    def on_train_epoch_end(self) -> None:
        self.log_dict(self.train_metrics.compute())
        self.train_metrics.reset()

    def configure_optimizers(self) -> Any:
        opt = torch.optim.AdamW(
            self.parameters(), lr=self.hparams.lr, weight_decay=self.hparams.weight_decay
        )
        # the schedule spans max_epochs (not max_steps), so a run stopped early and resumed
        # from last.ckpt follows exactly the schedule of an uninterrupted one
        t = self.trainer
        if t.max_epochs is not None and t.max_epochs > 0 and math.isfinite(t.num_training_batches):
            total = t.max_epochs * max(int(t.num_training_batches) // t.accumulate_grad_batches, 1)
        else:
            total = int(t.estimated_stepping_batches)
        total = max(total, 1)
        warmup = max(1, int(0.1 * total))

        def lr_factor(step: int) -> float:
            if step < warmup:
                return (step + 1) / warmup
            progress = min(1.0, (step - warmup) / max(total - warmup, 1))
            return 0.02 + 0.98 * 0.5 * (1 + math.cos(math.pi * progress))

        sched = torch.optim.lr_scheduler.LambdaLR(opt, lr_factor)
        return {"optimizer": opt, "lr_scheduler": {"scheduler": sched, "interval": "step"}}

    def build_predictor(self, meta_json: str = "{}") -> HeightmapPatchPredictor:
        """Eager predictor (the module that is scripted and exported), on CPU, eval mode."""
        net = NETS[self.hparams.net](
            patch_size=self.hparams.patch_size, **dict(self.hparams.net_kwargs or {})
        )
        net.load_state_dict({k: v.cpu() for k, v in self.net.state_dict().items()})
        return HeightmapPatchPredictor(
            CNNScorer(net),
            self.hparams.patch_size,
            self.hparams.resolution_m,
            net.stride,
            meta_json,
        ).eval()


FEATURES = {"heightmap_stats": heightmap_stats}


class ClassicalTask(_BinaryTask):
    """A :mod:`trav_nets.baselines` learner fitted once on the whole training split.

    The first training epoch only collects features and labels; at its end the learner is
    fitted and training stops. Validation, test, checkpoints and export then work as for
    the deep tasks (the fitted learner travels in the checkpoint in the baselines format).

    Args:
        learner: class name in :mod:`trav_nets.baselines` (e.g. "LogisticRegression").
        learner_kwargs: its constructor arguments.
        features: name in :data:`FEATURES` (torch functions of (N, 1, S, S) patches).
        patch_size, resolution_m: patch geometry (features and exported predictor).
        stride: window step of the predictor's dense mode, cells.
    """

    def __init__(
        self,
        learner: str = "LogisticRegression",
        learner_kwargs: dict[str, Any] | None = None,
        features: str = "heightmap_stats",
        patch_size: int = 60,
        resolution_m: float = 0.02,
        stride: int = 4,
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        if not hasattr(baselines, learner):
            raise ValueError(f"model.learner={learner!r}: not a class of trav_nets.baselines")
        if features not in FEATURES:
            raise ValueError(f"model.features={features!r}: expected one of {sorted(FEATURES)}")
        self.learner = getattr(baselines, learner)(**dict(learner_kwargs or {}))
        self.fitted = False
        self.automatic_optimization = False
        self._collected: list[tuple[torch.Tensor, torch.Tensor]] = []
        # Lightning wants at least one parameter to hand an optimiser
        self._dummy = torch.nn.Parameter(torch.zeros(()))

    def features(self, heights: torch.Tensor) -> torch.Tensor:
        return FEATURES[self.hparams.features](heights, self.hparams.resolution_m)

    def predict_proba(self, heights: torch.Tensor) -> torch.Tensor:
        """(N,) probabilities; 0.5 everywhere before the fit (Lightning's sanity check)."""
        if not self.fitted:
            return torch.full((heights.shape[0],), 0.5, dtype=heights.dtype, device=heights.device)
        f = self.features(heights).double()
        p = self.learner.predict_proba(f)
        return p[:, 1].to(heights.dtype).to(heights.device)

    def on_train_epoch_start(self) -> None:
        self._collected = []

    def training_step(self, batch: Any, batch_idx: int) -> None:
        x, y = batch
        # a no-op step (lr 0, no gradients) so that global_step counts batches like the deep
        # tasks do; checkpointing and resuming rely on it
        self.optimizers().step()
        if self.fitted:
            return
        self._collected.append((self.features(x).detach().cpu(), y.detach().cpu()))
        # fit on the last batch, before Lightning runs the epoch's validation
        if batch_idx + 1 >= self.trainer.num_training_batches:
            self._fit()

    def on_train_epoch_end(self) -> None:
        self.trainer.should_stop = True

    def _fit(self) -> None:
        if self._collected:
            X = torch.cat([c[0] for c in self._collected]).double()
            y = torch.cat([c[1] for c in self._collected]).long()
            self.learner.fit(X, y)
            self.fitted = True
            self._collected = []
            p = torch.as_tensor(self.learner.predict_proba(X))[:, 1]
            self.train_metrics.update(p.float(), y)
            self.log_dict(self.train_metrics.compute())
            self.train_metrics.reset()

    def configure_optimizers(self) -> Any:
        return torch.optim.SGD([self._dummy], lr=0.0)

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        if self.fitted:
            with tempfile.TemporaryDirectory() as d:
                path = os.path.join(d, "learner.pt")
                self.learner.save(path)
                with open(path, "rb") as f:
                    blob = f.read()
            checkpoint["learner_bytes"] = torch.frombuffer(
                bytearray(blob), dtype=torch.uint8
            ).clone()

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        blob = checkpoint.get("learner_bytes")
        if blob is not None:
            with tempfile.TemporaryDirectory() as d:
                path = os.path.join(d, "learner.pt")
                with open(path, "wb") as f:
                    f.write(blob.numpy().tobytes())
                self.learner = baselines.load(path)
            self.fitted = True

    def build_predictor(self, meta_json: str = "{}") -> HeightmapPatchPredictor:
        if not self.fitted:
            raise RuntimeError(f"ClassicalTask({self.hparams.learner}): export before fit")
        coef = getattr(self.learner, "coef_", None)
        intercept = getattr(self.learner, "intercept_", None)
        if (
            coef is not None
            and intercept is not None
            and torch.as_tensor(coef).reshape(-1, coef.shape[-1]).shape[0] == 1
        ):
            head: torch.nn.Module = LinearProbability(
                torch.as_tensor(coef), torch.as_tensor(intercept)
            )
        else:  # any other learner: its own scripted module (TorchScript export only)
            head = self.learner.to_torchscript()
        scorer = StatsScorer(
            head, self.hparams.patch_size, self.hparams.resolution_m, self.hparams.stride
        )
        return HeightmapPatchPredictor(
            scorer,
            self.hparams.patch_size,
            self.hparams.resolution_m,
            self.hparams.stride,
            meta_json,
        ).eval()
