"""The base of multi-class terrain tasks: class names, metrics, evaluation steps, predictions.

Every split logs (``val/`` and ``test/``): ``loss`` (cross-entropy of the probabilities),
``acc``, ``bacc`` (mean recall), ``f1`` (macro), ``auc`` (macro one-vs-rest ROC AUC over the
classes with positives and negatives), and per class ``precision/<class>``,
``recall/<class>``, ``f1/<class>`` (:func:`trav_nets.eval.metrics.confusion_metrics`);
``train/acc``. The confusion matrix of the last val/test epoch is kept
(:meth:`TerrainClassificationTask.confusion`) for the figure callbacks.

A task learns its classes (names, in output order) from the data: they are constructor
arguments (so checkpoints restore them), left None in the configs and set from the data
module before fitting (:meth:`TerrainClassificationTask.adopt_classes`).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import torch
from torchmetrics import MetricCollection
from torchmetrics.classification import (
    MulticlassAccuracy,
    MulticlassAUROC,
    MulticlassConfusionMatrix,
)

from trav_nets.eval.metrics import confusion_metrics
from trav_nets.tasks.base import TaskBase


class TerrainClassificationTask(TaskBase):
    """Metrics, evaluation steps and prediction bookkeeping of K-class classifiers.

    Subclasses call :meth:`adopt_classes` once the class names are known and provide
    ``predict_proba`` ((N, K) probabilities) and ``build_predictor``.
    """

    def __init__(self) -> None:
        super().__init__()
        self.class_names: tuple[str, ...] = ()
        self.last_confusion: dict[str, torch.Tensor] = {}

    @property
    def n_classes(self) -> int:
        return len(self.class_names)

    def adopt_classes(self, class_names: Sequence[str]) -> None:
        """Set the class names (output order) and build the metrics for them."""
        names = tuple(str(c) for c in class_names)
        if len(names) < 2 or len(set(names)) != len(names):
            raise ValueError(
                f"{type(self).__name__}: classes must be at least two distinct names, got "
                f"{list(class_names)}"
            )
        self.class_names = names
        k = len(names)
        self.train_metrics = MetricCollection(
            {"acc": MulticlassAccuracy(num_classes=k, average="micro")}, prefix="train/"
        )
        self.eval_metrics = torch.nn.ModuleDict(
            {
                split: MetricCollection(
                    {
                        "cm": MulticlassConfusionMatrix(num_classes=k),
                        "auc": MulticlassAUROC(num_classes=k, average=None),
                    }
                )
                for split in ("val", "test")
            }
        )

    def check_classes(self, class_names: Sequence[str], where: str) -> None:
        """Raise ValueError when ``class_names`` differ from the task's (naming both)."""
        if tuple(str(c) for c in class_names) != self.class_names:
            raise ValueError(
                f"{type(self).__name__}: trained for classes {list(self.class_names)}, but "
                f"{where} has classes {list(class_names)}"
            )

    def predict_proba(self, inputs: torch.Tensor) -> torch.Tensor:
        """(N, K) class probabilities of a batch of the family's inputs."""
        raise NotImplementedError

    def _eval_step(self, batch: Any, split: str) -> None:
        x, y = batch
        p = self.predict_proba(x)
        loss = torch.nn.functional.nll_loss(torch.log(p.clamp_min(1e-7)), y)
        self.eval_metrics[split].update(p, y)
        self.log(f"{split}/loss", loss, on_epoch=True, prog_bar=split == "val", batch_size=len(y))
        self.outputs[split].append((p.detach().cpu(), y.detach().cpu()))

    def _eval_epoch_end(self, split: str) -> None:
        metrics = self.eval_metrics[split]
        with warnings.catch_warnings():
            # a class absent from a (sanity-check) batch: its AUC is left out below anyway
            warnings.filterwarnings("ignore", message="No positive samples in targets")
            computed = metrics.compute()
        cm = computed["cm"].detach().cpu()
        self.last_confusion[split] = cm
        figures = confusion_metrics(cm, self.class_names, f"{split}/")
        # macro AUC over the classes that have positives and negatives in this split
        support = cm.sum(1)
        both = (support > 0) & (support < support.sum())
        auc = computed["auc"].detach().cpu().double()
        figures[f"{split}/auc"] = float(auc[both].mean()) if bool(both.any()) else float("nan")
        acc = figures.pop(f"{split}/acc")
        self.log_dict({k: v for k, v in figures.items() if "/support/" not in k})
        self.log(f"{split}/acc", acc, prog_bar=split == "val")
        metrics.reset()

    def _no_predictions(self) -> tuple[torch.Tensor, torch.Tensor]:
        return torch.zeros(0, self.n_classes), torch.zeros(0, dtype=torch.int64)

    def confusion(self, split: str) -> torch.Tensor | None:
        """(K, K) counts of the last epoch of ``split`` (rows = true class), or None."""
        return self.last_confusion.get(split)
