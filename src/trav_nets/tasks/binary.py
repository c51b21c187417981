"""The base of binary traversability tasks: metrics, evaluation steps, predictions.

Every split logs the same metrics (``val/`` and ``test/`` + ``loss``, ``auc``, ``acc``,
``bacc``, ``f1``, ``ap``; ``train/acc``), from :func:`trav_nets.eval.binary_metric_collection`.
"""

from __future__ import annotations

from typing import Any

import torch
import torch.nn.functional as F
from torchmetrics import MetricCollection

from trav_nets.eval.metrics import TraversableAccuracy, binary_metric_collection
from trav_nets.tasks.base import CHECKPOINT_FORMAT, TaskBase

__all__ = ["CHECKPOINT_FORMAT", "BinaryTraversabilityTask"]


class BinaryTraversabilityTask(TaskBase):
    """Metrics, evaluation steps and prediction bookkeeping of binary traversability tasks.

    Subclasses set ``family`` (the data they train on) and provide ``predict_proba`` and
    ``build_predictor`` (:class:`trav_nets.tasks.base.TaskBase`).
    """

    def __init__(self) -> None:
        super().__init__()
        base = binary_metric_collection()
        self.train_metrics = MetricCollection({"acc": TraversableAccuracy()}, prefix="train/")
        self.val_metrics = base.clone(prefix="val/")
        self.test_metrics = base.clone(prefix="test/")

    def predict_proba(self, inputs: torch.Tensor) -> torch.Tensor:
        """(N,) probability of traversable for a batch of the family's inputs."""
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

    def _no_predictions(self) -> tuple[torch.Tensor, torch.Tensor]:
        return torch.zeros(0), torch.zeros(0)
