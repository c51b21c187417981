"""The Manta thesis's direction experiments (thesis section 4, Figures 12-15).

The thesis splits a 10 m x 10 m heightmap into a 10 x 10 grid of 1 m cells and colours
each cell by the classifier's prediction for a run across it, once for each of 8
directions (0 to 315 degrees in steps of 45). Here a cell's run is the one whose patch is
centred on the cell centre: for a path-square predictor (``patch_offset_m`` = half the run
length, :mod:`trav_nets.data_modules.manta_thesis`) that is the run of ``2 * patch_offset_m``
metres whose midpoint is the cell centre, starting ``patch_offset_m`` behind it; for a
centred predictor (offset 0) it is the robot standing on the cell centre. Cells whose patch
leaves the map are unknown (NaN), never guessed from border-extended heights.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from trav_nets.maps.grid import extract_patches
from trav_nets.maps.oriented import patch_offset_of, predictor_geometry


@dataclass(frozen=True)
class DirectionGrid:
    """Predictions for runs across the cells of a coarse grid, one layer per direction.

    ``probability[k, i, j]`` is for the cell centred at world x = centres_x[j],
    y = centres_y[i], crossed with heading ``headings_rad[k]`` (0 = +x, counter-clockwise);
    NaN where the patch leaves the map.
    """

    probability: np.ndarray  # (K, ny, nx) float32
    headings_rad: np.ndarray  # (K,)
    centres_x: np.ndarray  # (nx,)
    centres_y: np.ndarray  # (ny,)
    cell_m: float
    patch_m: float  # side of the predictor's patch
    offset_m: float  # the patch centre lies this far ahead of the run's start

    @property
    def run_m(self) -> float | None:
        """Length of the run each prediction is for, when the patch is its path square
        (``offset_m`` = half the side); None for other placements."""
        return self.patch_m if abs(2 * self.offset_m - self.patch_m) < 1e-6 else None

    def traversable(self, threshold: float = 0.5) -> np.ndarray:
        """(K, ny, nx) float: 1 where p >= threshold, 0 below, NaN where unknown."""
        p = self.probability
        return np.where(np.isfinite(p), (p >= threshold).astype(np.float32), np.nan)


def cell_centres(n_cells: int, size_m: float, lo_m: float, cell_m: float) -> np.ndarray:
    """Centres of ``n_cells`` cells of ``cell_m``, the block centred on [lo, lo + size]."""
    first = lo_m + size_m / 2 - (n_cells - 1) * cell_m / 2
    return first + np.arange(n_cells) * cell_m


@torch.no_grad()
def direction_grid(
    predictor: Any,
    heights: np.ndarray,
    resolution_m: float,
    origin_xy: tuple[float, float] = (0.0, 0.0),
    cell_m: float = 1.0,
    headings: int = 8,
    meta: dict[str, Any] | None = None,
) -> DirectionGrid:
    """Predictions of ``predictor`` for the runs across each cell in each of ``headings``.

    Args:
        predictor: a heightmap patch predictor (eager, ``.ts`` or ``.pt2``): (N, 1, S, S)
            absolute heights in metres -> (N,) probabilities.
        heights: (H, W) world heightmap, metres; ``heights[i, j]`` at x = origin_x + j * res.
        resolution_m: its cell size.
        origin_xy: world xy of cell [0, 0].
        cell_m: side of a grid cell (the thesis: 1 m).
        headings: K directions 2 pi k / K (the thesis: 8).
        meta: the predictor's meta.json (patch geometry for ``.pt2`` modules).
    """
    s, res_p, _ = predictor_geometry(predictor, meta)
    offset = patch_offset_of(predictor, meta)
    h = np.asarray(heights, dtype=np.float32)
    if h.ndim != 2 or not np.isfinite(h).all():
        raise ValueError(f"heights: expected a finite 2-D map, got shape {h.shape}")
    if cell_m <= 0 or headings < 1:
        raise ValueError(
            f"cell_m={cell_m}, headings={headings}: expected cell_m > 0, headings >= 1"
        )
    size_y, size_x = (np.array(h.shape) * resolution_m).tolist()
    nx, ny = int(round(size_x / cell_m)), int(round(size_y / cell_m))
    if nx < 1 or ny < 1:
        raise ValueError(f"cell_m={cell_m}: larger than the {size_x:.2f} x {size_y:.2f} m map")
    lo_x, lo_y = origin_xy[0] - resolution_m / 2, origin_xy[1] - resolution_m / 2
    cx = cell_centres(nx, size_x, lo_x, cell_m)
    cy = cell_centres(ny, size_y, lo_y, cell_m)
    gx, gy = np.meshgrid(cx, cy)  # (ny, nx)
    yaws = 2 * np.pi * np.arange(headings) / headings
    probs = np.full((headings, ny, nx), np.nan, dtype=np.float32)
    for k, yaw in enumerate(yaws):
        # the run starts `offset` behind the cell centre, so its patch is centred on the cell
        x0 = gx.ravel() - offset * np.cos(yaw)
        y0 = gy.ravel() - offset * np.sin(yaw)
        patches, inside = extract_patches(
            h, resolution_m, origin_xy, x0, y0, np.full(x0.shape, yaw), s, res_p, offset_m=offset
        )
        p = torch.as_tensor(predictor(patches)).float().reshape(-1).numpy()
        probs[k] = np.where(inside.numpy(), p, np.nan).reshape(ny, nx)
    return DirectionGrid(probs, yaws, cx, cy, float(cell_m), float(s * res_p), float(offset))
