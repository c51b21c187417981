"""Colour features of image patches (Sarvadevabhatla, Tables 1-2), batched in torch.

A batch of patches is ``patches: (N, 3, H, W)`` RGB, either ``uint8`` (0-255) or floating
point in [0, 1] (any floating dtype; computed in float32 or the input's wider dtype). Every
function is pure and works on all patches at once.

How the paper is read here (Sarvadevabhatla, section 4 and Tables 1-2):

- **Colour spaces.** Table 2 names Hue, Saturation, Intensity for the v1-v4 features and
  "HSV values" for k-means; the paper defines neither. :func:`rgb_to_hsi` is the textbook
  HSI (Gonzalez & Woods): ``I = (R + G + B) / 3``, ``S = 1 - min(R, G, B) / I`` (0 on black),
  ``H = theta / 2 pi`` with ``theta`` the angle of the chromaticity vector
  (``arccos`` form; ``2 pi - theta`` when ``B > G``), 0 on greys; all three in [0, 1].
  :func:`rgb_to_hsv` is the hexcone HSV of OpenCV / scikit-image: ``V = max``,
  ``S = (max - min) / max`` (0 on black), ``H`` in [0, 1) (degrees / 360).
- **v1-v4 per channel** (:func:`histogram_features`, Table 1; 8 numbers per channel). The
  text: a 10-bin histogram of the channel over [0, 1], normalised to a probability
  distribution, gives (v1) the expected value, (v2) the expected standard deviation and
  (v3) the entropy; (v4) a 5-bin histogram of the patch's values "and the corresponding bin
  centres are used". We read v1 and v2 as the mean and standard deviation of the 10-bin
  distribution (bin b at centre ``(b + 0.5) / 10``), v3 as its entropy in bits, and v4 as
  the centres of 5 equal bins spanning the patch's own [min, max] (MATLAB ``hist(x, 5)``'s
  second output: ``min + (k + 0.5) (max - min) / 5``; fixed bins over [0, 1] would give
  constant centres). Values outside [0, 1] fall into the end bins; a value within
  ``EDGE_SLACK`` (4e-6) bin widths below an edge falls above it, so that values exactly on
  an edge (common for 8-bit colours) are binned alike in float32 and float64.
- **k-means** (:func:`kmeans_colour_features`): per patch, k-means on its pixels' colour
  vectors; the features are the cluster centres, ranked by the number of pixels assigned
  to each (the paper's footnote 5), largest first. Table 2 counts 9 for RGB and HSV
  (k = 3 centres x 3 values) and 18 for the "colour constancy" space (R/B, G/B). 18 over
  two values is read as k = 9 centres (the paper gives k only for RGB and HSV). Ratios use
  ``(R + eps) / (B + eps)`` with ``eps = 1/255`` so black pixels stay finite. Hue is
  clustered as a plain number in [0, 1) (no wrap-around), as a straight reading implies.
- :func:`batched_kmeans` is Lloyd's algorithm on every patch at once, with k-means++
  seeding drawn from a ``torch.Generator`` (deterministic for a given ``seed``) and
  ``n_init`` restarts (default 1, scikit-learn's ``"auto"`` for k-means++), keeping the
  lowest inertia. An empty cluster keeps its previous centre.
"""

from __future__ import annotations

import math

import torch

#: Sarvadevabhatla's v1-v4 numbers per channel: v1, v2, v3 and the five v4 bin centres
V1_V4_NAMES = ("v1_mean", "v2_std", "v3_entropy") + tuple(f"v4_centre{k}" for k in range(5))

#: Sarvadevabhatla k-means sizes (Table 2): (colour space, k)
SARVADEVABHATLA_KMEANS_K = {"rgb": 3, "hsv": 3, "ratio": 9}

RATIO_EPS = 1.0 / 255.0

#: histogram_features bins a value up to this many bin widths below an edge above it
EDGE_SLACK = 4e-6


def _describe(x: object) -> str:
    if isinstance(x, torch.Tensor):
        return f"shape {tuple(x.shape)} dtype {x.dtype}"
    return f"a {type(x).__name__}"


def as_float_rgb(patches: torch.Tensor, fn: str, channels: tuple[int, ...] = (3,)) -> torch.Tensor:
    """(N, C, H, W) float in [0, 1] from uint8 (divided by 255) or floating patches.

    Raises a ValueError naming ``fn`` when ``patches`` is not a 4-D tensor with one of
    ``channels`` channels, of dtype uint8 or floating point.
    """
    check_patches(patches, fn, channels)
    if patches.dtype == torch.uint8:
        return patches.to(torch.float32) / 255.0
    return patches if patches.dtype == torch.float64 else patches.to(torch.float32)


