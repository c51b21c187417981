"""Stones and roots: drawn per terrain class, then stamped onto any grid as raised features.

The world's height field and its colour texture both stamp the same world-frame stones and
root segments, each on its own grid (``trav_nets.geometry.Grid2D``); stamping takes the
maximum of the feature and what is already there (features on top of each other do not add).
"""

from __future__ import annotations

import math

import numpy as np

from trav_nets.geometry.grid import Grid2D
from trav_nets.sim import _config as C
from trav_nets.sim._random import STREAM_ROOTS, STREAM_STONES, component_rng
from trav_nets.sim.world_config import TerrainClass

__all__ = ["draw_roots", "draw_stones", "segment_distance", "stamp_roots", "stamp_stones"]

# Roots are chains of segments this long, metres.
ROOT_SEGMENT_M = 0.1


def segment_distance(x, y, pts: np.ndarray, reach: float = math.inf) -> np.ndarray:
    """Distance of grid points (x (1, W), y (H, 1)) to a polyline (P, 2).

    Only cells within ``reach`` of a segment get their true distance; the others keep ``inf``
    (callers that threshold the distance need no more, and it keeps long strips cheap).
    """
    xs, ys = x[0], y[:, 0]
    d = np.full((ys.size, xs.size), np.inf)
    for (ax, ay), (bx, by) in zip(pts[:-1], pts[1:]):
        if math.isfinite(reach):
            j0 = int(np.searchsorted(xs, min(ax, bx) - reach))
            j1 = int(np.searchsorted(xs, max(ax, bx) + reach, side="right"))
            i0 = int(np.searchsorted(ys, min(ay, by) - reach))
            i1 = int(np.searchsorted(ys, max(ay, by) + reach, side="right"))
        else:
            i0, i1, j0, j1 = 0, ys.size, 0, xs.size
        if i0 >= i1 or j0 >= j1:
            continue
        wx, wy = x[:, j0:j1], y[i0:i1]
        vx, vy = bx - ax, by - ay
        L2 = vx * vx + vy * vy
        t = 0.0 if L2 == 0 else np.clip(((wx - ax) * vx + (wy - ay) * vy) / L2, 0.0, 1.0)
        sub = d[i0:i1, j0:j1]
        np.minimum(sub, np.hypot(wx - ax - t * vx, wy - ay - t * vy), out=sub)
    return d


def _poisson_cells(class_map, c: TerrainClass, density: float, res, rng) -> np.ndarray:
    """Flat indices of Poisson(density * area) random cells of class ``c``."""
    cells = np.flatnonzero(class_map == c.id)
    if density <= 0 or cells.size == 0:
        return np.zeros(0, np.int64)
    n = int(rng.poisson(density * cells.size * res * res))
    return cells[rng.integers(0, cells.size, n)]


def draw_stones(
    class_map: np.ndarray, classes: list[TerrainClass], grid: Grid2D, scfg: dict, seed: int
) -> np.ndarray:
    """Stones of every class, centred on random cells of that class.

    Args:
        class_map: (H, W) uint8 class ids on ``grid``.
        classes: the world's terrain classes (``stone_density_per_m2``).
        grid: the world's grid.
        scfg: the resolved ``stones`` config.
        seed: world seed.

    Returns:
        (N, 6) float32: x, y, height_m, radius_x_m, radius_y_m, yaw of each stone.
    """
    h_range = C.value_range(scfg["height_m"], "stones.height_m")
    r_range = C.value_range(scfg["radius_m"], "stones.radius_m")
    a_range = C.value_range(scfg["aspect"], "stones.aspect")
    rows = []
    for c in classes:
        rng = component_rng(seed, STREAM_STONES, c.id)
        cells = _poisson_cells(class_map, c, c.stone_density_per_m2, grid.resolution_m, rng)
        n = cells.size
        if n == 0:
            continue
        x, y = grid.to_world(*np.unravel_index(cells, class_map.shape))
        rx = rng.uniform(*r_range, n)
        rows.append(
            np.stack(
                [
                    x,
                    y,
                    rng.uniform(*h_range, n),
                    rx,
                    rx * rng.uniform(*a_range, n),
                    rng.uniform(0, np.pi, n),
                ],
                axis=1,
            )
        )
    if not rows:
        return np.zeros((0, 6), np.float32)
    return np.concatenate(rows).astype(np.float32)


