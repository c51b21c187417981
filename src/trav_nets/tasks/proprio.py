"""The proprio family's tasks: terrain classes from proprioceptive windows (N, C, T).

- :class:`ProprioClassificationTask`: a :data:`trav_nets.nets.NETS` net of the family (the
  spectrogram CNN) trained with cross-entropy weighted by the training split's class counts.
- :class:`ProprioBaselineTask`: Sarvadevabhatla's one-vs-all AdaBoost (eq. 6-8) on its Fourier
  features of the accelerometer axes, fitted once like the heightmap family's
  :class:`trav_nets.tasks.BaselineTask`.

Both learn their *layout* from the data module before fitting: the class names (output
order), the channels with their units, the sample rate and the window length
(:data:`LAYOUT_KEYS`). The layout is part of the task's hyper-parameters, so checkpoints
restore it and the exported predictor states it in meta.json. A data module whose layout
differs from a fitted task's is refused with both named; a test-only data set
(``data.test_all_recordings``) holding a subset of the task's classes is re-labelled onto
the task's classes.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any, ClassVar

import torch
import torch.nn.functional as F

from trav_nets import baselines
from trav_nets.export.proprio import (
    BoostScorer,
    FourierFeatures,
    NetScorer,
    ProprioWindowPredictor,
)
from trav_nets.features.vibration import SARVADEVABHATLA_COEFFICIENTS_PER_AXIS
from trav_nets.nets import NETS
from trav_nets.tasks.base import GradientTrained
from trav_nets.tasks.classification import TerrainClassificationTask

#: what a proprio task learns from its data module (hyper-parameters of the task)
LAYOUT_KEYS = ("classes", "channels", "units", "rate_hz", "window_samples")


class _ProprioLayout(TerrainClassificationTask):
    """Layout bookkeeping shared by the family's tasks (module docstring)."""

    family: ClassVar[str] = "proprio"

    def has_layout(self) -> bool:
        return all(self.hparams.get(k) is not None for k in LAYOUT_KEYS)

    @property
    def layout(self) -> dict[str, Any]:
        return {k: self.hparams.get(k) for k in LAYOUT_KEYS}

    def _build(self) -> None:
        raise NotImplementedError

    def adopt_layout(self, datamodule: Any) -> bool:
        """Take the data module's layout (True), or check it against the task's (False).

        Raises:
            ValueError naming both layouts when they differ (channels, units, rate, window
            length, or classes the task does not know).
        """
        data = datamodule.layout()
        where = f"data.recordings_dir={getattr(datamodule, 'recordings_dir', '?')}"
        if not self.has_layout():
            self.hparams.update({k: data[k] for k in LAYOUT_KEYS})
            self._build()
            return True
        mine = self.layout
        same = {
            "channels": list(data["channels"]) == list(mine["channels"]),
            "units": list(data["units"]) == list(mine["units"]),
            "window_samples": int(data["window_samples"]) == int(mine["window_samples"]),
        }
        for key, ok in same.items():
            if not ok:
                raise ValueError(
                    f"{type(self).__name__}: trained on {key}={mine[key]}, but {where} gives "
                    f"{key}={data[key]}"
                )
        if not math.isclose(float(data["rate_hz"]), float(mine["rate_hz"]), rel_tol=1e-9):
            raise ValueError(
                f"{type(self).__name__}: trained at rate_hz={mine['rate_hz']}, but {where} gives "
                f"rate_hz={data['rate_hz']} (set data.rate_hz to resample)"
            )
        if list(data["classes"]) != list(mine["classes"]):
            unknown = sorted(set(data["classes"]) - set(mine["classes"]))
            if unknown:
                raise ValueError(
                    f"{type(self).__name__}: trained for classes {list(mine['classes'])}; {where} "
                    f"holds classes {unknown} it does not know"
                )
            datamodule.align_classes(mine["classes"])
        return False

    def setup(self, stage: str) -> None:
        dm = self._datamodule()
        if dm is not None and hasattr(dm, "layout"):
            self.adopt_layout(dm)
        elif not self.has_layout():
            raise RuntimeError(
                f"{type(self).__name__}: no layout (classes, channels, units, rate_hz, "
                "window_samples): train it with a proprio data module or pass them"
            )


