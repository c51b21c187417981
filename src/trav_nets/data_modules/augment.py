"""Photometric (and scale) augmentation of RGB ground patches, for lighting robustness.

Seed 000 notes that "a patch of grass in shade can very well look like a patch of dark
soil": a terrain classifier trained on a few sunny afternoons must be told that
brightness, contrast, colour cast and cast shadows are not terrain. The transforms here
are ``torchvision.transforms.v2`` transforms on RGB images ``(3, H, W)`` or
``(N, 3, H, W)``, uint8 in [0, 255] or floating point in [0, 1], applied **before**
:func:`trav_nets.nets.patch_cnn.normalise_rgb` (darkening multiplies intensities, which
only means something while black is 0).

:func:`photometric_augmentation` builds the whole pipeline; the data module calls it once
and applies the result to each training sample in ``__getitem__`` (so that every sample
draws its own factors: torchvision's colour jitter draws one set of factors per call,
shared by all images of a batch tensor, whereas :class:`RandomCastShadow` and
:class:`RandomZoom` draw per image). Randomness comes from torch's global generator, which
``DataLoader`` seeds differently in each worker; ``torch.manual_seed`` makes a sequence of
calls repeatable.
"""

from __future__ import annotations

import math
from typing import Any

import torch
import torch.nn.functional as F
from torchvision import tv_tensors
from torchvision.transforms import v2


def _check_images(images: torch.Tensor, name: str) -> None:
    if images.dim() not in (3, 4) or images.shape[-3] != 3:
        raise ValueError(
            f"{name}: expected RGB images (3, H, W) or (N, 3, H, W), got shape "
            f"{tuple(images.shape)}"
        )


def _check_range(value: tuple[float, float], name: str, lo: float, hi: float) -> tuple:
    a, b = (float(v) for v in value)
    if not lo <= a <= b <= hi:
        raise ValueError(f"{name}: expected ({lo:g} <= lo <= hi <= {hi:g}), got {value}")
    return a, b


def _like(result: torch.Tensor, inpt: torch.Tensor) -> torch.Tensor:
    """``result`` as the same tensor type as ``inpt`` (a tv_tensors.Image stays one)."""
    if isinstance(inpt, tv_tensors.TVTensor):
        return tv_tensors.wrap(result, like=inpt)
    return result


def half_plane_mask(
    height: int, width: int, angle_rad: float, point_xy: tuple[float, float], edge_px: float
) -> torch.Tensor:
    """Soft mask of the half-plane on the positive side of a line through ``point_xy``.

    With ``d = (x - x0) cos(angle) + (y - y0) sin(angle)`` the signed distance (pixels) of
    pixel centre ``(x, y)`` (x along columns, y along rows) to the line, the mask is
    ``clamp(0.5 + d / edge_px, 0, 1)``: 1 in the shadow, 0 outside, a linear ramp
    ``edge_px`` wide across the edge (a hard edge when ``edge_px`` is 0).

    Returns:
        (H, W) float32 in [0, 1].
    """
    y = torch.arange(int(height), dtype=torch.float32)[:, None]
    x = torch.arange(int(width), dtype=torch.float32)[None, :]
    d = (x - point_xy[0]) * math.cos(angle_rad) + (y - point_xy[1]) * math.sin(angle_rad)
    return (0.5 + d / max(float(edge_px), 1e-6)).clamp(0.0, 1.0)


def cast_shadow(image: torch.Tensor, mask: torch.Tensor, strength: float) -> torch.Tensor:
    """Darken ``image`` by ``1 - strength * mask``.

    Args:
        image: (3, H, W) RGB, uint8 or floating point.
        mask: (H, W) in [0, 1], 1 in the shadow.
        strength: fraction of the light the shadow removes, in [0, 1].

    Returns:
        Same shape and dtype (uint8 rounded to the nearest level).
    """
    out = image.to(torch.float32) * (1.0 - float(strength) * mask.to(image.device))
    if image.is_floating_point():
        return out.to(image.dtype)
    return out.round_().clamp_(0, 255).to(image.dtype)


