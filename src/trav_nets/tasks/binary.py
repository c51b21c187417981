"""The base of binary traversability tasks: metrics, evaluation steps, predictions.

Every split logs the same metrics (``val/`` and ``test/`` + ``loss``, ``auc``, ``acc``,
``bacc``, ``f1``, ``ap``; ``train/acc``), from :func:`trav_nets.eval.binary_metric_collection`.
"""

from __future__ import annotations

from typing import Any, ClassVar

import lightning as L
import torch
import torch.nn.functional as F
from lightning.pytorch.trainer.states import TrainerFn
from torchmetrics import MetricCollection

from trav_nets import __version__
from trav_nets.eval.metrics import TraversableAccuracy, binary_metric_collection

#: layout of the task checkpoints (hparams names, state); 1 = trav_nets 0.2
CHECKPOINT_FORMAT = 1


class BinaryTraversabilityTask(L.LightningModule):
    """Metrics, evaluation steps and prediction bookkeeping of binary traversability tasks.

    Subclasses set :attr:`family` (the data they train on) and provide ``predict_proba``
    and ``build_predictor``; tasks whose model is not fitted by gradient steps set
    :attr:`fitted_by_trainer` to False and provide ``fit_baseline`` instead.
    """

    #: the model family: data modules of the same family feed this task
    family: ClassVar[str] = ""
    #: True: ``trainer.fit`` trains it; False: ``fit_baseline(loader)`` fits it in one pass
    fitted_by_trainer: ClassVar[bool] = True

    def __init__(self) -> None:
        super().__init__()
        base = binary_metric_collection()
        self.train_metrics = MetricCollection({"acc": TraversableAccuracy()}, prefix="train/")
        self.val_metrics = base.clone(prefix="val/")
        self.test_metrics = base.clone(prefix="test/")
        # predictions of the last val/test epoch, read by callbacks and evaluate.py
        self.outputs: dict[str, list[tuple[torch.Tensor, torch.Tensor]]] = {"val": [], "test": []}

    def predict_proba(self, inputs: torch.Tensor) -> torch.Tensor:
        """(N,) probability of traversable for a batch of the family's inputs."""
        raise NotImplementedError

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        # which code wrote it: trav_nets.run.load_run refuses newer formats by this
        checkpoint["trav_nets"] = {"version": __version__, "checkpoint_format": CHECKPOINT_FORMAT}
        # torch's random state at the end of the epoch (it drives the shuffling, dropout and
        # augmentation): a run resumed from this checkpoint goes on as the uninterrupted one
        checkpoint["rng_states"] = {"torch": torch.get_rng_state()}

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        states = checkpoint.get("rng_states")
        trainer = getattr(self, "_trainer", None)
        # only when resuming a fit (testing a checkpoint must not reset the caller's RNG)
        if states is not None and trainer is not None and trainer.state.fn == TrainerFn.FITTING:
            torch.set_rng_state(states["torch"])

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

    @property
    def model_name(self) -> str:
        """Name of the net or baseline (tables, meta.json)."""
        raise NotImplementedError

    def predictor_meta(self) -> dict[str, Any]:
        """Fields of meta.json that the task knows (the exporter adds the rest)."""
        return {
            "model": self.model_name,
            "hparams": {
                k: v
                for k, v in self.hparams.items()
                if isinstance(v, (int, float, str, bool, type(None)))
            },
        }
