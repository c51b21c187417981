"""Procedural worlds: macro relief, terrain classes, micro-roughness, stones, roots, obstacles.

A world is a pure function of a config (``conf/world/<name>.yaml``) and a seed: the same pair
gives bitwise identical arrays. Each component draws from its own random stream
(``trav_nets.sim._random``), so changing, say, the obstacle density leaves the relief, the
class map and the stones as they were.

Array convention: ``trav_nets.geometry.Grid2D`` (shared with MuJoCo's hfield):
``heights[i, j]`` is the height of the cell centred at world ``x = origin_x + j * resolution_m``,
``y = origin_y + i * resolution_m``; row index grows with +y (north), column index with +x
(east). The texture has the same orientation (row 0 at the south edge) and covers the cells'
area, ``W * resolution_m`` by ``H * resolution_m``. See docs/world.md for every config key.

The parts: ``world_config`` (schema, defaults, validation), ``_relief`` (macro relief
generators), ``stamping`` (stones and roots), ``obstacles`` (geoms and footprints),
``texture`` (colour); this module assembles them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from trav_nets.geometry.grid import Grid2D
from trav_nets.sim import _config as C
from trav_nets.sim._config import WorldConfigError
from trav_nets.sim._random import (
    STREAM_REGIONS,
    STREAM_RELIEF,
    STREAM_ROUGHNESS,
    STREAM_TEXTURE,
    component_rng,
)
from trav_nets.sim._relief import (
    GENERATORS,
    bumps,
    ditches,
    holes,
    rails,
    slope,
    smooth_noise,
    steps,
    unit_noise,
)
from trav_nets.sim.obstacles import OBSTACLE_RIGID, Obstacle, place_obstacles
from trav_nets.sim.stamping import (
    draw_roots,
    draw_stones,
    segment_distance,
    stamp_roots,
    stamp_stones,
)
from trav_nets.sim.texture import terrain_texture
from trav_nets.sim.world_config import (
    DEFAULT_CLASSES,
    TerrainClass,
    layer_value,
    load_world_config,
    resolve_world_config,
)

__all__ = [
    "DEFAULT_CLASSES",
    "GENERATORS",
    "Obstacle",
    "TerrainClass",
    "World",
    "WorldConfigError",
    "bumps",
    "ditches",
    "generate_world",
    "holes",
    "load_world_config",
    "rails",
    "resolve_world_config",
    "slope",
    "smooth_noise",
    "stamp_roots",
    "stamp_stones",
    "steps",
]


@dataclass(eq=False)
class World:
    """A generated world: the truth a recording is made on.

    Attributes:
        name: config name.
        seed: generation seed.
        resolution_m: cell size, metres.
        origin_xy: (2,) float64, world (x, y) of the centre of cell [0, 0], metres.
        heights: (H, W) float32, metres: collision surface (macro + micro-roughness + stones/roots).
        heights_macro: (H, W) float32, metres: the macro relief only.
        class_map: (H, W) uint8, ``TerrainClass.id`` per cell.
        obstacle_map: (H, W) uint8: 0 free, 1 rigid obstacle footprint, 2 vegetation footprint.
        classes: the terrain classes of this world.
        obstacles: rigid obstacles and vegetation geoms.
        texture: (Ht, Wt, 3) uint8 RGB over the cells' area, row 0 at the south edge.
        config: the resolved (defaults filled in) JSON-serialisable config.
        stones: (N, 6) float32: x, y, height_m, radius_x_m, radius_y_m, yaw of each stone.
        root_segments: (K, 6) float32: x0, y0, x1, y1, height_m, half_width_m of root segments.
    """

    name: str
    seed: int
    resolution_m: float
    origin_xy: np.ndarray
    heights: np.ndarray
    heights_macro: np.ndarray
    class_map: np.ndarray
    obstacle_map: np.ndarray
    classes: list[TerrainClass]
    obstacles: list[Obstacle]
    texture: np.ndarray
    config: dict
    stones: np.ndarray = field(default_factory=lambda: np.zeros((0, 6), np.float32))
    root_segments: np.ndarray = field(default_factory=lambda: np.zeros((0, 6), np.float32))
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def shape(self) -> tuple[int, int]:
        return self.heights.shape

    @property
    def grid(self) -> Grid2D:
        """The grid of ``heights``, ``class_map`` and ``obstacle_map``."""
        return Grid2D(self.resolution_m, self.origin_xy, self.heights.shape)

    @property
    def size_m(self) -> tuple[float, float]:
        """(size_x, size_y) of the area covered by the cells, metres."""
        return self.grid.size_m

    def height_at(self, x, y) -> np.ndarray:
        """Bilinear interpolation of ``heights`` at world (x, y); clamped at the map edges.

        Args:
            x, y: arrays of any (broadcastable) shape, metres.

        Returns:
            float64 array of the broadcast shape, metres.
        """
        return self.grid.bilinear(self.heights, x, y)

    def class_at(self, x, y) -> np.ndarray:
        """Class id of the cell containing world (x, y) (nearest cell centre, clamped)."""
        return self.grid.nearest(self.class_map, x, y)

    def class_names(self) -> dict[int, str]:
        return {c.id: c.name for c in self.classes}

    def class_by_name(self, name: str) -> TerrainClass:
        for c in self.classes:
            if c.name == name:
                return c
        raise KeyError(f"world '{self.name}' has no terrain class '{name}'")

    def free_mask(self, clearance_m: float = 0.5, max_slope_deg: float = 15.0) -> np.ndarray:
        """(H, W) bool: cells at least ``clearance_m`` from rigid obstacles and the map edge,
        with the macro slope below ``max_slope_deg`` everywhere within ``clearance_m``."""
        key = (float(clearance_m), float(max_slope_deg))
        if key in self._cache:
            return self._cache[key]
        res = self.resolution_m
        k = max(int(math.ceil(clearance_m / res)), 0)
        h, w = self.heights.shape
        free = np.zeros((h, w), bool)
        free[k : h - k, k : w - k] = True
        rigid = self.obstacle_map == OBSTACLE_RIGID
        if rigid.any():
            free &= ndimage.distance_transform_edt(~rigid) * res > clearance_m
        gy, gx = np.gradient(self.heights_macro.astype(np.float64), res)
        steep = np.hypot(gx, gy) > math.tan(math.radians(max_slope_deg))
        if steep.any():
            free &= ndimage.distance_transform_edt(~steep) * res > clearance_m
        self._cache[key] = free
        return free

    def sample_free_pose(
        self,
        rng: np.random.Generator,
        clearance_m: float = 0.5,
        max_slope_deg: float = 15.0,
    ) -> tuple[float, float, float]:
        """A random (x, y, yaw) at least ``clearance_m`` from rigid obstacles and the map edges,
        on ground no steeper than ``max_slope_deg`` within ``clearance_m``.

        Vegetation does not count as an obstacle (the rover may start in tall grass).
        """
        idx = np.flatnonzero(self.free_mask(clearance_m, max_slope_deg))
        if idx.size == 0:
            raise RuntimeError(
                f"world '{self.name}' (seed {self.seed}): no free pose with clearance "
                f"{clearance_m} m and slope <= {max_slope_deg} deg"
            )
        i, j = np.unravel_index(idx[rng.integers(idx.size)], self.heights.shape)
        x, y = self.grid.to_world(i, j)
        return float(x), float(y), float(rng.uniform(-math.pi, math.pi))

    def truth_arrays(self) -> dict[str, np.ndarray]:
        """The world's truth for a recording's ``truth/`` part (plain numpy arrays)."""
        return {
            "heights": self.heights,
            "heights_macro": self.heights_macro,
            "class_map": self.class_map,
            "obstacle_map": self.obstacle_map,
            "resolution_m": np.asarray(self.resolution_m, np.float64),
            "origin_xy": np.asarray(self.origin_xy, np.float64),
            "stones": self.stones,
            "root_segments": self.root_segments,
        }


# ----------------------------------------------------------------------------- generation


def generate_world(config: Mapping, seed: int) -> World:
    """Build a world from a config (see ``resolve_world_config``) and a seed, deterministically."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise WorldConfigError(f"world seed: expected an integer >= 0, got {seed!r}")
    seed = int(seed)
    cfg = resolve_world_config(config)
    grid = Grid2D.centred(cfg["size_m"], cfg["resolution_m"])
    res, shape = grid.resolution_m, grid.shape
    classes = [
        TerrainClass(name=name, **{**c, "color": tuple(float(v) for v in c["color"])})
        for name, c in cfg["classes"].items()
    ]
    by_name = {c.name: c for c in classes}

    macro = relief(cfg["relief"], shape, res, seed)
    if cfg["zero_mean"]:
        macro -= np.float32(macro.mean(dtype=np.float64))
    class_map = _class_map(cfg["regions"], grid, seed, by_name)
    rough = _roughness(class_map, classes, res, cfg["roughness_blend_m"], seed)
    stones = draw_stones(class_map, classes, grid, cfg["stones"], seed)
    root_segments = draw_roots(class_map, classes, grid, cfg["roots"], seed)
    features = np.zeros(shape, np.float64)
    stamp_stones(features, grid, stones)
    stamp_roots(features, grid, root_segments)
    heights = (macro.astype(np.float64) + rough + features).astype(np.float32)

    obstacles, obstacle_map = place_obstacles(
        cfg["obstacles"], heights, class_map, grid, seed, by_name
    )
    texture = terrain_texture(
        class_map,
        classes,
        resolution_m=res,
        texture_resolution_m=float(cfg["texture_resolution_m"]),
        rng=component_rng(seed, STREAM_TEXTURE),
        origin_xy=np.array(grid.origin_xy),
        stones=stones,
        root_segments=root_segments,
        stone_cfg=cfg["stones"],
        root_cfg=cfg["roots"],
    )
    return World(
        name=cfg["name"],
        seed=seed,
        resolution_m=res,
        origin_xy=np.array(grid.origin_xy),
        heights=heights,
        heights_macro=macro.astype(np.float32),
        class_map=class_map,
        obstacle_map=obstacle_map,
        classes=classes,
        obstacles=obstacles,
        texture=texture,
        config=cfg,
        stones=stones,
        root_segments=root_segments,
    )


