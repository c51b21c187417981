"""The dense terrain-image predictor: class probabilities and vibration cost per pixel.

Contract (docs/predictors.md, ``kind: "terrain_image"``)::

    frames:  (N, 3, H, W) uint8 RGB camera frames (or rectified top-down images),
             channel-first, any H, W >= patch_size_px. Pixels above the horizon may hold any value
             (their outputs mean nothing).
    returns: (probs, cost)
             probs: (N, K, H, W) float32 class probabilities, summing to 1 over K at every
                    pixel, classes in the order of meta.json ``classes``.
             cost:  (N, 1, H, W) float32 predicted vibration cost per pixel, in meta.json
                    ``cost_unit`` (the training targets' units, de-normalised with the
                    training mean and standard deviation).

The net (:class:`trav_nets.nets.PatchCNN`) was trained on rectified top-down ground
patches of ``patch_size_px`` pixels covering ``patch_size_m`` metres (meta.json); applied
to a raw perspective frame it sees the ground at other scales, which the training-time
zoom augmentation only partly covers. Inside: uint8 -> float in [0, 1], the net's
per-channel normalisation (``input_mean``, ``input_std``), the fully convolutional net
(batch norm folded into the convolutions) giving maps at stride 8, then bilinear
upsampling of the logits to the input resolution, aligned so that map cell ``(u, v)``
lands on its centre pixel ``(8 u, 8 v)`` (edge-replicated beyond the last cell), and a
softmax over classes (upsampling the logits and then taking the softmax keeps every
pixel's probabilities summing to 1).

Distance-matched frames (``frame_scales``, :mod:`trav_nets.export.frame_scales`): built
with a camera's plan, the predictor reads each band of rows of a frame enlarged by its
band's factor (the band with its context rows, bilinear, after normalisation), runs the net
on it and samples the maps at the band's own pixels, so that far ground reaches the net at
about the scale it was trained at; the output contract is unchanged, but frames must then
have exactly the calibrated size (meta.json ``frame_scales.frame_size``). Its ``unscaled``
method (eager and ``.ts``) is the plain x1 reading of any size, for patches and rectified
images.

The same module is scripted (``.ts``) and exported (``.pt2``, with dynamic batch, height
and width, height and width >= patch_size_px; only the batch is dynamic when distance-matched). It
checks its input and fails with a message naming ``frames`` and what was expected: rank
other than 4, channels other than 3, dtype other than uint8, height or width below ``patch_size_px`` (one training patch; or,
distance-matched, another size than the calibrated one).
"""

from __future__ import annotations

import copy
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any, List, Tuple  # noqa: UP035 (TorchScript's attribute types)

import torch
import torch.nn.functional as F
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval

from trav_nets.export.frame_scales import DEFAULT_FACTORS, FrameScales, frame_plan, read_camera
from trav_nets.export.input_range import range_entry
from trav_nets.nets.patch_cnn import RGB_MEAN, RGB_STD, STRIDE, check_rgb_normalisation

KIND = "terrain_image"

#: the ``input_range`` of frames: what a uint8 can hold, which the dtype check ensures
RGB_RANGE_WHY = (
    "8-bit RGB: a uint8 frame holds only 0-255, so the uint8 dtype check is the range check; "
    "float frames, in [0, 1] or in [0, 255], are refused"
)


def fold_batch_norm(net: nn.Module) -> nn.Module:
    """An eval-mode copy of ``net`` with every ``Conv2d`` followed by a ``BatchNorm2d`` (inside
    an ``nn.Sequential``) replaced by one convolution with the norm's affine map folded in;
    the same outputs up to float rounding."""
    net = copy.deepcopy(net).eval()
    for module in net.modules():
        if not isinstance(module, nn.Sequential):
            continue
        children = list(module.named_children())
        for (a, conv), (b, norm) in zip(children, children[1:]):
            if isinstance(conv, nn.Conv2d) and isinstance(norm, nn.BatchNorm2d):
                setattr(module, a, fuse_conv_bn_eval(conv, norm))
                setattr(module, b, nn.Identity())
    return net