def check_patches(patches: torch.Tensor, fn: str, channels: tuple[int, ...] = (3,)) -> None:
    """Raise a ValueError naming ``fn`` unless ``patches`` is a uint8 or floating
    (N, C, H, W) tensor with C in ``channels`` and H, W >= 1."""
    if not isinstance(patches, torch.Tensor) or patches.ndim != 4:
        raise ValueError(f"{fn}: patches must be a (N, C, H, W) tensor, got {_describe(patches)}")
    if patches.shape[1] not in channels:
        raise ValueError(
            f"{fn}: patches must have {' or '.join(map(str, channels))} channels (dim 1), "
            f"got {_describe(patches)}"
        )
    if patches.shape[2] < 1 or patches.shape[3] < 1:
        raise ValueError(f"{fn}: patches must have H, W >= 1, got {_describe(patches)}")
    if patches.dtype != torch.uint8 and not patches.is_floating_point():
        raise ValueError(f"{fn}: patches must be uint8 or floating point, got {_describe(patches)}")


def rgb_to_hsi(patches: torch.Tensor) -> torch.Tensor:
    """Textbook HSI (Gonzalez & Woods) of RGB patches.

    Args:
        patches: (N, 3, H, W) uint8 or float RGB in [0, 1].

    Returns:
        (N, 3, H, W) float: hue (angle / 2 pi, in [0, 1); 0 on greys), saturation
        (``1 - 3 min / (R + G + B)``; 0 on black) and intensity (``(R + G + B) / 3``).
    """
    rgb = as_float_rgb(patches, "rgb_to_hsi")
    r, g, b = rgb.unbind(1)
    total = r + g + b
    intensity = total / 3.0
    lo = torch.minimum(torch.minimum(r, g), b)
    sat = torch.where(total > 0, 1.0 - 3.0 * lo / total.clamp_min(1e-12), torch.zeros_like(total))
    # atan2 of the chromaticity vector is the arccos form without its loss near greys
    theta = torch.atan2(math.sqrt(3.0) * (g - b), 2.0 * r - g - b)
    hue = torch.remainder(theta / (2.0 * math.pi), 1.0)
    hue = torch.where(hue >= 1.0, torch.zeros_like(hue), hue)
    return torch.stack([hue, sat, intensity], dim=1)


def rgb_to_hsv(patches: torch.Tensor) -> torch.Tensor:
    """Hexcone HSV (as ``cv2.cvtColor(..., COLOR_RGB2HSV)`` on float32, hue / 360).

    Args:
        patches: (N, 3, H, W) uint8 or float RGB in [0, 1].

    Returns:
        (N, 3, H, W) float: hue in [0, 1) (0 on greys), saturation ``(max - min) / max``
        (0 on black), value ``max``.
    """
    rgb = as_float_rgb(patches, "rgb_to_hsv")
    r, g, b = rgb.unbind(1)
    hi, _ = rgb.max(dim=1)
    lo, _ = rgb.min(dim=1)
    delta = hi - lo
    sat = torch.where(hi > 0, delta / hi.clamp_min(1e-12), torch.zeros_like(hi))
    d = delta.clamp_min(1e-12)
    hue6 = torch.where(
        hi == r,
        torch.remainder((g - b) / d, 6.0),
        torch.where(hi == g, (b - r) / d + 2.0, (r - g) / d + 4.0),
    )
    hue = torch.where(delta > 0, hue6 / 6.0, torch.zeros_like(hi))
    hue = torch.where(hue >= 1.0, hue - 1.0, hue)
    return torch.stack([hue, sat, hi], dim=1)


def normalised_colour(patches: torch.Tensor, eps: float = RATIO_EPS) -> torch.Tensor:
    """Sarvadevabhatla's colour-constancy channels ``(R + eps) / (B + eps)``, ``(G + eps) / (B + eps)``.

    Args:
        patches: (N, 3, H, W) uint8 or float RGB in [0, 1].
        eps: added to numerator and denominator (1/255: one grey level) so black is finite.

    Returns:
        (N, 2, H, W) float, dimensionless.
    """
    rgb = as_float_rgb(patches, "normalised_colour")
    if not eps > 0:
        raise ValueError(f"normalised_colour: eps must be > 0, got {eps!r}")
    b = rgb[:, 2:3] + eps
    return (rgb[:, :2] + eps) / b


