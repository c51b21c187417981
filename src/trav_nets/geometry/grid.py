"""Regular grids in the world frame: world <-> cell index, bilinear sampling, extent.

Convention (shared by worlds, recordings' ``truth/``, MuJoCo's hfield and ``trav_nets.maps``):
``values[i, j]`` belongs to the cell *centred* at world

    x = origin_x + j * resolution_m,    y = origin_y + i * resolution_m

so the row index ``i`` grows with +y (north) and the column index ``j`` with +x (east);
``origin_xy`` is the centre of cell [0, 0], not a corner. The cells cover the area
``origin - resolution_m / 2 .. origin + (shape - 1/2) * resolution_m`` (``extent_m``);
bilinear interpolation is defined between the first and the last cell centre
(``centre_extent_m``, ``contains``).

``Grid3D`` extends the same convention with a third axis: ``values[i, j, k]`` is at
``z = origin_z + k * resolution_m`` (x and y as above).

This module is numpy only (the simulator imports it); the torch sampler for batches of
patches is ``trav_nets.geometry.grid_torch``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Grid2D", "Grid3D", "bilinear_at_index"]


def bilinear_at_index(values: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Bilinear interpolation of a 2-D array at continuous indices, clamped at the edges.

    Args:
        values: (H, W) array.
        i, j: continuous row / column indices, broadcastable to one shape; indices outside
            ``[0, H - 1] x [0, W - 1]`` take the value at the nearest edge point.

    Returns:
        float64 array of the broadcast shape of ``i`` and ``j``.
    """
    h, w = values.shape
    i = np.clip(i, 0.0, h - 1.0)
    j = np.clip(j, 0.0, w - 1.0)
    i0 = np.minimum(np.floor(i).astype(np.int64), max(h - 2, 0))
    j0 = np.minimum(np.floor(j).astype(np.int64), max(w - 2, 0))
    i1 = np.minimum(i0 + 1, h - 1)
    j1 = np.minimum(j0 + 1, w - 1)
    fi = i - i0
    fj = j - j0
    g = values.astype(np.float64, copy=False)
    top = g[i0, j0] * (1 - fj) + g[i0, j1] * fj
    bottom = g[i1, j0] * (1 - fj) + g[i1, j1] * fj
    return top * (1 - fi) + bottom * fi


def _normalise_fields(grid: Grid2D | Grid3D, origin_field: str, ndim: int) -> None:
    """Check a grid's fields and store them as float / tuple of floats / tuple of ints."""
    kind = type(grid).__name__
    res = float(grid.resolution_m)
    if not (math.isfinite(res) and res > 0):
        raise ValueError(f"{kind}.resolution_m: expected a number > 0, got {grid.resolution_m!r}")
    given = getattr(grid, origin_field)
    origin = tuple(float(v) for v in np.asarray(given, np.float64).reshape(-1))
    if len(origin) != ndim:
        raise ValueError(f"{kind}.{origin_field}: expected {ndim} coordinates, got {given!r}")
    shape = tuple(int(n) for n in grid.shape)
    if len(shape) != ndim or min(shape) < 1:
        raise ValueError(f"{kind}.shape: expected {ndim} sizes >= 1, got {grid.shape!r}")
    object.__setattr__(grid, "resolution_m", res)
    object.__setattr__(grid, origin_field, origin)
    object.__setattr__(grid, "shape", shape)