def relief(items: list, shape: tuple[int, int], resolution_m: float, seed: int) -> np.ndarray:
    """The macro relief of a world: the sum of its resolved ``relief`` items.

    Args:
        items: the resolved ``relief`` list (generator items and ``mix`` items).
        shape: (H, W) cells.
        resolution_m: cell size, metres.
        seed: world seed (item ``k`` draws from its own stream).

    Returns:
        (H, W) float32 heights, metres (not zero-mean: ``generate_world`` does that).
    """
    total = np.zeros(shape, np.float32)
    for i, item in enumerate(items):
        rng = component_rng(seed, STREAM_RELIEF, i)
        total += _relief_item(item, shape, resolution_m, rng, f"relief[{i}]")
    return total


def _relief_item(item: dict, shape, res: float, rng, key: str) -> np.ndarray:
    if item["type"] == "mix":
        opts = item["options"]
        lo, hi = C.int_range(item.get("choose", 1), f"{key}.choose")
        n = int(rng.integers(lo, hi + 1))
        picked = sorted(rng.choice(len(opts), size=n, replace=False).tolist())
        total = np.zeros(shape, np.float32)
        for k in picked:
            sub = np.random.default_rng(rng.integers(2**63))
            total += _relief_item(opts[k], shape, res, sub, f"{key}.options[{k}]")
        return total
    params = {k: v for k, v in item.items() if k != "type"}
    try:
        return GENERATORS[item["type"]](shape, res, rng, **params)
    except WorldConfigError as e:
        raise WorldConfigError(f"{key} ({item['type']}): {e}") from None