def histogram_features(
    channels: torch.Tensor, n_bins: int = 10, n_centres: int = 5
) -> torch.Tensor:
    """Sarvadevabhatla's v1-v4 (Table 1) of every channel of every patch.

    Per channel: v1 and v2, the mean and standard deviation of the ``n_bins`` histogram over
    [0, 1] taken as a distribution over its bin centres; v3, its entropy in bits; v4, the
    ``n_centres`` bin centres of a histogram over the patch's own [min, max]. Module
    docstring: the reading of the paper.

    Args:
        channels: (N, C, H, W) float, values in [0, 1] (e.g. R, G, B or H, S, I).
        n_bins: bins of the distribution (the paper's 10).
        n_centres: bins whose centres are v4 (the paper's 5).

    Returns:
        (N, C * (3 + n_centres)) float, channel-major: ``v1, v2, v3, v4_0 .. v4_{n-1}`` of
        channel 0, then channel 1, ... (:data:`V1_V4_NAMES` for the defaults).
    """
    if (
        not isinstance(channels, torch.Tensor)
        or channels.ndim != 4
        or not channels.is_floating_point()
    ):
        raise ValueError(
            f"histogram_features: channels must be a floating (N, C, H, W) tensor, got "
            f"{_describe(channels)}"
        )
    if n_bins < 1 or n_centres < 1:
        raise ValueError(
            f"histogram_features: n_bins and n_centres must be >= 1, got {n_bins}, {n_centres}"
        )
    n, c = channels.shape[:2]
    x = channels.reshape(n, c, -1)
    # a value on a bin edge (0.2 = 51/255, a saturation of 1/2) is often computed a hair
    # below it in float32: within EDGE_SLACK of an edge counts as on it
    idx = (x * n_bins + EDGE_SLACK).floor().clamp(0, n_bins - 1).long()
    counts = torch.zeros(n, c, n_bins, dtype=x.dtype, device=x.device)
    counts.scatter_add_(2, idx, torch.ones_like(x))
    p = counts / x.shape[-1]
    centres = (torch.arange(n_bins, dtype=x.dtype, device=x.device) + 0.5) / n_bins
    v1 = (p * centres).sum(-1)
    v2 = (p * (centres - v1[..., None]).square()).sum(-1).clamp_min(0.0).sqrt()
    v3 = -(p * torch.log2(torch.where(p > 0, p, torch.ones_like(p)))).sum(-1)
    lo, hi = x.amin(-1), x.amax(-1)
    k = (torch.arange(n_centres, dtype=x.dtype, device=x.device) + 0.5) / n_centres
    v4 = lo[..., None] + (hi - lo)[..., None] * k
    return torch.cat([v1[..., None], v2[..., None], v3[..., None], v4], dim=-1).reshape(n, -1)


def _sq_dist(points: torch.Tensor, centres: torch.Tensor) -> torch.Tensor:
    """(B, P, k) squared distances, summed coordinate by coordinate (no cancellation)."""
    d = points.new_zeros(points.shape[0], points.shape[1], centres.shape[1])
    for j in range(points.shape[2]):
        d += (points[:, :, j, None] - centres[:, None, :, j]).square()
    return d


def _kmeans_pp(points: torch.Tensor, k: int, gen: torch.Generator) -> torch.Tensor:
    """(B, k, D) k-means++ seeds: each next centre drawn with probability ~ D^2."""
    b, p, _ = points.shape
    rows = torch.arange(b, device=points.device)
    first = torch.randint(p, (b,), generator=gen, device=points.device)
    centres = [points[rows, first]]
    d2 = _sq_dist(points, centres[0][:, None]).squeeze(-1)
    for _ in range(1, k):
        total = d2.sum(-1, keepdim=True)
        w = torch.where(total > 0, d2, torch.ones_like(d2))  # all points equal: any one
        nxt = torch.multinomial(w, 1, generator=gen).squeeze(-1)
        centres.append(points[rows, nxt])
        d2 = torch.minimum(d2, _sq_dist(points, centres[-1][:, None]).squeeze(-1))
    return torch.stack(centres, dim=1)