def example_frames(n: int = 4, height: int = 96, width: int = 128, seed: int = 0) -> torch.Tensor:
    """(n, 3, H, W) uint8 synthetic frames (for parity checks): a sky band over ground made
    of a few terrain regions of different colours and textures, with sensor noise."""
    g = torch.Generator().manual_seed(seed)
    y = torch.arange(height, dtype=torch.float32)[:, None] / height
    x = torch.arange(width, dtype=torch.float32)[None, :] / width
    frames = torch.empty(n, 3, height, width)
    for i in range(n):
        colours = 40 + 180 * torch.rand(3, 3, generator=g)  # three regions, RGB
        split = 0.3 + 0.4 * torch.rand(2, generator=g)
        region = (x > split[0]).long() + ((y > split[1]) & (x > split[0])).long()
        texture = 25 * torch.rand(height, width, generator=g) ** 2
        ground = colours[:, region] + texture
        sky = torch.tensor([150.0, 190.0, 235.0])[:, None, None] * (1 - 0.3 * y)
        horizon = 0.15 + 0.2 * float(torch.rand(1, generator=g))
        frames[i] = torch.where(y < horizon, sky, ground)
    frames += 6 * torch.randn(frames.shape, generator=g)
    return frames.round().clamp(0, 255).to(torch.uint8)


