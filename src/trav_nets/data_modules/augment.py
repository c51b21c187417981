"""Photometric (scale and mirror) augmentation of RGB ground patches, for lighting robustness.

Sarvadevabhatla notes that "a patch of grass in shade can very well look like a patch of dark
soil": a terrain classifier trained on a few sunny afternoons must be told that
brightness, contrast, colour cast and cast shadows are not terrain. The transforms here
are ``torchvision.transforms.v2`` transforms on RGB images ``(3, H, W)`` or
``(N, 3, H, W)``, uint8 in [0, 255] or floating point in [0, 1], applied **before**
:func:`trav_nets.nets.patch_cnn.normalise_rgb` (darkening multiplies intensities, which
only means something while black is 0).

:func:`photometric_augmentation` builds the whole pipeline; the data module calls it once
and applies the result to each training sample in ``__getitem__`` (so that every sample
draws its own factors: torchvision's colour jitter draws one set of factors per call,
shared by all images of a batch tensor, whereas :class:`RandomExposure`,
:class:`RandomIlluminant`, :class:`RandomCastShadow`, :class:`RandomZoom` and
:class:`RandomMirror` draw per image).
Randomness comes from torch's global generator, which ``DataLoader`` seeds differently in
each worker; ``torch.manual_seed`` makes a sequence of calls repeatable.

A per-pixel class map given beside the image as a ``tv_tensors.Mask`` (``transform(image,
mask)``, ``(H, W)``, or ``(N, H, W)`` beside a batch; ``data.class_labels=cells``) follows
the geometric transforms, :class:`RandomZoom` (nearest neighbour, the same reflection
padding) and :class:`RandomMirror`, and passes the photometric ones unchanged: each pixel
keeps the class of the ground it shows.
"""

from __future__ import annotations

import math
from typing import Any

import torch
import torch.nn.functional as F
from torchvision import tv_tensors
from torchvision.transforms import v2

from trav_nets.nets.patch_cnn import check_margin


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


def _check_value(value: float, name: str, lo: float, hi: float) -> float:
    v = float(value)
    if not lo <= v <= hi:
        raise ValueError(f"{name}: expected {lo:g} <= value <= {hi:g}, got {value}")
    return v


def _scale_channels(image: torch.Tensor, factor: torch.Tensor) -> torch.Tensor:
    """``image`` times ``factor`` (broadcast over (3, H, W)), saturating like a camera:
    floating point clipped to [0, 1], uint8 rounded to the nearest level in [0, 255]."""
    out = image.to(torch.float32) * factor
    if image.is_floating_point():
        return out.clamp_(0.0, 1.0).to(image.dtype)
    return out.round_().clamp_(0, 255).to(image.dtype)


def _images_of(flat_inputs: list[Any]) -> tuple[torch.Tensor, int]:
    """The first tensor among a transform's inputs and how many images it holds (1 for a
    (3, H, W) image, N for an (N, 3, H, W) batch)."""
    image = next(
        x for x in flat_inputs if isinstance(x, torch.Tensor) and not isinstance(x, tv_tensors.Mask)
    )
    return image, image.shape[0] if image.dim() == 4 else 1


def _is_image(inpt: Any) -> bool:
    """Whether a transform's input is an image (batch) for the photometric transforms to
    change: a tensor of 3 or 4 dimensions that is not a class mask."""
    return (
        isinstance(inpt, torch.Tensor)
        and not isinstance(inpt, tv_tensors.Mask)
        and inpt.dim() in (3, 4)
    )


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


def stripe_mask(
    height: int,
    width: int,
    angle_rad: float,
    point_xy: tuple[float, float],
    edge_px: float,
    stripe_px: float,
) -> torch.Tensor:
    """Soft mask of a stripe ``stripe_px`` wide: the shadow of a trunk, pole or sapling.

    The product of two opposite :func:`half_plane_mask` es: the positive side of the line
    through ``point_xy`` and the negative side of the parallel line ``stripe_px`` further
    along the normal ``(cos(angle), sin(angle))``.

    Returns:
        (H, W) float32 in [0, 1].
    """
    far = (
        point_xy[0] + stripe_px * math.cos(angle_rad),
        point_xy[1] + stripe_px * math.sin(angle_rad),
    )
    return half_plane_mask(height, width, angle_rad, point_xy, edge_px) * half_plane_mask(
        height, width, angle_rad + math.pi, far, edge_px
    )


