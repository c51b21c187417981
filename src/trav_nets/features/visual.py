"""Hand-made image-patch features of Sarvadevabhatla and TNUD (pure functions, batched torch).

- :mod:`~trav_nets.features.visual_colour`: Sarvadevabhatla's colour features (HSI / HSV, v1-v4,
  k-means on RGB, HSV and R/B, G/B) and the batched k-means behind them.
- :mod:`~trav_nets.features.visual_texture`: Sarvadevabhatla's DOOG filter bank.
- :mod:`~trav_nets.features.visual_contrast`: TNUD's multiscale CIELAB lightness
  contrast distance (eq. 2-4) and the TNUD uniform / non-uniform decision.
- :mod:`~trav_nets.features.visual_sfta`: TNUD's SFTA texture vector (eq. 7-9).

This module puts Sarvadevabhatla's Table 2 together (:func:`sarvadevabhatla_visual_features`). Table 2
sums to 114 = 24 + 9 + 18 + 24 + 9 + 30, in its order; the paper's section 5 speaks of
112 visual features, a count we cannot reproduce from its tables. Each module's docstring
says how its part of the paper is read.
"""

from __future__ import annotations

import torch

from trav_nets.features.visual_colour import (
    SARVADEVABHATLA_KMEANS_K,
    V1_V4_NAMES,
    as_float_rgb,
    histogram_features,
    kmeans_colour_features,
    normalised_colour,
    rgb_to_hsi,
    rgb_to_hsv,
)
from trav_nets.features.visual_texture import doog_feature_names, doog_features


def _kmeans_names(space: str, values: tuple[str, ...], k: int) -> list[str]:
    return [f"kmeans_{space}_c{j}_{v}" for j in range(k) for v in values]


def _sarvadevabhatla_names() -> tuple[str, ...]:
    names = [f"{ch}_{v}" for ch in ("r", "g", "b") for v in V1_V4_NAMES]
    names += _kmeans_names("rgb", ("r", "g", "b"), SARVADEVABHATLA_KMEANS_K["rgb"])
    names += _kmeans_names("ratio", ("rb", "gb"), SARVADEVABHATLA_KMEANS_K["ratio"])
    names += [f"{ch}_{v}" for ch in ("hue", "sat", "int") for v in V1_V4_NAMES]
    names += _kmeans_names("hsv", ("h", "s", "v"), SARVADEVABHATLA_KMEANS_K["hsv"])
    names += list(doog_feature_names())
    return tuple(names)


#: column names of :func:`sarvadevabhatla_visual_features` (114), in Table 2's order
SARVADEVABHATLA_VISUAL_FEATURE_NAMES = _sarvadevabhatla_names()


def _sarvadevabhatla_chunk(rgb: torch.Tensor, n_init: int, seed: int) -> torch.Tensor:
    hsi = rgb_to_hsi(rgb)
    k = SARVADEVABHATLA_KMEANS_K
    return torch.cat(
        [
            histogram_features(rgb),
            kmeans_colour_features(rgb, k["rgb"], n_init=n_init, seed=seed),
            kmeans_colour_features(normalised_colour(rgb), k["ratio"], n_init=n_init, seed=seed),
            histogram_features(hsi),
            kmeans_colour_features(rgb_to_hsv(rgb), k["hsv"], n_init=n_init, seed=seed),
            doog_features(rgb),
        ],
        dim=1,
    )


def sarvadevabhatla_visual_features(
    patches: torch.Tensor, *, kmeans_n_init: int = 1, seed: int = 0, batch_size: int = 256
) -> torch.Tensor:
    """Sarvadevabhatla's visual feature vector of each patch (Table 2, 114 numbers).

    Args:
        patches: (N, 3, H, W) uint8 or float RGB in [0, 1].
        kmeans_n_init: k-means++ restarts per patch and colour space.
        seed: k-means generator seed, restarted for each batch of ``batch_size`` patches
            (the result is deterministic for given patches, seed and batch size).
        batch_size: patches per internal batch (bounds memory: k-means holds
            ``batch_size * kmeans_n_init * H * W * 9`` floats).

    Returns:
        (N, 114) float32 (float64 for float64 input), columns named by
        :data:`SARVADEVABHATLA_VISUAL_FEATURE_NAMES`: v1-v4 of R, G, B (24); RGB k-means centres
        (9); R/B, G/B k-means centres (18); v1-v4 of hue, saturation, intensity (24); HSV
        k-means centres (9); DOOG (30).
    """
    rgb = as_float_rgb(patches, "sarvadevabhatla_visual_features")
    if batch_size < 1:
        raise ValueError(
            f"sarvadevabhatla_visual_features: batch_size must be >= 1, got {batch_size}"
        )
    if rgb.shape[0] == 0:
        return rgb.new_zeros(0, len(SARVADEVABHATLA_VISUAL_FEATURE_NAMES))
    parts = [_sarvadevabhatla_chunk(c, kmeans_n_init, seed) for c in rgb.split(batch_size)]
    return torch.cat(parts)
