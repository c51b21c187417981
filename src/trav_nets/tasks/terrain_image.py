"""The terrain_image family's net task: what the wheels will feel, from a ground patch.

:class:`TerrainImageTask` trains a :data:`trav_nets.nets.NETS` net of the family (the fully
convolutional patch CNN) on rectified ground patches (``data=patches``,
:class:`trav_nets.data_modules.PatchDataModule`) with two heads:

- the **vibration cost** (self-supervised, seeds 000 and 001): a Huber loss on the cost
  standardised by the training split's mean and standard deviation (kept in the
  hyper-parameters, so the exported predictor returns the cost in its own units);
- the **terrain class**, learned only when the data's ``target`` is ``class`` (labels from
  the recordings: ``meta.terrain``, or the simulator's class map), cross-entropy weighted by
  the training split's class counts.

Batches are ``(patches (B, 3, S, S) uint8, cost (B,), class (B,))`` (NaN / -1: none).
Every split logs ``<split>/rmse``, ``mae`` and ``r`` (Pearson) of the cost in its units,
``rmse/<class>`` per terrain class, ``loss``; with classes learned also ``acc``, ``bacc``,
``f1`` and the per-class figures of :func:`trav_nets.eval.metrics.confusion_metrics`.

The layout (classes, patch size in pixels and metres, cost kind and unit, speed
normalisation, whether classes are learned) comes from the data module before fitting and
is part of the hyper-parameters: checkpoints restore it and meta.json states it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar

import torch
import torch.nn.functional as F
from torchmetrics import MetricCollection
from torchmetrics.classification import MulticlassAccuracy, MulticlassConfusionMatrix

from trav_nets.eval.metrics import confusion_metrics
from trav_nets.export.terrain_image import TerrainImagePredictor
from trav_nets.nets import NETS
from trav_nets.nets.patch_cnn import normalise_rgb
from trav_nets.tasks.base import GradientTrained, TaskBase

#: what a terrain_image task learns from its data module
LAYOUT_KEYS = (
    "classes",
    "patch_px",
    "patch_m",
    "cost",
    "cost_unit",
    "speed_normalisation",
    "learn_classes",
)
#: the class list of data without terrain classes (a single, uninformative class)
NO_CLASSES = ("ground",)


def regression_metrics(pred: torch.Tensor, target: torch.Tensor, prefix: str) -> dict[str, float]:
    """``rmse``, ``mae`` and Pearson ``r`` of (N,) predictions against (N,) targets."""
    p, t = pred.double(), target.double()
    out = {
        f"{prefix}rmse": float(torch.sqrt(torch.mean((p - t) ** 2))),
        f"{prefix}mae": float(torch.mean(torch.abs(p - t))),
    }
    if p.numel() >= 2 and float(p.std()) > 0 and float(t.std()) > 0:
        out[f"{prefix}r"] = float(torch.corrcoef(torch.stack([p, t]))[0, 1])
    else:
        out[f"{prefix}r"] = float("nan")
    return out


class TerrainImageTask(GradientTrained, TaskBase):
    """A terrain_image net trained on ground patches (module docstring).

    Args:
        net: name in :data:`trav_nets.nets.NETS` (a net of the terrain_image family).
        net_kwargs: arguments of the net besides ``num_classes``.
        classes, patch_px, patch_m, cost, cost_unit, speed_normalisation, learn_classes: the
            layout; None: taken from the data module.
        cost_mean, cost_std: the standardisation of the cost; None: from the training split.
        cost_weight, class_weight: weights of the two losses.
        huber_delta: the Huber loss's delta, in standard deviations of the cost.
        class_weights: cross-entropy weights: "auto" (N / (K n_k) of the training split) or
            None (uniform).
        lr, weight_decay: AdamW; warm-up, then cosine.
    """

    family: ClassVar[str] = "terrain_image"

    def __init__(
        self,
        net: str = "patch_cnn",
        net_kwargs: dict[str, Any] | None = None,
        classes: Sequence[str] | None = None,
        patch_px: int | None = None,
        patch_m: float | None = None,
        cost: str | None = None,
        cost_unit: str | None = None,
        speed_normalisation: dict[str, Any] | None = None,
        learn_classes: bool | None = None,
        cost_mean: float | None = None,
        cost_std: float | None = None,
        cost_weight: float = 1.0,
        class_weight: float = 1.0,
        huber_delta: float = 1.0,
        class_weights: str | None = "auto",
        lr: float = 2e-3,
        weight_decay: float = 1e-4,
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        nets = sorted(k for k, v in NETS.items() if getattr(v, "family", "") == self.family)
        if net not in nets:
            raise ValueError(f"model.net={net!r}: expected a terrain_image net, one of {nets}")
        if class_weights not in ("auto", None):
            raise ValueError(f"model.class_weights={class_weights!r}: expected 'auto' or null")
        self.net: torch.nn.Module | None = None
        self.class_names: tuple[str, ...] = ()
        self.cost_outputs: dict[str, list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]]] = {
            "val": [],
            "test": [],
        }
        self.last_confusion: dict[str, torch.Tensor] = {}
        if self.has_layout():
            self._build()

    # ------------------------------------------------------------------ layout
    def has_layout(self) -> bool:
        return all(
            self.hparams.get(k) is not None for k in LAYOUT_KEYS if k != "speed_normalisation"
        )

    @property
    def n_classes(self) -> int:
        return len(self.class_names)

    def _make_net(self) -> torch.nn.Module:
        hp = self.hparams
        return NETS[hp.net](num_classes=len(hp.classes), **dict(hp.net_kwargs or {}))

    def _build(self) -> None:
        names = tuple(str(c) for c in self.hparams.classes)
        self.class_names = names
        k = len(names)
        self.net = self._make_net()
        self.register_buffer("class_weight_", torch.ones(k))
        self.train_metrics = MetricCollection(
            {"acc": MulticlassAccuracy(num_classes=max(k, 2), average="micro")}, prefix="train/"
        )
        self.eval_cm = torch.nn.ModuleDict(
            {s: MulticlassConfusionMatrix(num_classes=max(k, 2)) for s in ("val", "test")}
        )

    def adopt_layout(self, datamodule: Any) -> bool:
        """Take the data module's layout (True), or check it against the task's (False)."""
        data = dict(datamodule.layout())
        data["learn_classes"] = bool(datamodule.hparams.target == "class")
        if not data["classes"]:
            data["classes"] = list(NO_CLASSES)
        where = f"data.recordings_dir={getattr(datamodule, 'recordings_dir', '?')}"
        if not self.has_layout():
            if data["learn_classes"] and len(data["classes"]) < 2:
                raise ValueError(
                    f"data.target=class: {where} has classes {data['classes']}; learning "
                    "classes needs at least two"
                )
            self.hparams.update({k: data[k] for k in LAYOUT_KEYS})
            self._build()
            return True
        for key in ("patch_px", "patch_m", "cost"):
            if data[key] != self.hparams[key]:
                raise ValueError(
                    f"{type(self).__name__}: trained with {key}={self.hparams[key]}, but {where} "
                    f"gives {key}={data[key]}"
                )
        unknown = sorted(set(data["classes"]) - set(self.class_names))
        if unknown and self.hparams.learn_classes:
            raise ValueError(
                f"{type(self).__name__}: trained for classes {list(self.class_names)}; {where} "
                f"holds classes {unknown} it does not know"
            )
        if hasattr(datamodule, "align_classes"):
            datamodule.align_classes(self.class_names)
        return False

    def setup(self, stage: str) -> None:
        trainer = getattr(self, "_trainer", None)
        dm = getattr(trainer, "datamodule", None) if trainer is not None else None
        if dm is not None and hasattr(dm, "layout"):
            self.adopt_layout(dm)
        elif not self.has_layout():
            raise RuntimeError(
                f"{type(self).__name__}: no layout (classes, patch geometry, cost): train it "
                "with a terrain_image data module or pass them"
            )
        if stage != "fit" or dm is None or not hasattr(dm, "train_costs"):
            return
        if self.hparams.cost_mean is None or self.hparams.cost_std is None:
            c = dm.train_costs().double()
            if c.numel() < 2:
                raise ValueError(f"{type(self).__name__}: fewer than 2 training costs")
            self.hparams.cost_mean = float(c.mean())
            self.hparams.cost_std = float(c.std().clamp_min(1e-6))
        if self.hparams.learn_classes and self.hparams.class_weights == "auto":
            counts = torch.as_tensor(dm.class_counts("train"), dtype=torch.float32)
            w = counts.sum() / (len(counts) * counts.clamp_min(1))
            self.class_weight_.copy_(w)

    # ------------------------------------------------------------------ model
    @property
    def model_name(self) -> str:
        return str(self.hparams.net)

    def forward(self, patches: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(logits (N, K), cost (N,) in the cost's units) of (N, 3, S, S) uint8 patches."""
        if self.net is None:
            raise RuntimeError(f"{type(self).__name__}: no layout yet (call setup or pass it)")
        logits, z = self.net.patch_outputs(normalise_rgb(patches))
        return logits, self._cost_units(z)

    def _cost_units(self, z: torch.Tensor) -> torch.Tensor:
        mean, std = self.hparams.cost_mean, self.hparams.cost_std
        if mean is None or std is None:
            raise RuntimeError(f"{type(self).__name__}: the cost standardisation is not set")
        return z * std + mean

    def predict_proba(self, patches: torch.Tensor) -> torch.Tensor:
        return torch.softmax(self(patches)[0], dim=1)

    def _losses(self, batch: Any) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, dict]:
        x, cost, y = batch
        logits, z = self.net.patch_outputs(normalise_rgb(x))
        hp = self.hparams
        has_cost = torch.isfinite(cost)
        target = (cost - hp.cost_mean) / hp.cost_std
        loss = z.sum() * 0.0
        parts: dict[str, torch.Tensor] = {}
        if bool(has_cost.any()):
            parts["cost"] = F.huber_loss(
                z[has_cost], target[has_cost].to(z.dtype), delta=hp.huber_delta
            )
            loss = loss + hp.cost_weight * parts["cost"]
        has_class = y >= 0
        if hp.learn_classes and bool(has_class.any()):
            parts["class"] = F.cross_entropy(
                logits[has_class], y[has_class], weight=self.class_weight_
            )
            loss = loss + hp.class_weight * parts["class"]
        return loss, logits, self._cost_units(z), parts

    def training_step(self, batch: Any, batch_idx: int) -> torch.Tensor:
        loss, logits, _, parts = self._losses(batch)
        y = batch[2]
        n = len(y)
        if self.hparams.learn_classes and bool((y >= 0).any()):
            self.train_metrics.update(logits.detach()[y >= 0], y[y >= 0])
        for k, v in parts.items():
            self.log(f"train/loss_{k}", v, on_step=False, on_epoch=True, batch_size=n)
        self.log("train/loss", loss, on_step=True, on_epoch=True, prog_bar=True, batch_size=n)
        return loss

    def on_train_epoch_end(self) -> None:
        if self.hparams.learn_classes:
            super().on_train_epoch_end()
        else:
            self.train_metrics.reset()

    # ------------------------------------------------------------------ evaluation
    def on_validation_epoch_start(self) -> None:
        super().on_validation_epoch_start()
        self.cost_outputs["val"] = []

    def on_test_epoch_start(self) -> None:
        super().on_test_epoch_start()
        self.cost_outputs["test"] = []

    def _eval_step(self, batch: Any, split: str) -> None:
        loss, logits, pred, _ = self._losses(batch)
        _, cost, y = batch
        p = torch.softmax(logits, dim=1)
        self.log(f"{split}/loss", loss, on_epoch=True, prog_bar=split == "val", batch_size=len(y))
        known = y >= 0
        if bool(known.any()):
            self.eval_cm[split].update(p[known], y[known])
        self.outputs[split].append((p.detach().cpu(), y.detach().cpu()))
        self.cost_outputs[split].append(
            (pred.detach().cpu(), cost.detach().cpu(), y.detach().cpu())
        )

    def cost_predictions(self, split: str) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(predicted cost, target cost, class) (N,) of the last epoch of ``split``."""
        if not self.cost_outputs[split]:
            return torch.zeros(0), torch.zeros(0), torch.zeros(0, dtype=torch.int64)
        p, c, y = zip(*self.cost_outputs[split])
        return torch.cat(p), torch.cat(c), torch.cat(y)

    def _eval_epoch_end(self, split: str) -> None:
        pred, cost, y = self.cost_predictions(split)
        ok = torch.isfinite(cost)
        figures: dict[str, float] = {}
        if bool(ok.any()):
            figures.update(regression_metrics(pred[ok], cost[ok], f"{split}/"))
            for c, name in enumerate(self.class_names):
                m = ok & (y == c)
                if bool(m.any()):
                    figures[f"{split}/rmse/{name}"] = float(
                        torch.sqrt(torch.mean((pred[m].double() - cost[m].double()) ** 2))
                    )
        cm = self.eval_cm[split].compute().detach().cpu()[: self.n_classes, : self.n_classes]
        self.eval_cm[split].reset()
        self.last_confusion[split] = cm
        if self.hparams.learn_classes and int(cm.sum()) > 0:
            figs = confusion_metrics(cm, self.class_names, f"{split}/")
            figures.update({k: v for k, v in figs.items() if "/support/" not in k})
        if figures:
            rmse = figures.pop(f"{split}/rmse", math.nan)
            self.log_dict(figures)
            self.log(f"{split}/rmse", rmse, prog_bar=split == "val")

    def _no_predictions(self) -> tuple[torch.Tensor, torch.Tensor]:
        return torch.zeros(0, self.n_classes), torch.zeros(0, dtype=torch.int64)

    def confusion(self, split: str) -> torch.Tensor | None:
        """(K, K) counts of the last epoch of ``split`` (rows = true class), or None."""
        return self.last_confusion.get(split)

    # ------------------------------------------------------------------ export
    def build_predictor(self, meta_json: str = "{}") -> TerrainImagePredictor:
        """Eager dense predictor (the module that is scripted and exported), CPU, eval mode."""
        if self.net is None:
            raise RuntimeError(f"{type(self).__name__}: export before the layout is known")
        net = self._make_net()
        net.load_state_dict({k: v.cpu() for k, v in self.net.state_dict().items()})
        hp = self.hparams
        return TerrainImagePredictor(
            net.eval(),
            list(self.class_names),
            float(hp.cost_mean),
            float(hp.cost_std),
            str(hp.cost_unit),
            dict(hp.speed_normalisation) if hp.speed_normalisation else None,
            int(hp.patch_px),
            float(hp.patch_m),
            meta_json=meta_json,
        ).eval()

    def predictor_meta(self) -> dict[str, Any]:
        meta = super().predictor_meta()
        meta["classes_learned"] = bool(self.hparams.learn_classes)
        return meta
