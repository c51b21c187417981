"""The metric table of binary traversability (the same numbers the tasks log)."""

from __future__ import annotations

import torch
from torchmetrics import MetricCollection
from torchmetrics.classification import (
    BinaryAccuracy,
    BinaryAUROC,
    BinaryAveragePrecision,
    BinaryF1Score,
    MulticlassAccuracy,
)
from torchmetrics.functional.classification import (
    binary_accuracy,
    binary_auroc,
    binary_average_precision,
    binary_f1_score,
    multiclass_accuracy,
)


class BinaryBalancedAccuracy(MulticlassAccuracy):
    """Mean of the true-positive and true-negative rates at p >= ``threshold``."""

    def __init__(self, threshold: float = 0.5, **kwargs) -> None:
        super().__init__(num_classes=2, average="macro", **kwargs)
        self.threshold = threshold

    def update(self, preds: torch.Tensor, target: torch.Tensor) -> None:
        super().update((preds >= self.threshold).long(), target.long())


def binary_metric_collection() -> MetricCollection:
    """The metrics the binary tasks log per split (clone it with a split prefix)."""
    return MetricCollection(
        {
            "auc": BinaryAUROC(),
            "acc": BinaryAccuracy(),
            "bacc": BinaryBalancedAccuracy(),
            "f1": BinaryF1Score(),
            "ap": BinaryAveragePrecision(),
        }
    )


def binary_metrics(p: torch.Tensor, y: torch.Tensor, prefix: str = "") -> dict[str, float]:
    """AUC, accuracy and balanced accuracy (p >= 0.5), F1 and average precision of
    probabilities ``p`` (N,) for labels ``y`` (N,)."""
    p = torch.as_tensor(p).float()
    y = torch.as_tensor(y).long()
    return {
        f"{prefix}auc": float(binary_auroc(p, y)),
        f"{prefix}acc": float(binary_accuracy(p, y)),
        f"{prefix}bacc": float(
            multiclass_accuracy((p >= 0.5).long(), y, num_classes=2, average="macro")
        ),
        f"{prefix}f1": float(binary_f1_score(p, y)),
        f"{prefix}ap": float(binary_average_precision(p, y)),
    }