def _lloyd(points: torch.Tensor, centres: torch.Tensor, max_iter: int, tol: float) -> torch.Tensor:
    b, _, dim = points.shape
    scale = points.var(dim=1).mean(-1).clamp_min(1e-30)  # scikit-learn's tol is relative
    active = torch.arange(b, device=points.device)  # sets still moving
    for _ in range(max_iter):
        x, c = points[active], centres[active]
        # |x|^2 is the same for every centre: the nearest centre needs only |c|^2 - 2 x.c
        labels = torch.baddbmm(c.square().sum(-1)[:, None], x, c.transpose(1, 2), alpha=-2).argmin(
            -1
        )
        counts = torch.zeros(c.shape[:2], dtype=x.dtype, device=x.device)
        counts.scatter_add_(1, labels, torch.ones_like(labels, dtype=x.dtype))
        sums = torch.zeros_like(c).scatter_add_(1, labels[..., None].expand(-1, -1, dim), x)
        new = torch.where(counts[..., None] > 0, sums / counts.clamp_min(1)[..., None], c)
        moving = (new - c).square().sum(dim=(1, 2)) > tol * scale[active]
        centres = centres.index_copy(0, active, new)
        active = active[moving]
        if active.numel() == 0:
            break
    return centres


def batched_kmeans(
    points: torch.Tensor,
    k: int,
    *,
    n_init: int = 1,
    max_iter: int = 100,
    tol: float = 1e-4,
    seed: int = 0,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """k-means of each of B point sets, all at once (k-means++ seeds, Lloyd iterations).

    Args:
        points: (B, P, D) float, B independent sets of P points.
        k: clusters per set (1 <= k <= P).
        n_init: k-means++ restarts per set; the run with the lowest inertia is returned
            (1: scikit-learn's ``n_init="auto"`` for k-means++).
        max_iter: Lloyd iterations at most.
        tol: stop when every set's squared centre shift is below ``tol`` times the mean
            per-coordinate variance of its points (scikit-learn's convention).
        seed: seed of the ``torch.Generator`` that draws the seeds (same seed, same result).

    Returns:
        centres (B, k, D), labels (B, P) int64 (index of the nearest centre) and inertia
        (B,) (sum of squared distances of the points to their centres).
    """
    if not isinstance(points, torch.Tensor) or points.ndim != 3 or not points.is_floating_point():
        raise ValueError(
            f"batched_kmeans: points must be a floating (B, P, D) tensor, got {_describe(points)}"
        )
    if not 1 <= k <= points.shape[1]:
        raise ValueError(f"batched_kmeans: k must be in [1, P={points.shape[1]}], got {k}")
    if n_init < 1 or max_iter < 1:
        raise ValueError(
            f"batched_kmeans: n_init and max_iter must be >= 1, got {n_init}, {max_iter}"
        )
    b = points.shape[0]
    gen = torch.Generator(device=points.device).manual_seed(int(seed))
    rep = points.repeat_interleave(n_init, dim=0)
    centres = _lloyd(rep, _kmeans_pp(rep, k, gen), max_iter, tol)
    d = _sq_dist(rep, centres)
    dmin, labels = d.min(-1)
    inertia = dmin.sum(-1)
    best = inertia.view(b, n_init).argmin(-1) + torch.arange(b, device=points.device) * n_init
    return centres[best], labels[best], inertia[best]


def kmeans_colour_features(
    channels: torch.Tensor, k: int, *, n_init: int = 1, seed: int = 0
) -> torch.Tensor:
    """Sarvadevabhatla's k-means features: per patch, the k cluster centres of its pixels' colours,
    ranked by cluster size (most pixels first; ties keep k-means order).

    Args:
        channels: (N, D, H, W) float, a colour space (e.g. RGB in [0, 1], HSV,
            :func:`normalised_colour`); each pixel is one D-vector.
        k: clusters (Table 2: 3 for RGB and HSV; 9 for R/B, G/B by our reading).
        n_init: k-means++ restarts (:func:`batched_kmeans`).
        seed: generator seed.

    Returns:
        (N, k * D) float: centre 0's D values (largest cluster), then centre 1's, ...
    """
    if (
        not isinstance(channels, torch.Tensor)
        or channels.ndim != 4
        or not channels.is_floating_point()
    ):
        raise ValueError(
            f"kmeans_colour_features: channels must be a floating (N, D, H, W) tensor, got "
            f"{_describe(channels)}"
        )
    n, dim = channels.shape[:2]
    points = channels.reshape(n, dim, -1).transpose(1, 2)
    centres, labels, _ = batched_kmeans(points.contiguous(), k, n_init=n_init, seed=seed)
    counts = torch.nn.functional.one_hot(labels, k).sum(1)
    order = torch.sort(counts, dim=-1, descending=True, stable=True).indices
    ranked = torch.gather(centres, 1, order[..., None].expand(-1, -1, dim))
    return ranked.reshape(n, k * dim)
