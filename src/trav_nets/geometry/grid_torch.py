"""Bilinear sampling of a ``Grid2D`` with torch, for batches of patches (``trav_nets.maps``).

Kept apart from ``trav_nets.geometry.grid`` so that the simulator, which only needs numpy,
does not import torch. Same convention and the same clamping at the edges as
``Grid2D.bilinear``; the arithmetic is float32 (``torch.nn.functional.grid_sample``).
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from trav_nets.geometry.grid import Grid2D

__all__ = ["bilinear_at_index_torch", "world_to_index_torch"]

# an index this far beyond the first / last cell centre still counts as inside (float32 noise)
INSIDE_TOL_CELLS = 1e-6


def world_to_index_torch(
    grid: Grid2D, x: torch.Tensor, y: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Continuous (i, j) of world points given as float64 tensors, returned as float32."""
    j = ((x - grid.origin_xy[0]) / grid.resolution_m).to(torch.float32)
    i = ((y - grid.origin_xy[1]) / grid.resolution_m).to(torch.float32)
    return i, j


def bilinear_at_index_torch(
    values: torch.Tensor, i: torch.Tensor, j: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Bilinear sample of an (H, W) tensor at continuous indices, clamped at the edges.

    Args:
        values: (H, W) float32.
        i, j: (..., A, B) float32 row / column indices.

    Returns:
        samples (..., A, B) float32 and inside (..., A, B) bool: True where (i, j) lies within
        the cell centres' span (``Grid2D.contains``, with a 1e-6-cell tolerance).
    """
    hh, ww = values.shape
    t = INSIDE_TOL_CELLS
    inside = (i >= -t) & (i <= hh - 1 + t) & (j >= -t) & (j <= ww - 1 + t)
    gx = j / max(ww - 1, 1) * 2 - 1
    gy = i / max(hh - 1, 1) * 2 - 1
    lead = i.shape[:-2]
    n = int(np.prod(lead)) if len(lead) else 1
    grid = torch.stack([gx, gy], dim=-1).reshape(n, i.shape[-2], i.shape[-1], 2)
    src = values[None, None].expand(n, 1, hh, ww)
    out = F.grid_sample(src, grid, mode="bilinear", padding_mode="border", align_corners=True)
    return out.reshape(*lead, i.shape[-2], i.shape[-1]), inside
