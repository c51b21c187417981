"""The heightmap patch predictor: the object that leaves a heightmap training run.

Contract (docs/predictors.md)::

    heights: (N, 1, S, S) float32, metres, absolute heights sampled at ``resolution_m``,
             centred on the robot, heading along increasing column index, the robot's
             left toward row 0.
    returns: (N,) float32 probability that the robot gets across (advances at least the
             training threshold along its heading).

``dense(heights (1, 1, H, W))`` evaluates every patch of a larger, already rotated map in
one pass and returns (1, 1, (H - S) // stride + 1, (W - S) // stride + 1) probabilities,
cell (u, v) being the patch whose top-left cell is (stride u, stride v); ``stride`` and
``patch_size`` are attributes of the module and fields of its meta.json.

The same module is scripted (``.ts``) and exported (``.pt2``). It checks its input and
fails with a message naming the argument and what was expected.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from trav_nets.export.input_range import range_entry, refuse_outside
from trav_nets.features.heightmap import centre_heights, heightmap_stats, heightmap_stats_dense

KIND = "heightmap_patch_traversability"

#: heights beyond this (metres, either sign) are not terrain: the predictor rejects them
#: (the deepest and highest points on Earth are within 11 km of sea level)
MAX_ABS_HEIGHT_M = 20000.0
MAX_ABS_HEIGHT_WHY = (
    "the deepest and highest points on Earth are within 11 km of sea level: beyond, the "
    "heights are not terrain in metres (finite but absurd heights gave NaN probabilities)"
)


class CNNScorer(nn.Module):
    """Probabilities from a fully convolutional net with ``dense_logits``."""

    def __init__(self, net: nn.Module) -> None:
        super().__init__()
        self.net = net

    def forward(self, heights: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(self.net.dense_logits(heights).flatten(1)[:, 0])

    @torch.jit.export
    def dense(self, heights: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(self.net.dense_logits(heights))


class LinearProbability(nn.Module):
    """(N, D) -> (N,) sigmoid(x w + b): an eager copy of a fitted linear learner."""

    def __init__(self, coef: torch.Tensor, intercept: torch.Tensor) -> None:
        super().__init__()
        self.register_buffer("coef", coef.reshape(-1).to(torch.float32).clone())
        self.register_buffer("intercept", intercept.reshape(-1)[:1].to(torch.float32).clone())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(x @ self.coef + self.intercept)


class StatsScorer(nn.Module):
    """Probabilities of a classical learner on the Manta thesis's six statistics."""

    def __init__(
        self, learner: nn.Module, patch_size: int, resolution_m: float, stride: int
    ) -> None:
        super().__init__()
        self.learner = learner
        self.patch_size = int(patch_size)
        self.resolution_m = float(resolution_m)
        self.stride = int(stride)

    def forward(self, heights: torch.Tensor) -> torch.Tensor:
        return self.learner(heightmap_stats(heights, self.resolution_m)).reshape(-1)

    @torch.jit.export
    def dense(self, heights: torch.Tensor) -> torch.Tensor:
        f = heightmap_stats_dense(heights, self.patch_size, self.resolution_m, self.stride)
        n, d, h, w = f.shape
        p = self.learner(f.permute(0, 2, 3, 1).reshape(n * h * w, d))
        return p.reshape(n, 1, h, w)