def flatten_shading(
    image: torch.Tensor, amount: torch.Tensor | float, sigma_px: float
) -> torch.Tensor:
    """Remove the fraction ``amount`` of ``image``'s fine shading detail, in log intensity.

    A surface lit by the sun shows its relief: ``I = albedo (ambient + sun cos(theta))``,
    and under a low sun the ``cos(theta)`` term of stones and tufts dominates the fine
    texture. In a cast shadow only the (near-isotropic) sky light is left, and that detail
    fades. With ``L = log(I + e)`` (``e`` one grey level, so that black stays finite) and
    ``B`` the Gaussian blur of ``L`` at ``sigma_px``, the result is
    ``exp(L - amount (L - B)) - e``: the local geometric mean is kept, the detail around it
    scaled by ``1 - amount`` (0: unchanged; 1: only the blurred image is left).

    Args:
        image: (3, H, W) RGB, uint8 or floating point in [0, 1].
        amount: scalar, or (H, W) per pixel (a shadow's mask times its amount), in [0, 1].
        sigma_px: the blur's standard deviation in pixels, > 0 (detail finer than about
            ``2 pi sigma_px`` is flattened).

    Returns:
        (3, H, W) float32 in [0, 1] (not yet rounded: :func:`cast_shadow` rounds once).
    """
    x = image.to(torch.float32)
    if not image.is_floating_point():
        x = x / 255.0
    eps = 1.0 / 255.0
    log_i = torch.log(x + eps)
    # the sampled Gaussian over 3 sigma (within the image), separably, reflected at the borders
    radius = min(max(1, math.ceil(3.0 * float(sigma_px))), min(x.shape[-2:]) - 1)
    j = torch.arange(-radius, radius + 1, dtype=torch.float32, device=image.device)
    k = torch.exp(-0.5 * (j / float(sigma_px)) ** 2)
    k = (k / k.sum()).expand(x.shape[0], 1, 1, -1)
    padded = F.pad(log_i[None], (radius, radius, radius, radius), mode="reflect")
    blurred = F.conv2d(padded, k, groups=x.shape[0])
    blurred = F.conv2d(blurred, k.transpose(-1, -2), groups=x.shape[0])[0]
    a = torch.as_tensor(amount, dtype=torch.float32, device=image.device)
    return (torch.exp(log_i - a * (log_i - blurred)) - eps).clamp_(0.0, 1.0)


def cast_shadow(
    image: torch.Tensor,
    mask: torch.Tensor,
    strength: float | tuple[float, float, float],
    flatten: float = 0.0,
    sigma_px: float = 6.0,
) -> torch.Tensor:
    """Darken ``image`` by ``1 - strength * mask``; with ``flatten`` > 0, also fade the fine
    shading detail in the shadow (:func:`flatten_shading` by ``flatten * mask``).

    Args:
        image: (3, H, W) RGB, uint8 or floating point.
        mask: (H, W) in [0, 1], 1 in the shadow.
        strength: fraction of the light the shadow removes, in [0, 1]: one for all channels,
            or one per channel (R, G, B; a shadow lit by the blue sky keeps more blue).
        flatten: fraction of the fine shading detail the shadow removes, in [0, 1].
        sigma_px: the scale of that detail (:func:`flatten_shading`).

    Returns:
        Same shape and dtype (uint8 rounded to the nearest level).
    """
    s = torch.as_tensor(strength, dtype=torch.float32, device=image.device).reshape(-1, 1, 1)
    mask = mask.to(image.device)
    if float(flatten) <= 0.0:
        return _scale_channels(image, 1.0 - s * mask)
    out = flatten_shading(image, float(flatten) * mask, sigma_px) * (1.0 - s * mask)
    if image.is_floating_point():
        return out.clamp_(0.0, 1.0).to(image.dtype)
    return (out * 255.0).round_().clamp_(0, 255).to(image.dtype)


