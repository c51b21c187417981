"""Sampling a world heightmap in the robot's frame: oriented patches and rotated grids.

World grids follow ``trav_nets.geometry.Grid2D``: ``heights[i, j]`` is at
x = origin_x + j * resolution_m, y = origin_y + i * resolution_m (row index grows with +y).

Oriented patches follow the predictor contract (docs/predictors.md): cell (r, c) of an
S x S patch is at robot-frame coordinates

    x_base = (c - (S - 1) / 2) * res,    y_base = ((S - 1) / 2 - r) * res

so the heading points along increasing column index and the robot's left toward row 0,
and the robot sits at the patch centre. This is the Manta thesis's warpAffine crop-and-rotate,
done for a whole batch of poses at once with bilinear interpolation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from trav_nets.geometry.grid import Grid2D
from trav_nets.geometry.grid_torch import bilinear_at_index_torch, world_to_index_torch


def _as_map(heights: np.ndarray | torch.Tensor) -> torch.Tensor:
    h = torch.as_tensor(np.asarray(heights) if not isinstance(heights, torch.Tensor) else heights)
    if h.ndim != 2:
        raise ValueError(f"heights: expected a 2-D (H, W) map, got shape {tuple(h.shape)}")
    return h.to(torch.float32)


def patch_offsets(patch_size: int, patch_resolution_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Robot-frame (x_base, y_base) of the cells of an S x S patch, each (S, S), metres."""
    s = int(patch_size)
    idx = np.arange(s, dtype=np.float64) - (s - 1) / 2.0
    xb = np.broadcast_to(idx[None, :] * patch_resolution_m, (s, s))
    yb = np.broadcast_to(-idx[:, None] * patch_resolution_m, (s, s))
    return xb, yb


def extract_patches(
    heights: np.ndarray | torch.Tensor,
    resolution_m: float,
    origin_xy: tuple[float, float],
    x: np.ndarray,
    y: np.ndarray,
    yaw: np.ndarray,
    patch_size: int,
    patch_resolution_m: float | None = None,
    chunk: int = 1024,
    offset_m: float = 0.0,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Oriented patches around robot poses.

    Args:
        heights: (H, W) float, metres, world grid.
        resolution_m: cell size of ``heights``.
        origin_xy: world xy of cell [0, 0].
        x, y, yaw: (N,) robot poses in the world (metres, radians).
        patch_size: S.
        patch_resolution_m: patch cell size; default ``resolution_m``.
        chunk: poses per grid_sample call (bounds memory).
        offset_m: the patch centre lies this far ahead of the robot along its heading
            (0: centred on the robot; the predictor's ``patch_offset_m``).

    Returns:
        patches (N, 1, S, S) float32 absolute heights, metres, and inside (N,) bool, True
        when the whole patch lies on the map (outside cells repeat the border).
    """
    h = _as_map(heights)
    grid = Grid2D(resolution_m, origin_xy, tuple(h.shape))
    res_p = float(patch_resolution_m or resolution_m)
    xb, yb = (
        torch.as_tensor(a.copy(), dtype=torch.float64) for a in patch_offsets(patch_size, res_p)
    )
    yaw = torch.as_tensor(np.asarray(yaw, dtype=np.float64)).reshape(-1)
    x = torch.as_tensor(np.asarray(x, dtype=np.float64)).reshape(-1) + offset_m * torch.cos(yaw)
    y = torch.as_tensor(np.asarray(y, dtype=np.float64)).reshape(-1) + offset_m * torch.sin(yaw)
    n, s = x.shape[0], int(patch_size)
    patches = torch.empty(n, 1, s, s, dtype=torch.float32)
    inside = torch.empty(n, dtype=torch.bool)
    for a in range(0, n, chunk):
        b = min(a + chunk, n)
        c, sn = torch.cos(yaw[a:b])[:, None, None], torch.sin(yaw[a:b])[:, None, None]
        wx = x[a:b, None, None] + c * xb - sn * yb
        wy = y[a:b, None, None] + sn * xb + c * yb
        vals, ins = bilinear_at_index_torch(h, *world_to_index_torch(grid, wx, wy))
        patches[a:b, 0] = vals
        inside[a:b] = ins.flatten(1).all(dim=1)
    return patches, inside


@dataclass(frozen=True)
class RotatedGrid:
    """A heightmap resampled on a grid aligned with one heading.

    Rotated cell (r, c) is at robot-style coordinates u = u0 + c * res (along the heading)
    and v = v0 - r * res (toward the left of the heading), i.e. at world point
    u * (cos yaw, sin yaw) + v * (-sin yaw, cos yaw).
    """

    heights: torch.Tensor  # (R, C) float32, metres (border-extended outside the map)
    valid: torch.Tensor  # (R, C) bool, True on the map
    yaw: float
    u0: float
    v0: float
    resolution_m: float


def rotated_grid(
    heights: np.ndarray | torch.Tensor,
    resolution_m: float,
    origin_xy: tuple[float, float],
    yaw: float,
    out_resolution_m: float | None = None,
) -> RotatedGrid:
    """Resample a whole map on a grid aligned with heading ``yaw`` covering all of it."""
    h = _as_map(heights)
    grid = Grid2D(resolution_m, origin_xy, tuple(h.shape))
    res = float(out_resolution_m or resolution_m)
    x_lo, x_hi, y_lo, y_hi = grid.centre_extent_m
    xs = np.array([x_lo, x_hi, x_lo, x_hi])
    ys = np.array([y_lo, y_lo, y_hi, y_hi])
    c, s = np.cos(yaw), np.sin(yaw)
    us, vs = xs * c + ys * s, -xs * s + ys * c
    u0, v0 = float(us.min()), float(vs.max())
    nc = int(np.floor((us.max() - u0) / res + 1e-6)) + 1
    nr = int(np.floor((v0 - vs.min()) / res + 1e-6)) + 1
    u = torch.as_tensor(u0 + np.arange(nc) * res, dtype=torch.float64)[None, :]
    v = torch.as_tensor(v0 - np.arange(nr) * res, dtype=torch.float64)[:, None]
    wx = u * c - v * s
    wy = u * s + v * c
    vals, inside = bilinear_at_index_torch(h, *world_to_index_torch(grid, wx, wy))
    return RotatedGrid(vals, inside, float(yaw), u0, v0, res)
