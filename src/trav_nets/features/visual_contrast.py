"""TNUD's multiscale lightness contrast distance and terrain non-uniformity detection.

Inputs are RGB frames or patches ``(N, 3, H, W)``, ``uint8`` (0-255) or float in [0, 1],
taken as sRGB. How the paper (section 3.2, eq. 2-4) is read here:

- **Lightness** (:func:`srgb_to_lightness`): CIE 1976 L* of sRGB under D65, as
  ``skimage.color.rgb2lab``: linearise each channel (``c / 12.92`` up to 0.04045, else
  ``((c + 0.055) / 1.055) ** 2.4``), ``Y = 0.212671 R + 0.715160 G + 0.072169 B``,
  ``L* = 116 f(Y) - 16`` with ``f(t) = t ** (1/3)`` above ``(6/29) ** 3``, else
  ``t / (3 (6/29) ** 2) + 4/29``. L* is in [0, 100].
- **Contrast** (eq. 2-3): ``C = STD / max(MEAN, 1)`` of L*, over the whole image for
  ``C(I)`` and over each w x w block for ``C(x)``; population standard deviation (divide
  by the count). The blocks "overlap": here every pixel is the centre of one block
  (stride 1; rows ``y - (w-1)//2 .. y + w//2``), the image edge-replicated outwards, so a
  map has the image's size. The paper does not give w; ``block_size_px`` defaults to 15.
- **Contrast distance** (eq. 4): ``CD(x) = |C(I) - C(x)|``.
- **Scales**: the frame itself, and the frame resized to a half and a quarter "by bicubic
  interpolation" (here torch's antialiased bicubic, the filter of PIL's ``BICUBIC`` and
  of MATLAB's ``imresize``; 8-bit frames are resized as 8-bit, rounded, like both of
  those; float frames are clipped to [0, 1]) before the RGB -> L* conversion. ``C(I)`` is each scale's own image. Each scale's map is brought back to the
  frame's size bilinearly (:func:`contrast_distance_maps` returns (N, S, H, W)).
- **Fusion** (:func:`fused_contrast_distance`): the pixelwise maximum over the scales
  (the "refined contrast distance map").
- **TNUD** (:func:`tnud_is_uniform`): the paper weighs the refined map against
  ``contrastDistance_threshold = 0.5`` and does not say how a map becomes one decision.
  Here a patch is non-uniform when more than ``max_fraction`` of its refined map exceeds
  the threshold (default 0: any pixel). On patches, ``C(I)`` is the patch's own contrast;
  to use a frame's, compute the frame's map and crop it (:func:`tnud_decision`).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F

from trav_nets.features.visual_colour import as_float_rgb, check_patches

#: TNUD's contrast-distance threshold (section 4.1)
TNUD_CONTRAST_DISTANCE_THRESHOLD = 0.5

#: TNUD's three scales: the frame, a half and a quarter
TNUD_SCALES = (1.0, 0.5, 0.25)

#: block side of eq. 3 in pixels (ours; the paper does not give it)
TNUD_BLOCK_SIZE_PX = 15

# sRGB -> XYZ (D65) middle row, as skimage.color
_Y_FROM_LINEAR_RGB = (0.212671, 0.715160, 0.072169)
_DELTA = 6.0 / 29.0


def _srgb_linear(c: torch.Tensor) -> torch.Tensor:
    return torch.where(c <= 0.04045, c / 12.92, ((c.clamp_min(0.0) + 0.055) / 1.055) ** 2.4)


def _luminance_luts(device: torch.device) -> torch.Tensor:
    """(3, 256) float32: channel c's share of Y for each 8-bit value."""
    lin = _srgb_linear(torch.arange(256, dtype=torch.float64) / 255.0)
    w = torch.tensor(_Y_FROM_LINEAR_RGB, dtype=torch.float64)
    return (w[:, None] * lin[None, :]).to(torch.float32).to(device)


def srgb_to_lightness(patches: torch.Tensor) -> torch.Tensor:
    """CIE L* of sRGB images (D65; as ``skimage.color.rgb2lab(...)[..., 0]``).

    Args:
        patches: (N, 3, H, W) uint8 or float sRGB in [0, 1].

    Returns:
        (N, 1, H, W) float32 (float64 for float64 input), L* in [0, 100].
    """
    check_patches(patches, "srgb_to_lightness")
    if patches.dtype == torch.uint8:
        luts = _luminance_luts(patches.device)
        idx = patches.int()
        # three table look-ups: cheaper than linearising 3 floats per pixel
        y = luts[0].index_select(0, idx[:, 0].reshape(-1))
        y += luts[1].index_select(0, idx[:, 1].reshape(-1))
        y += luts[2].index_select(0, idx[:, 2].reshape(-1))
        y = y.view(patches.shape[0], 1, *patches.shape[2:])
    else:
        rgb = as_float_rgb(patches, "srgb_to_lightness")
        w = torch.tensor(_Y_FROM_LINEAR_RGB, dtype=rgb.dtype, device=rgb.device)
        y = (_srgb_linear(rgb) * w[:, None, None]).sum(1, keepdim=True)
    f = y.clamp_min(_DELTA**3).pow_(1.0 / 3.0)
    toe = y.mul(1.0 / (3.0 * _DELTA**2)).add_(4.0 / 29.0)
    return torch.where(y > _DELTA**3, f, toe).mul_(116.0).sub_(16.0)