class TerrainImagePredictor(nn.Module):
    """Input checks + normalisation + the net + upsampling; the contract is the module
    docstring.

    Args:
        net: a :class:`trav_nets.nets.PatchCNN` (or any net with ``num_classes`` whose
            forward gives ``(logits (N, K, h, w), cost (N, 1, h, w))`` at stride 8 with
            cell ``(u, v)`` centred on pixel ``(8 u, 8 v)``); copied, in eval mode, batch
            norm folded.
        classes: K class names, in output order.
        cost_mean, cost_std: the training targets' mean and standard deviation (cost_unit);
            the cost head's output ``c`` becomes ``cost_mean + cost_std * c``.
        cost_unit: unit of the vibration cost (e.g. "m/s^2").
        speed_normalisation: how the cost was normalised by driving speed (a JSON-able
            dict stored in meta.json), or None.
        patch_size_px, patch_size_m: side of the training patches, pixels and metres.
        input_mean, input_std: per-channel RGB normalisation the net was trained with.
        meta_json: the meta.json text stored in the artifact.
        frame_scales: a distance-matched plan for one camera's frames (module docstring),
            or None: every frame is read once as it is.
    """

    kind = KIND
    family = "terrain_image"
    input_name = "frames"
    output_name = "probs"
    output_names = ("probs", "cost")
    input_dtype = torch.uint8
    #: (row_start, row_end, crop_start, crop_end, factor) per band; empty: not distance-matched
    bands: list[tuple[int, int, int, int, float]]

    def __init__(
        self,
        net: nn.Module,
        classes: Sequence[str],
        cost_mean: float,
        cost_std: float,
        cost_unit: str,
        speed_normalisation: dict[str, Any] | None,
        patch_size_px: int,
        patch_size_m: float,
        input_mean: Sequence[float] = RGB_MEAN,
        input_std: Sequence[float] = RGB_STD,
        meta_json: str = "{}",
        frame_scales: FrameScales | None = None,
    ) -> None:
        super().__init__()
        self.classes = [str(c) for c in classes]
        k = int(getattr(net, "num_classes", len(self.classes)))
        if len(self.classes) != k:
            raise ValueError(
                f"TerrainImagePredictor: classes names {len(self.classes)} classes "
                f"{self.classes} but the net has {k} outputs"
            )
        if not float(cost_std) > 0:
            raise ValueError(f"TerrainImagePredictor: cost_std must be > 0, got {cost_std}")
        check_rgb_normalisation(input_mean, input_std, "TerrainImagePredictor")
        if speed_normalisation is not None and not isinstance(speed_normalisation, dict):
            raise ValueError(
                "TerrainImagePredictor: speed_normalisation must be a dict or None, got "
                f"{type(speed_normalisation).__name__}"
            )
        json.dumps(speed_normalisation)  # fails now, not at export, if not JSON-able
        self.net = fold_batch_norm(net)
        self.num_classes = k
        self.cost_mean = float(cost_mean)
        self.cost_std = float(cost_std)
        self.cost_unit = str(cost_unit)
        self.speed_normalisation = (
            None if speed_normalisation is None else dict(speed_normalisation)
        )
        self.patch_size_px = int(patch_size_px)
        self.patch_size_m = float(patch_size_m)
        self.stride = int(getattr(net, "stride", STRIDE))
        # a frame must hold one training patch: the geometry is the data's (meta.json)
        self.min_side_px = self.patch_size_px
        self.input_mean = [float(v) for v in input_mean]
        self.input_std = [float(v) for v in input_std]
        # x / 255 then (x - mean) / std, as one multiply-add: x * scale + shift
        std = torch.tensor(self.input_std, dtype=torch.float32)
        mean = torch.tensor(self.input_mean, dtype=torch.float32)
        self.register_buffer("scale", (1.0 / (255.0 * std)).reshape(1, 3, 1, 1))
        self.register_buffer("shift", (-mean / std).reshape(1, 3, 1, 1))
        self.meta_json = str(meta_json)
        self._set_frame_scales(frame_scales)
        # a deployed predictor is inference only: outputs carry no autograd graph
        self.requires_grad_(False)

    def _set_frame_scales(self, frame_scales: FrameScales | None) -> None:
        self.frame_scales = frame_scales
        self.bands = [] if frame_scales is None else [b.as_tuple() for b in frame_scales.bands]
        self.frame_height = 0 if frame_scales is None else int(frame_scales.height)
        self.frame_width = 0 if frame_scales is None else int(frame_scales.width)
        if frame_scales is not None and min(self.frame_height, self.frame_width) < self.min_side_px:
            raise ValueError(
                f"TerrainImagePredictor: frame_scales is for {self.frame_height}x"
                f"{self.frame_width} frames; the predictor reads frames of >= {self.min_side_px} px"
            )
        for r0, r1, c0, c1, f in self.bands:  # each crop, enlarged, one training patch at least
            if int((c1 - c0) * f) < self.min_side_px:
                raise ValueError(
                    f"TerrainImagePredictor: frame_scales band rows {r0}-{r1} reads rows "
                    f"{c0}-{c1} x{f:g}: {int((c1 - c0) * f)} rows, expected >= {self.min_side_px}"
                )

    def with_frame_scales(self, plan: FrameScales | None) -> TerrainImagePredictor:
        """A copy of this predictor that reads frames as ``plan`` says (None: x1)."""
        other = copy.deepcopy(self)
        other._set_frame_scales(plan)
        return other

    def matched_to(
        self,
        calibration: str | Path,
        factors: Sequence[float] = DEFAULT_FACTORS,
        label: str = "frame_calibration",
    ) -> TerrainImagePredictor:
        """A copy distance-matched to the camera of ``calibration`` (a calibration.json, a
        recording or a folder of recordings sharing one camera), enlarging by ``factors``
        (:func:`trav_nets.export.frame_scales.frame_plan`); ``label`` names the argument in
        errors."""
        camera, T_base_cam, source = read_camera(calibration, label)
        rf = int(getattr(self.net, "receptive_field_px", 0)) or 2 * self.min_side_px
        plan = frame_plan(
            camera,
            T_base_cam,
            self.patch_size_px / self.patch_size_m,
            factors,
            context_px=(rf + 1) // 2,
            min_side_px=self.min_side_px,
            calibration=source,
            stride=self.stride,
        )
        return self.with_frame_scales(plan)

    def _check(self, frames: torch.Tensor, calibrated: bool) -> None:
        """The contract's input checks; ``calibrated``: also the frame size of a
        distance-matched predictor."""
        if frames.dim() != 4:
            raise ValueError(
                "frames: expected a rank-4 tensor (N, 3, H, W) of uint8 RGB, got rank "
                + str(frames.dim())
            )
        if frames.shape[1] != 3:
            raise ValueError(
                "frames: expected 3 channels (RGB, channel-first (N, 3, H, W)), got "
                + str(frames.shape[1])
                + " channels"
            )
        if frames.dtype != torch.uint8:
            # TorchScript prints a dtype as its enum number; say how to fix it instead.
            raise ValueError(
                "frames: expected uint8 RGB in [0, 255], got another dtype; pass "
                "frames.to(torch.uint8) (not floats in [0, 1])"
            )
        h, w = frames.shape[2], frames.shape[3]
        if h < self.min_side_px or w < self.min_side_px:
            raise ValueError(
                "frames: expected height and width >= "
                + str(self.min_side_px)
                + " pixels (one training patch), got "
                + str(h)
                + "x"
                + str(w)
            )
        if calibrated and len(self.bands) > 0 and (h != self.frame_height or w != self.frame_width):
            raise ValueError(
                "frames: this predictor is distance-matched to its camera's frames of "
                + "height x width "
                + str(self.frame_height)
                + "x"
                + str(self.frame_width)
                + " (meta.json frame_scales), got "
                + str(h)
                + "x"
                + str(w)
                + "; give frames of that size, or call unscaled() (TorchScript) for any size"
            )

    def _grid(
        self, maps: torch.Tensor, r0: int, r1: int, c0: int, f: float, width: int
    ) -> torch.Tensor:
        """(N, r1 - r0, width, 2) ``grid_sample`` grid reading frame rows ``r0..r1`` (all
        ``width`` columns) from ``maps`` of the frame's rows from ``c0`` on, enlarged by ``f``:
        pixel centre y -> (y - c0 + 0.5) f - 0.5 in the net's input -> / stride in cells (cell
        (u, v) is centred on input pixel (s u, s v)) -> [-1, 1] over the cells' centres
        (align_corners=True). The plain reading is ``r0 = c0 = 0``, ``f = 1``."""
        h, w = maps.shape[2], maps.shape[3]
        s = float(self.stride)
        ys = torch.arange(r0, r1, dtype=maps.dtype, device=maps.device) - float(c0)
        xs = torch.arange(width, dtype=maps.dtype, device=maps.device)
        gy = ((ys + 0.5) * f - 0.5) * (2.0 / (s * (h - 1))) - 1.0
        gx = ((xs + 0.5) * f - 0.5) * (2.0 / (s * (w - 1))) - 1.0
        rows = r1 - r0
        grid = torch.stack([gx[None, :].expand(rows, width), gy[:, None].expand(rows, width)], -1)
        return grid[None].expand(maps.shape[0], rows, width, 2)

    def _upsample(self, maps: torch.Tensor, grid: torch.Tensor) -> torch.Tensor:
        """(N, C, h, w) cell maps -> (N, C, H, W), bilinear, edge cells replicated outwards
        (slicing an upsampled map instead would tie torch.export to sizes divisible by 8)."""
        return F.grid_sample(maps, grid, mode="bilinear", padding_mode="border", align_corners=True)

    def _band(
        self, x: torch.Tensor, band: tuple[int, int, int, int, float], width: int
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Logits and cost (N, C, rows, W) of one band's rows: its crop enlarged by its
        factor, the net on it, and its maps sampled at the band's pixel centres."""
        r0, r1, c0, c1, f = band
        crop = x[:, :, c0:c1]
        if f != 1.0:
            crop = F.interpolate(crop, scale_factor=f, mode="bilinear", align_corners=False)
        logits, cost = self.net(crop)
        grid = self._grid(logits, r0, r1, c0, f, width)
        return self._upsample(logits, grid), self._upsample(cost, grid)

    def _read(self, frames: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        if not torch.jit.is_scripting() and torch.compiler.is_compiling():
            # torch.export drops the dtype test of _check (decided while tracing); an explicit
            # cast makes the program check the dtype at run time instead
            frames = frames.to(torch.uint8, copy=True)
        return frames, frames.to(torch.float32) * self.scale + self.shift

    def _unscaled(self, frames: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        frames, x = self._read(frames)
        height, width = frames.shape[2], frames.shape[3]
        logits, cost = self.net(x)
        grid = self._grid(logits, 0, height, 0, 1.0, width)
        probs = torch.softmax(self._upsample(logits, grid), dim=1)
        cost = self.cost_mean + self.cost_std * self._upsample(cost, grid)
        return probs, cost

    def forward(self, frames: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        self._check(frames, True)
        if len(self.bands) == 0:
            return self._unscaled(frames)
        frames, x = self._read(frames)
        logits: list[torch.Tensor] = []
        costs: list[torch.Tensor] = []
        for band in self.bands:
            band_logits, band_cost = self._band(x, band, frames.shape[3])
            logits.append(band_logits)
            costs.append(band_cost)
        probs = torch.softmax(torch.cat(logits, dim=2), dim=1)
        return probs, self.cost_mean + self.cost_std * torch.cat(costs, dim=2)

    @torch.jit.export
    def unscaled(self, frames: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The frames read once as they are (any size >= patch_size_px): the forward of a predictor
        without ``frame_scales``; for patches and rectified top-down images."""
        self._check(frames, False)
        return self._unscaled(frames)

    @torch.jit.export
    def meta(self) -> str:
        return self.meta_json

    # Plain Python below: not reachable from the scripted methods, so not compiled.
    def contract(self) -> dict[str, Any]:
        """The family-specific fields of meta.json (docs/predictors.md)."""
        k = self.num_classes
        matched = self.frame_scales is not None
        size = [self.frame_height, self.frame_width] if matched else ["H", "W"]
        return {
            "kind": KIND,
            "classes": list(self.classes),
            "cost_unit": self.cost_unit,
            "cost_mean": self.cost_mean,
            "cost_std": self.cost_std,
            "speed_normalisation": self.speed_normalisation,
            "patch_size_px": self.patch_size_px,
            "patch_size_m": self.patch_size_m,
            "dense_stride": self.stride,
            "receptive_field_px": int(getattr(self.net, "receptive_field_px", 0)) or None,
            "frame_scales": self.frame_scales.to_json() if matched else None,
            "input_range": {self.input_name: range_entry(0, 255, "RGB level", RGB_RANGE_WHY)},
            "methods": {
                "forward": "frames -> (probs, cost)"
                + (" at the calibrated frame size, distance-matched" if matched else ""),
                "unscaled": "frames of any size >= min_size_px -> (probs, cost), each read "
                "once as it is (TorchScript .ts and eager only; a .pt2 holds forward alone)",
            }
            if matched
            else {"forward": "frames -> (probs, cost)"},
            "input": {
                "name": self.input_name,
                "shape": ["N", 3, *size],
                "dtype": "uint8",
                "min_size_px": self.min_side_px,
                "layout": "RGB, channel-first (N, 3, H, W), values 0-255; "
                + (
                    f"H, W = {self.frame_height}, {self.frame_width} exactly (the calibrated "
                    "camera; unscaled() takes any H, W >= "
                    f"{self.min_side_px})"
                    if matched
                    else f"H, W >= {self.min_side_px}"
                )
                + "; normalised inside as (rgb / 255 - input_mean) / input_std",
                "input_mean": list(self.input_mean),
                "input_std": list(self.input_std),
            },
            "output": {
                "names": list(self.output_names),
                "shape": [["N", k, *size], ["N", 1, *size]],
                "dtype": "float32",
                "meaning": "probs: probability of each terrain class per pixel (channels in "
                "the order of classes, summing to 1); cost: predicted vibration cost per "
                "pixel in cost_unit; both at the input resolution, meaningless above the "
                "horizon",
            },
        }

    def example_inputs(self, n: int = 4, seed: int = 0) -> torch.Tensor:
        """(n, 3, 96, 128) uint8 synthetic frames for the exporter's parity check (of the
        calibrated size when distance-matched)."""
        if self.frame_scales is not None:
            return example_frames(n, self.frame_height, self.frame_width, seed)
        return example_frames(n, 96, 128, seed)

    def parity_inputs(self, examples: torch.Tensor) -> dict[str, torch.Tensor]:
        """Inputs per scripted method that an exported copy must reproduce."""
        if self.frame_scales is None:
            return {"forward": examples}
        return {"forward": examples, "unscaled": example_frames(2, 96, 128, 1)}

    def onnx_dynamic_axes(self) -> dict[str, dict[int, str]]:
        """ONNX dynamic axes of the input and both outputs."""
        axes = {0: "N"} if self.frame_scales is not None else {0: "N", 2: "H", 3: "W"}
        return {name: dict(axes) for name in (self.input_name, *self.output_names)}

    def dynamic_shapes(self) -> dict[int, Any]:
        """torch.export dimensions of ``frames``: batch, height and width (>= patch_size_px); only the
        batch when distance-matched (the bands are for one frame size)."""
        batch = torch.export.Dim("batch", min=1, max=1 << 16)
        if self.frame_scales is not None:
            return {0: batch}
        side = {"min": self.min_side_px, "max": 1 << 14}
        return {
            0: batch,
            2: torch.export.Dim("height", **side),
            3: torch.export.Dim("width", **side),
        }


# TorchScript reads a module attribute's type from its class annotation, but cannot parse
# the postponed (string) annotations of this file, nor list[...]: the type of ``bands``
# (empty when not distance-matched, so not inferable from its value) as typing objects
TerrainImagePredictor.__annotations__["bands"] = List[Tuple[int, int, int, int, float]]  # noqa: UP006