class RandomCastShadow(v2.Transform):
    """With probability ``p`` per image, a cast shadow darkening part of it.

    For each image independently: a line through a uniform random point of the image at a
    uniform random angle; the pixels on one side (or, with probability ``stripe_p``, in a
    stripe between that line and a parallel one, :func:`stripe_mask`, whose width is
    uniform in ``stripe_width`` times the shorter side: the shadow of a trunk; or, with
    probability ``whole_p``, the whole image: the shade of a building or a canopy that the
    robot drives in) are multiplied by ``1 - s`` with ``s`` uniform in ``strength``,
    across a soft edge whose width is uniform in ``[0, edge_fraction * min(H, W)]`` pixels
    (:func:`half_plane_mask`). With ``tint`` > 0 the strength differs per channel,
    ``s_c = clip(s * (1 + tint * u_c), 0, 1)`` with ``u_c`` uniform in [-1, 1]: the light
    left in a shadow (the sky's) has another colour than the light it blocks (the sun's).
    With ``flatten`` (lo, hi) above zero, the shadow also removes a fraction uniform in
    ``flatten`` of the fine shading detail under it (:func:`flatten_shading` at
    ``sigma_px``): the relief that the low sun drew and the sky light does not.

    Args:
        p: probability that an image gets a shadow.
        strength: (lo, hi) fraction of the light removed, 0 <= lo <= hi <= 1.
        edge_fraction: largest edge width as a fraction of the image's shorter side.
        tint: relative spread of the strength between channels, in [0, 1] (0: grey shadows).
        stripe_p: probability that a shadow is a stripe rather than a half-plane.
        stripe_width: (lo, hi) stripe width as a fraction of the shorter side, in (0, 2].
        whole_p: probability that a shadow that is not a stripe covers the whole image.
        flatten: (lo, hi) fraction of the fine shading detail removed, in [0, 1]
            ((0, 0): none, and the shadows draw exactly the random numbers they drew before
            the option existed).
        sigma_px: scale of that detail in pixels (:func:`flatten_shading`), > 0.
    """

    def __init__(
        self,
        p: float = 0.5,
        strength: tuple[float, float] = (0.3, 0.7),
        edge_fraction: float = 0.2,
        tint: float = 0.0,
        stripe_p: float = 0.0,
        stripe_width: tuple[float, float] = (0.1, 0.5),
        whole_p: float = 0.0,
        flatten: tuple[float, float] = (0.0, 0.0),
        sigma_px: float = 6.0,
    ) -> None:
        super().__init__()
        self.p = _check_value(p, "RandomCastShadow: p", 0.0, 1.0)
        self.strength = _check_range(strength, "RandomCastShadow: strength", 0.0, 1.0)
        self.edge_fraction = _check_value(
            edge_fraction, "RandomCastShadow: edge_fraction", 0.0, 10.0
        )
        self.tint = _check_value(tint, "RandomCastShadow: tint", 0.0, 1.0)
        self.stripe_p = _check_value(stripe_p, "RandomCastShadow: stripe_p", 0.0, 1.0)
        self.stripe_width = _check_range(stripe_width, "RandomCastShadow: stripe_width", 0.0, 2.0)
        if self.stripe_width[0] <= 0.0:
            raise ValueError(
                f"RandomCastShadow: stripe_width must be > 0, got {tuple(stripe_width)}"
            )
        self.whole_p = _check_value(whole_p, "RandomCastShadow: whole_p", 0.0, 1.0)
        self.flatten = _check_range(flatten, "RandomCastShadow: flatten", 0.0, 1.0)
        self.sigma_px = _check_value(sigma_px, "RandomCastShadow: sigma_px", 1e-3, 1e3)

    def make_params(self, flat_inputs: list[Any]) -> dict[str, Any]:
        """Per image: ``angle_rad``, ``point_xy``, ``edge_px``, ``strength`` (R, G, B; all
        0: no shadow), ``stripe_px`` (0: not a stripe), ``whole`` (the whole image in the
        shadow) and ``flatten`` (the fraction of shading detail removed)."""
        image, n = _images_of(flat_inputs)
        _check_images(image, "RandomCastShadow")
        h, w = image.shape[-2], image.shape[-1]
        lo, hi = self.strength
        wlo, whi = self.stripe_width
        flo, fhi = self.flatten
        u = torch.rand(n, 11)
        # the options added later draw their numbers after, and only when on
        extra = torch.rand(n, 2) if (self.whole_p > 0.0 or fhi > 0.0) else torch.ones(n, 2)
        shadows = []
        for r, (r_whole, r_flat) in zip(u.tolist(), extra.tolist()):
            s = lo + (hi - lo) * r[0] if r[1] < self.p else 0.0
            per_channel = tuple(
                min(max(s * (1.0 + self.tint * (2.0 * v - 1.0)), 0.0), 1.0) for v in r[6:9]
            )
            stripe = (wlo + (whi - wlo) * r[10]) * min(h, w) if r[9] < self.stripe_p else 0.0
            shadows.append(
                {
                    "strength": per_channel,
                    "angle_rad": 2 * math.pi * r[2],
                    "point_xy": (r[3] * (w - 1), r[4] * (h - 1)),
                    "edge_px": r[5] * self.edge_fraction * min(h, w),
                    "stripe_px": stripe,
                    "whole": stripe == 0.0 and r_whole < self.whole_p,
                    "flatten": flo + (fhi - flo) * r_flat if fhi > 0.0 else 0.0,
                }
            )
        return {"shadows": shadows}

    def transform(self, inpt: Any, params: dict[str, Any]) -> Any:
        if not _is_image(inpt):  # class masks pass unchanged
            return inpt
        _check_images(inpt, "RandomCastShadow")
        images = inpt if inpt.dim() == 4 else inpt[None]
        h, w = images.shape[-2], images.shape[-1]
        out = []
        for image, s in zip(images, params["shadows"]):
            if max(s["strength"]) <= 0.0:
                out.append(image)
                continue
            if s.get("whole", False):
                mask = torch.ones(h, w)
            elif s["stripe_px"] > 0.0:
                mask = stripe_mask(
                    h, w, s["angle_rad"], s["point_xy"], s["edge_px"], s["stripe_px"]
                )
            else:
                mask = half_plane_mask(h, w, s["angle_rad"], s["point_xy"], s["edge_px"])
            out.append(
                cast_shadow(image, mask, s["strength"], s.get("flatten", 0.0), self.sigma_px)
            )
        result = torch.stack(out)
        return _like(result if inpt.dim() == 4 else result[0], inpt)


