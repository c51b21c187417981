"""Fully convolutional terrain patch CNN: class logits and vibration cost from RGB.

It replaces the hand-made visual features of Sarvadevabhatla and TNUD (colour/texture features
of rectified ground patches fed to a classifier of contact-derived terrain classes, or to
a regressor of the vibration they cause) by one small network with two heads:

* a **terrain-class head**: K logits (the classes the proprioceptive labels name), and
* a **vibration-cost head**: one number, the normalised vibration cost (the task
  normalises its targets to zero mean and unit variance; the predictor undoes it).

Input and normalisation. The net takes ``(N, 3, H, W)`` float32 RGB already normalised as
``(rgb / 255 - input_mean) / input_std`` per channel (:func:`normalise_rgb`; by default
the ImageNet mean and standard deviation, :data:`RGB_MEAN` and :data:`RGB_STD`). The data
module (patches) and the exported predictor (whole uint8 frames) both call
:func:`normalise_rgb`, so the two see the same numbers.

Fully convolutional. Every layer is a padded ("same") convolution, three of them with
stride 2, so an ``(N, 3, H, W)`` input gives dense maps of ``ceil(H / 8) x ceil(W / 8)``
cells (:data:`STRIDE` = 8): output cell ``(u, v)`` is centred on input pixel
``(8 u, 8 v)``. Its receptive field is 71 x 71 px (:data:`RECEPTIVE_FIELD_PX`). The net
takes inputs of any size: the patch geometry (pixels per side and the ground they cover,
``data.patch_px`` and ``data.patch_m``; 64 px and 0.3 m in ``conf/data/terrain_image.yaml``) is
the data's, and travels with the predictor in meta.json (``patch_size_px``,
``patch_size_m``). Training reduces the dense maps to one output per patch
(:meth:`PatchCNN.patch_outputs`, 8 x 8 cells for a 64 px patch); the predictor applies the
same weights to a whole frame in one pass (about 0.19 GMAC for 320 x 240 at the default
width).

Patch pooling of the class head (``class_pool``). The cost is always the mean of the
cost map over the patch: its target is the vibration of a stretch of wheel track longer
than the patch. The class logits of a patch are, by ``class_pool``:

* ``"mean"`` (the default): the mean of the cells' logits;
* ``"prob_mean"``: the log of the mean of the cells' class probabilities, so that a
  patch's probabilities are the mean of its cells' (what ``evaluate.py`` reads from the
  dense predictor, :func:`trav_nets.eval.terrain_image.patch_predictions`), and one
  confident cell cannot outvote the rest as it can in a mean of logits;
* ``"centre"``: the logits at the patch's centre pixel (bilinear in the cell grid; every
  cell's receptive field still covers the whole patch). A patch's label is the class
  under its centre, and each cell of the dense predictor is asked for the class at its
  own centre; the means also train the cells near a patch's edge, which may lie on
  another class, to name the class at the centre.

On held-out park worlds neither alternative beat the mean (docs/vision.md, section 7).

Window class head (``class_window`` = k > 0 cells). With the pools above a patch's class
is a mean of local decisions: each cell's 1x1 head sees only its own features, so the
class is a linear function of the patch's mean features, like a bag of local words.
Sarvadevabhatla's AdaBoost instead reads statistics of the whole patch (the moments v1-v4 of
each channel, colour clusters, texture energies) through a nonlinear classifier. With
``class_window`` the class head becomes that: the mean of the trunk's features over a
window of k x k cells, then a two-layer 1x1 MLP (``2w -> 2w``, ReLU, ``2w -> K``).

* Training (:meth:`PatchCNN.patch_outputs`) takes the mean over the patch's own cells (8 x 8
  for a 64 px patch, the margin's cells left out), then the MLP: one nonlinear decision
  per patch.
* The dense map (:meth:`PatchCNN.forward`) gives each cell ``u`` the MLP of the mean over
  cells ``u - k // 2 .. u + k - 1 - k // 2``. This is the 64 px patch centred on pixel
  ``8 u`` when k = 8, so the map answers at every cell the question training asked of a
  patch. At the edge of the input the mean is over the cells that exist.

k must be the training patch's cells (``patch_px / 8``; the task checks it), and the
class pool must be ``"mean"``. The receptive field of a class cell grows to
``71 + 8 (k - 1)`` px (127 for k = 8); the cost head is unchanged. On held-out park
worlds it did not beat the 1x1 head under non-uniform light, and it blurs class edges in
whole frames (docs/vision.md, section 7).

Log-chromaticity input (``chroma=True``). Sarvadevabhatla classifies under non-uniform light
with normalised colour (R/B, G/B) among its features, because a ratio of channels does not
change when a shadow or a cloud scales all three. A net of ReLU convolutions on RGB can
only approximate a ratio piecewise; with ``chroma`` the net computes two more input
channels itself, ``log((R + e) / (G + e))`` and ``log((B + e) / (G + e))`` of RGB in
[0, 1] (recovered from the normalised input, ``e`` = :data:`CHROMA_EPS`, which keeps
near-black pixels from amplifying noise), and the first convolution reads five channels.
A shadow of any depth leaves them unchanged on pixels well above ``e``; a change of the
illuminant's colour (von Kries) adds a constant to each. Nothing changes outside the net:
the input is still normalised RGB, and the exported predictor still takes uint8 frames.

Log input (``log_input=True``). Light falls on the ground as a factor: a shadow, a cloud
or the exposure multiplies a pixel's RGB, and the ground's own texture is another factor
(its albedo). In ``log(RGB)`` both factors are terms of a sum, so that a shadow shifts
every channel of the pixels it covers by the same amount and a zero-sum filter (an edge,
a texture) reads the same contrast in shade as in sun, where on linear RGB the contrast
of shaded ground is as many times smaller as the shadow is dark. With ``log_input`` the
net replaces its input by ``log(rgb + e) - log(input_mean + e)`` per channel (RGB in
[0, 1] recovered from the normalised input, ``e`` = :data:`CHROMA_EPS`), so the mean
colour is still zero and zero padding still the mean colour; the first convolution reads
three channels (five with ``chroma``, whose ratios are then computed from the same RGB).
On held-out park worlds it moved the class accuracy under non-uniform light inside the
noise and lowered it under uniform light (docs/vision.md, section 7).

Input without brightness (``local_norm_px`` = sigma > 0). Under non-uniform light the
nets name shaded ground by its brightness: gravel in a building's shade is as dark as
sunlit road and is called road, until it is brightened 2.5 times (docs/vision.md, section
7). With ``local_norm_px`` the net's input is the log
RGB of ``log_input`` less the local mean of its log intensity, ``L = mean_c log(rgb_c +
e)`` blurred by a Gaussian of ``sigma`` pixels (a normalised convolution: at the input's
edge the mean is over the pixels inside). Any light that varies more slowly than
``sigma`` is gone from the input: a shadow, the exposure, the ground's own albedo alike.
The channels' differences (the colour, as ``chroma`` has it) and the contrast finer than
``sigma`` (texture, edges) are kept. With ``chroma`` the ratios are added as before.

Layers (``w`` = ``width``, every convolution 3x3 followed by the norm and a ReLU)::

    3 (5 with chroma) -> w/2 stride 2 | w/2 -> w stride 2 | w -> w | w -> 2w stride 2 |
    2w -> 2w | 2w -> 2w dilation 2 | dropout | two 1x1 heads: 2w -> K logits, 2w -> 1 cost
    (with class_window: k x k window mean | 1x1 2w -> 2w | ReLU | 1x1 2w -> K logits)

Batch norm rather than group norm: the task trains on batches of hundreds of patches, so
the batch statistics are good; in eval mode batch norm is a per-channel affine map that
the predictor folds into the preceding convolution (no cost at run time, scripts and
exports everywhere), while group norm would stay a per-frame reduction at inference and
would make a cell's output depend on the whole frame it sits in (unlike training
patches).

Padding. Zero padding of the normalised input is the mean colour. A training patch's
cells all see some padding (the receptive field is wider than the patch), while the
cells inside a frame see their real neighbours; the photometric/scale augmentation
(:mod:`trav_nets.data_modules.augment`) and the spatial mean keep that difference small,
but a patch cut from a frame is not scored exactly like the same patch alone. Patches cut
with a margin of real ground (``data.margin_px``; :meth:`PatchCNN.patch_outputs` then
pools only the cells centred inside the patch, :func:`margin_cells`) narrow that
difference: with a margin of 16 px the outermost cells of a patch see 19 px of padding,
against 35 px without. On the park data that raised neither the class accuracy under
non-uniform light nor the whole-frame pixel accuracy (docs/vision.md, section 7).
"""

