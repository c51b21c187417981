"""The heightmap family's net task: a :data:`trav_nets.nets.NETS` net on oriented patches.

:class:`HeightmapTraversabilityTask` trains a heightmap net with class-balanced BCE and
left-right flip augmentation (a symmetric robot crosses a patch and its mirror image
alike); it builds the exported :class:`trav_nets.export.HeightmapPatchPredictor`.
The family's baseline task is :class:`trav_nets.tasks.baseline.BaselineTask`.
"""

from __future__ import annotations

from typing import Any, ClassVar

import torch
import torch.nn.functional as F

from trav_nets.export.heightmap import CNNScorer, HeightmapPatchPredictor
from trav_nets.features.heightmap import centre_heights
from trav_nets.nets import NETS
from trav_nets.tasks.base import GradientTrained
from trav_nets.tasks.binary import BinaryTraversabilityTask


class HeightmapTraversabilityTask(GradientTrained, BinaryTraversabilityTask):
    """A heightmap-patch net trained for binary traversability.

    Args:
        net: name in :data:`trav_nets.nets.NETS`.
        net_kwargs: arguments of the net (besides ``patch_size``).
        patch_size: S, cells per patch side.
        resolution_m: patch cell size, metres (kept for the exported predictor).
        patch_offset_m: how far ahead of the robot the training patches are centred
            (kept for the exported predictor's contract).
        lr, weight_decay: AdamW settings; the learning rate follows a cosine schedule over
            the trainer's estimated steps.
        pos_weight: BCE weight of positives: "auto" (negatives / positives of the training
            split, read from the data module), a number, or None.
        flip_augment: mirror patches left-right at random during training.
        noise_augment_m: during training, add Gaussian height noise with a standard
            deviation drawn per patch in [0, noise_augment_m] (real elevation maps are
            noisy and quantised: 8-bit maps of a 3 m range step by 1.2 cm); 0 disables.
    """

    family: ClassVar[str] = "heightmap"

    def __init__(
        self,
        net: str = "heightmap_cnn",
        net_kwargs: dict[str, Any] | None = None,
        patch_size: int = 60,
        resolution_m: float = 0.02,
        patch_offset_m: float = 0.0,
        lr: float = 2e-3,
        weight_decay: float = 1e-4,
        pos_weight: float | str | None = "auto",
        flip_augment: bool = True,
        noise_augment_m: float = 0.0,
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        nets = sorted(k for k, v in NETS.items() if v.family == self.family)
        if net not in nets:
            raise ValueError(f"model.net={net!r}: expected a heightmap net, one of {nets}")
        self.net = NETS[net](patch_size=patch_size, **dict(net_kwargs or {}))
        self.register_buffer("pos_weight_value", torch.tensor(1.0))

    def on_fit_start(self) -> None:
        pw = self.hparams.pos_weight
        if pw == "auto":
            dm = getattr(self.trainer, "datamodule", None)
            pw = getattr(dm, "pos_weight", 1.0) if dm is not None else 1.0
        self.pos_weight_value.fill_(1.0 if pw is None else float(pw))

    @property
    def model_name(self) -> str:
        return str(self.hparams.net)

    def forward(self, heights: torch.Tensor) -> torch.Tensor:
        """Logits (N,) of (N, 1, S, S) patches (centred here)."""
        return self.net(heights - centre_heights(heights))

    def predict_proba(self, heights: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(self(heights))

    def training_step(self, batch: Any, batch_idx: int) -> torch.Tensor:
        x, y = batch
        if self.hparams.flip_augment:
            flip = torch.rand(x.shape[0], device=x.device) < 0.5
            x = torch.where(flip[:, None, None, None], x.flip(2), x)
        if self.hparams.noise_augment_m > 0:
            sigma = torch.rand(x.shape[0], 1, 1, 1, device=x.device) * self.hparams.noise_augment_m
            x = x + sigma * torch.randn_like(x)
        logits = self(x)
        loss = F.binary_cross_entropy_with_logits(logits, y, pos_weight=self.pos_weight_value)
        self.train_metrics.update(torch.sigmoid(logits.detach()), y.long())
        self.log("train/loss", loss, on_step=True, on_epoch=True, prog_bar=True, batch_size=len(y))
        return loss

    def build_predictor(self, meta_json: str = "{}") -> HeightmapPatchPredictor:
        """Eager predictor (the module that is scripted and exported), on CPU, eval mode."""
        net = NETS[self.hparams.net](
            patch_size=self.hparams.patch_size, **dict(self.hparams.net_kwargs or {})
        )
        net.load_state_dict({k: v.cpu() for k, v in self.net.state_dict().items()})
        return HeightmapPatchPredictor(
            CNNScorer(net),
            self.hparams.patch_size,
            self.hparams.resolution_m,
            net.stride,
            meta_json,
            self.hparams.get("patch_offset_m", 0.0),
        ).eval()