def illuminate(image: torch.Tensor, gains: tuple[float, float, float]) -> torch.Tensor:
    """Multiply each channel of ``image`` by its gain (the von Kries model of a change of
    illuminant colour), saturating like a camera: uint8 at 255, floating point at 1.

    Args:
        image: (3, H, W) RGB, uint8 or floating point in [0, 1].
        gains: (R, G, B) gains > 0.

    Returns:
        Same shape and dtype (uint8 rounded to the nearest level).
    """
    g = torch.as_tensor(gains, dtype=torch.float32, device=image.device).reshape(3, 1, 1)
    return _scale_channels(image, g)


def _illuminate_each(inpt: Any, gains: list, name: str) -> Any:
    """``inpt`` (an image (3, H, W) or a batch (N, 3, H, W)) with image i under its channel
    gains ``gains[i]`` (:func:`illuminate`); class masks pass unchanged."""
    if not _is_image(inpt):
        return inpt
    _check_images(inpt, name)
    images = inpt.as_subclass(torch.Tensor)
    if inpt.dim() == 3:
        return _like(illuminate(images, gains[0]), inpt)
    return _like(torch.stack([illuminate(x, g) for x, g in zip(images, gains)]), inpt)


class RandomIlluminant(v2.Transform):
    """Per image, a random illuminant colour: channel gains ``exp(u_c)``, ``u_c`` uniform in
    ``[-log_gain, log_gain]`` independently for R, G and B (:func:`illuminate`).

    A warm low sun, a blue sky and a camera's white balance change the colour of the light
    by a diagonal map of RGB to first order (von Kries); ``ColorJitter``'s hue rotation
    does not model it. Brightness is left to ``ColorJitter``.

    Args:
        log_gain: largest natural-log gain per channel, in [0, 1] (0.1: about +-10 %).
    """

    def __init__(self, log_gain: float = 0.1) -> None:
        super().__init__()
        self.log_gain = _check_value(log_gain, "RandomIlluminant: log_gain", 0.0, 1.0)

    def make_params(self, flat_inputs: list[Any]) -> dict[str, Any]:
        image, n = _images_of(flat_inputs)
        _check_images(image, "RandomIlluminant")
        u = (2.0 * torch.rand(n, 3) - 1.0) * self.log_gain
        return {"gains": torch.exp(u).tolist()}

    def transform(self, inpt: Any, params: dict[str, Any]) -> Any:
        return _illuminate_each(inpt, params["gains"], "RandomIlluminant")


