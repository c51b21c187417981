"""Obstacles and vegetation: MuJoCo geoms placed on a world's terrain, and their footprints.

Rigid geoms (rocks, trunks, walls) collide; vegetation (grass tufts, saplings' crowns) is
visual and depth only. Each obstacle item of the world config draws from its own random
stream; placement tries random spots (or spots around random cluster centres) and keeps the
ones that respect the item's classes, the map edge and the spacing to earlier geoms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from trav_nets.geometry.grid import Grid2D
from trav_nets.sim import _config as C
from trav_nets.sim._random import STREAM_OBSTACLES, component_rng

__all__ = [
    "OBSTACLE_COMPLIANT",
    "OBSTACLE_FREE",
    "OBSTACLE_RIGID",
    "Obstacle",
    "place_obstacles",
]

OBSTACLE_FREE, OBSTACLE_RIGID, OBSTACLE_COMPLIANT = 0, 1, 2

# Random spots tried per obstacle (and per cluster centre) before giving up on it.
MAX_TRIES = 50


@dataclass(frozen=True)
class Obstacle:
    """One MuJoCo geom standing on the terrain.

    ``quat`` is the full orientation (w, x, y, z): ``R = Rz(yaw) @ Ry(tilt)``, i.e. a capsule or
    cylinder axis leans by ``tilt`` towards the ``yaw`` heading. Use ``quat`` in the MJCF;
    ``yaw`` alone is exact only for untilted geoms.

    Attributes:
        kind: MuJoCo geom type: "box" | "cylinder" | "capsule" | "ellipsoid" | "sphere".
        pos: world-frame geom centre, metres.
        size: MuJoCo size semantics, padded with zeros to 3 (box/ellipsoid: half-extents;
            sphere: radius; cylinder: radius, half-height; capsule: radius, half-length).
        yaw: heading about +z, rad.
        rigid: True collides (rocks, trunks, walls); False is vegetation: visual + depth only.
        rgba: colour.
        label: "rock" | "trunk" | "log" | "wall" | "grass_tuft" | "sapling" | ...
        quat: full orientation (w, x, y, z).
    """

    kind: str
    pos: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float
    rigid: bool
    rgba: tuple[float, float, float, float]
    label: str
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)


def _yaw_tilt_quat(yaw: float, tilt: float) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) of Rz(yaw) @ Ry(tilt)."""
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    ct, st = math.cos(tilt / 2), math.sin(tilt / 2)
    return (cy * ct, -sy * st, cy * st, sy * ct)


def _footprint(kind, size, yaw, tilt, x, y, gx, gy, res: float) -> np.ndarray:
    """Bool mask of the geom's vertical projection on the grid points (gx (1, w), gy (h, 1)).

    Footprints are widened to at least one cell, so that a 1 cm grass blade still marks the
    cell it stands in.
    """
    dx, dy = gx - x, gy - y
    u = dx * math.cos(yaw) + dy * math.sin(yaw)
    v = -dx * math.sin(yaw) + dy * math.cos(yaw)
    if kind == "box":
        return (np.abs(u) <= max(size[0], res / 2)) & (np.abs(v) <= max(size[1], res / 2))
    r_min = res / math.sqrt(2.0)  # a disc this wide always holds a cell centre
    if kind == "ellipsoid":
        return (u / max(size[0], r_min)) ** 2 + (v / max(size[1], r_min)) ** 2 <= 1.0
    if kind == "sphere":
        return u * u + v * v <= max(size[0], r_min) ** 2
    # capsule / cylinder: the axis projects onto a segment along the yaw heading
    half = size[1] * math.sin(tilt)
    along = np.clip(u, -half, half)
    return (u - along) ** 2 + v * v <= max(size[0], r_min) ** 2


def _xy_radius(kind, size, tilt) -> float:
    """Radius of a disc around the centre that contains the footprint, metres."""
    if kind in ("box", "ellipsoid"):
        return math.hypot(size[0], size[1]) if kind == "box" else max(size[0], size[1])
    if kind == "sphere":
        return size[0]
    return size[1] * math.sin(tilt) + 2 * size[0]


def _vertical_half(kind, size, tilt) -> float:
    if kind in ("box", "ellipsoid"):
        return size[2]
    if kind == "sphere":
        return size[0]
    if kind == "cylinder":
        return size[1] * math.cos(tilt) + size[0] * math.sin(tilt)
    return size[1] * math.cos(tilt) + size[0]