from __future__ import annotations

import math
from typing import ClassVar

import torch
import torch.nn.functional as F
from torch import nn

#: output cells per input pixel, both axes: the maps have ceil(H / STRIDE) x ceil(W / STRIDE) cells
STRIDE = 8
#: side of the square input region one output cell depends on, pixels
RECEPTIVE_FIELD_PX = 71
#: per-channel mean and standard deviation of RGB in [0, 1] (ImageNet's): default normalisation
RGB_MEAN = (0.485, 0.456, 0.406)
RGB_STD = (0.229, 0.224, 0.225)
#: offset added to RGB in [0, 1] before the log-chromaticity ratios (``chroma=True``): 5 grey levels
CHROMA_EPS = 0.02
#: how :meth:`PatchCNN.patch_outputs` reduces the class map of a patch (module docstring)
CLASS_POOLS = ("mean", "prob_mean", "centre")


def normalise_rgb(
    rgb: torch.Tensor,
    mean: tuple[float, float, float] = RGB_MEAN,
    std: tuple[float, float, float] = RGB_STD,
) -> torch.Tensor:
    """The net's input from RGB images.

    Args:
        rgb: (N, 3, H, W) or (3, H, W) RGB; uint8 in [0, 255], or floating point in [0, 1].
        mean, std: per-channel mean and standard deviation of RGB in [0, 1].

    Returns:
        Same shape, float32: ``(rgb / 255 - mean) / std`` (uint8) or ``(rgb - mean) / std``.
    """
    if rgb.dim() not in (3, 4) or rgb.shape[-3] != 3:
        raise ValueError(
            f"normalise_rgb: rgb must be (N, 3, H, W) or (3, H, W), got shape {tuple(rgb.shape)}"
        )
    x = rgb.to(torch.float32)
    if not rgb.is_floating_point():
        x = x / 255.0
    m = torch.tensor(mean, dtype=torch.float32, device=x.device).reshape(3, 1, 1)
    s = torch.tensor(std, dtype=torch.float32, device=x.device).reshape(3, 1, 1)
    return (x - m) / s