class RandomExposure(v2.Transform):
    """Per image, a random exposure: one gain ``2 ** u`` for all three channels, ``u``
    uniform in ``[lo, hi]`` stops (:func:`illuminate` with equal gains, saturating).

    Light falls on the ground as a factor: the same gravel is several times darker in a
    building's shade than in the sun, and a camera's exposure moves every pixel by one
    factor too. ``ColorJitter``'s brightness factor is uniform in ``[1 - b, 1 + b]``, so it
    rarely darkens by more than half (``b = 0.4``: never below 0.6); a gain uniform in
    stops darkens and brightens alike, by up to ``2 ** -lo`` and ``2 ** hi`` times, so
    that a net cannot tell a terrain by how bright it is within that range.

    Args:
        stops: (lo, hi) range of ``u``, each in [-4, 4] ((0, 0): the identity).
    """

    def __init__(self, stops: tuple[float, float] = (-1.0, 1.0)) -> None:
        super().__init__()
        self.stops = _check_range(stops, "RandomExposure: stops", -4.0, 4.0)

    def make_params(self, flat_inputs: list[Any]) -> dict[str, Any]:
        image, n = _images_of(flat_inputs)
        _check_images(image, "RandomExposure")
        lo, hi = self.stops
        u = lo + (hi - lo) * torch.rand(n)
        return {"gains": torch.exp2(u).tolist()}

    def transform(self, inpt: Any, params: dict[str, Any]) -> Any:
        gains = [(g, g, g) for g in params["gains"]]
        return _illuminate_each(inpt, gains, "RandomExposure")


def zoom(image: torch.Tensor, factor: float, nearest: bool = False) -> torch.Tensor:
    """Scale ``image`` about its centre by ``factor``, keeping its size.

    Bilinear resampling (antialiased when shrinking) to ``round(factor * H) x
    round(factor * W)``, then a centre crop (factor > 1) or reflection padding
    (factor < 1) back to ``H x W``. With ``nearest``, nearest-neighbour resampling on the
    same pixel grid (``NEAREST_EXACT``: output pixel centre ``i`` reads input
    ``(i + 0.5) / factor - 0.5``, as the bilinear one does), for class maps.

    Args:
        image: (3, H, W) or (N, 3, H, W), uint8 or floating point; with ``nearest`` any
            (..., H, W) tensor (a class map).
        factor: > 0, 1 leaves the image unchanged.
        nearest: nearest-neighbour resampling.

    Returns:
        Same shape and dtype.
    """
    h, w = image.shape[-2], image.shape[-1]
    size = [max(1, round(factor * h)), max(1, round(factor * w))]
    if size == [h, w]:
        return image
    if nearest:  # through float32 (1-channel images): torch resizes no int8 / int64
        plain = image.as_subclass(torch.Tensor)
        x = plain.reshape(-1, 1, h, w).to(torch.float32)
        x = v2.functional.resize(x, size, interpolation=v2.InterpolationMode.NEAREST_EXACT)
        return _centre_crop_or_reflect(x, h, w).reshape(plain.shape).to(image.dtype)
    out = v2.functional.resize(image, size, antialias=True)
    return _centre_crop_or_reflect(out, h, w)