def _class_map(regions: dict, grid: Grid2D, seed: int, by_name: dict) -> np.ndarray:
    """(H, W) uint8 class ids: the background, then each layer painted over in order."""
    shape = grid.shape
    cmap = np.full(shape, by_name[regions["background"]].id, np.uint8)
    for i, layer in enumerate(regions["layers"]):
        rng = component_rng(seed, STREAM_REGIONS, i)
        kind = layer["type"]
        if kind in ("strips_x", "strips_y"):
            names = layer["classes"]
            n_cells = shape[1] if kind == "strips_x" else shape[0]
            band = np.minimum(np.arange(n_cells) * len(names) // n_cells, len(names) - 1)
            ids = np.array([by_name[n].id for n in names], np.uint8)[band]
            cmap[:] = ids[None, :] if kind == "strips_x" else ids[:, None]
            continue
        eligible = np.ones(shape, bool)
        if layer_value(layer, "over"):
            eligible = np.isin(cmap, [by_name[n].id for n in layer["over"]])
        inside = _layer_inside(layer, grid, rng, eligible)
        if inside is not None:
            cmap[inside & eligible] = by_name[layer["class"]].id
    return cmap


def _layer_inside(layer: dict, grid: Grid2D, rng, eligible: np.ndarray) -> np.ndarray | None:
    """(H, W) bool cells a patches / blobs / rect / strip layer covers (None: none)."""
    res = grid.resolution_m
    if layer["type"] == "patches":
        field_ = unit_noise(grid.shape, layer_value(layer, "scale_m") / res, rng)
        frac = float(layer["fraction"])
        vals = field_[eligible]
        if vals.size == 0 or frac <= 0:
            return None
        thresh = np.quantile(vals, 1.0 - frac) if frac < 1 else -np.inf
        return field_ > thresh
    sdf = _LAYER_SDF[layer["type"]](layer, grid, rng)
    noise_m = float(layer_value(layer, "border_noise_m"))
    if noise_m > 0:
        border_px = layer_value(layer, "border_scale_m") / res
        sdf = sdf + noise_m * unit_noise(grid.shape, border_px, rng)
    return sdf < 0


def _blobs_sdf(layer: dict, grid: Grid2D, rng) -> np.ndarray:
    """Signed distance (metres, < 0 inside) of a set of discs."""
    x, y = grid.cell_centres()
    lo, hi = C.value_range(layer["radius_m"], "radius_m")
    centres = layer_value(layer, "center_m") or []
    n_lo, n_hi = C.int_range(layer_value(layer, "count"), "count")
    n = len(centres) if centres else int(rng.integers(n_lo, n_hi + 1))
    sdf = np.full(grid.shape, np.inf)
    half = np.array([grid.shape[1] * grid.resolution_m / 2, grid.shape[0] * grid.resolution_m / 2])
    for k in range(n):
        c = centres[k] if centres else rng.uniform(-0.9 * half, 0.9 * half)
        r = float(rng.uniform(lo, hi)) if hi > lo else lo
        sdf = np.minimum(sdf, np.hypot(x - c[0], y - c[1]) - r)
    return sdf


def _rect_sdf(layer: dict, grid: Grid2D, rng) -> np.ndarray:
    """Signed distance (metres, < 0 inside) of a rotated rectangle."""
    x, y = grid.cell_centres()
    cx, cy = layer["center_m"]
    sx, sy = layer["size_m"]
    a = math.radians(layer_value(layer, "yaw_deg"))
    u = (x - cx) * math.cos(a) + (y - cy) * math.sin(a)
    v = -(x - cx) * math.sin(a) + (y - cy) * math.cos(a)
    du = np.abs(u) - sx / 2
    dv = np.abs(v) - sy / 2
    outside = np.hypot(np.maximum(du, 0), np.maximum(dv, 0))
    return outside + np.minimum(np.maximum(du, dv), 0)


def _strip_sdf(layer: dict, grid: Grid2D, rng) -> np.ndarray:
    """Signed distance (metres, < 0 inside) of a polyline of width ``width_m``, rounded by
    Chaikin corner cutting (end points kept)."""
    x, y = grid.cell_centres()
    pts = np.asarray(layer["points_m"], np.float64)
    for _ in range(3):
        if len(pts) < 3:
            break
        q = 0.75 * pts[:-1] + 0.25 * pts[1:]
        r = 0.25 * pts[:-1] + 0.75 * pts[1:]
        mid = np.stack([q, r], axis=1).reshape(-1, 2)[1:-1]
        pts = np.concatenate([pts[:1], mid, pts[-1:]])
    width = float(layer["width_m"])
    reach = width / 2 + 6.0 * float(layer_value(layer, "border_noise_m")) + 2 * grid.resolution_m
    return segment_distance(x, y, pts, reach) - width / 2


_LAYER_SDF = {"blobs": _blobs_sdf, "rect": _rect_sdf, "strip": _strip_sdf}


def _roughness(class_map, classes, res, blend_m, seed) -> np.ndarray:
    """Per-class micro-roughness, blended across class borders over ``blend_m``."""
    shape = class_map.shape
    present = [c for c in classes if np.any(class_map == c.id)]
    if len(present) == 1:
        c = present[0]
        rng = component_rng(seed, STREAM_ROUGHNESS, c.id)
        return c.roughness_amplitude_m * unit_noise(shape, c.roughness_scale_m / res, rng)
    total = np.zeros(shape)
    weight = np.zeros(shape)
    sigma = blend_m / res
    for c in present:
        w = (class_map == c.id).astype(np.float64)
        if sigma > 0:
            w = ndimage.gaussian_filter(w, sigma, mode="nearest")
        if c.roughness_amplitude_m > 0:
            rng = component_rng(seed, STREAM_ROUGHNESS, c.id)
            total += w * c.roughness_amplitude_m * unit_noise(shape, c.roughness_scale_m / res, rng)
        weight += w
    return total / np.maximum(weight, 1e-12)
