"""Heightmap-patch traversability CNN (the Manta thesis's successor, Chavez-Garcia et al. 2018).

The net looks at an oriented heightmap patch (heading along +columns, robot's left toward
row 0) and returns one logit: positive when the robot is expected to get across.

Two properties make it cheap to turn into maps:

* **Fully convolutional.** Every layer is a valid (unpadded) convolution or pooling, and the
  classifier head is a convolution whose kernel covers what remains of the patch, so the
  same weights applied to a whole (rotated) heightmap give a dense map of logits in one
  pass: output cell ``(u, v)`` is exactly the logit of the patch whose top-left corner is
  input cell ``(stride * u, stride * v)``.
* **Invariant to a constant height offset.** The first convolution's kernels are
  constrained to sum to zero, so the net only ever sees height *differences*; centring a
  patch on the robot's height (what the predictor contract promises) and not centring it
  give the same answer, which is what lets a whole map be evaluated without per-patch
  centring.
"""

from __future__ import annotations

from typing import ClassVar

import torch
import torch.nn.functional as F
from torch import nn


class ZeroSumConv2d(nn.Conv2d):
    """Convolution whose kernels (per output channel) sum to zero: blind to height offsets."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        w = self.weight - self.weight.mean(dim=(1, 2, 3), keepdim=True)
        return F.conv2d(x, w, self.bias, self.stride, self.padding, self.dilation, self.groups)


class HeightmapCNN(nn.Module):
    """Small fully convolutional binary classifier on (N, 1, S, S) height patches.

    Args:
        patch_size: S, cells per side of the input patch.
        channels: channels of the three feature stages.
        hidden: channels of the head's hidden layer.
        dropout: dropout before the last 1x1 convolution (training only).
        height_scale_m: heights are divided by this before the first layer, so that
            typical obstacles (about 0.1 m) give activations of order one.
    """

    family: ClassVar[str] = "heightmap"

    def __init__(
        self,
        patch_size: int = 60,
        channels: tuple[int, int, int] = (16, 32, 32),
        hidden: int = 64,
        dropout: float = 0.2,
        height_scale_m: float = 0.1,
    ) -> None:
        super().__init__()
        c1, c2, c3 = (int(c) for c in channels)
        self.patch_size = int(patch_size)
        self.height_scale_m = float(height_scale_m)
        self.features = nn.Sequential(
            ZeroSumConv2d(1, c1, kernel_size=5),
            nn.ReLU(inplace=True),
            nn.MaxPool2d(2),
            nn.Conv2d(c1, c2, kernel_size=3),
            nn.BatchNorm2d(c2),
            nn.ReLU(inplace=True),
            nn.MaxPool2d(2),
            nn.Conv2d(c2, c3, kernel_size=3),
            nn.BatchNorm2d(c3),
            nn.ReLU(inplace=True),
        )
        self.stride = 4
        side = self._feature_side(self.patch_size)
        if side < 1:
            raise ValueError(f"patch_size={patch_size} is too small for HeightmapCNN (min 22)")
        self.head = nn.Sequential(
            nn.Conv2d(c3, hidden, kernel_size=side),
            nn.ReLU(inplace=True),
            nn.Dropout(dropout),
            nn.Conv2d(hidden, 1, kernel_size=1),
        )

    @staticmethod
    def _feature_side(s: int) -> int:
        s = (s - 4) // 2
        s = (s - 2) // 2
        return s - 2

    def dense_logits(self, heights: torch.Tensor) -> torch.Tensor:
        """Logits for every patch of a larger map.

        Args:
            heights: (N, 1, H, W) float32, metres, H and W >= patch_size.

        Returns:
            (N, 1, (H - S) // 4 + 1, (W - S) // 4 + 1) logits; cell (u, v) is the patch
            whose top-left input cell is (4 u, 4 v).
        """
        return self.head(self.features(heights / self.height_scale_m))

    def forward(self, heights: torch.Tensor) -> torch.Tensor:
        """Logits (N,) for patches heights: (N, 1, S, S) float32 metres."""
        return self.dense_logits(heights).flatten(1)[:, 0]