def example_patches(patch_size: int, n: int = 16, seed: int = 0) -> torch.Tensor:
    """(n, 1, S, S) smooth random terrain patches with steps, metres (for parity checks)."""
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(n, 1, patch_size, patch_size, generator=g).cumsum(-1).cumsum(-2)
    x = x / x.flatten(1).abs().amax(1)[:, None, None, None] * 0.2
    step = (torch.arange(patch_size) > patch_size // 2).float() * 0.15
    x[n // 2 :] += step
    return (x + 1.5).float()


class HeightmapPatchPredictor(nn.Module):
    """Input checks + centring + a scorer; see the module docstring for the contract.

    Besides the scripted methods, it tells the exporter what it is (:meth:`contract`,
    the family-specific fields of meta.json) and how to check it
    (:meth:`example_inputs`, :meth:`parity_inputs`): the interface every predictor in
    :data:`trav_nets.export.PREDICTORS` has.
    """

    kind = KIND
    family = "heightmap"
    input_name = "heights"
    output_name = "probability"

    def __init__(
        self,
        scorer: nn.Module,
        patch_size: int,
        resolution_m: float,
        stride: int,
        meta_json: str,
        patch_offset_m: float = 0.0,
    ) -> None:
        super().__init__()
        self.scorer = scorer
        self.patch_offset_m = float(patch_offset_m)
        self.patch_size = int(patch_size)
        self.resolution_m = float(resolution_m)
        self.stride = int(stride)
        self.meta_json = str(meta_json)
        self.max_abs_height_m = float(MAX_ABS_HEIGHT_M)
        # a deployed predictor is inference only: outputs carry no autograd graph
        self.requires_grad_(False)

    def _check(self, heights: torch.Tensor, name: str, square: bool) -> None:
        self._check_layout(heights, name)
        self._check_size(heights, name, square)
        self._check_finite(heights, name, square)

    def _check_layout(self, heights: torch.Tensor, name: str) -> None:
        if heights.dim() != 4:
            raise ValueError(
                name + ": expected a rank-4 tensor (N, 1, H, W), got rank " + str(heights.dim())
            )
        if heights.dtype != torch.float32:
            # TorchScript prints a dtype as its enum number; say how to fix it instead.
            raise ValueError(
                name
                + ": expected float32 heights in metres, got another dtype; pass heights.float()"
            )
        if heights.shape[1] != 1:
            raise ValueError(name + ": expected 1 channel, got " + str(heights.shape[1]))

    def _check_size(self, heights: torch.Tensor, name: str, square: bool) -> None:
        s = self.patch_size
        h, w = heights.shape[2], heights.shape[3]
        if square and (h != s or w != s):
            raise ValueError(
                name
                + ": expected patches of "
                + str(s)
                + "x"
                + str(s)
                + " cells at "
                + str(self.resolution_m)
                + " m, got "
                + str(h)
                + "x"
                + str(w)
            )
        if not square and (h < s or w < s):
            raise ValueError(
                name
                + ": map of "
                + str(h)
                + "x"
                + str(w)
                + " cells is smaller than one patch ("
                + str(s)
                + "x"
                + str(s)
                + ")"
            )

    def _check_finite(self, heights: torch.Tensor, name: str, square: bool) -> None:
        # NaN/inf fail the range test too: |NaN| <= limit is False
        message = (
            name
            + ": contains NaN, infinite or implausible heights (beyond +-"
            + str(int(self.max_abs_height_m))
            + " m); pass terrain heights in metres (meta.json input_range)"
        )
        first = "patch" if square else "map"
        dims = [first, "channel", "row", "column"]
        refuse_outside(heights, heights.abs() <= self.max_abs_height_m, message, dims)

    def forward(self, heights: torch.Tensor) -> torch.Tensor:
        self._check(heights, "heights", True)
        if not torch.jit.is_scripting() and torch.compiler.is_compiling():
            # torch.export drops the dtype test above (it is decided while tracing); an
            # explicit cast makes the program check the dtype at run time instead
            # ("Tensor dtype mismatch! Expected: Float, Got: double")
            heights = heights.to(torch.float32, copy=True)
        return self.scorer(heights - centre_heights(heights))

    @torch.jit.export
    def dense(self, heights: torch.Tensor) -> torch.Tensor:
        """Probabilities of every patch of a (1, 1, H, W) map (see module docstring)."""
        self._check(heights, "heights", False)
        return self.scorer.dense(heights - heights.mean())

    @torch.jit.export
    def meta(self) -> str:
        return self.meta_json

    # Plain Python below: not reachable from the scripted methods, so not compiled.
    def contract(self) -> dict[str, Any]:
        """The family-specific fields of meta.json (docs/predictors.md)."""
        s = self.patch_size
        return {
            "kind": KIND,
            "resolution_m": self.resolution_m,
            "patch_size": s,
            "dense_stride": self.stride,
            "patch_offset_m": self.patch_offset_m,
            "input_range": {
                self.input_name: range_entry(
                    -MAX_ABS_HEIGHT_M, MAX_ABS_HEIGHT_M, "m", MAX_ABS_HEIGHT_WHY
                )
            },
            "input": {
                "name": self.input_name,
                "shape": ["N", 1, s, s],
                "dtype": "float32",
                "units": "m",
                "range_m": [-MAX_ABS_HEIGHT_M, MAX_ABS_HEIGHT_M],
                "layout": "absolute heights (centred inside), patch centre patch_offset_m "
                "ahead of the robot along its heading (0: the robot at the centre), heading "
                "along increasing column index, robot's left toward row 0",
            },
            "output": {
                "shape": ["N"],
                "dtype": "float32",
                "meaning": "probability that the robot gets across the patch driving along its "
                "heading (advancement over the label window at least the label threshold)",
            },
        }

    def example_inputs(self, n: int = 16, seed: int = 0) -> torch.Tensor:
        """(n, 1, S, S) plausible patches for the exporter's parity check."""
        return example_patches(self.patch_size, n, seed)

    def parity_inputs(self, examples: torch.Tensor) -> dict[str, torch.Tensor]:
        """Inputs per scripted method that an exported copy must reproduce."""
        big = examples[:1].repeat(1, 1, 2, 2)
        return {"forward": examples, "dense": big}
