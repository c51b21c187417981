"""The metric table of binary traversability (the same numbers the tasks log).

One decision rule everywhere: a sample is predicted traversable when its probability is
at least :data:`THRESHOLD` (p >= 0.5). torchmetrics' binary metrics threshold with
``p > 0.5``; the metrics here binarise first, so accuracy, balanced accuracy and F1 all
follow the rule (tested with probabilities exactly at 0.5).
"""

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

#: predicted traversable when p >= THRESHOLD
THRESHOLD = 0.5


def decide(p: torch.Tensor, threshold: float = THRESHOLD) -> torch.Tensor:
    """(N,) int64 decisions: 1 (traversable) where ``p >= threshold``."""
    return (p >= threshold).long()


class _Decided:
    """Mixin: the metric sees the decisions p >= ``threshold``, not the probabilities."""

    def __init__(self, threshold: float = THRESHOLD, **kwargs) -> None:
        super().__init__(**kwargs)
        self.decision_threshold = threshold

    def update(self, preds: torch.Tensor, target: torch.Tensor) -> None:
        super().update(decide(preds, self.decision_threshold), target.long())


class TraversableAccuracy(_Decided, BinaryAccuracy):
    """Accuracy of the decisions p >= ``threshold``."""


class TraversableF1(_Decided, BinaryF1Score):
    """F1 score (traversable = positive) of the decisions p >= ``threshold``."""


class BinaryBalancedAccuracy(_Decided, MulticlassAccuracy):
    """Mean of the true-positive and true-negative rates of the decisions p >= ``threshold``."""

    def __init__(self, threshold: float = THRESHOLD, **kwargs) -> None:
        super().__init__(threshold, num_classes=2, average="macro", **kwargs)


class TraversabilityAUROC(BinaryAUROC):
    """ROC AUC, NaN when the labels hold one class only (torchmetrics returns 0 there)."""

    def compute(self) -> torch.Tensor:
        target = torch.cat(self.target) if isinstance(self.target, list) else self.target
        if target.numel() == 0 or bool(target.min() == target.max()):
            return torch.tensor(float("nan"))
        return super().compute()


def binary_metric_collection() -> MetricCollection:
    """The metrics the binary tasks log per split (clone it with a split prefix)."""
    return MetricCollection(
        {
            "auc": TraversabilityAUROC(),
            "acc": TraversableAccuracy(),
            "bacc": BinaryBalancedAccuracy(),
            "f1": TraversableF1(),
            "ap": BinaryAveragePrecision(),
        }
    )


def binary_metrics(p: torch.Tensor, y: torch.Tensor, prefix: str = "") -> dict[str, float]:
    """AUC (NaN with one class only), accuracy, balanced accuracy and F1 (decisions
    p >= 0.5), average precision of probabilities ``p`` (N,) for labels ``y`` (N,)."""
    p = torch.as_tensor(p).float()
    y = torch.as_tensor(y).long()
    d = decide(p)
    one_class = y.numel() == 0 or bool(y.min() == y.max())
    return {
        f"{prefix}auc": float("nan") if one_class else float(binary_auroc(p, y)),
        f"{prefix}acc": float(binary_accuracy(d, y)),
        f"{prefix}bacc": float(multiclass_accuracy(d, y, num_classes=2, average="macro")),
        f"{prefix}f1": float(binary_f1_score(d, y)),
        f"{prefix}ap": float(binary_average_precision(p, y)),
    }