def _centre_crop_or_reflect(out: torch.Tensor, h: int, w: int) -> torch.Tensor:
    """``out`` (..., H', W'), resized from an ``h x w`` image, back to ``h x w`` about its
    centre: cropped when larger, reflection-padded (through float32) when smaller."""
    top, left = (out.shape[-2] - h) // 2, (out.shape[-1] - w) // 2
    if top >= 0 and left >= 0:
        return out[..., top : top + h, left : left + w]
    pad = [-left, w - out.shape[-1] + left, -top, h - out.shape[-2] + top]  # l, r, t, b
    x = out.to(torch.float32) if not out.is_floating_point() else out
    squeeze = x.dim() == 3
    x = F.pad(x[None] if squeeze else x, [max(p, 0) for p in pad], mode="reflect")
    x = x[0] if squeeze else x
    return x.to(out.dtype) if not out.is_floating_point() else x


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
        _, n = _images_of(flat_inputs)
        lo, hi = self.scale
        return {"factors": (lo + (hi - lo) * torch.rand(n)).tolist()}

    def transform(self, inpt: Any, params: dict[str, Any]) -> Any:
        if isinstance(inpt, tv_tensors.Mask):  # class maps: (H, W), or (N, H, W) of a batch
            plain, f = inpt.as_subclass(torch.Tensor), params["factors"]
            if plain.dim() == 2:
                return _like(zoom(plain, f[0], nearest=True), inpt)
            return _like(torch.stack([zoom(m, g, nearest=True) for m, g in zip(plain, f)]), inpt)
        if not _is_image(inpt):
            return inpt
        _check_images(inpt, "RandomZoom")
        images = inpt.as_subclass(torch.Tensor)
        if inpt.dim() == 3:
            return _like(zoom(images, params["factors"][0]), inpt)
        return _like(torch.stack([zoom(x, f) for x, f in zip(images, params["factors"])]), inpt)


class RandomMirror(v2.Transform):
    """Mirror each image left-right (its columns reversed) with probability ``p``.

    A rectified ground patch has row 0 at the far (forward) edge and column 0 at the left
    (:mod:`trav_nets.labels.footprint`); mirroring it about the forward axis gives the
    patch of the mirrored ground seen by the same camera, which is mounted on the robot's
    centre line: the perspective blur (along the forward axis, strongest at the far edge)
    stays where it was. Terrain appearance has no left or right, so this doubles the
    patches without showing the net an image its camera cannot take. (A top-bottom flip
    or a quarter turn would move the blur, and are not offered.)

    Args:
        p: probability in [0, 1] of mirroring an image.
    """

    def __init__(self, p: float = 0.5) -> None:
        super().__init__()
        self.p = _check_value(p, "RandomMirror: p", 0.0, 1.0)

    def make_params(self, flat_inputs: list[Any]) -> dict[str, Any]:
        _, n = _images_of(flat_inputs)
        return {"mirror": torch.rand(n) < self.p}

    def transform(self, inpt: Any, params: dict[str, Any]) -> Any:
        if isinstance(inpt, tv_tensors.Mask):  # class maps: (H, W), or (N, H, W) of a batch
            plain, mirror = inpt.as_subclass(torch.Tensor), params["mirror"]
            if plain.dim() == 2:
                return _like(plain.flip(-1) if bool(mirror[0]) else plain, inpt)
            return _like(torch.where(mirror[:, None, None], plain.flip(-1), plain), inpt)
        if not _is_image(inpt):
            return inpt
        _check_images(inpt, "RandomMirror")
        images = inpt.as_subclass(torch.Tensor)
        mirror = params["mirror"]
        if inpt.dim() == 3:
            return _like(images.flip(-1) if bool(mirror[0]) else images, inpt)
        return _like(torch.where(mirror[:, None, None, None], images.flip(-1), images), inpt)


