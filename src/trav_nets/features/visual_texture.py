"""Sarvadevabhatla's DOOG texture features: a bank of difference-of-offset-Gaussian filters.

Sarvadevabhatla (Table 2) counts 30 "DOOG texture features [20]" and gives nothing else: no
orientations, scales, filter shape or pooling. Our reading, after Malik & Perona's
difference-of-offset-Gaussians filters:

- A kernel at scale ``sigma`` (px) and orientation ``theta`` is built from elongated
  Gaussians ``g(u, v) ~ exp(-u^2 / (2 (e sigma)^2) - (v - delta)^2 / (2 sigma^2))`` in
  coordinates rotated by theta: ``u = x cos(theta) - y sin(theta)`` along the bar,
  ``v = x sin(theta) + y cos(theta)`` across it, x = column offset, y = row offset
  (rows grow downwards, so theta turns counter-clockwise on screen), e = ``elongation``.
  Each Gaussian is sampled at pixel centres inside the square of radius
  ``ceil(truncate * max(e sigma, sigma) + |delta|)`` and normalised to sum 1.
- ``kind="even"`` (default): ``-g(delta=-sigma) + 2 g(0) - g(delta=+sigma)``, a bar
  detector (zero sum). ``kind="odd"``: ``g(delta=-sigma/2) - g(delta=+sigma/2)``, an edge
  detector.
- The default bank is even kernels at 6 orientations (0, 30, ..., 150 degrees) x 5 scales
  (sigma 0.75, 1, 1.5, 2, 3 px; e = 3, truncate = 3): 30 filters, Sarvadevabhatla's count.
- Filters run on the intensity ``(R + G + B) / 3`` as a true convolution (the kernel
  flipped, as ``scipy.ndimage.convolve``), the patch edge-replicated outwards
  (scipy's ``mode="nearest"``); the feature of a filter is the mean absolute response
  over the patch (zero-sum kernels average to about 0 otherwise).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
import torch.nn.functional as F

from trav_nets.features.visual_colour import as_float_rgb

#: Sarvadevabhatla DOOG bank (ours): scales in pixels and number of orientations; 5 x 6 = 30
DOOG_SIGMAS_PX = (0.75, 1.0, 1.5, 2.0, 3.0)
DOOG_N_ORIENTATIONS = 6
DOOG_ELONGATION = 3.0
DOOG_TRUNCATE = 3.0
DOOG_KINDS = ("even", "odd")

_OFFSETS = {"even": ((-1.0, -1.0), (0.0, 2.0), (1.0, -1.0)), "odd": ((-0.5, 1.0), (0.5, -1.0))}


def _check_kind(kind: str, fn: str) -> None:
    if kind not in _OFFSETS:
        raise ValueError(f"{fn}: kind must be one of {DOOG_KINDS}, got {kind!r}")


def doog_radius_px(
    sigma_px: float,
    kind: str = "even",
    elongation: float = DOOG_ELONGATION,
    truncate: float = DOOG_TRUNCATE,
) -> int:
    """Half-width r of :func:`doog_kernel`'s (2r + 1, 2r + 1) support."""
    _check_kind(kind, "doog_radius_px")
    shift = max(abs(o) for o, _ in _OFFSETS[kind]) * sigma_px
    return math.ceil(truncate * max(elongation * sigma_px, sigma_px) + shift)


def doog_kernel(
    sigma_px: float,
    theta_rad: float,
    kind: str = "even",
    elongation: float = DOOG_ELONGATION,
    truncate: float = DOOG_TRUNCATE,
) -> torch.Tensor:
    """One DOOG kernel (module docstring for the construction).

    Args:
        sigma_px: across-bar Gaussian sigma, pixels (> 0).
        theta_rad: orientation of the bar's long axis, radians (counter-clockwise on screen).
        kind: ``"even"`` (three Gaussians, -1 2 -1) or ``"odd"`` (two, +1 -1).
        elongation: along-bar sigma over across-bar sigma.
        truncate: support half-width in sigmas of the longer axis (plus the offset).

    Returns:
        (2r + 1, 2r + 1) float64, r = :func:`doog_radius_px`; row index = y, column = x,
        centre at (r, r); sums to 0.
    """
    _check_kind(kind, "doog_kernel")
    if not sigma_px > 0 or not elongation > 0 or not truncate > 0:
        raise ValueError(
            f"doog_kernel: sigma_px, elongation and truncate must be > 0, got "
            f"{sigma_px!r}, {elongation!r}, {truncate!r}"
        )
    r = doog_radius_px(sigma_px, kind, elongation, truncate)
    ax = torch.arange(-r, r + 1, dtype=torch.float64)
    y, x = torch.meshgrid(ax, ax, indexing="ij")
    c, s = math.cos(theta_rad), math.sin(theta_rad)
    u = x * c - y * s
    v = x * s + y * c
    su, sv = elongation * sigma_px, sigma_px
    out = torch.zeros_like(x)
    for offset, weight in _OFFSETS[kind]:
        g = torch.exp(-(u**2) / (2 * su**2) - (v - offset * sigma_px) ** 2 / (2 * sv**2))
        out += weight * g / g.sum()
    return out