def _draw_int(rng: np.random.Generator, value) -> int:
    """An int, or a uniform draw from an inclusive [min, max] (validated before)."""
    lo, hi = C.int_range(value, "count")
    return int(rng.integers(lo, hi + 1))


@dataclass(frozen=True)
class _Shape:
    """One drawn geom before placement: MuJoCo size, tilt and yaw (rad), footprint radius and
    crown radius (0 without a crown), metres."""

    size: np.ndarray
    tilt: float
    yaw: float
    radius: float
    crown_radius: float


class _Placer:
    """Places the obstacle items of one world, in order, on its height and class maps."""

    def __init__(self, heights: np.ndarray, class_map: np.ndarray, grid: Grid2D, by_name: dict):
        self.heights = heights
        self.class_map = class_map
        self.grid = grid
        self.by_name = by_name
        self.omap = np.zeros(grid.shape, np.uint8)
        self.obstacles: list[Obstacle] = []
        self.placed: list[tuple[float, float, float, bool]] = []  # x, y, radius, rigid
        x_lo, _, y_lo, _ = grid.extent_m
        self.half = np.array(grid.size_m) / 2
        self.lo_xy = np.array([x_lo, y_lo])
        self.hi_xy = self.lo_xy + 2 * self.half
        cx, cy = grid.cell_centres()
        self.cx_grid, self.cy_grid = cx[0], cy[:, 0]

    def place_item(self, item: dict, rng: np.random.Generator) -> None:
        """Clusters first (when the item has them), then ``count`` scattered geoms."""
        if item["clusters"] is not None:
            cl = item["clusters"]
            for _ in range(_draw_int(rng, cl["count"])):
                self._place_cluster(item, cl, rng)
        for _ in range(_draw_int(rng, item["count"])):
            for _ in range(MAX_TRIES):
                x, y = rng.uniform(self.lo_xy, self.hi_xy)
                if self._try_place(item, rng, x, y):
                    break

    def _place_cluster(self, item: dict, cl: dict, rng: np.random.Generator) -> None:
        margin = 0.05 * 2 * self.half
        for _ in range(MAX_TRIES):
            c = rng.uniform(self.lo_xy + margin, self.hi_xy - margin)
            if self._class_ok(item, *c):
                break
        else:
            return
        radius = float(rng.uniform(*C.value_range(cl["radius_m"], "radius_m")))
        for _ in range(_draw_int(rng, cl["members"])):
            off = rng.normal(0.0, radius / 2, 2)
            norm = np.hypot(*off)
            if norm > radius:
                off *= radius / norm
            self._try_place(item, rng, c[0] + off[0], c[1] + off[1])

    def _class_ok(self, item: dict, x: float, y: float) -> bool:
        if not item["classes"]:
            return True
        i, j, _ = self.grid.cell_of(x, y)
        return self.class_map[i, j] in {self.by_name[n].id for n in item["classes"]}

    @staticmethod
    def _draw_shape(item: dict, rng: np.random.Generator) -> _Shape:
        size = rng.uniform(item["size_m"]["min"], item["size_m"]["max"])
        tilt = math.radians(rng.uniform(*C.value_range(item["tilt_deg"], "tilt_deg")))
        yaw = float(rng.uniform(-math.pi, math.pi))
        rc = 0.0
        if item["crown"] is not None:
            rc = float(rng.uniform(*C.value_range(item["crown"]["radius_m"], "crown.radius_m")))
        return _Shape(size, tilt, yaw, _xy_radius(item["kind"], size, tilt), rc)

    def _fits(self, item: dict, x: float, y: float, shape: _Shape) -> bool:
        """Inside the map (with the crown) and clear of the geoms placed before."""
        rc, r = shape.crown_radius, shape.radius
        reach = max(r, rc + shape.size[1] * math.sin(shape.tilt) if rc else 0.0)
        xy = np.array([x, y])
        if np.any(xy - reach < self.lo_xy) or np.any(xy + reach > self.hi_xy):
            return False
        spacing = item["min_spacing_m"]
        for px, py, pr, prigid in self.placed:
            # rigid geoms keep their spacing from everything; vegetation only avoids rigid geoms
            if (item["rigid"] or prigid) and math.hypot(x - px, y - py) < r + pr + (
                spacing if item["rigid"] and prigid else 0.0
            ):
                return False
        return True

    def _footprint_window(self, kind, size, yaw, tilt, x, y, reach):
        i0, i1, j0, j1 = self.grid.window(x, y, reach)
        mask = _footprint(
            kind,
            size,
            yaw,
            tilt,
            x,
            y,
            self.cx_grid[None, j0:j1],
            self.cy_grid[i0:i1, None],
            self.grid.resolution_m,
        )
        return (i0, i1, j0, j1), mask

    def _try_place(self, item: dict, rng: np.random.Generator, x: float, y: float) -> bool:
        shape = self._draw_shape(item, rng)
        if not self._class_ok(item, x, y) or not self._fits(item, x, y, shape):
            return False
        kind, size, yaw, tilt = item["kind"], shape.size, shape.yaw, shape.tilt
        (i0, i1, j0, j1), mask = self._footprint_window(kind, size, yaw, tilt, x, y, shape.radius)
        ground = (
            float(self.heights[i0:i1, j0:j1][mask].min())
            if mask.any()
            else self.grid.bilinear(self.heights, x, y).item()
        )
        z = ground + _vertical_half(kind, size, tilt) - item["sink_m"]
        rgb = np.asarray(item["rgba"][:3]) * (1 + item["rgba_variation"] * rng.standard_normal(3))
        rgba = (*np.clip(rgb, 0.0, 1.0), item["rgba"][3])
        size3 = tuple(float(s) for s in size) + (0.0,) * (3 - len(size))
        self.obstacles.append(
            Obstacle(
                kind=kind,
                pos=(float(x), float(y), float(z)),
                size=size3,
                yaw=yaw,
                rigid=item["rigid"],
                rgba=tuple(float(c) for c in rgba),
                label=item["label"],
                quat=_yaw_tilt_quat(yaw, tilt),
            )
        )
        sub = self.omap[i0:i1, j0:j1]
        if item["rigid"]:
            sub[mask] = OBSTACLE_RIGID
        else:
            sub[mask & (sub != OBSTACLE_RIGID)] = OBSTACLE_COMPLIANT
        self.placed.append((float(x), float(y), shape.radius, item["rigid"]))
        if item["crown"] is not None:
            self._add_crown(item, np.array([x, y, z]), shape)
        return True

    def _add_crown(self, item: dict, base: np.ndarray, shape: _Shape) -> None:
        """A sapling's crown: an ellipsoid around the top of the stem, never colliding."""
        yaw, tilt, rc = shape.yaw, shape.tilt, shape.crown_radius
        axis = np.array(
            [math.sin(tilt) * math.cos(yaw), math.sin(tilt) * math.sin(yaw), math.cos(tilt)]
        )
        top = base + shape.size[1] * axis
        tx, ty = float(top[0]), float(top[1])
        self.obstacles.append(
            Obstacle(
                kind="ellipsoid",
                pos=(tx, ty, float(top[2] + 0.6 * rc)),
                size=(rc, rc, 1.3 * rc),
                yaw=yaw,
                rigid=False,
                rgba=tuple(float(c) for c in item["crown"]["rgba"]),
                label=item["label"],
                quat=_yaw_tilt_quat(yaw, 0.0),
            )
        )
        (i0, i1, j0, j1), crown = self._footprint_window("sphere", (rc,), 0.0, 0.0, tx, ty, rc)
        sub = self.omap[i0:i1, j0:j1]
        sub[crown & (sub != OBSTACLE_RIGID)] = OBSTACLE_COMPLIANT


def place_obstacles(
    items: list[dict], heights: np.ndarray, class_map: np.ndarray, grid: Grid2D, seed: int, by_name
) -> tuple[list[Obstacle], np.ndarray]:
    """Place the resolved obstacle items of a world config, item ``k`` from its own stream.

    Args:
        items: the resolved ``obstacles`` list of the world config.
        heights: (H, W) float32 terrain heights on ``grid`` (geoms stand on the lowest point
            of their footprint, minus ``sink_m``).
        class_map: (H, W) uint8 class ids (an item's ``classes`` restrict where it stands).
        grid: the world's grid.
        seed: world seed.
        by_name: terrain class name -> ``TerrainClass``.

    Returns:
        the geoms, and the (H, W) uint8 obstacle map: ``OBSTACLE_FREE``, ``OBSTACLE_RIGID``
        (rigid footprints) or ``OBSTACLE_COMPLIANT`` (vegetation footprints).
    """
    placer = _Placer(heights, class_map, grid, by_name)
    for idx, item in enumerate(items):
        placer.place_item(item, component_rng(seed, STREAM_OBSTACLES, idx))
    return placer.obstacles, placer.omap