def photometric_augmentation(
    brightness: float = 0.4,
    contrast: float = 0.4,
    saturation: float = 0.4,
    hue: float = 0.05,
    shadow_p: float = 0.5,
    shadow_strength: tuple[float, float] = (0.3, 0.9),
    scale: tuple[float, float] | None = (0.7, 1.4),
    illuminant: float = 0.1,
    shadow_tint: float = 0.2,
    shadow_stripe_p: float = 0.3,
    mirror_p: float = 0.0,
    shadow_whole_p: float = 0.0,
    shadow_flatten: tuple[float, float] = (0.0, 0.0),
    shadow_flatten_sigma_px: float = 6.0,
    exposure_stops: tuple[float, float] = (0.0, 0.0),
) -> v2.Transform:
    """The training augmentation of RGB ground patches (module docstring); the defaults
    are ``conf/data/terrain_image.yaml``'s.

    In order: optional :class:`RandomMirror` (``mirror_p``), optional
    :class:`RandomZoom` (``scale``), ``v2.ColorJitter`` (brightness,
    contrast and saturation factors uniform in ``[1 - x, 1 + x]``, hue shift uniform in
    ``[-hue, hue]``, applied in a random order), optional :class:`RandomExposure`
    (``exposure_stops``), optional :class:`RandomIlluminant`
    (``illuminant``) and :class:`RandomCastShadow` (``shadow_p``, ``shadow_strength``,
    ``shadow_tint``, ``shadow_stripe_p``, ``shadow_whole_p``, ``shadow_flatten``,
    ``shadow_flatten_sigma_px``).

    Args:
        brightness, contrast, saturation: jitter strengths >= 0 (0: off).
        hue: hue jitter in [0, 0.5] (0: off).
        shadow_p: probability of a cast shadow per image.
        shadow_strength: (lo, hi) fraction of the light the shadow removes ((0, 0): off).
        scale: (lo, hi) zoom factors, or None for no zoom.
        illuminant: largest log gain per channel of the illuminant colour (0: off).
        shadow_tint: relative spread of the shadow's strength between channels (0: grey).
        shadow_stripe_p: probability that a shadow is a stripe (a trunk's) rather than a
            half-plane.
        mirror_p: probability of mirroring an image left-right (0: off).
        shadow_whole_p: probability that a shadow (not a stripe) covers the whole image.
        shadow_flatten: (lo, hi) fraction of the fine shading detail a shadow removes
            ((0, 0): off).
        shadow_flatten_sigma_px: the scale of that detail, pixels.
        exposure_stops: (lo, hi) range, in stops, of a gain common to the three channels
            ((0, 0): off).

    Returns:
        A transform of (3, H, W) or (N, 3, H, W) uint8 / float-in-[0, 1] RGB images that
        keeps shape and dtype; all strengths and probabilities zero and ``scale=None``
        give the identity.
    """
    jitter = _colour_jitter(brightness, contrast, saturation, hue)
    steps: list[v2.Transform] = []
    if float(mirror_p) > 0.0:
        steps.append(RandomMirror(mirror_p))
    if scale is not None:
        steps.append(RandomZoom(scale))
    steps.append(jitter)
    lo, hi = _check_range(exposure_stops, "photometric_augmentation: exposure_stops", -4.0, 4.0)
    if (lo, hi) != (0.0, 0.0):
        steps.append(RandomExposure((lo, hi)))
    if float(illuminant) > 0.0:
        steps.append(RandomIlluminant(illuminant))
    steps.append(
        RandomCastShadow(
            shadow_p,
            shadow_strength,
            tint=shadow_tint,
            stripe_p=shadow_stripe_p,
            whole_p=shadow_whole_p,
            flatten=tuple(shadow_flatten),
            sigma_px=shadow_flatten_sigma_px,
        )
    )
    return v2.Compose(steps)


