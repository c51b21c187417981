"""The terrain_image family's tasks: what the wheels will feel, from a ground patch.

:class:`TerrainImageTask` trains a :data:`trav_nets.nets.NETS` net of the family (the fully
convolutional patch CNN) on rectified ground patches (``data=terrain_image``,
:class:`trav_nets.data_modules.PatchDataModule`) with two heads:

- the **vibration cost** (self-supervised, Sarvadevabhatla and TNUD): a Huber loss on the cost
  standardised by the training split's mean and standard deviation (kept in the
  hyper-parameters, so the exported predictor returns the cost in its own units);
- the **terrain class**, learned only when the data's ``target`` is ``class`` (labels from
  the recordings: ``meta.terrain``, or the simulator's class map), cross-entropy weighted by
  the training split's class counts.

Batches are ``(patches (B, 3, S, S) uint8, cost (B,), class (B,))`` (NaN / -1: none); with
the data's ``margin_px`` = m > 0 each patch comes with m pixels of the ground around it
(``(B, 3, S + 2 m, S + 2 m)``): the net pools only the cells of the patch itself, and the
baselines' features see the patch alone. With the data's ``class_labels=cells`` the
training batches' ``class`` is ``(B, h, w)``, the class under each cell of the net's map:
the class loss is then the mean over the patch's own cells of each cell's cross-entropy,
and the training accuracy is per cell (validation and test stay per patch).
Every split logs ``<split>/rmse``, ``mae`` and ``r`` (Pearson) of the cost in its units,
``rmse/<class>`` per terrain class, ``loss``; with classes learned also ``acc``, ``bacc``,
``f1`` and the per-class figures of :func:`trav_nets.eval.metrics.confusion_metrics`.

:class:`TerrainImageBaselineTask` fits the papers' learners on their hand-made features of
the same patches, once (not by gradient steps): Sarvadevabhatla's one-vs-all AdaBoost (eq. 6-8) on
its colour and texture features for the terrain class, and TNUD's Gaussian-process
regression on SFTA features for the cost, one GP per TNUD uniformity class or one for all.
They are evaluated like the net (same metrics, same batches) but not exported: their
features (k-means, multi-level Otsu) do not run as a dense frame predictor.

The layout (classes, patch size in pixels and metres, cost kind and unit, speed
normalisation, whether classes are learned) comes from the data module before fitting and
is part of the hyper-parameters: checkpoints restore it and meta.json states it.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import torch
import torch.nn.functional as F
from torchmetrics import MetricCollection
from torchmetrics.classification import MulticlassAccuracy, MulticlassConfusionMatrix

from trav_nets import baselines
from trav_nets.eval.metrics import confusion_metrics
from trav_nets.export.terrain_image import TerrainImagePredictor
from trav_nets.features.visual import sarvadevabhatla_visual_features
from trav_nets.features.visual_contrast import tnud_is_uniform
from trav_nets.features.visual_sfta import sfta_features
from trav_nets.nets import NETS
from trav_nets.nets.patch_cnn import crop_margin, margin_cells, normalise_rgb
from trav_nets.tasks.base import GradientTrained, TaskBase

#: what a terrain_image task learns from its data module
LAYOUT_KEYS = (
    "classes",
    "patch_px",
    "patch_m",
    "margin_px",
    "cost",
    "cost_unit",
    "speed_normalisation",
    "learn_classes",
)
#: the class list of data without terrain classes (a single, uninformative class)
NO_CLASSES = ("ground",)
#: layout keys a checkpoint may lack (older ones lack margin_px: no margin)
OPTIONAL_LAYOUT_KEYS = ("speed_normalisation", "margin_px")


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


class _TerrainImageBase(TaskBase):
    """Layout, evaluation and predictions shared by the family's tasks (module docstring).

    Subclasses provide ``_build_model()`` (called once the layout is known),
    ``patch_outputs(patches) -> (probs (N, K), cost (N,) in the cost's units; NaN: the
    model predicts none)`` and ``_eval_loss(batch, probs, cost)``.
    """

    family: ClassVar[str] = "terrain_image"
    #: train.py exports the task's predictor (the net's dense frame predictor)
    exportable: ClassVar[bool] = True

    def _init_state(self) -> None:
        self.class_names: tuple[str, ...] = ()
        self.cost_outputs: dict[str, list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]]] = {
            "val": [],
            "test": [],
        }
        self.last_confusion: dict[str, torch.Tensor] = {}

    # ------------------------------------------------------------------ layout
    def has_layout(self) -> bool:
        return all(
            self.hparams.get(k) is not None for k in LAYOUT_KEYS if k not in OPTIONAL_LAYOUT_KEYS
        )

    @property
    def margin_px(self) -> int:
        """Pixels of ground around each patch in the images the task is given (layout)."""
        return int(self.hparams.get("margin_px") or 0)

    @property
    def n_classes(self) -> int:
        return len(self.class_names)

    def _build(self) -> None:
        names = tuple(str(c) for c in self.hparams.classes)
        self.class_names = names
        k = max(len(names), 2)
        self.eval_cm = torch.nn.ModuleDict(
            {s: MulticlassConfusionMatrix(num_classes=k) for s in ("val", "test")}
        )
        self._build_model()

    def _build_model(self) -> None:
        raise NotImplementedError

    def adopt_layout(self, datamodule: Any) -> bool:
        """Take the data module's layout (True), or check it against the task's (False)."""
        data = dict(datamodule.layout())
        data["learn_classes"] = bool(datamodule.hparams.target == "class")
        if not data["classes"]:
            data["classes"] = list(NO_CLASSES)
        where = f"data.recordings_dir={getattr(datamodule, 'recordings_dir', '?')}"
        data["margin_px"] = int(data.get("margin_px") or 0)  # 0: a data module without margins
        if not self.has_layout():
            if data["learn_classes"] and len(data["classes"]) < 2:
                raise ValueError(
                    f"data.target=class: {where} has classes {data['classes']}; learning "
                    "classes needs at least two"
                )
            self.hparams.update({k: data[k] for k in LAYOUT_KEYS})
            self._build()
            return True
        for key in ("patch_px", "patch_m", "margin_px", "cost"):
            mine = self.margin_px if key == "margin_px" else self.hparams[key]
            if data[key] != mine:
                raise ValueError(
                    f"{type(self).__name__}: trained with {key}={mine}, but {where} "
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
        dm = self._datamodule()
        if dm is not None and hasattr(dm, "layout"):
            self.adopt_layout(dm)
        elif not self.has_layout():
            raise RuntimeError(
                f"{type(self).__name__}: no layout (classes, patch geometry, cost): train it "
                "with a terrain_image data module or pass them"
            )

    def patch_outputs(self, patches: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        raise NotImplementedError

    def predict_proba(self, patches: torch.Tensor) -> torch.Tensor:
        """(N, K) class probabilities of (N, 3, S, S) uint8 patches."""
        return self.patch_outputs(patches)[0]

    def _eval_loss(self, batch: Any, probs: torch.Tensor, cost: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    # ------------------------------------------------------------------ evaluation
    def on_validation_epoch_start(self) -> None:
        super().on_validation_epoch_start()
        self.cost_outputs["val"] = []

    def on_test_epoch_start(self) -> None:
        super().on_test_epoch_start()
        self.cost_outputs["test"] = []

    def _eval_step(self, batch: Any, split: str) -> None:
        _, cost, y = batch
        probs, pred = self.patch_outputs(batch[0])
        loss = self._eval_loss(batch, probs, pred)
        self.log(f"{split}/loss", loss, on_epoch=True, prog_bar=split == "val", batch_size=len(y))
        known = y >= 0
        if bool(known.any()):
            self.eval_cm[split].update(probs[known], y[known])
        self.outputs[split].append((probs.detach().cpu(), y.detach().cpu()))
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
        ok = torch.isfinite(cost) & torch.isfinite(pred)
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
        rmse = figures.pop(f"{split}/rmse", None)
        if figures:
            self.log_dict(figures)
        if rmse is not None:
            self.log(f"{split}/rmse", rmse, prog_bar=split == "val")

    def _no_predictions(self) -> tuple[torch.Tensor, torch.Tensor]:
        return torch.zeros(0, self.n_classes), torch.zeros(0, dtype=torch.int64)

    def confusion(self, split: str) -> torch.Tensor | None:
        """(K, K) counts of the last epoch of ``split`` (rows = true class), or None."""
        return self.last_confusion.get(split)

    def predictor_meta(self) -> dict[str, Any]:
        meta = super().predictor_meta()
        meta["classes_learned"] = bool(self.hparams.learn_classes)
        # the margin of ground around each training patch (data.margin_px): what the net's
        # cells at a patch's edge saw beyond it; evaluate.py cuts test patches with the same
        meta["margin_px"] = self.margin_px
        return meta


class TerrainImageTask(GradientTrained, _TerrainImageBase):
    """A terrain_image net trained on ground patches (module docstring).

    Args:
        net: name in :data:`trav_nets.nets.NETS` (a net of the terrain_image family).
        net_kwargs: arguments of the net besides ``num_classes``.
        classes, patch_px, patch_m, margin_px, cost, cost_unit, speed_normalisation,
            learn_classes: the layout; None: taken from the data module.
        cost_mean, cost_std: the standardisation of the cost; None: from the training split.
        cost_weight, class_weight: weights of the two losses.
        huber_delta: the Huber loss's delta, in standard deviations of the cost.
        class_weights: cross-entropy weights: None (uniform, the default: Sarvadevabhatla's
            AdaBoost too starts from a uniform distribution) or "auto" (N / (K n_k) of
            the training split, which on the park data called gravel concrete, a class
            rare in training; docs/vision.md section 7).
        label_smoothing: the class loss's target puts 1 - e on the label and e / K on
            every class (torch's ``cross_entropy`` ``label_smoothing``); 0: plain labels.
        lr, weight_decay: AdamW; warm-up, then cosine.
    """

    def __init__(
        self,
        net: str = "patch_cnn",
        net_kwargs: dict[str, Any] | None = None,
        classes: Sequence[str] | None = None,
        patch_px: int | None = None,
        patch_m: float | None = None,
        margin_px: int | None = None,
        cost: str | None = None,
        cost_unit: str | None = None,
        speed_normalisation: dict[str, Any] | None = None,
        learn_classes: bool | None = None,
        cost_mean: float | None = None,
        cost_std: float | None = None,
        cost_weight: float = 1.0,
        class_weight: float = 1.0,
        huber_delta: float = 1.0,
        class_weights: str | None = None,
        lr: float = 2e-3,
        weight_decay: float = 1e-4,
        label_smoothing: float = 0.0,
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        if not 0.0 <= float(label_smoothing) < 1.0:
            raise ValueError(f"model.label_smoothing={label_smoothing}: expected 0 <= e < 1")
        nets = sorted(k for k, v in NETS.items() if getattr(v, "family", "") == self.family)
        if net not in nets:
            raise ValueError(f"model.net={net!r}: expected a terrain_image net, one of {nets}")
        if class_weights not in ("auto", None):
            raise ValueError(f"model.class_weights={class_weights!r}: expected 'auto' or null")
        self.net: torch.nn.Module | None = None
        self._init_state()
        if self.has_layout():
            self._build()

    def _make_net(self) -> torch.nn.Module:
        hp = self.hparams
        return NETS[hp.net](num_classes=max(len(hp.classes), 2), **dict(hp.net_kwargs or {}))

    def predictor_meta(self) -> dict[str, Any]:
        meta = super().predictor_meta()
        # how a patch's class was read from the dense class map in training (PatchCNN
        # class_pool): "mean" over the patch, or at its "centre" pixel; evaluate.py reads
        # the patches' classes from the predictor's maps the same way
        meta["class_pool"] = str(getattr(self.net, "class_pool", "mean"))
        # cells of the window class head (PatchCNN class_window; 0: each cell's own 1x1 head)
        meta["class_window"] = int(getattr(self.net, "class_window", 0))
        experts = getattr(self.net, "expert_kwargs", None)
        if experts is not None:  # a product of experts (PatchCNNExperts): each one's own args
            meta["experts"] = [dict(e) for e in experts]
        return meta

    def _build_model(self) -> None:
        k = max(self.n_classes, 2)
        self.net = self._make_net()
        window = int(getattr(self.net, "class_window", 0))
        stride = int(getattr(self.net, "stride", 1))
        if window and window * stride != int(self.hparams.patch_px):
            raise ValueError(
                f"model.net_kwargs.class_window={window}: the window head must span the "
                f"training patch, data.patch_px={self.hparams.patch_px} / {stride} = "
                f"{int(self.hparams.patch_px) / stride:g} cells"
            )
        self.register_buffer("class_weight_", torch.ones(k))
        self.train_metrics = MetricCollection(
            {"acc": MulticlassAccuracy(num_classes=k, average="micro")}, prefix="train/"
        )

    def setup(self, stage: str) -> None:
        super().setup(stage)
        dm = self._datamodule()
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
            self.class_weight_[: len(w)].copy_(w)

    @property
    def model_name(self) -> str:
        return str(self.hparams.net)

    def _the_net(self, net: torch.nn.Module | None = None) -> torch.nn.Module:
        """``net``, or the task's own net; a RuntimeError before the layout is known."""
        if self.net is None:
            raise RuntimeError(f"{type(self).__name__}: no layout yet (call setup or pass it)")
        return self.net if net is None else net

    def _trained_nets(self) -> list[torch.nn.Module]:
        """The nets the training loss is computed on, one loss each: the experts of a
        product of experts that trains them each on its own (PatchCNNExperts
        ``train_each``), or the net itself."""
        net = self._the_net()
        if getattr(net, "train_each", False):
            return list(net.members)
        return [net]

    def _net_outputs(
        self, patches: torch.Tensor, net: torch.nn.Module | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        logits, z = self._the_net(net).patch_outputs(normalise_rgb(patches), self.margin_px)
        return logits[:, : self.n_classes], z

    def forward(self, patches: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(logits (N, K), cost (N,) in the cost's units) of (N, 3, S, S) uint8 patches."""
        logits, z = self._net_outputs(patches)
        return logits, self._cost_units(z)

    def patch_outputs(self, patches: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        logits, cost = self(patches)
        return torch.softmax(logits, dim=1), cost

    def _cost_units(self, z: torch.Tensor) -> torch.Tensor:
        mean, std = self.hparams.cost_mean, self.hparams.cost_std
        if mean is None or std is None:
            raise RuntimeError(f"{type(self).__name__}: the cost standardisation is not set")
        return z * std + mean

    def _loss_terms(
        self, log_probs: torch.Tensor, z: torch.Tensor, cost: torch.Tensor, y: torch.Tensor
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """The weighted loss and its parts from (N, K) log-probabilities and (N,)
        standardised costs against the batch's cost (NaN: none) and class (-1: none)."""
        hp = self.hparams
        has_cost = torch.isfinite(cost)
        loss = z.sum() * 0.0
        parts: dict[str, torch.Tensor] = {}
        if bool(has_cost.any()):
            target = (cost[has_cost] - hp.cost_mean) / hp.cost_std
            parts["cost"] = F.huber_loss(z[has_cost], target.to(z.dtype), delta=hp.huber_delta)
            loss = loss + hp.cost_weight * parts["cost"]
        has_class = y >= 0
        if hp.learn_classes and bool(has_class.any()):
            lp, weight = log_probs[has_class], self.class_weight_[: self.n_classes]
            parts["class"] = F.nll_loss(lp, y[has_class], weight=weight)
            e = float(hp.get("label_smoothing") or 0.0)
            if e > 0:  # as torch's cross_entropy: the e / K part weighted like the label's
                w = weight[y[has_class]]
                uniform = -(lp * weight).sum(1) / lp.shape[1]
                parts["class"] = (1 - e) * parts["class"] + e * uniform.sum() / w.sum()
            loss = loss + hp.class_weight * parts["class"]
        return loss, parts

    def _losses(self, batch: Any) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, dict]:
        """The loss, the class logits it was computed on (M, K), their labels (M,) and the
        loss's parts. M is the batch's patches, or with cell labels (``class`` (B, h, w),
        ``data.class_labels=cells``) its patches' cells (:meth:`_cell_outputs`).

        Experts trained each on its own (:meth:`_trained_nets`): the loss and its parts
        are the sums of the experts' own, the logits their product (the sum of their
        log-probabilities)."""
        x, cost, labels = batch
        losses: list[torch.Tensor] = []
        parts: dict[str, torch.Tensor] = {}
        log_probs: list[torch.Tensor] = []
        for net in self._trained_nets():
            if labels.dim() == 3:
                logits, z, y = self._cell_outputs(x, labels, net)
            else:
                logits, z = self._net_outputs(x, net)
                y = labels
            log_p = F.log_softmax(logits, dim=1)
            loss, own = self._loss_terms(log_p, z, cost, y)
            losses.append(loss)
            for k, v in own.items():
                parts[k] = parts[k] + v if k in parts else v
            log_probs.append(log_p)
        if len(losses) == 1:
            return losses[0], logits, y, parts
        return torch.stack(losses).sum(), torch.stack(log_probs).sum(0), y, parts

    def _cell_outputs(
        self, x: torch.Tensor, cells: torch.Tensor, net: torch.nn.Module | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Each cell of the patches' own dense class map against the class under it.

        Args:
            x: (B, 3, H, W) uint8 patches with their margin.
            cells: (B, h, w) class of the ground under each cell of the net's map of ``x``
                (cell u centred on pixel 8 u; -1: unknown).
            net: the net (an expert of the task's net); None: the task's net.

        Returns:
            logits (B * h' * w', K) of the cells centred inside the patch itself (its
            margin's left out, :func:`margin_cells`), their classes (B * h' * w',) and the
            patches' costs (B,), the mean of the same cells' cost map.
        """
        logits, cost = self._the_net(net)(normalise_rgb(x))
        if tuple(logits.shape[-2:]) != tuple(cells.shape[-2:]):
            raise ValueError(
                f"cell labels {tuple(cells.shape[-2:])} do not match the net's map "
                f"{tuple(logits.shape[-2:])} of {tuple(x.shape[-2:])} px patches"
            )
        rows, cols = (margin_cells(n, self.margin_px) for n in x.shape[-2:])
        logits = logits[:, : self.n_classes, rows, cols]
        k = logits.shape[1]
        flat = logits.permute(0, 2, 3, 1).reshape(-1, k)
        return flat, cost[..., rows, cols].mean(dim=(1, 2, 3)), cells[:, rows, cols].reshape(-1)

    def _eval_loss(self, batch: Any, probs: torch.Tensor, cost: torch.Tensor) -> torch.Tensor:
        # from the outputs the evaluation step already has (no second pass of the net)
        z = (cost - self.hparams.cost_mean) / self.hparams.cost_std
        return self._loss_terms(torch.log(probs.clamp_min(1e-12)), z, batch[1], batch[2])[0]

    def training_step(self, batch: Any, batch_idx: int) -> torch.Tensor:
        loss, logits, y, parts = self._losses(batch)
        n = len(batch[2])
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

    def build_predictor(self, meta_json: str = "{}") -> TerrainImagePredictor:
        """Eager dense predictor (the module that is scripted and exported), CPU, eval mode."""
        if self.net is None:
            raise RuntimeError(f"{type(self).__name__}: export before the layout is known")
        net = self._make_net()
        net.load_state_dict({k: v.cpu() for k, v in self.net.state_dict().items()})
        hp = self.hparams
        classes = list(self.class_names)
        if len(classes) < 2:  # the net has two class outputs at least
            classes = classes + [f"unused_{i}" for i in range(2 - len(classes))]
        return TerrainImagePredictor(
            net.eval(),
            classes,
            float(hp.cost_mean),
            float(hp.cost_std),
            str(hp.cost_unit),
            dict(hp.speed_normalisation) if hp.speed_normalisation else None,
            int(hp.patch_px),
            float(hp.patch_m),
            meta_json=meta_json,
        ).eval()


#: feature name -> function of (N, 3, S, S) uint8 patches -> (N, D) (the baselines' inputs)
PATCH_FEATURES = {
    "sarvadevabhatla": lambda p: sarvadevabhatla_visual_features(p).double(),
    "sfta": lambda p: sfta_features(p).double(),
    "sfta_fractal": lambda p: sfta_features(p, fractal_only=True).double(),
}
#: what each baseline learns from a patch
BASELINE_TARGETS = {"AdaBoost": "class", "GaussianProcess": "cost"}


class TerrainImageBaselineTask(_TerrainImageBase):
    """A :mod:`trav_nets.baselines` learner fitted once on patch features (module docstring).

    Args:
        baseline: ``"AdaBoost"`` (terrain classes; needs ``data.target=class``) or
            ``"GaussianProcess"`` (the vibration cost).
        baseline_kwargs: the learner's arguments.
        features: name in :data:`PATCH_FEATURES` (Sarvadevabhatla's colour/texture vector; SFTA).
        tnud: one learner per TNUD uniformity class of the patch (TNUD), falling back to
            the learner of all patches for a class with fewer than ``min_per_class``.
        tnud_threshold: TNUD's contrast-distance threshold (0.5).
        min_per_class: training patches a TNUD class needs for a learner of its own.
        max_train: at most this many training patches (a seeded random subset); None: all.
        seed: seed of that subset.
        classes, patch_px, patch_m, margin_px, cost, cost_unit, speed_normalisation,
            learn_classes: the layout; None: taken from the data module.
    """

    fitted_by_trainer: ClassVar[bool] = False
    #: not exported: the features do not run as a dense frame predictor (module docstring)
    exportable: ClassVar[bool] = False

    def __init__(
        self,
        baseline: str = "GaussianProcess",
        baseline_kwargs: dict[str, Any] | None = None,
        features: str = "sfta",
        tnud: bool = False,
        tnud_threshold: float = 0.5,
        min_per_class: int = 20,
        max_train: int | None = None,
        seed: int = 0,
        classes: Sequence[str] | None = None,
        patch_px: int | None = None,
        patch_m: float | None = None,
        margin_px: int | None = None,
        cost: str | None = None,
        cost_unit: str | None = None,
        speed_normalisation: dict[str, Any] | None = None,
        learn_classes: bool | None = None,
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        if baseline not in BASELINE_TARGETS:
            raise ValueError(
                f"model.baseline={baseline!r}: expected one of {sorted(BASELINE_TARGETS)}"
            )
        if features not in PATCH_FEATURES:
            raise ValueError(
                f"model.features={features!r}: expected one of {sorted(PATCH_FEATURES)}"
            )
        self.learners: dict[str, baselines.BaselineModel] = {}
        # the training features' standardisation (with the learners in the extra state)
        self.feature_mean = torch.zeros(0, dtype=torch.float64)
        self.feature_std = torch.zeros(0, dtype=torch.float64)
        self._init_state()
        if self.has_layout():
            self._build()

    def _build_model(self) -> None:
        pass

    @property
    def target(self) -> str:
        return BASELINE_TARGETS[self.hparams.baseline]

    @property
    def model_name(self) -> str:
        hp = self.hparams
        tnud = " per TNUD class" if hp.tnud else ""
        return f"{hp.baseline} ({hp.features}{tnud})"

    def features(self, patches: torch.Tensor) -> torch.Tensor:
        """(N, D) float64 standardised features of (N, 3, S + 2 m, S' + 2 m) uint8 patches
        with their margin of m = ``margin_px`` pixels: the features describe the patch alone
        (the papers' patches have no margin)."""
        f = PATCH_FEATURES[self.hparams.features](self._patch_alone(patches).cpu())
        if self.feature_mean.numel():
            f = (f - self.feature_mean) / self.feature_std
        return f

    def _patch_alone(self, images: torch.Tensor) -> torch.Tensor:
        return crop_margin(images, self.margin_px)

    def _groups(self, patches: torch.Tensor) -> list[str]:
        if not self.hparams.tnud:
            return ["all"] * patches.shape[0]
        alone = self._patch_alone(patches).cpu()
        uniform = tnud_is_uniform(alone, float(self.hparams.tnud_threshold))
        return ["uniform" if bool(u) else "non_uniform" for u in uniform]

    def _training_set(self, batches: Any) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(patches, cost float64, class) of the training batches that carry the learner's
        target, at most ``max_train`` of them (a seeded random subset)."""
        xs, cs, ys = [], [], []
        for x, c, y in batches:
            xs.append(x.cpu())
            cs.append(c.cpu())
            ys.append(y.cpu())
        if not xs:
            raise ValueError(f"{self.model_name}: the training split holds no patches")
        x, c, y = torch.cat(xs), torch.cat(cs).double(), torch.cat(ys)
        if self.target == "class" and not self.hparams.learn_classes:
            raise ValueError(
                f"{self.model_name} learns terrain classes: train it with data.target=class"
            )
        idx = torch.nonzero(torch.isfinite(c) if self.target == "cost" else y >= 0).flatten()
        limit = self.hparams.max_train
        if limit is not None and idx.numel() > int(limit):
            g = torch.Generator().manual_seed(int(self.hparams.seed))
            idx = idx[torch.randperm(idx.numel(), generator=g)[: int(limit)]]
        if idx.numel() < 2:
            raise ValueError(f"{self.model_name}: fewer than 2 training patches with a target")
        return x[idx], c[idx], y[idx]

    def fit_baseline(self, batches: Any, datamodule: Any = None) -> dict[str, float]:
        """Fit on the training batches ``(patches, cost, class)``; the training metrics."""
        if datamodule is not None and hasattr(datamodule, "layout"):
            self.adopt_layout(datamodule)
        elif not self.has_layout():
            raise RuntimeError(f"{type(self).__name__}: fit_baseline needs a patch data module")
        x, c, y = self._training_set(batches)
        if y.dim() != 1:
            raise ValueError(
                f"{self.model_name}: learns one class per patch, but the training "
                f"batches carry a class per cell {tuple(y.shape[1:])} "
                "(data.class_labels=cells); use data.class_labels=patch"
            )
        raw = PATCH_FEATURES[self.hparams.features](self._patch_alone(x))
        self.feature_mean = raw.mean(0)
        self.feature_std = raw.std(0).clamp_min(1e-9)
        f = (raw - self.feature_mean) / self.feature_std
        groups = self._groups(x)
        target = c if self.target == "cost" else y
        self.learners = {"all": self._fit_one(f, target)}
        for name in ("uniform", "non_uniform") if self.hparams.tnud else ():
            m = torch.tensor([g == name for g in groups])
            if int(m.sum()) >= int(self.hparams.min_per_class):
                self.learners[name] = self._fit_one(f[m], target[m])
        probs, pred = self._predict_features(f, groups)
        out = {"train/samples": len(y)}
        if self.target == "class":
            out["train/acc"] = float((probs.argmax(1) == y).float().mean())
            return out
        out["train/rmse"] = float(torch.sqrt(torch.mean((pred.double() - c) ** 2)))
        if self.hparams.tnud:
            out["train/uniform_fraction"] = float(np.mean([g == "uniform" for g in groups]))
        return out

    def _fit_one(self, f: torch.Tensor, target: torch.Tensor) -> baselines.BaselineModel:
        learner = baselines.create(
            self.hparams.baseline, **dict(self.hparams.baseline_kwargs or {})
        )
        if self.target == "class" and int(target.unique().numel()) < 2:
            raise ValueError(f"{self.model_name}: the training patches hold one class only")
        learner.fit(f, target)
        return learner

    def _predict_features(
        self, f: torch.Tensor, groups: Sequence[str]
    ) -> tuple[torch.Tensor, torch.Tensor]:
        n, k = f.shape[0], max(self.n_classes, 1)
        probs = torch.full((n, k), 1.0 / k)
        cost = torch.full((n,), float("nan"))
        if n == 0:
            return probs, cost
        for name in dict.fromkeys(groups):
            m = torch.tensor([g == name for g in groups])
            learner = self.learners.get(name, self.learners["all"])
            if self.target == "cost":
                mean = learner.predict(f[m])
                mean = mean[0] if isinstance(mean, tuple) else mean
                cost[m] = torch.as_tensor(mean).float()
            else:
                p = torch.as_tensor(learner.predict_proba(f[m])).float()
                full = torch.zeros(int(m.sum()), k)
                present = torch.as_tensor(learner.classes_, dtype=torch.int64)
                full[:, present] = p
                probs[m] = full
        return probs, cost

    def patch_outputs(self, patches: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        if not self.learners:
            raise RuntimeError(f"{type(self).__name__}({self.model_name}): predict before fit")
        probs, cost = self._predict_features(self.features(patches), self._groups(patches))
        return probs.to(patches.device), cost.to(patches.device)

    def _eval_loss(self, batch: Any, probs: torch.Tensor, cost: torch.Tensor) -> torch.Tensor:
        _, target, y = batch
        if self.target == "cost":
            ok = torch.isfinite(target) & torch.isfinite(cost)
            return (
                torch.mean((cost[ok] - target[ok]) ** 2) if bool(ok.any()) else cost.new_zeros(())
            )
        known = y >= 0
        if not bool(known.any()):
            return probs.new_zeros(())
        return F.nll_loss(torch.log(probs[known].clamp_min(1e-7)), y[known])

    # the fitted learners travel in state_dict() (and so in every checkpoint)
    def get_extra_state(self) -> dict[str, Any] | None:
        if not self.learners:
            return None
        return {
            "learners": {name: m.state_dict() for name, m in self.learners.items()},
            "feature_mean": self.feature_mean.tolist(),
            "feature_std": self.feature_std.tolist(),
        }

    def set_extra_state(self, state: dict[str, Any] | None) -> None:
        if state:
            self.learners = {
                name: baselines.from_state_dict(s, f"{type(self).__name__}[{name}]")
                for name, s in state["learners"].items()
            }
            self.feature_mean = torch.tensor(state["feature_mean"], dtype=torch.float64)
            self.feature_std = torch.tensor(state["feature_std"], dtype=torch.float64)

    def build_predictor(self, meta_json: str = "{}") -> PatchwisePredictor:
        """The eager patch-by-patch predictor ``evaluate.py`` scores (never exported)."""
        if not self.learners:
            raise RuntimeError(f"{type(self).__name__}({self.model_name}): predict before fit")
        meta = json.loads(meta_json) if meta_json else {}
        meta.update(
            classes=list(self.class_names),
            classes_learned=bool(self.hparams.learn_classes) and self.target == "class",
            cost_unit=str(self.hparams.cost_unit),
            margin_px=self.margin_px,
        )
        return PatchwisePredictor(self, json.dumps(meta))


class PatchwisePredictor(torch.nn.Module):
    """A patch baseline in the dense predictor's calling convention, for evaluation only:
    each (3, H, W) input is one patch, its (K,) probabilities and cost broadcast over its
    pixels. ``dense`` is False: whole frames are not judged pixel by pixel."""

    dense = False

    def __init__(self, task: TerrainImageBaselineTask, meta_json: str) -> None:
        super().__init__()
        self.task = task
        self.meta_json = meta_json
        self.classes = list(task.class_names)

    def meta(self) -> str:
        return self.meta_json

    def forward(self, frames: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(probs (N, K, H, W), cost (N, 1, H, W)) of (N, 3, H, W) uint8 patches."""
        probs, cost = self.task.patch_outputs(frames)
        n, _, h, w = frames.shape
        return (
            probs[:, :, None, None].expand(n, probs.shape[1], h, w),
            cost[:, None, None, None].expand(n, 1, h, w),
        )