class ProprioClassificationTask(GradientTrained, _ProprioLayout):
    """A proprio net trained for K terrain classes.

    Args:
        net: name in :data:`trav_nets.nets.NETS` (a net of the proprio family).
        net_kwargs: arguments of the net besides ``n_channels``, ``n_classes``,
            ``window_samples``.
        classes, channels, units, rate_hz, window_samples: the layout (module docstring);
            None: taken from the data module.
        class_weights: cross-entropy weights: "auto" (N / (K n_k) from the training split's
            counts n_k, read from the data module) or None (uniform).
        lr, weight_decay: AdamW; the learning rate warms up, then follows a cosine.
        label_smoothing: of the cross-entropy.
        gain_augment: during training, each window is scaled by exp(g), g ~ N(0,
            gain_augment^2) (robustness to speed and load); 0 disables.
    """

    def __init__(
        self,
        net: str = "proprio_cnn",
        net_kwargs: dict[str, Any] | None = None,
        classes: Sequence[str] | None = None,
        channels: Sequence[str] | None = None,
        units: Sequence[str] | None = None,
        rate_hz: float | None = None,
        window_samples: int | None = None,
        class_weights: str | None = "auto",
        lr: float = 3e-3,
        weight_decay: float = 1e-4,
        label_smoothing: float = 0.0,
        gain_augment: float = 0.0,
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        nets = sorted(k for k, v in NETS.items() if v.family == self.family)
        if net not in nets:
            raise ValueError(f"model.net={net!r}: expected a proprio net, one of {nets}")
        if class_weights not in ("auto", None):
            raise ValueError(f"model.class_weights={class_weights!r}: expected 'auto' or null")
        self.net: torch.nn.Module | None = None
        self.register_buffer("normalisation_fitted", torch.tensor(False))
        if self.has_layout():
            self._build()

    def _make_net(self) -> torch.nn.Module:
        hp = self.hparams
        return NETS[hp.net](
            n_channels=len(hp.channels),
            n_classes=len(hp.classes),
            window_samples=int(hp.window_samples),
            **dict(hp.net_kwargs or {}),
        )

    def _build(self) -> None:
        self.adopt_classes(self.hparams.classes)
        self.net = self._make_net()
        self.register_buffer("class_weight", torch.ones(self.n_classes))

    def setup(self, stage: str) -> None:
        super().setup(stage)
        dm = self.trainer.datamodule
        if stage != "fit" or dm is None or not hasattr(dm, "layout"):
            return
        if not bool(self.normalisation_fitted):
            self.net.fit_normalisation(dm.train_windows())
            self.normalisation_fitted.fill_(True)
            if self.hparams.class_weights == "auto":
                counts = torch.as_tensor(dm.class_counts("train"), dtype=torch.float32)
                w = counts.sum() / (len(counts) * counts.clamp_min(1))
                self.class_weight.copy_(w)

    @property
    def model_name(self) -> str:
        return str(self.hparams.net)

    def forward(self, windows: torch.Tensor) -> torch.Tensor:
        """Logits (N, K) of windows (N, C, T)."""
        if self.net is None:
            raise RuntimeError(f"{type(self).__name__}: no layout yet (call setup or pass it)")
        return self.net(windows)

    def predict_proba(self, windows: torch.Tensor) -> torch.Tensor:
        return torch.softmax(self(windows), dim=1)

    def training_step(self, batch: Any, batch_idx: int) -> torch.Tensor:
        x, y = batch
        if self.hparams.gain_augment > 0:
            g = torch.randn(x.shape[0], 1, 1, device=x.device) * self.hparams.gain_augment
            x = x * torch.exp(g)
        logits = self(x)
        loss = F.cross_entropy(
            logits, y, weight=self.class_weight, label_smoothing=self.hparams.label_smoothing
        )
        self.train_metrics.update(logits.detach(), y)
        self.log("train/loss", loss, on_step=True, on_epoch=True, prog_bar=True, batch_size=len(y))
        return loss

    def build_predictor(self, meta_json: str = "{}") -> ProprioWindowPredictor:
        """Eager predictor (the module that is scripted and exported), on CPU, eval mode."""
        if self.net is None:
            raise RuntimeError(f"{type(self).__name__}: export before the layout is known")
        net = self._make_net()
        net.load_state_dict({k: v.cpu() for k, v in self.net.state_dict().items()})
        hp = self.hparams
        return ProprioWindowPredictor(
            NetScorer(net.eval()),
            hp.classes,
            hp.channels,
            hp.units,
            float(hp.rate_hz),
            int(hp.window_samples),
            meta_json,
        ).eval()


class ProprioBaselineTask(_ProprioLayout):
    """Sarvadevabhatla's accelerometric classifier: one-vs-all AdaBoost on Fourier features.

    Args:
        baseline: "AdaBoost" (:class:`trav_nets.baselines.AdaBoost`).
        baseline_kwargs: its arguments (``n_rounds``, ``scheme``: "one_vs_all" is eq. 6-8,
            ``softmax_k``: k of eq. 8).
        feature_channels: the channels whose Fourier features are used (Sarvadevabhatla: the three
            accelerometer axes).
        n_coefficients: Fourier bins per channel (Sarvadevabhatla: 89, 267 features over 3 axes).
        classes, channels, units, rate_hz, window_samples: the layout; None: taken from the
            data module.
    """

    fitted_by_trainer: ClassVar[bool] = False

    def __init__(
        self,
        baseline: str = "AdaBoost",
        baseline_kwargs: dict[str, Any] | None = None,
        feature_channels: Sequence[str] = ("imu.ax", "imu.ay", "imu.az"),
        n_coefficients: int = SARVADEVABHATLA_COEFFICIENTS_PER_AXIS,
        classes: Sequence[str] | None = None,
        channels: Sequence[str] | None = None,
        units: Sequence[str] | None = None,
        rate_hz: float | None = None,
        window_samples: int | None = None,
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        if baseline != "AdaBoost":
            raise ValueError(
                f"model.baseline={baseline!r}: the proprio family's baseline is 'AdaBoost' "
                "(Sarvadevabhatla's one-vs-all scheme)"
            )
        if isinstance(feature_channels, str) or not feature_channels:
            raise ValueError(
                f"model.feature_channels={feature_channels!r}: expected a list of channel names"
            )
        self.baseline = baselines.create(baseline, **dict(baseline_kwargs or {}))
        self.fitted = False
        self.features: FourierFeatures | None = None
        self.scorer: BoostScorer | None = None
        if self.has_layout():
            self._build()

    def _build(self) -> None:
        hp = self.hparams
        self.adopt_classes(hp.classes)
        missing = [c for c in hp.feature_channels if c not in hp.channels]
        if missing:
            raise ValueError(
                f"model.feature_channels: {missing} not among the data's channels "
                f"{list(hp.channels)}"
            )
        index = [list(hp.channels).index(c) for c in hp.feature_channels]
        self.features = FourierFeatures(index, int(hp.window_samples), int(hp.n_coefficients))

    @property
    def model_name(self) -> str:
        return f"{self.hparams.baseline} (Fourier features)"

    def fit_baseline(
        self, batches: Iterable[tuple[torch.Tensor, torch.Tensor]], datamodule: Any = None
    ) -> dict[str, float]:
        """Fit on every (windows, labels) batch; returns the training metrics."""
        if datamodule is not None and hasattr(datamodule, "layout"):
            self.adopt_layout(datamodule)
        elif not self.has_layout():
            raise RuntimeError(f"{type(self).__name__}: fit_baseline needs a proprio data module")
        feats, labels = [], []
        device = self.features.cos.device
        for x, y in batches:
            feats.append(self.features(x.to(device)).detach().cpu())
            labels.append(y.detach().cpu())
        if not feats:
            raise ValueError(f"{self.model_name}: the training split holds no windows to fit on")
        X, y = torch.cat(feats), torch.cat(labels).long()
        if int(y.unique().numel()) < 2:
            raise ValueError(
                f"{self.model_name}: the training windows hold one class only "
                f"({self.class_names[int(y[0])]!r}); AdaBoost needs two or more"
            )
        self.baseline.fit(X, y)
        self.fitted = True
        self._build_scorer()
        p = self.predict_proba_features(X)
        return {"train/acc": float((p.argmax(1) == y).float().mean()), "train/samples": len(y)}

    def _build_scorer(self) -> None:
        learner = self.baseline
        present = torch.as_tensor(learner.classes_, dtype=torch.int64)
        k = self.n_classes
        scale = learner.softmax_k if learner.scheme == "one_vs_all" else 1.0 / max(k - 1, 1)
        self.scorer = BoostScorer(
            self.features, _AllClasses(learner.to_module(), present, k), scale
        )

    def predict_proba_features(self, features: torch.Tensor) -> torch.Tensor:
        z = self.scorer.decision(features)
        return torch.softmax(z * self.scorer.logit_scale, dim=1).float()

    def predict_proba(self, windows: torch.Tensor) -> torch.Tensor:
        if not self.fitted:
            raise RuntimeError(f"{type(self).__name__}({self.model_name}): predict before fit")
        # the stump table stays where the task is (a trainer may have moved it)
        return self.scorer(windows.to(self.features.cos.device)).to(windows.device)

    # the fitted baseline travels in state_dict() (and so in every checkpoint)
    def get_extra_state(self) -> dict[str, Any] | None:
        return self.baseline.state_dict() if self.fitted else None

    def set_extra_state(self, state: dict[str, Any] | None) -> None:
        if state is not None:
            self.baseline = baselines.from_state_dict(state, f"{type(self).__name__}")
            self.fitted = True
            self._build_scorer()

    def build_predictor(self, meta_json: str = "{}") -> ProprioWindowPredictor:
        """Eager predictor (the module that is scripted and exported), on CPU, eval mode."""
        if not self.fitted:
            raise RuntimeError(f"{type(self).__name__}({self.model_name}): export before fit")
        hp = self.hparams
        return ProprioWindowPredictor(
            self.scorer,
            hp.classes,
            hp.channels,
            hp.units,
            float(hp.rate_hz),
            int(hp.window_samples),
            meta_json,
        ).eval()


class _AllClasses(torch.nn.Module):
    """A learner's (N, K') decision values spread onto all K classes: the columns of classes
    it never saw in training read -1 (Sarvadevabhatla's confidence for "not this class")."""

    def __init__(self, decision: torch.nn.Module, present: torch.Tensor, n_classes: int) -> None:
        super().__init__()
        self.decision = decision
        self.register_buffer("present", present)
        self.n_classes = int(n_classes)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        z = self.decision(features)
        out = torch.full((z.shape[0], self.n_classes), -1.0, dtype=z.dtype, device=z.device)
        return out.index_copy(1, self.present, z)
