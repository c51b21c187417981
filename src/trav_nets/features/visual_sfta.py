"""TNUD's texture features: segmentation-based fractal texture analysis (SFTA, eq. 7-9).

SFTA (Costa et al. 2012, TNUD's ref. [33]) on grey patches, batched in torch:

1. **Grey levels** (:func:`grey_levels`): RGB patches become 8-bit BT.601 luma
   ``0.299 R + 0.587 G + 0.114 B`` rounded (as ``rgb2gray`` / ``cv2.cvtColor``);
   (N, 1, H, W) input is taken as grey.
2. **Thresholds** (:func:`multilevel_otsu_thresholds`): ``n_t`` thresholds by multi-level
   Otsu on the 256-bin histogram: the exact maximiser of the between-class variance over
   ``n_t + 1`` contiguous classes (as ``skimage.filters.threshold_multiotsu``, which is
   exhaustive and infeasible beyond a few classes), found by dynamic programming over the
   histogram in O(n_t 256^2) per patch. A threshold t puts grey levels ``<= t`` below it.
   Ties go to the lowest grey level. (Costa's released code uses a recursive two-class
   Otsu instead; the paper and TNUD name the multi-level algorithm.)
3. **Two-threshold binary decomposition** (eq. 7): with ``T = {t_1 < ... < t_nt}`` and
   ``n_l`` the patch's highest grey level, binary image j (0-based) is
   ``t_{j+1} < I <= n_l`` for ``j < n_t`` (pairs ``{t, n_l}``) and
   ``t_i < I <= t_{i+1}`` for ``j = n_t + i - 1`` with ``t_{n_t + 1} = n_l`` (contiguous
   pairs of ``T u {n_l}``): 2 n_t images.
4. **Borders** (:func:`border_image`, eq. 8): pixels of the region with at least one
   8-neighbour outside it; outside the patch counts as inside the region (the cut edges of a
   patch are not region boundaries).
5. **Box-counting dimension** (:func:`box_counting_dimension`, eq. 9): the border image is
   zero-padded (bottom, right) to a 2^m square; N(s) counts the s x s boxes (s = 1, 2, 4,
   ..., 2^m) holding a border pixel; D is the least-squares slope of ``log N(s)`` against
   ``log(1 / s)``. An empty image has D = 0.
6. **Vector** (:func:`sfta_features`): per binary image, ``[D, mean grey level, size]``:
   6 n_t numbers (Costa's SFTA). Mean and size are of the region's pixels
   (``stats_on="region"``) or of its border pixels (``"border"``, as Costa's released
   code). TNUD keeps only the dimensions: ``fractal_only=True`` gives the 2 n_t of
   its ``x in R^{2 n_t}``. TNUD defers n_t to its ref. [24]; the default 8 is
   Costa's (48 features).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

from trav_nets.features.visual_colour import as_float_rgb

#: SFTA threshold count (Costa et al.'s default; TNUD defers to its ref. [24])
SFTA_N_THRESHOLDS = 8

#: measurements per binary image in :func:`sfta_features`, in order
SFTA_MEASURES = ("fractal_dimension", "mean_grey", "size")

_GREY = (0.299, 0.587, 0.114)
_LEVELS = 256


def grey_levels(patches: torch.Tensor) -> torch.Tensor:
    """8-bit grey levels (BT.601 luma) of RGB patches, or of grey patches as given.

    uint8 RGB is converted exactly, ``(299 R + 587 G + 114 B + 500) // 1000`` (halves round
    up); float RGB in [0, 1] as ``round(255 (0.299 R + 0.587 G + 0.114 B))``.

    Args:
        patches: (N, 3, H, W) or (N, 1, H, W), uint8 or float in [0, 1].

    Returns:
        (N, H, W) int64 in 0 .. 255.
    """
    x = as_float_rgb(patches, "grey_levels", channels=(1, 3))
    if patches.dtype == torch.uint8:
        v = patches.long()
        if v.shape[1] == 1:
            return v[:, 0]
        return (299 * v[:, 0] + 587 * v[:, 1] + 114 * v[:, 2] + 500) // 1000
    x = x.to(torch.float64)
    if x.shape[1] == 3:
        w = torch.tensor(_GREY, dtype=torch.float64, device=x.device)
        x = (x * w[:, None, None]).sum(1, keepdim=True)
    return torch.round(x[:, 0] * 255.0).clamp(0, 255).long()


def _check_grey(grey: torch.Tensor, fn: str) -> None:
    if not isinstance(grey, torch.Tensor) or grey.ndim != 3 or grey.is_floating_point():
        raise ValueError(
            f"{fn}: grey must be an integer (N, H, W) tensor of 0..255, got "
            + (
                f"shape {tuple(grey.shape)} dtype {grey.dtype}"
                if isinstance(grey, torch.Tensor)
                else type(grey).__name__
            )
        )


def _class_scores(p: torch.Tensor, levels: torch.Tensor) -> torch.Tensor:
    """(B, K+1, K+1) float64: ``m^2 / w`` of the class of bins [i, j) (0 if empty, -inf if
    i >= j), for bin weights p (B, K) at grey levels ``levels`` (B, K)."""
    zero = p.new_zeros(p.shape[0], 1)
    w = torch.cat([zero, p.cumsum(-1)], -1)
    m = torch.cat([zero, (p * levels).cumsum(-1)], -1)
    dw = w[:, None, :] - w[:, :, None]
    s = (m[:, None, :] - m[:, :, None]).square_().div_(dw).nan_to_num_(0.0, 0.0, 0.0)  # 0/0: empty
    n = w.shape[-1]
    lower = torch.ones(n, n, dtype=torch.bool, device=p.device).tril()
    return s.masked_fill_(lower, -math.inf)


def _otsu_dp(hist: torch.Tensor, n_thresholds: int) -> torch.Tensor:
    """(B, n_t) int64 thresholds maximising the between-class variance of a (B, L) histogram.

    The dynamic programme runs over each histogram's occupied levels only (padded to the
    batch's largest count with empty bins at the end): a threshold anywhere in a run of
    empty bins gives the same classes, and the lowest, the occupied level below the run,
    is the one returned.
    """
    occupied = hist > 0
    # at least n_t + 1 bins so that every class can have one (empty ones past the data)
    k = min(hist.shape[-1], max(int(occupied.sum(-1).max()), n_thresholds + 1))
    order = torch.sort((~occupied).to(torch.uint8), dim=-1, stable=True).indices[:, :k]
    p = hist.gather(1, order)
    p = p / p.sum(-1, keepdim=True)
    s = _class_scores(p, order.to(p.dtype))
    best = s[:, 0, :]  # one class: bins [0, j)
    back = []
    for _ in range(n_thresholds):
        best, arg = (best[:, :, None] + s).max(dim=1)
        back.append(arg)
    end = torch.full((hist.shape[0], 1), k, dtype=torch.long, device=hist.device)
    starts = []
    for arg in reversed(back):
        end = arg.gather(1, end)
        starts.append(end)
    last_below = torch.cat(starts[::-1], dim=1) - 1  # last compressed bin of the lower class
    n_occupied = occupied.sum(-1, keepdim=True)
    top = order.gather(1, (n_occupied - 1).clamp_min(0))
    t = order.gather(1, last_below.clamp_min(0))
    return torch.where(last_below < n_occupied, t, top)  # past the data: an empty class


def multilevel_otsu_thresholds(
    grey: torch.Tensor, n_thresholds: int = SFTA_N_THRESHOLDS, chunk: int = 1
) -> torch.Tensor:
    """Exact multi-level Otsu thresholds of each grey patch (module docstring).

    Args:
        grey: (N, H, W) integer grey levels 0 .. 255 (:func:`grey_levels`).
        n_thresholds: n_t (1 .. 255).
        chunk: patches per dynamic-programming batch (each holds a few (K+1)^2 float64
            tables, K <= 256 the batch's largest number of distinct grey levels). On a CPU
            one patch at a time is fastest (its tables fit the cache and K is its own).

    Returns:
        (N, n_t) int64 non-decreasing thresholds; class k holds ``t_k < I <= t_{k+1}``. A
        patch with fewer than ``n_t + 1`` distinct levels gets empty classes (repeated
        thresholds, or thresholds at its top level).
    """
    _check_grey(grey, "multilevel_otsu_thresholds")
    if not 1 <= n_thresholds < _LEVELS:
        raise ValueError(
            f"multilevel_otsu_thresholds: n_thresholds must be in [1, {_LEVELS - 1}], got {n_thresholds}"
        )
    flat = grey.flatten(1).clamp(0, _LEVELS - 1)
    hist = torch.zeros(flat.shape[0], _LEVELS, dtype=torch.float64, device=grey.device)
    hist.scatter_add_(1, flat, torch.ones_like(flat, dtype=torch.float64))
    out = [_otsu_dp(h, n_thresholds) for h in hist.split(max(1, int(chunk)))]
    return torch.cat(out) if out else torch.zeros(0, n_thresholds, dtype=torch.long)


def sfta_binary_images(grey: torch.Tensor, thresholds: torch.Tensor) -> torch.Tensor:
    """Eq. 7's two-threshold binary decomposition (module docstring, item 3).

    Args:
        grey: (N, H, W) integer grey levels.
        thresholds: (N, n_t) increasing thresholds.

    Returns:
        (N, 2 n_t, H, W) bool.
    """
    _check_grey(grey, "sfta_binary_images")
    top = grey.flatten(1).amax(-1, keepdim=True)
    lower = torch.cat([thresholds, thresholds], dim=1)
    upper = torch.cat([top.expand_as(thresholds), thresholds[:, 1:], top], dim=1)
    g = grey[:, None]
    return (g > lower[..., None, None]) & (g <= upper[..., None, None])


def border_image(binary: torch.Tensor) -> torch.Tensor:
    """Eq. 8: region pixels with an 8-neighbour outside the region (outside the patch: inside).

    Args:
        binary: (N, K, H, W) bool.

    Returns:
        (N, K, H, W) bool.
    """
    if not isinstance(binary, torch.Tensor) or binary.ndim != 4 or binary.dtype != torch.bool:
        raise ValueError("border_image: binary must be a (N, K, H, W) bool tensor")
    # 3 x 3 erosion as two 3-wide ANDs; the pad of True keeps the patch's cut edges inside
    e = F.pad(binary, (1, 1, 1, 1), value=True)
    e = e[..., :-2] & e[..., 1:-1] & e[..., 2:]
    e = e[..., :-2, :] & e[..., 1:-1, :] & e[..., 2:, :]
    return binary & ~e


def box_counts(binary: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Occupied boxes at box sizes 1, 2, 4, ... 2^m (the image zero-padded to a 2^m square).

    Args:
        binary: (N, K, H, W) bool.

    Returns:
        counts (N, K, m + 1) float64 and box sizes (m + 1,) float64 pixels.
    """
    if not isinstance(binary, torch.Tensor) or binary.ndim != 4 or binary.dtype != torch.bool:
        raise ValueError("box_counts: binary must be a (N, K, H, W) bool tensor")
    h, w = binary.shape[-2:]
    m = math.ceil(math.log2(max(h, w, 1)))
    side = 2**m
    x = F.pad(binary, (0, side - w, 0, side - h))
    counts = [x.flatten(2).sum(-1)]
    for _ in range(m):
        x = x[..., 0::2, :] | x[..., 1::2, :]  # a box of side 2s: any of its four s-boxes
        x = x[..., 0::2] | x[..., 1::2]
        counts.append(x.flatten(2).sum(-1))
    sizes = 2.0 ** torch.arange(m + 1, dtype=torch.float64)
    return torch.stack(counts, -1).to(torch.float64), sizes


def box_counting_dimension(binary: torch.Tensor) -> torch.Tensor:
    """Eq. 9 by box counting: slope of ``log N(s)`` on ``log(1 / s)`` (least squares).

    Args:
        binary: (N, K, H, W) bool (e.g. :func:`border_image`).

    Returns:
        (N, K) float64; 0 for an empty image, 0 for a 1 x 1 image (one box size).
    """
    counts, sizes = box_counts(binary)
    if sizes.numel() < 2:
        return counts.new_zeros(counts.shape[:2])
    x = -torch.log(sizes)
    x = x - x.mean()
    y = torch.log(counts.clamp_min(1.0))
    slope = ((y - y.mean(-1, keepdim=True)) * x).sum(-1) / (x * x).sum()
    return torch.where(counts[..., 0] > 0, slope, torch.zeros_like(slope))


def sfta_features(
    patches: torch.Tensor,
    n_thresholds: int = SFTA_N_THRESHOLDS,
    *,
    fractal_only: bool = False,
    stats_on: str = "region",
) -> torch.Tensor:
    """SFTA feature vectors (module docstring).

    Args:
        patches: (N, 3, H, W) RGB or (N, 1, H, W) grey, uint8 or float in [0, 1].
        n_thresholds: n_t.
        fractal_only: keep only the 2 n_t fractal dimensions (TNUD's vector).
        stats_on: ``"region"`` or ``"border"``: the pixels the mean grey level and size
            are taken over.

    Returns:
        (N, 6 n_t) float64 ``[D, mean grey (0-255), size (pixels)]`` per binary image
        (:func:`sfta_feature_names`), or (N, 2 n_t) dimensions with ``fractal_only``.
    """
    if stats_on not in ("region", "border"):
        raise ValueError(f"sfta_features: stats_on must be 'region' or 'border', got {stats_on!r}")
    grey = grey_levels(patches)
    binary = sfta_binary_images(grey, multilevel_otsu_thresholds(grey, n_thresholds))
    borders = border_image(binary)
    dim = box_counting_dimension(borders)
    if fractal_only:
        return dim
    where = binary if stats_on == "region" else borders
    size = where.sum(dim=(2, 3)).to(torch.float64)
    total = (where * grey[:, None]).sum(dim=(2, 3)).to(torch.float64)
    mean = torch.where(size > 0, total / size.clamp_min(1.0), torch.zeros_like(size))
    return torch.stack([dim, mean, size], dim=-1).flatten(1)


def sfta_feature_names(
    n_thresholds: int = SFTA_N_THRESHOLDS, fractal_only: bool = False
) -> tuple[str, ...]:
    """Names of :func:`sfta_features`'s columns, e.g. ``sfta_b3_mean_grey``."""
    measures = SFTA_MEASURES[:1] if fractal_only else SFTA_MEASURES
    return tuple(f"sfta_b{j}_{m}" for j in range(2 * n_thresholds) for m in measures)