def check_margin(images: torch.Tensor, margin_px: int, owner: str) -> int:
    """``margin_px`` as an int, or a ValueError naming ``owner`` unless it is >= 0 and
    leaves pixels of the ``(..., H, W)`` images on both axes."""
    m = int(margin_px)
    h, w = images.shape[-2:]
    if m < 0 or h <= 2 * m or w <= 2 * m:
        raise ValueError(
            f"{owner}: margin_px={margin_px} must leave pixels of {h} x {w} images (and be >= 0)"
        )
    return m


def crop_margin(images: torch.Tensor, margin_px: int) -> torch.Tensor:
    """The ``(..., H - 2 m, W - 2 m)`` inside of images with a margin of ``m`` pixels on
    every side (a view; the images themselves for ``m`` = 0).

    Raises:
        ValueError: ``m`` < 0, or the images are not larger than ``2 m`` both ways.
    """
    m = check_margin(images, margin_px, "crop_margin")
    h, w = images.shape[-2:]
    return images[..., m : h - m, m : w - m] if m else images


def margin_cells(pixels: int, margin_px: int) -> slice:
    """The cells of a dense map (cell ``u`` centred on input pixel ``STRIDE * u``) whose
    centres lie inside an input ``pixels`` wide without its ``margin_px`` on both sides."""
    m = int(margin_px)
    cells = slice(-(-m // STRIDE), -(-(pixels - m) // STRIDE))
    if m < 0 or cells.stop <= cells.start:
        raise ValueError(
            f"margin_cells: margin_px={margin_px} must leave a cell centred inside {pixels} px"
        )
    return cells


def check_rgb_normalisation(mean, std, owner: str) -> None:
    """Raise a ValueError naming ``owner`` unless ``mean`` and ``std`` hold 3 values (RGB)
    and every ``std`` is > 0."""
    if len(mean) != 3 or len(std) != 3 or min(std) <= 0:
        raise ValueError(
            f"{owner}: input_mean and input_std must hold 3 values (RGB), input_std > 0; "
            f"got {list(mean)}, {list(std)}"
        )


def _conv(c_in: int, c_out: int, stride: int = 1, dilation: int = 1) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(
            c_in,
            c_out,
            kernel_size=3,
            stride=stride,
            padding=dilation,
            dilation=dilation,
            bias=False,
        ),
        nn.BatchNorm2d(c_out),
        nn.ReLU(inplace=True),
    )


def gaussian_kernel(sigma: float) -> torch.Tensor:
    """(2 r + 1,) float32 weights of the Gaussian of ``sigma`` sampled at the integers
    ``-r .. r``, ``r = ceil(3 sigma)``, summing to 1; ``[1.0]`` for sigma 0."""
    if sigma <= 0.0:
        return torch.ones(1)
    r = math.ceil(3.0 * sigma)
    t = torch.arange(-r, r + 1, dtype=torch.float64)
    k = torch.exp(-0.5 * (t / sigma) ** 2)
    return (k / k.sum()).to(torch.float32)


class PatchCNN(nn.Module):
    """Normalised RGB ``(N, 3, H, W)`` -> dense ``(logits, cost)`` maps (module docstring).

    Args:
        num_classes: K >= 2 terrain classes (both heads always exist; a regression-only
            task can ignore the logits).
        width: channels of the middle stage (the first has ``width // 2``, the last
            ``2 * width``); compute grows as ``width ** 2``.
        dropout: channel dropout before the heads (training only).
        chroma: add the two log-chromaticity channels to the input (module docstring).
        log_input: replace the input by its log RGB, centred on the mean colour (module
            docstring).
        class_pool: one of :data:`CLASS_POOLS`, the class logits of a patch in
            :meth:`patch_outputs`: the mean of the cells' logits, the log of the mean of
            their probabilities, or the logits at the centre pixel (module docstring).
        class_window: k > 0: the window class head over k x k cells (module docstring;
            with ``class_pool="mean"`` only); 0: the 1x1 class head of each cell.
        input_mean, input_std: the normalisation of the input (:func:`normalise_rgb`),
            undone inside for the chromaticity and the log input (``chroma``,
            ``log_input``).
        local_norm_px: sigma > 0, pixels: the input without brightness, log RGB less the
            Gaussian local mean of its log intensity (module docstring); 0: off.
    """

    family: ClassVar[str] = "terrain_image"
    stride: ClassVar[int] = STRIDE

    def __init__(
        self,
        num_classes: int,
        width: int = 32,
        dropout: float = 0.1,
        chroma: bool = False,
        class_pool: str = "mean",
        log_input: bool = False,
        input_mean: tuple[float, float, float] = RGB_MEAN,
        input_std: tuple[float, float, float] = RGB_STD,
        class_window: int = 0,
        local_norm_px: float = 0.0,
    ) -> None:
        super().__init__()
        self.num_classes = int(num_classes)
        self.width = int(width)
        self.chroma = bool(chroma)
        self.log_input = bool(log_input)
        self.chroma_eps = float(CHROMA_EPS)  # an attribute: TorchScript reads no globals
        if self.num_classes < 2:
            raise ValueError(f"PatchCNN: num_classes must be >= 2, got {num_classes}")
        if self.width < 2 or self.width % 2:
            raise ValueError(f"PatchCNN: width must be an even number >= 2, got {width}")
        if class_pool not in CLASS_POOLS:
            raise ValueError(
                f"PatchCNN: class_pool must be one of {list(CLASS_POOLS)}, got {class_pool!r}"
            )
        self.class_pool = class_pool
        self.class_window = int(class_window)
        if self.class_window < 0 or self.class_window != class_window:
            raise ValueError(
                f"PatchCNN: class_window must be an int >= 0 (cells), got {class_window!r}"
            )
        if self.class_window and class_pool != "mean":
            raise ValueError(
                f"PatchCNN: class_window={class_window} pools the features itself; "
                f"class_pool must be 'mean', got {class_pool!r}"
            )
        sigma = float(local_norm_px)
        if not (math.isfinite(sigma) and sigma >= 0.0):
            raise ValueError(
                f"PatchCNN: local_norm_px must be a sigma >= 0 (px), got {local_norm_px!r}"
            )
        self.local_norm_px = sigma
        # the sampled 1-D Gaussian of the local mean (not in the state dict: fixed by sigma)
        self.register_buffer("norm_kernel", gaussian_kernel(sigma), False)
        # side of the input region a class cell depends on, px (wider with the window head,
        # and by the local mean's reach on both sides without brightness)
        self.receptive_field_px = (
            RECEPTIVE_FIELD_PX
            + STRIDE * max(self.class_window - 1, 0)
            + (self.norm_kernel.numel() - 1)
        )
        check_rgb_normalisation(input_mean, input_std, "PatchCNN")
        # not in the state dict: fixed by the constructor, and older checkpoints lack them
        self.register_buffer(
            "input_mean", torch.tensor(input_mean, dtype=torch.float32).reshape(1, 3, 1, 1), False
        )
        self.register_buffer(
            "input_std", torch.tensor(input_std, dtype=torch.float32).reshape(1, 3, 1, 1), False
        )
        w = self.width
        self.trunk = nn.Sequential(
            _conv(5 if self.chroma else 3, w // 2, stride=2),
            _conv(w // 2, w, stride=2),
            _conv(w, w),
            _conv(w, 2 * w, stride=2),
            _conv(2 * w, 2 * w),
            _conv(2 * w, 2 * w, dilation=2),
        )
        self.dropout = nn.Dropout2d(float(dropout))
        # the window head's hidden layer (an identity for the 1x1 head: old checkpoints load)
        self.class_hidden: nn.Module = (
            nn.Sequential(nn.Conv2d(2 * w, 2 * w, kernel_size=1), nn.ReLU(inplace=True))
            if self.class_window
            else nn.Identity()
        )
        self.class_head = nn.Conv2d(2 * w, self.num_classes, kernel_size=1)
        self.cost_head = nn.Conv2d(2 * w, 1, kernel_size=1)

    @staticmethod
    def output_size(height: int, width: int) -> tuple[int, int]:
        """Cells ``(ceil(H / 8), ceil(W / 8))`` of the maps of an (N, 3, H, W) input."""
        return -(-int(height) // STRIDE), -(-int(width) // STRIDE)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Dense maps of normalised RGB ``x``: (N, 3, H, W) float32 (:func:`normalise_rgb`).

        Returns:
            logits: (N, K, ceil(H / 8), ceil(W / 8)) class logits.
            cost: (N, 1, ceil(H / 8), ceil(W / 8)) normalised vibration cost.
        """
        h = self.features(x)
        return self.class_head(self.class_hidden(self.window_mean(h))), self.cost_head(h)

    def features(self, x: torch.Tensor) -> torch.Tensor:
        """(N, 2 w, ceil(H / 8), ceil(W / 8)) trunk features of normalised RGB ``x``, the
        heads' input (after the dropout)."""
        if self.local_norm_px > 0.0:
            h = self.without_brightness(x)
        elif self.log_input:
            h = self.log_rgb(x)
        else:
            h = x
        if self.chroma:
            h = torch.cat([h, self.log_chromaticity(x)], dim=1)
        return self.dropout(self.trunk(h))

    def window_mean(self, h: torch.Tensor) -> torch.Tensor:
        """Each cell ``u`` of the (N, C, H', W') maps ``h`` replaced by their mean over cells
        ``u - k // 2 .. u + k - 1 - k // 2`` on both axes (those inside the maps), k =
        ``class_window``; ``h`` itself for k = 0."""
        k = self.class_window
        if k == 0:
            return h
        lo, hi = k // 2, k - 1 - k // 2
        total = F.avg_pool2d(F.pad(h, (lo, hi, lo, hi)), k, stride=1, divisor_override=1)
        ones = torch.ones_like(h[:1, :1])
        count = F.avg_pool2d(F.pad(ones, (lo, hi, lo, hi)), k, stride=1, divisor_override=1)
        return total / count

    def _log_unnormalised(self, x: torch.Tensor) -> torch.Tensor:
        """``log(rgb + e)`` of the RGB in [0, 1] that normalised ``x`` came from."""
        rgb = (x * self.input_std + self.input_mean).clamp(0.0, 1.0)
        return torch.log(rgb + self.chroma_eps)

    def log_rgb(self, x: torch.Tensor) -> torch.Tensor:
        """``(N, 3, H, W)``: ``log(rgb + e) - log(input_mean + e)`` of the RGB in [0, 1] that
        normalised ``x`` came from (``e`` = CHROMA_EPS): zero at the mean colour."""
        return self._log_unnormalised(x) - torch.log(self.input_mean + self.chroma_eps)

    def without_brightness(self, x: torch.Tensor) -> torch.Tensor:
        """``(N, 3, H, W)``: :meth:`log_rgb` less the local mean of its log intensity, the
        mean of the three channels blurred by the Gaussian of ``local_norm_px`` (borders:
        the mean over the pixels inside).

        The blur is separable, each axis a product with its banded (Toeplitz) matrix
        (:meth:`_band`): the same sums as a zero-padded convolution, about 20 times faster
        on the CPU than ``conv2d`` with a one-channel kernel 97 taps wide
        (``benchmarks/dense_predictor.py --experts 16``). The kernel's mass inside the
        input (the blur of ones, which normalises the mean at the borders) is the outer
        product of the two matrices' sums. The matrices take ``4 (H^2 + W^2)`` bytes (19 MB
        for a 1920 x 1080 frame)."""
        log_rgb = self.log_rgb(x)
        level = log_rgb.mean(dim=1, keepdim=True)
        rows = self._band(x.shape[-2], x)
        cols = self._band(x.shape[-1], x)
        blurred = torch.matmul(rows, torch.matmul(level, cols))
        mass = rows.sum(dim=1)[:, None] * cols.sum(dim=0)[None, :]
        return log_rgb - blurred / mass

    def _band(self, n: int, like: torch.Tensor) -> torch.Tensor:
        """(n, n) symmetric matrix ``B[i, j] = k[j - i + r]`` where ``|j - i| <= r`` (0
        elsewhere), ``k`` = ``norm_kernel`` of ``2 r + 1`` taps: ``x @ B`` is the
        zero-padded convolution of ``x`` with the (symmetric) kernel along its last axis."""
        k = self.norm_kernel.to(like.dtype)
        r = (k.numel() - 1) // 2
        i = torch.arange(n, device=like.device)
        d = i[None, :] - i[:, None] + r
        inside = (d >= 0) & (d <= 2 * r)
        return k[d.clamp(0, 2 * r)] * inside.to(like.dtype)

    def log_chromaticity(self, x: torch.Tensor) -> torch.Tensor:
        """``(N, 2, H, W)``: ``log((R + e) / (G + e))``, ``log((B + e) / (G + e))`` of the
        RGB in [0, 1] that normalised ``x`` (N, 3, H, W) came from (``e`` = CHROMA_EPS)."""
        log_rgb = self._log_unnormalised(x)
        return torch.cat([log_rgb[:, 0:1] - log_rgb[:, 1:2], log_rgb[:, 2:3] - log_rgb[:, 1:2]], 1)

    def patch_outputs(
        self, x: torch.Tensor, margin_px: int = 0
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """One output per patch: the class logits pooled as ``class_pool`` says (with
        ``"prob_mean"`` they are log-probabilities; with ``class_window``, the MLP of the
        mean features), and the spatial mean of the cost map, both over the cells of the
        patch itself (:func:`margin_cells`).

        Args:
            x: (N, 3, S + 2 m, S' + 2 m) normalised RGB patches (S = 64 in training) with
                a margin of ``margin_px`` = m pixels of the ground around them: its cells
                are left out of the pooling (the centre, for ``"centre"``, is the same).

        Returns:
            logits: (N, K); cost: (N,) normalised vibration cost.
        """
        rows = margin_cells(x.shape[-2], margin_px)  # every cell without a margin
        cols = margin_cells(x.shape[-1], margin_px)
        if self.class_window:  # one decision on the mean features of the patch's cells
            h = self.features(x)[..., rows, cols]
            pooled = h.mean(dim=(2, 3), keepdim=True)
            logits = self.class_head(self.class_hidden(pooled)).flatten(1)
            return logits, self.cost_head(h).mean(dim=(1, 2, 3))
        logits, cost = self(x)
        cost = cost[..., rows, cols]
        if self.class_pool == "centre":  # the centre of the whole input is the patch's
            wy = self.centre_weights(x.shape[-2], logits.shape[-2], logits)
            wx = self.centre_weights(x.shape[-1], logits.shape[-1], logits)
            return torch.einsum("nkhw,h,w->nk", logits, wy, wx), cost.mean(dim=(1, 2, 3))
        logits = logits[..., rows, cols]
        if self.class_pool == "prob_mean":
            cells = logits.shape[-2] * logits.shape[-1]
            log_p = torch.log_softmax(logits.flatten(2), dim=1)  # (N, K, cells)
            pooled = torch.logsumexp(log_p, dim=2) - math.log(cells)
        else:  # "mean"
            pooled = logits.mean(dim=(2, 3))
        return pooled, cost.mean(dim=(1, 2, 3))

    @staticmethod
    def centre_weights(pixels: int, cells: int, like: torch.Tensor) -> torch.Tensor:
        """``(cells,)`` linear-interpolation weights, summing to 1, that sample a map of
        ``cells`` cells (cell ``u`` centred on pixel ``STRIDE * u``) at the centre pixel
        ``(pixels - 1) / 2`` of an input ``pixels`` wide."""
        at = (pixels - 1) / 2.0 / STRIDE  # the centre in cell units
        u = torch.arange(cells, dtype=like.dtype, device=like.device)
        return (1.0 - (u - at).abs()).clamp_min(0.0)