def draw_roots(
    class_map: np.ndarray, classes: list[TerrainClass], grid: Grid2D, rcfg: dict, seed: int
) -> np.ndarray:
    """Roots of every class: meandering chains of ``ROOT_SEGMENT_M`` segments with a constant
    height; a root's half width equals its height (a half-buried cylinder).

    Args: as ``draw_stones``, with the resolved ``roots`` config.

    Returns:
        (K, 6) float32 root segments: x0, y0, x1, y1, height_m, half_width_m.
    """
    h_range = C.value_range(rcfg["height_m"], "roots.height_m")
    l_range = C.value_range(rcfg["length_m"], "roots.length_m")
    curv = float(rcfg["curvature"])
    seg_m = ROOT_SEGMENT_M
    rows = []
    for c in classes:
        rng = component_rng(seed, STREAM_ROOTS, c.id)
        cells = _poisson_cells(class_map, c, c.root_density_per_m2, grid.resolution_m, rng)
        for cell in cells:
            p = np.array(grid.to_world(*np.unravel_index(cell, class_map.shape)))
            h = rng.uniform(*h_range)
            heading = rng.uniform(0, 2 * np.pi)
            n_seg = max(int(round(rng.uniform(*l_range) / seg_m)), 1)
            for _ in range(n_seg):
                heading += curv * rng.standard_normal()
                q = p + seg_m * np.array([np.cos(heading), np.sin(heading)])
                rows.append([p[0], p[1], q[0], q[1], h, h])
                p = q
    if not rows:
        return np.zeros((0, 6), np.float32)
    return np.asarray(rows, np.float32)


def _window_centres(grid: Grid2D, i0: int, i1: int, j0: int, j1: int):
    """World x (1, j1 - j0) and y (i1 - i0, 1) of the cell centres of an index window."""
    gx = grid.origin_xy[0] + np.arange(j0, j1)[None, :] * grid.resolution_m
    gy = grid.origin_xy[1] + np.arange(i0, i1)[:, None] * grid.resolution_m
    return gx, gy


def stamp_stones(out: np.ndarray, grid: Grid2D, stones: np.ndarray) -> None:
    """Raise ``out`` in place to the ellipsoidal caps of ``stones`` (maximum, not sum).

    Args:
        out: (H, W) float64 heights on ``grid`` (any grid: the texture stamps on its own).
        grid: the grid of ``out``.
        stones: (N, 6) as returned by ``draw_stones``.
    """
    for x, y, h, rx, ry, yaw in stones.astype(np.float64):
        i0, i1, j0, j1 = grid.window(x, y, max(rx, ry))
        if i0 >= i1 or j0 >= j1:
            continue
        gx, gy = _window_centres(grid, i0, i1, j0, j1)
        dx, dy = gx - x, gy - y
        u = dx * math.cos(yaw) + dy * math.sin(yaw)
        v = -dx * math.sin(yaw) + dy * math.cos(yaw)
        cap = h * np.sqrt(np.clip(1.0 - (u / rx) ** 2 - (v / ry) ** 2, 0.0, None))
        np.maximum(out[i0:i1, j0:j1], cap, out=out[i0:i1, j0:j1])


def stamp_roots(out: np.ndarray, grid: Grid2D, segments: np.ndarray) -> None:
    """Raise ``out`` (H, W) on ``grid`` in place to half-cylinder root segments (maximum, not
    sum); ``segments`` (K, 6) as returned by ``draw_roots``."""
    for x0, y0, x1, y1, h, w in segments.astype(np.float64):
        i0, i1, j0, j1 = grid.window(
            (x0 + x1) / 2, (y0 + y1) / 2, w + math.hypot(x1 - x0, y1 - y0) / 2
        )
        if i0 >= i1 or j0 >= j1:
            continue
        gx, gy = _window_centres(grid, i0, i1, j0, j1)
        d = segment_distance(gx, gy, np.array([[x0, y0], [x1, y1]]))
        ridge = h * np.sqrt(np.clip(1.0 - (d / w) ** 2, 0.0, None))
        np.maximum(out[i0:i1, j0:j1], ridge, out=out[i0:i1, j0:j1])