def doog_bank(
    sigmas_px: Sequence[float] = DOOG_SIGMAS_PX,
    n_orientations: int = DOOG_N_ORIENTATIONS,
    kind: str = "even",
    elongation: float = DOOG_ELONGATION,
    truncate: float = DOOG_TRUNCATE,
) -> list[torch.Tensor]:
    """The bank, one stack per scale.

    Returns:
        list over ``sigmas_px`` of (n_orientations, 2r + 1, 2r + 1) float64 kernels at
        orientations ``pi k / n_orientations``, k = 0 .. n_orientations - 1. Filter f of
        :func:`doog_responses` is scale ``f // n_orientations``, orientation
        ``f % n_orientations``.
    """
    if n_orientations < 1 or len(sigmas_px) < 1:
        raise ValueError(
            f"doog_bank: need >= 1 scale and orientation, got {len(sigmas_px)}, {n_orientations}"
        )
    thetas = [math.pi * k / n_orientations for k in range(n_orientations)]
    return [
        torch.stack([doog_kernel(s, t, kind, elongation, truncate) for t in thetas])
        for s in sigmas_px
    ]


def _intensity(patches: torch.Tensor, fn: str) -> torch.Tensor:
    x = as_float_rgb(patches, fn, channels=(1, 3))
    return x.mean(dim=1, keepdim=True) if x.shape[1] == 3 else x


def doog_responses(
    patches: torch.Tensor,
    sigmas_px: Sequence[float] = DOOG_SIGMAS_PX,
    n_orientations: int = DOOG_N_ORIENTATIONS,
    kind: str = "even",
    elongation: float = DOOG_ELONGATION,
    truncate: float = DOOG_TRUNCATE,
) -> torch.Tensor:
    """Per-pixel responses of the DOOG bank (a conv2d per scale).

    Args:
        patches: (N, 3, H, W) uint8 or float RGB in [0, 1] (filtered on the intensity
            ``(R + G + B) / 3``), or (N, 1, H, W) grey.
        sigmas_px, n_orientations, kind, elongation, truncate: the bank (:func:`doog_bank`).

    Returns:
        (N, len(sigmas_px) * n_orientations, H, W) float, scale-major: as
        ``scipy.ndimage.convolve(intensity, kernel, mode="nearest")`` per filter.
    """
    x = _intensity(patches, "doog_responses")
    out = []
    for stack in doog_bank(sigmas_px, n_orientations, kind, elongation, truncate):
        r = stack.shape[-1] // 2
        weight = stack.flip(-1, -2)[:, None].to(x.dtype)  # conv2d correlates: flip = convolve
        padded = F.pad(x, (r, r, r, r), mode="replicate")
        out.append(F.conv2d(padded, weight))
    return torch.cat(out, dim=1)


def doog_features(
    patches: torch.Tensor,
    sigmas_px: Sequence[float] = DOOG_SIGMAS_PX,
    n_orientations: int = DOOG_N_ORIENTATIONS,
    kind: str = "even",
    elongation: float = DOOG_ELONGATION,
    truncate: float = DOOG_TRUNCATE,
) -> torch.Tensor:
    """Sarvadevabhatla's DOOG texture features: mean absolute response of each filter per patch.

    Args:
        patches: (N, 3, H, W) uint8 or float RGB in [0, 1], or (N, 1, H, W) grey.
        sigmas_px, n_orientations, kind, elongation, truncate: the bank (:func:`doog_bank`).

    Returns:
        (N, len(sigmas_px) * n_orientations) float (30 by default), intensity units,
        scale-major (:func:`doog_feature_names`).
    """
    resp = doog_responses(patches, sigmas_px, n_orientations, kind, elongation, truncate)
    return resp.abs().mean(dim=(2, 3))


def doog_feature_names(
    sigmas_px: Sequence[float] = DOOG_SIGMAS_PX, n_orientations: int = DOOG_N_ORIENTATIONS
) -> tuple[str, ...]:
    """Names of :func:`doog_features`'s columns, e.g. ``doog_s1.5_o30``."""
    return tuple(
        f"doog_s{s:g}_o{round(180 * k / n_orientations):d}"
        for s in sigmas_px
        for k in range(n_orientations)
    )
