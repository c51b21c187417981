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


# ---------------------------------------------------------------------- multi-class


def confusion_metrics(
    cm: torch.Tensor, class_names: list[str] | tuple[str, ...], prefix: str = ""
) -> dict[str, float]:
    """The figures of a multi-class confusion matrix (rows = true class, columns = predicted).

    - ``acc``: trace / total;
    - ``bacc``: the mean recall over classes that occur (scikit-learn's
      ``balanced_accuracy_score``);
    - ``f1``: the mean F1 over all K classes (``f1_score(average="macro",
      labels=range(K), zero_division=0)``);
    - ``precision/<class>``, ``recall/<class>``, ``f1/<class>``: per class; 0 where the
      denominator is 0 (scikit-learn's ``zero_division=0``);
    - ``support/<class>``: samples of that class.

    Args:
        cm: (K, K) counts.
        class_names: K names (the keys of the per-class figures).
        prefix: prepended to every key (e.g. ``"test/"``).
    """
    cm = torch.as_tensor(cm).double()
    k = cm.shape[0]
    if cm.shape != (k, k) or len(class_names) != k:
        raise ValueError(
            f"confusion_metrics: cm must be (K, K) with K = {len(class_names)} class names, got "
            f"shape {tuple(cm.shape)}"
        )
    tp = cm.diagonal()
    support, predicted = cm.sum(1), cm.sum(0)
    total = float(cm.sum())
    recall = torch.where(support > 0, tp / support.clamp_min(1), torch.zeros_like(tp))
    precision = torch.where(predicted > 0, tp / predicted.clamp_min(1), torch.zeros_like(tp))
    denom = precision + recall
    f1 = torch.where(
        denom > 0, 2 * precision * recall / denom.clamp_min(1e-300), torch.zeros_like(tp)
    )
    present = support > 0
    out = {
        f"{prefix}acc": float(tp.sum() / total) if total else float("nan"),
        f"{prefix}bacc": float(recall[present].mean()) if bool(present.any()) else float("nan"),
        f"{prefix}f1": float(f1.mean()),
    }
    for i, name in enumerate(class_names):
        out[f"{prefix}precision/{name}"] = float(precision[i])
        out[f"{prefix}recall/{name}"] = float(recall[i])
        out[f"{prefix}f1/{name}"] = float(f1[i])
        out[f"{prefix}support/{name}"] = float(support[i])
    return out


def confusion_percent(cm: torch.Tensor) -> torch.Tensor:
    """(K, K) float64 confusion matrix in Sarvadevabhatla's form: row i is true class i, in percent
    of its samples (a row without samples is NaN)."""
    cm = torch.as_tensor(cm).double()
    rows = cm.sum(1, keepdim=True)
    return torch.where(rows > 0, 100.0 * cm / rows.clamp_min(1), torch.full_like(cm, float("nan")))


def confusion_counts(pred: torch.Tensor, y: torch.Tensor, k: int) -> torch.Tensor:
    """(K, K) int64 counts, rows = true class, columns = predicted class."""
    pred, y = torch.as_tensor(pred).long(), torch.as_tensor(y).long()
    return torch.bincount(y * k + pred, minlength=k * k).reshape(k, k)


def multiclass_metrics(
    p: torch.Tensor, y: torch.Tensor, class_names: list[str] | tuple[str, ...], prefix: str = ""
) -> dict[str, float]:
    """:func:`confusion_metrics` of the decisions ``argmax p`` plus ``auc``, the macro
    one-vs-rest ROC AUC over classes that have both positives and negatives (NaN if none).

    Args:
        p: (N, K) class probabilities.
        y: (N,) int true class ids in [0, K).
        class_names: K names.
    """
    p = torch.as_tensor(p).float()
    y = torch.as_tensor(y).long()
    k = len(class_names)
    cm = confusion_counts(p.argmax(1), y, k)
    out = confusion_metrics(cm, class_names, prefix)
    aucs = [
        float(binary_auroc(p[:, i], (y == i).long()))
        for i in range(k)
        if 0 < int((y == i).sum()) < y.numel()
    ]
    out[f"{prefix}auc"] = sum(aucs) / len(aucs) if aucs else float("nan")
    return out