def global_contrast(lightness: torch.Tensor) -> torch.Tensor:
    """Eq. 2: ``STD(I) / max(MEAN(I), 1)`` of each image.

    Args:
        lightness: (N, 1, H, W) float, L*.

    Returns:
        (N,) float, dimensionless.
    """
    flat = lightness.flatten(1)
    mean = flat.mean(-1)
    std = (flat - mean[:, None]).square().mean(-1).sqrt()
    return std / mean.clamp_min(1.0)


def _window_sum(x: torch.Tensor, w: int, dim: int) -> torch.Tensor:
    """Sums of w consecutive entries along ``dim`` (length n -> n - w + 1), by adding
    shifted copies for the binary digits of w: about 2 log2(w) additions."""
    n = x.shape[dim] - w + 1
    out, offset, run, span, bits = None, 0, x, 1, w
    while bits:
        if bits & 1:
            piece = run.narrow(dim, offset, n)
            out = piece.clone() if out is None else out.add_(piece)
            offset += span
        bits >>= 1
        if bits:
            m = run.shape[dim] - span
            run = run.narrow(dim, 0, m) + run.narrow(dim, span, m)  # sums of 2 span entries
            span *= 2
    return out


def _box_mean(x: torch.Tensor, w: int) -> torch.Tensor:
    """(N, C, H, W) mean over the w x w block at each pixel, image edges replicated."""
    lo, hi = (w - 1) // 2, w // 2
    x = F.pad(x, (lo, hi, lo, hi), mode="replicate")
    return _window_sum(_window_sum(x, w, 2), w, 3) / (w * w)


def block_contrast(
    lightness: torch.Tensor, block_size_px: int = TNUD_BLOCK_SIZE_PX
) -> torch.Tensor:
    """Eq. 3: ``STD(x) / max(MEAN(x), 1)`` of the block x centred on every pixel.

    Args:
        lightness: (N, 1, H, W) float, L*.
        block_size_px: block side w.

    Returns:
        (N, 1, H, W) float, dimensionless.
    """
    if int(block_size_px) != block_size_px or block_size_px < 1:
        raise ValueError(
            f"block_contrast: block_size_px must be an int >= 1, got {block_size_px!r}"
        )
    w = int(block_size_px)
    # centred on the image mean: E[x^2] - E[x]^2 then loses less to rounding
    centre = lightness.mean(dim=(1, 2, 3), keepdim=True)
    d = lightness - centre
    m = _box_mean(torch.cat([d, d * d], dim=1), w)
    mean, mean_sq = m[:, :1], m[:, 1:]
    std = mean_sq.sub_(mean * mean).clamp_min_(0.0).sqrt_()
    return std.div_(mean.add_(centre).clamp_min_(1.0))


def _check_scale(scale: float, fn: str) -> float:
    s = float(scale)
    if not 0.0 < s <= 1.0:
        raise ValueError(f"{fn}: scales must be in (0, 1], got {scale!r}")
    return s


def resize_bicubic(patches: torch.Tensor, scale: float) -> torch.Tensor:
    """Antialiased bicubic resize of RGB images by ``scale`` (as PIL's ``BICUBIC``), clipped.

    uint8 images stay uint8 (rounded and saturated, as PIL and MATLAB's ``imresize`` do
    for 8-bit images; torch's fast path); float images are clipped to [0, 1].

    Args:
        patches: (N, 3, H, W) uint8 or float RGB in [0, 1].
        scale: factor in (0, 1]; the size is ``round(H scale) x round(W scale)`` (>= 1).

    Returns:
        (N, 3, h, w) of the input's dtype (float32 for float16), the input for scale 1.
    """
    check_patches(patches, "resize_bicubic")
    rgb = patches if patches.dtype == torch.uint8 else as_float_rgb(patches, "resize_bicubic")
    s = _check_scale(scale, "resize_bicubic")
    if s == 1.0:
        return rgb
    size = (max(1, round(rgb.shape[2] * s)), max(1, round(rgb.shape[3] * s)))
    out = F.interpolate(rgb, size=size, mode="bicubic", antialias=True, align_corners=False)
    return out if out.dtype == torch.uint8 else out.clamp(0.0, 1.0)