def _colour_jitter(
    brightness: float, contrast: float, saturation: float, hue: float
) -> v2.ColorJitter:
    """``v2.ColorJitter`` of :func:`photometric_augmentation`'s strengths, checked."""
    for name, value in (("brightness", brightness), ("contrast", contrast)):
        if float(value) < 0:
            raise ValueError(f"photometric_augmentation: {name} must be >= 0, got {value}")
    if float(saturation) < 0:
        raise ValueError(f"photometric_augmentation: saturation must be >= 0, got {saturation}")
    if not 0.0 <= float(hue) <= 0.5:
        raise ValueError(f"photometric_augmentation: hue must be in [0, 0.5], got {hue}")
    return v2.ColorJitter(
        brightness=float(brightness),
        contrast=float(contrast),
        saturation=float(saturation),
        hue=float(hue),
    )


def check_border_paste(p: float, max_frac: float) -> tuple[float, float]:
    """``(p, max_frac)`` of :func:`paste_borders` as floats, or a ValueError naming the
    data config key (``data.border_paste_p``, ``data.border_paste_max``) and the range."""
    p = _check_value(p, "data.border_paste_p", 0.0, 1.0)
    if not 0.0 <= float(max_frac) < 0.5:
        raise ValueError(f"data.border_paste_max: expected 0 <= value < 0.5, got {max_frac}")
    return p, float(max_frac)


def paste_borders(
    batch: torch.Tensor, p: float, max_frac: float = 0.4, margin_px: int = 0
) -> torch.Tensor:
    """Mixed-patch augmentation: a border strip of some patches replaced by the same strip
    of another patch of the batch.

    A patch's label is the terrain under its centre, but a patch cut near a class edge
    also shows the other class. With probability ``p`` each patch gets one strip (a side
    drawn uniformly: top, bottom, left or right) of a width drawn uniformly in
    ``(0, max_frac]`` of its side (at least one pixel) from another patch of the batch
    (drawn uniformly among the others), so the class under the centre, and with it the
    label, stays the patch's own.

    Images with a margin of ground around the patch (``margin_px`` = m, ``data.margin_px``)
    get the strip over the margin on that side plus the width drawn as a fraction of the
    patch's own side, so that the patch shows the other class as often and as deep as
    without a margin.

    Args:
        batch: (B, 3, H, W) images (any dtype); returned as a new tensor.
        p: probability per patch, in [0, 1].
        max_frac: largest strip width as a fraction of the patch's side, in [0, 0.5): the
            strip never reaches the centre pixel.
        margin_px: pixels of margin around the patch on every side of each image.
    """
    p, max_frac = check_border_paste(p, max_frac)
    if batch.ndim != 4:
        raise ValueError(
            f"paste_borders: expected (B, C, H, W) images, got shape {tuple(batch.shape)}"
        )
    out = batch.clone()
    b, _, h, w = batch.shape
    m = check_margin(batch, margin_px, "paste_borders")
    if b < 2 or p == 0.0 or max_frac == 0.0:
        return out
    chosen = torch.rand(b) < p
    donors = (torch.arange(b) + torch.randint(1, b, (b,))) % b  # never the patch itself
    sides = torch.randint(4, (b,))
    fracs = (1.0 - torch.rand(b)) * max_frac  # in (0, max_frac]
    for i in chosen.nonzero().flatten().tolist():
        side, d = int(sides[i]), int(donors[i])
        n = m + max(1, int(fracs[i] * ((h if side < 2 else w) - 2 * m)))
        rows = slice(0, n) if side == 0 else slice(h - n, h) if side == 1 else slice(0, h)
        cols = slice(0, n) if side == 2 else slice(w - n, w) if side == 3 else slice(0, w)
        out[i, :, rows, cols] = batch[d, :, rows, cols]
    return out
