"""The heightmap family's baseline task: a :mod:`trav_nets.baselines` model on patch features.

A baseline is fitted once, on the features of the whole training split, in closed form or
by its own iterations: not by gradient steps. So :class:`BaselineTask` is not trained by
``trainer.fit``; :func:`trav_nets.run.train` calls :meth:`BaselineTask.fit_baseline` with
the training loader, then validates, checkpoints, tests and exports it like any task. The
fitted baseline is part of the module's ``state_dict`` (``get_extra_state``, the
:meth:`trav_nets.baselines.BaselineModel.state_dict` payload), so a checkpoint holds it
and ``load_from_checkpoint`` restores it.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any, ClassVar

import torch

from trav_nets import baselines
from trav_nets.eval.metrics import decide
from trav_nets.export.heightmap import HeightmapPatchPredictor, LinearProbability, StatsScorer
from trav_nets.features import FEATURES
from trav_nets.tasks.binary import BinaryTraversabilityTask


class BaselineTask(BinaryTraversabilityTask):
    """A :mod:`trav_nets.baselines` model fitted once on the training split's features.

    Args:
        baseline: class name in :mod:`trav_nets.baselines` (e.g. "LogisticRegression").
        baseline_kwargs: its constructor arguments.
        features: name in :data:`trav_nets.features.FEATURES` (torch functions of
            (N, 1, S, S) patches and the resolution).
        patch_size, resolution_m: patch geometry (features and exported predictor).
        stride: window step of the predictor's dense mode, cells.
        patch_offset_m: how far ahead of the robot the training patches are centred.
    """

    family: ClassVar[str] = "heightmap"
    fitted_by_trainer: ClassVar[bool] = False

    def __init__(
        self,
        baseline: str = "LogisticRegression",
        baseline_kwargs: dict[str, Any] | None = None,
        features: str = "heightmap_stats",
        patch_size: int = 60,
        resolution_m: float = 0.02,
        stride: int = 4,
        patch_offset_m: float = 0.0,
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        if features not in FEATURES:
            raise ValueError(f"model.features={features!r}: expected one of {sorted(FEATURES)}")
        self.baseline = baselines.create(baseline, **dict(baseline_kwargs or {}))
        self.fitted = False

    @property
    def model_name(self) -> str:
        return str(self.hparams.baseline)

    def features(self, heights: torch.Tensor) -> torch.Tensor:
        """(N, D) features of (N, 1, S, S) patches."""
        return FEATURES[self.hparams.features](heights, self.hparams.resolution_m)

    def fit_baseline(
        self, batches: Iterable[tuple[torch.Tensor, torch.Tensor]], datamodule: Any = None
    ) -> dict[str, float]:
        """Fit on every (patches, labels) batch of ``batches``; returns the training metrics.

        ``datamodule`` (the set-up data module the batches come from) is not needed here:
        the patch geometry is in the task's arguments."""
        feats, labels = [], []
        for x, y in batches:
            feats.append(self.features(x).detach().cpu())
            labels.append(y.detach().cpu())
        if not feats:
            raise ValueError(f"{self.model_name}: the training split holds no samples to fit on")
        X = torch.cat(feats).double()
        y = torch.cat(labels).long()
        self.baseline.fit(X, y)
        self.fitted = True
        p = torch.as_tensor(self.baseline.predict_proba(X))[:, 1].float()
        return {
            "train/acc": float((decide(p) == y).float().mean()),
            "train/samples": len(y),
        }

    def predict_proba(self, heights: torch.Tensor) -> torch.Tensor:
        if not self.fitted:
            raise RuntimeError(f"BaselineTask({self.model_name}): predict before fit_baseline")
        p = self.baseline.predict_proba(self.features(heights).double())
        return torch.as_tensor(p)[:, 1].to(heights.dtype).to(heights.device)

    # the fitted baseline travels in state_dict() (and so in every checkpoint)
    def get_extra_state(self) -> dict[str, Any] | None:
        return self.baseline.state_dict() if self.fitted else None

    def set_extra_state(self, state: dict[str, Any] | None) -> None:
        if state is not None:
            self.baseline = baselines.from_state_dict(state, f"BaselineTask({self.model_name})")
            self.fitted = True

    def build_predictor(self, meta_json: str = "{}") -> HeightmapPatchPredictor:
        """Eager predictor: a linear baseline as an exportable module, others as TorchScript."""
        if not self.fitted:
            raise RuntimeError(f"BaselineTask({self.model_name}): export before fit_baseline")
        coef = getattr(self.baseline, "coef_", None)
        intercept = getattr(self.baseline, "intercept_", None)
        if (
            coef is not None
            and intercept is not None
            and torch.as_tensor(coef).reshape(-1, coef.shape[-1]).shape[0] == 1
        ):
            head: torch.nn.Module = LinearProbability(
                torch.as_tensor(coef), torch.as_tensor(intercept)
            )
        else:  # any other baseline: its own scripted module (TorchScript export only)
            head = self.baseline.to_torchscript()
        scorer = StatsScorer(
            head, self.hparams.patch_size, self.hparams.resolution_m, self.hparams.stride
        )
        return HeightmapPatchPredictor(
            scorer,
            self.hparams.patch_size,
            self.hparams.resolution_m,
            self.hparams.stride,
            meta_json,
            self.hparams.get("patch_offset_m", 0.0),
        ).eval()