def contrast_distance_map(
    frames: torch.Tensor, scale: float = 1.0, block_size_px: int = TNUD_BLOCK_SIZE_PX
) -> torch.Tensor:
    """Eq. 4 at one scale: ``|C(I) - C(x)|`` of the frames resized by ``scale``.

    Args:
        frames: (N, 3, H, W) uint8 or float sRGB in [0, 1].
        scale: resize factor in (0, 1] (TNUD: 1, 1/2, 1/4).
        block_size_px: block side w, in pixels of the resized image.

    Returns:
        (N, 1, h, w) float at the resized size (``round(H scale) x round(W scale)``).
    """
    small = resize_bicubic(frames, scale)
    lightness = srgb_to_lightness(small)
    c_img = global_contrast(lightness)
    return block_contrast(lightness, block_size_px).sub_(c_img[:, None, None, None]).abs_()


def contrast_distance_maps(
    frames: torch.Tensor,
    scales: Sequence[float] = TNUD_SCALES,
    block_size_px: int = TNUD_BLOCK_SIZE_PX,
) -> torch.Tensor:
    """The multiscale contrast distance maps, each brought back to the frames' size.

    Args:
        frames: (N, 3, H, W) uint8 or float sRGB in [0, 1] (whole frames or patches).
        scales: resize factors in (0, 1] (TNUD: 1, 1/2, 1/4).
        block_size_px: block side w at every scale.

    Returns:
        (N, S, H, W) float, dimensionless; channel s is scale ``scales[s]``'s map,
        resized bilinearly to H x W.
    """
    if len(scales) < 1:
        raise ValueError("contrast_distance_maps: scales must name at least one scale")
    h, w = frames.shape[-2:]
    maps = []
    for s in scales:
        m = contrast_distance_map(frames, s, block_size_px)
        if m.shape[-2:] != (h, w):
            m = F.interpolate(m, size=(h, w), mode="bilinear", align_corners=False)
        maps.append(m)
    return torch.cat(maps, dim=1)


def fused_contrast_distance(maps: torch.Tensor) -> torch.Tensor:
    """The refined contrast distance map: the maximum over the scales.

    Args:
        maps: (N, S, H, W) float from :func:`contrast_distance_maps`.

    Returns:
        (N, H, W) float.
    """
    if not isinstance(maps, torch.Tensor) or maps.ndim != 4:
        raise ValueError(
            f"fused_contrast_distance: maps must be a (N, S, H, W) tensor, got {type(maps).__name__}"
            + (f" of shape {tuple(maps.shape)}" if isinstance(maps, torch.Tensor) else "")
        )
    return maps.amax(dim=1)


def tnud_decision(
    fused: torch.Tensor,
    threshold: float = TNUD_CONTRAST_DISTANCE_THRESHOLD,
    max_fraction: float = 0.0,
) -> torch.Tensor:
    """Uniform / non-uniform from refined contrast distance maps (or crops of them).

    Args:
        fused: (N, H, W) float, refined maps (:func:`fused_contrast_distance`).
        threshold: contrast distance above which a pixel counts as non-uniform (0.5).
        max_fraction: a map is uniform while at most this fraction of its pixels exceed
            ``threshold`` (0: uniform iff no pixel exceeds it).

    Returns:
        (N,) bool, True where uniform.
    """
    if not isinstance(fused, torch.Tensor) or fused.ndim != 3:
        raise ValueError(
            "tnud_decision: fused must be a (N, H, W) tensor, got "
            + (
                f"shape {tuple(fused.shape)}"
                if isinstance(fused, torch.Tensor)
                else type(fused).__name__
            )
        )
    if not 0.0 <= max_fraction < 1.0:
        raise ValueError(f"tnud_decision: max_fraction must be in [0, 1), got {max_fraction!r}")
    above = (fused > threshold).flatten(1).to(torch.float64).mean(-1)
    return above <= max_fraction


def tnud_is_uniform(
    patches: torch.Tensor,
    threshold: float = TNUD_CONTRAST_DISTANCE_THRESHOLD,
    *,
    scales: Sequence[float] = TNUD_SCALES,
    block_size_px: int = TNUD_BLOCK_SIZE_PX,
    max_fraction: float = 0.0,
) -> torch.Tensor:
    """TNUD's terrain non-uniformity detection of each patch (module docstring).

    Args:
        patches: (N, 3, h, w) uint8 or float sRGB in [0, 1]; each patch is its own image I.
        threshold: contrast distance threshold (TNUD: 0.5).
        scales: resize factors (TNUD: 1, 1/2, 1/4).
        block_size_px: block side w.
        max_fraction: see :func:`tnud_decision`.

    Returns:
        (N,) bool, True where the patch is uniform.
    """
    maps = contrast_distance_maps(patches, scales, block_size_px)
    return tnud_decision(fused_contrast_distance(maps), threshold, max_fraction)
