"""Oriented traversability maps (the Manta thesis Figs. 13-22; Chavez-Garcia et al. 2018).

For each heading, the heightmap is resampled on a grid aligned with that heading
(:func:`trav_nets.maps.grid.rotated_grid`), the predictor evaluates every patch of it (in
one pass with its ``dense`` method, else patch by patch), and the result is sampled back
onto a world-aligned grid. The minimal map over headings is the probability of the most
pessimistic heading.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from trav_nets.atomic import npz_bytes, write_bytes
from trav_nets.geometry.grid_torch import bilinear_at_index_torch
from trav_nets.maps.grid import rotated_grid


@dataclass(frozen=True)
class OrientedMaps:
    """Traversability probability per heading on a world-aligned grid.

    ``probability[k, i, j]`` is at world x = origin_x + j * resolution_m,
    y = origin_y + i * resolution_m, for a robot centred there with heading
    ``headings_rad[k]`` (0 = +x, counter-clockwise); NaN where the patch leaves the map.
    """

    probability: np.ndarray  # (K, H, W) float32
    headings_rad: np.ndarray  # (K,)
    resolution_m: float
    origin_xy: tuple[float, float]

    @property
    def minimum(self) -> np.ndarray:
        """(H, W) minimum over the headings where each is defined (NaN if none is)."""
        return np.fmin.reduce(self.probability, axis=0)

    def save_npz(self, path: Any) -> None:
        """The maps as a compressed ``.npz`` (written atomically, byte-reproducible)."""
        arrays = {
            "probability": self.probability,
            "minimum": self.minimum,
            "headings_rad": self.headings_rad,
            "resolution_m": np.asarray(self.resolution_m),
            "origin_xy": np.asarray(self.origin_xy),
        }
        write_bytes(Path(path), npz_bytes(arrays))


def patch_offset_of(predictor: Any, meta: dict[str, Any] | None) -> float:
    """How far ahead of the robot its patch is centred (0 for predictors without the field)."""
    offset = getattr(predictor, "patch_offset_m", None)
    return float((meta or {}).get("patch_offset_m", 0.0) if offset is None else offset)


def predictor_geometry(predictor: Any, meta: dict[str, Any] | None) -> tuple[int, float, int]:
    """(patch_size, resolution_m, dense stride) of a predictor, from its attributes or meta.json."""
    meta = meta or {}
    s = int(getattr(predictor, "patch_size", meta.get("patch_size", 0)) or 0)
    res = float(getattr(predictor, "resolution_m", meta.get("resolution_m", 0.0)) or 0.0)
    stride = int(getattr(predictor, "stride", meta.get("dense_stride", 4)) or 4)
    if s <= 0 or res <= 0:
        raise ValueError("predictor: need patch_size and resolution_m (attributes or meta.json)")
    return s, res, stride


@torch.no_grad()
def _dense_probs(
    predictor: Any, grid: torch.Tensor, s: int, stride: int, batch: int
) -> torch.Tensor:
    if hasattr(predictor, "dense"):
        return predictor.dense(grid[None, None].contiguous())[0, 0]
    patches = grid[None, None].unfold(2, s, stride).unfold(3, s, stride)  # (1, 1, h, w, S, S)
    h, w = patches.shape[2:4]
    flat = patches.reshape(h * w, 1, s, s)
    out = torch.cat([predictor(flat[a : a + batch].contiguous()) for a in range(0, h * w, batch)])
    return out.reshape(h, w)


def oriented_traversability_maps(
    predictor: Any,
    heights: np.ndarray | torch.Tensor,
    resolution_m: float,
    origin_xy: tuple[float, float] = (0.0, 0.0),
    headings: int | list[float] = 8,
    meta: dict[str, Any] | None = None,
    batch_size: int = 4096,
) -> OrientedMaps:
    """Traversability maps of a whole heightmap for several headings.

    Args:
        predictor: a heightmap patch predictor (eager, ``.ts`` or ``.pt2`` module).
        heights: (H, W) float, metres, ``heights[i, j]`` at x = origin_x + j * res,
            y = origin_y + i * res.
        resolution_m: cell size of ``heights``.
        origin_xy: world xy of cell [0, 0].
        headings: a count K (headings 2 pi k / K) or a list of headings in radians.
        meta: the predictor's meta.json (needed for ``.pt2`` modules without attributes;
            ``patch_offset_m``, absent in older predictors, means a centred patch).
        batch_size: patches per call when the predictor has no ``dense`` method.

    Returns:
        maps on a world grid of cell ``resolution_m(predictor) * stride``.
    """
    s, res_p, stride = predictor_geometry(predictor, meta)
    ahead = patch_offset_of(predictor, meta)
    h = torch.as_tensor(np.asarray(heights, dtype=np.float32))
    if h.ndim != 2:
        raise ValueError(f"heights: expected a 2-D (H, W) map, got shape {tuple(h.shape)}")
    if not torch.isfinite(h).all():
        raise ValueError("heights: contains NaN or infinite values; fill holes before mapping")
    extent = (np.array(h.shape) - 1) * resolution_m
    if extent.min() < s * res_p:
        raise ValueError(
            f"heights: map of {extent[1]:.2f} m x {extent[0]:.2f} m is smaller than one patch "
            f"({s} cells at {res_p} m = {s * res_p:.2f} m)"
        )
    yaws = (
        [2 * np.pi * k / int(headings) for k in range(int(headings))]
        if isinstance(headings, (int, np.integer))
        else [float(a) for a in headings]
    )
    out_res = res_p * stride
    nx = int(np.floor(extent[1] / out_res)) + 1
    ny = int(np.floor(extent[0] / out_res)) + 1
    wx = torch.as_tensor(origin_xy[0] + np.arange(nx) * out_res, dtype=torch.float64)[None, :]
    wy = torch.as_tensor(origin_xy[1] + np.arange(ny) * out_res, dtype=torch.float64)[:, None]
    probs = np.full((len(yaws), ny, nx), np.nan, dtype=np.float32)
    half = (s - 1) / 2.0
    for k, yaw in enumerate(yaws):
        g = rotated_grid(h, resolution_m, origin_xy, yaw, res_p)
        p = _dense_probs(predictor, g.heights, s, stride, batch_size).float()
        invalid = (~g.valid).float()[None, None]
        ok = F.max_pool2d(invalid, kernel_size=s, stride=stride)[0, 0] == 0
        ok = ok[: p.shape[0], : p.shape[1]]
        c, sn = np.cos(yaw), np.sin(yaw)
        u = wx * c + wy * sn
        v = -wx * sn + wy * c
        # the robot at (u, v) sees the patch centred ``ahead`` metres further along u
        b = ((u + ahead - g.u0) / res_p - half) / stride
        a = ((g.v0 - v) / res_p - half) / stride
        a32, b32 = a.float(), b.float()
        val, inside = bilinear_at_index_torch(p, a32, b32)
        okv, _ = bilinear_at_index_torch(ok.float(), a32, b32)
        good = inside & (okv > 0.999)
        probs[k] = torch.where(good, val, torch.full_like(val, float("nan"))).numpy()
    return OrientedMaps(
        probs, np.asarray(yaws), out_res, (float(origin_xy[0]), float(origin_xy[1]))
    )