@dataclass(frozen=True)
class Grid2D:
    """A regular 2-D grid of square cells in the world's x-y plane (see the module docstring).

    Attributes:
        resolution_m: cell size, metres.
        origin_xy: world (x, y) of the centre of cell [0, 0], metres.
        shape: (H, W) = (rows along +y, columns along +x).
    """

    resolution_m: float
    origin_xy: tuple[float, float]
    shape: tuple[int, int]

    def __post_init__(self) -> None:
        _normalise_fields(self, "origin_xy", 2)

    @classmethod
    def centred(cls, size_m: tuple[float, float], resolution_m: float) -> Grid2D:
        """The grid of a world: ``round(size / resolution)`` cells per axis, centred on (0, 0).

        Args:
            size_m: (size_x, size_y), metres.
            resolution_m: cell size, metres.
        """
        res = float(resolution_m)
        shape = (int(round(float(size_m[1]) / res)), int(round(float(size_m[0]) / res)))
        origin = (-shape[1] * res / 2 + res / 2, -shape[0] * res / 2 + res / 2)
        return cls(res, origin, shape)

    @classmethod
    def of(cls, values: np.ndarray, resolution_m: float, origin_xy) -> Grid2D:
        """The grid of a 2-D array ``values`` (H, W) with this resolution and origin."""
        return cls(resolution_m, origin_xy, np.shape(values)[:2])

    # -- world <-> index -----------------------------------------------------------------
    def to_index(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Continuous (row, column) indices (i, j) of world points; float64, broadcast shape.

        Integer values are cell centres; ``i = -0.5`` is the south edge of the grid.
        """
        j = (np.asarray(x, np.float64) - self.origin_xy[0]) / self.resolution_m
        i = (np.asarray(y, np.float64) - self.origin_xy[1]) / self.resolution_m
        return i, j

    def to_world(self, i, j) -> tuple[np.ndarray, np.ndarray]:
        """World (x, y) of (continuous or integer) indices (i, j); float64."""
        x = self.origin_xy[0] + np.asarray(j, np.float64) * self.resolution_m
        y = self.origin_xy[1] + np.asarray(i, np.float64) * self.resolution_m
        return x, y

    def cell_of(self, x, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The cell holding each world point (nearest cell centre).

        Returns:
            i, j: int64 indices clipped to the grid; inside: bool, True where the point lies in
            the cells' area (unclipped index within the grid).
        """
        fi, fj = self.to_index(x, y)
        i = np.rint(fi).astype(np.int64)
        j = np.rint(fj).astype(np.int64)
        h, w = self.shape
        inside = (i >= 0) & (i < h) & (j >= 0) & (j < w)
        return np.clip(i, 0, h - 1), np.clip(j, 0, w - 1), inside

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """World coordinates of the cell centres: x (1, W) and y (H, 1), float64, metres."""
        x = self.origin_xy[0] + np.arange(self.shape[1])[None, :] * self.resolution_m
        y = self.origin_xy[1] + np.arange(self.shape[0])[:, None] * self.resolution_m
        return x, y

    def window(self, x: float, y: float, reach_m: float) -> tuple[int, int, int, int]:
        """Index window ``[i0, i1) x [j0, j1)`` of the cells within ``reach_m`` of world (x, y).

        The window is clipped to the grid; it is empty (i0 >= i1 or j0 >= j1) when the disc
        misses the grid.
        """
        j_c = (x - self.origin_xy[0]) / self.resolution_m
        i_c = (y - self.origin_xy[1]) / self.resolution_m
        k = reach_m / self.resolution_m
        h, w = self.shape
        i0, i1 = max(int(math.floor(i_c - k)), 0), min(int(math.ceil(i_c + k)) + 1, h)
        j0, j1 = max(int(math.floor(j_c - k)), 0), min(int(math.ceil(j_c + k)) + 1, w)
        return i0, i1, j0, j1

    # -- extent ----------------------------------------------------------------------------
    @property
    def size_m(self) -> tuple[float, float]:
        """(size_x, size_y) of the cells' area = (W * resolution_m, H * resolution_m)."""
        return self.shape[1] * self.resolution_m, self.shape[0] * self.resolution_m

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the cells' area (outer cell edges), metres."""
        res = self.resolution_m
        x0, y0 = self.origin_xy[0] - res / 2, self.origin_xy[1] - res / 2
        sx, sy = self.size_m
        return x0, x0 + sx, y0, y0 + sy

    @property
    def centre_extent_m(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the cell centres, where interpolation needs no clamping."""
        res = self.resolution_m
        h, w = self.shape
        x0, y0 = self.origin_xy
        return x0, x0 + (w - 1) * res, y0, y0 + (h - 1) * res

    def contains(self, x, y, tol_cells: float = 0.0) -> np.ndarray:
        """Bool, broadcast shape: True where world (x, y) lies within the cell centres' span
        (``centre_extent_m``), widened by ``tol_cells`` cells on every side."""
        return self._inside(*self.to_index(x, y), tol_cells)

    def _inside(self, i, j, tol_cells: float = 0.0):
        h, w = self.shape
        t = tol_cells
        return (i >= -t) & (i <= h - 1 + t) & (j >= -t) & (j <= w - 1 + t)

    # -- sampling --------------------------------------------------------------------------
    def bilinear(self, values: np.ndarray, x, y, outside: str = "clamp") -> np.ndarray:
        """Bilinear interpolation of ``values`` at world points.

        Args:
            values: (H, W) array on this grid.
            x, y: world coordinates, metres, broadcastable to one shape.
            outside: "clamp" (points beyond the cell centres take the nearest edge value) or
                "nan" (NaN beyond the centres' span, see ``contains``).

        Returns:
            float64 array of the broadcast shape.
        """
        self._check_values(values)
        if outside not in ("clamp", "nan"):
            raise ValueError(f"Grid2D.bilinear: outside must be 'clamp' or 'nan', got {outside!r}")
        i, j = self.to_index(x, y)
        out = bilinear_at_index(values, i, j)
        if outside == "nan":
            out = np.where(self._inside(i, j), out, np.nan)
        return out

    def nearest(self, values: np.ndarray, x, y) -> np.ndarray:
        """``values`` of the cell holding each world point (clamped to the grid)."""
        self._check_values(values)
        i, j, _ = self.cell_of(x, y)
        return values[i, j]

    def _check_values(self, values: np.ndarray) -> None:
        if tuple(np.shape(values)[:2]) != self.shape:
            raise ValueError(
                f"Grid2D: values of shape {np.shape(values)} on a grid of shape {self.shape}"
            )


@dataclass(frozen=True)
class Grid3D:
    """A regular 3-D grid of cubic cells (voxels), ``values[i, j, k]`` at
    x = origin_x + j * res, y = origin_y + i * res, z = origin_z + k * res (cell centres).

    Attributes:
        resolution_m: cell size, metres.
        origin_xyz: world (x, y, z) of the centre of cell [0, 0, 0], metres.
        shape: (H, W, D) = (cells along +y, +x, +z).
    """

    resolution_m: float
    origin_xyz: tuple[float, float, float]
    shape: tuple[int, int, int]

    def __post_init__(self) -> None:
        _normalise_fields(self, "origin_xyz", 3)

    @property
    def xy(self) -> Grid2D:
        """The horizontal grid (rows along +y, columns along +x)."""
        return Grid2D(self.resolution_m, self.origin_xyz[:2], self.shape[:2])

    def to_index(self, x, y, z) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Continuous indices (i, j, k) of world points; float64."""
        i, j = self.xy.to_index(x, y)
        k = (np.asarray(z, np.float64) - self.origin_xyz[2]) / self.resolution_m
        return i, j, k

    def to_world(self, i, j, k) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World (x, y, z) of indices (i, j, k); float64."""
        x, y = self.xy.to_world(i, j)
        return x, y, self.origin_xyz[2] + np.asarray(k, np.float64) * self.resolution_m

    @property
    def extent_m(self) -> tuple[float, float, float, float, float, float]:
        """(x_min, x_max, y_min, y_max, z_min, z_max) of the cells' volume, metres."""
        z0 = self.origin_xyz[2] - self.resolution_m / 2
        return (*self.xy.extent_m, z0, z0 + self.shape[2] * self.resolution_m)

    def contains(self, x, y, z) -> np.ndarray:
        """Bool: True where the world point lies within the cell centres' span (as
        ``Grid2D.contains``)."""
        i, j, k = self.to_index(x, y, z)
        return self.xy._inside(i, j) & (k >= 0) & (k <= self.shape[2] - 1)