class RandomCastShadow(v2.Transform):
    """With probability ``p`` per image, a cast shadow: a half-plane darkened by a factor.

    For each image independently: a line through a uniform random point of the image at a
    uniform random angle; the pixels on one side are multiplied by ``1 - s`` with ``s``
    uniform in ``strength``, across a soft edge whose width is uniform in
    ``[0, edge_fraction * min(H, W)]`` pixels (:func:`half_plane_mask`).

    Args:
        p: probability that an image gets a shadow.
        strength: (lo, hi) fraction of the light removed, 0 <= lo <= hi <= 1.
        edge_fraction: largest edge width as a fraction of the image's shorter side.
    """

    def __init__(
        self, p: float = 0.5, strength: tuple[float, float] = (0.3, 0.7), edge_fraction=0.2
    ) -> None:
        super().__init__()
        self.p = _check_range((p, p), "RandomCastShadow: p", 0.0, 1.0)[0]
        self.strength = _check_range(strength, "RandomCastShadow: strength", 0.0, 1.0)
        self.edge_fraction = _check_range(
            (edge_fraction, edge_fraction), "RandomCastShadow: edge_fraction", 0.0, 10.0
        )[0]

    def make_params(self, flat_inputs: list[Any]) -> dict[str, Any]:
        """Per image: ``angle_rad``, ``point_xy``, ``edge_px``, ``strength`` (0: no shadow)."""
        image = next(x for x in flat_inputs if isinstance(x, torch.Tensor))
        _check_images(image, "RandomCastShadow")
        n = image.shape[0] if image.dim() == 4 else 1
        h, w = image.shape[-2], image.shape[-1]
        lo, hi = self.strength
        u = torch.rand(n, 6)
        shadows = []
        for r in u.tolist():
            s = lo + (hi - lo) * r[0] if r[1] < self.p else 0.0
            shadows.append(
                {
                    "strength": s,
                    "angle_rad": 2 * math.pi * r[2],
                    "point_xy": (r[3] * (w - 1), r[4] * (h - 1)),
                    "edge_px": r[5] * self.edge_fraction * min(h, w),
                }
            )
        return {"shadows": shadows}

    def transform(self, inpt: Any, params: dict[str, Any]) -> Any:
        if not isinstance(inpt, torch.Tensor) or inpt.dim() not in (3, 4):
            return inpt
        _check_images(inpt, "RandomCastShadow")
        images = inpt if inpt.dim() == 4 else inpt[None]
        h, w = images.shape[-2], images.shape[-1]
        out = []
        for image, s in zip(images, params["shadows"]):
            if s["strength"] <= 0.0:
                out.append(image)
                continue
            mask = half_plane_mask(h, w, s["angle_rad"], s["point_xy"], s["edge_px"])
            out.append(cast_shadow(image, mask, s["strength"]))
        result = torch.stack(out)
        return _like(result if inpt.dim() == 4 else result[0], inpt)


def zoom(image: torch.Tensor, factor: float) -> torch.Tensor:
    """Scale ``image`` about its centre by ``factor``, keeping its size.

    Bilinear resampling (antialiased when shrinking) to ``round(factor * H) x
    round(factor * W)``, then a centre crop (factor > 1) or reflection padding
    (factor < 1) back to ``H x W``.

    Args:
        image: (3, H, W) or (N, 3, H, W), uint8 or floating point.
        factor: > 0, 1 leaves the image unchanged.

    Returns:
        Same shape and dtype.
    """
    h, w = image.shape[-2], image.shape[-1]
    size = [max(1, round(factor * h)), max(1, round(factor * w))]
    if size == [h, w]:
        return image
    out = v2.functional.resize(image, size, antialias=True)
    top, left = (size[0] - h) // 2, (size[1] - w) // 2
    if top >= 0 and left >= 0:
        return out[..., top : top + h, left : left + w]
    pad = [-left, w - size[1] + left, -top, h - size[0] + top]  # left, right, top, bottom
    x = out.to(torch.float32) if not out.is_floating_point() else out
    squeeze = x.dim() == 3
    x = F.pad(x[None] if squeeze else x, [max(p, 0) for p in pad], mode="reflect")
    x = x[0] if squeeze else x
    return x.to(image.dtype) if not image.is_floating_point() else x


class RandomZoom(v2.Transform):
    """Scale each image about its centre by a factor uniform in ``scale`` (:func:`zoom`).

    A net trained on rectified patches of a fixed ground resolution then tolerates the
    change of scale across a raw camera frame (near ground larger, far ground smaller).

    Args:
        scale: (lo, hi) zoom factors, 0.4 <= lo <= hi <= 4, e.g. (0.7, 1.4) (below 0.4 the
            reflection padding would be wider than the shrunk image).
    """

    def __init__(self, scale: tuple[float, float] = (0.7, 1.4)) -> None:
        super().__init__()
        self.scale = _check_range(scale, "RandomZoom: scale", 0.4, 4.0)

    def make_params(self, flat_inputs: list[Any]) -> dict[str, Any]:
        image = next(x for x in flat_inputs if isinstance(x, torch.Tensor))
        n = image.shape[0] if image.dim() == 4 else 1
        lo, hi = self.scale
        return {"factors": (lo + (hi - lo) * torch.rand(n)).tolist()}

    def transform(self, inpt: Any, params: dict[str, Any]) -> Any:
        if not isinstance(inpt, torch.Tensor) or inpt.dim() not in (3, 4):
            return inpt
        _check_images(inpt, "RandomZoom")
        images = inpt.as_subclass(torch.Tensor)
        if inpt.dim() == 3:
            return _like(zoom(images, params["factors"][0]), inpt)
        return _like(torch.stack([zoom(x, f) for x, f in zip(images, params["factors"])]), inpt)


def photometric_augmentation(
    brightness: float = 0.4,
    contrast: float = 0.4,
    saturation: float = 0.4,
    hue: float = 0.05,
    shadow_p: float = 0.5,
    shadow_strength: tuple[float, float] = (0.3, 0.7),
    scale: tuple[float, float] | None = (0.7, 1.4),
) -> v2.Transform:
    """The training augmentation of RGB ground patches (module docstring).

    In order: optional :class:`RandomZoom` (``scale``), ``v2.ColorJitter`` (brightness,
    contrast and saturation factors uniform in ``[1 - x, 1 + x]``, hue shift uniform in
    ``[-hue, hue]``, applied in a random order) and :class:`RandomCastShadow`
    (``shadow_p``, ``shadow_strength``).

    Args:
        brightness, contrast, saturation: jitter strengths >= 0 (0: off).
        hue: hue jitter in [0, 0.5] (0: off).
        shadow_p: probability of a cast shadow per image.
        shadow_strength: (lo, hi) fraction of the light the shadow removes ((0, 0): off).
        scale: (lo, hi) zoom factors, or None for no zoom.

    Returns:
        A transform of (3, H, W) or (N, 3, H, W) uint8 / float-in-[0, 1] RGB images that
        keeps shape and dtype; all strengths zero and ``scale=None`` give the identity.
    """
    for name, value in (("brightness", brightness), ("contrast", contrast)):
        if float(value) < 0:
            raise ValueError(f"photometric_augmentation: {name} must be >= 0, got {value}")
    if float(saturation) < 0:
        raise ValueError(f"photometric_augmentation: saturation must be >= 0, got {saturation}")
    if not 0.0 <= float(hue) <= 0.5:
        raise ValueError(f"photometric_augmentation: hue must be in [0, 0.5], got {hue}")
    steps: list[v2.Transform] = []
    if scale is not None:
        steps.append(RandomZoom(scale))
    steps.append(
        v2.ColorJitter(
            brightness=float(brightness),
            contrast=float(contrast),
            saturation=float(saturation),
            hue=float(hue),
        )
    )
    steps.append(RandomCastShadow(shadow_p, shadow_strength))
    return v2.Compose(steps)
