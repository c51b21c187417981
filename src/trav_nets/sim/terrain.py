"""Procedural worlds: macro relief, terrain classes, micro-roughness, stones, roots, obstacles.

A world is a pure function of a config (``conf/world/<name>.yaml``) and a seed: the same pair
gives bitwise identical arrays. Each component draws from its own random stream
(``numpy.random.default_rng([seed, component, index])``), so changing, say, the obstacle
density leaves the relief, the class map and the stones as they were.

Array convention (shared with MuJoCo's hfield): ``heights[i, j]`` is the height of the cell
centred at world ``x = origin_x + j * resolution_m``, ``y = origin_y + i * resolution_m``; row
index grows with +y (north), column index with +x (east). The texture has the same
orientation (row 0 at the south edge) and covers the cells' area, ``W * resolution_m`` by
``H * resolution_m``. See docs/world.md for every config key.
"""

from __future__ import annotations

import copy
import inspect
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy import ndimage

from trav_nets.sim import _config as C
from trav_nets.sim._config import WorldConfigError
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
    "steps",
]

# Random-stream ids, one per world component (never renumber: it would change every world).
_STREAM_RELIEF = 1
_STREAM_REGIONS = 2
_STREAM_ROUGHNESS = 3
_STREAM_STONES = 4
_STREAM_ROOTS = 5
_STREAM_OBSTACLES = 6
_STREAM_TEXTURE = 7

OBSTACLE_FREE, OBSTACLE_RIGID, OBSTACLE_COMPLIANT = 0, 1, 2

# Built-in terrain classes; a world config overrides any field per class. Roughness amplitude
# is the RMS height (metres) of the micro-relief, its scale the sigma (metres) of the Gaussian
# that shapes it: dominant wavelengths are ~2*pi*scale. The rover's wheel (radius 0.11 m)
# filters wavelengths much below its contact patch, so gravel is rough at 5-15 cm wavelengths
# with ~1 cm RMS (a few cm peak to peak), grass is lumpier and softer-looking at ~0.4 m, road and
# concrete are flat to about a millimetre.
DEFAULT_CLASSES: dict[str, dict[str, Any]] = {
    "road": {
        "id": 0,
        "friction": 0.9,
        "roughness_amplitude_m": 0.001,
        "roughness_scale_m": 0.1,
        "stone_density_per_m2": 0.0,
        "root_density_per_m2": 0.0,
        "color": [0.22, 0.22, 0.23],
        "texture_image": "gravel",
        "texture_tile_m": 0.8,
        "texture_contrast": 0.22,
        "texture_octaves": 2,
        "color_variation": 0.06,
        "variation_scale_m": 1.5,
    },
    "grass": {
        "id": 1,
        "friction": 0.6,
        "roughness_amplitude_m": 0.005,
        "roughness_scale_m": 0.06,
        "stone_density_per_m2": 0.0,
        "root_density_per_m2": 0.0,
        "color": [0.27, 0.42, 0.14],
        "texture_image": "grass",
        "texture_tile_m": 1.5,
        "texture_contrast": 0.45,
        "texture_octaves": 2,
        "color_variation": 0.12,
        "variation_scale_m": 1.0,
    },
    "concrete": {
        "id": 2,
        "friction": 0.85,
        "roughness_amplitude_m": 0.0012,
        "roughness_scale_m": 0.15,
        "stone_density_per_m2": 0.0,
        "root_density_per_m2": 0.0,
        "color": [0.66, 0.65, 0.62],
        "texture_image": "brick",
        "texture_tile_m": 4.0,
        "texture_contrast": 0.1,
        "texture_octaves": 1,
        "color_variation": 0.05,
        "variation_scale_m": 2.0,
    },
    "gravel": {
        "id": 3,
        "friction": 0.65,
        "roughness_amplitude_m": 0.008,
        "roughness_scale_m": 0.02,
        "stone_density_per_m2": 0.0,
        "root_density_per_m2": 0.0,
        "color": [0.55, 0.50, 0.44],
        "texture_image": "gravel",
        "texture_tile_m": 1.2,
        "texture_contrast": 0.5,
        "texture_octaves": 2,
        "color_variation": 0.07,
        "variation_scale_m": 1.0,
    },
    "sand": {
        "id": 4,
        "friction": 0.5,
        "roughness_amplitude_m": 0.004,
        "roughness_scale_m": 0.3,
        "stone_density_per_m2": 0.0,
        "root_density_per_m2": 0.0,
        "color": [0.80, 0.72, 0.52],
        "texture_image": "none",
        "texture_tile_m": 1.0,
        "texture_contrast": 0.0,
        "texture_octaves": 2,
        "color_variation": 0.06,
        "variation_scale_m": 0.8,
    },
    "woodchip": {
        "id": 5,
        "friction": 0.55,
        "roughness_amplitude_m": 0.006,
        "roughness_scale_m": 0.03,
        "stone_density_per_m2": 0.0,
        "root_density_per_m2": 0.0,
        "color": [0.45, 0.30, 0.18],
        "texture_image": "gravel",
        "texture_tile_m": 2.0,
        "texture_contrast": 0.55,
        "texture_octaves": 2,
        "color_variation": 0.1,
        "variation_scale_m": 1.0,
    },
}

TEXTURE_IMAGES = ("grass", "gravel", "brick", "none")

DEFAULT_WORLD: dict[str, Any] = {
    "name": "world",
    "size_m": [30.0, 30.0],
    "resolution_m": 0.04,
    "texture_resolution_m": 0.02,
    "zero_mean": True,
    "roughness_blend_m": 0.08,
    "relief": [],
    "classes": {},  # overrides of DEFAULT_CLASSES (and new classes)
    "regions": {"background": "grass", "layers": []},
    "stones": {
        "height_m": [0.04, 0.08],
        "radius_m": [0.05, 0.11],
        "aspect": [0.6, 1.0],
        "color": [0.50, 0.48, 0.45],
        "color_variation": 0.12,
    },
    "roots": {
        "height_m": [0.04, 0.08],
        "length_m": [0.8, 2.0],
        "curvature": 0.35,
        "color": [0.33, 0.22, 0.13],
    },
    "obstacles": [],
}


@dataclass(frozen=True)
class TerrainClass:
    """One terrain class: physics (friction, micro-roughness, stones, roots) and appearance.

    Attributes:
        name: "road", "grass", "concrete", "gravel", "sand", "woodchip", ...
        id: value in ``World.class_map``.
        friction: sliding friction coefficient (MuJoCo ``friction[0]``).
        roughness_amplitude_m: RMS height of the micro-roughness, metres.
        roughness_scale_m: sigma of the Gaussian that shapes it, metres.
        stone_density_per_m2: stones (40-80 mm high by default) per square metre of this class.
        root_density_per_m2: roots per square metre of this class.
        color: base RGB in [0, 1].
        texture_image: photograph modulating the colour: "grass" | "gravel" | "brick" | "none".
        texture_tile_m: ground size covered by one 512 px photograph, metres.
        texture_contrast: how strongly the photograph's luminance modulates the colour.
        texture_octaves: 1 or 2 tilings of the photograph (2 hides its repetition; 1 keeps a
            regular pattern such as paving slabs).
        color_variation: std of the low-frequency brightness/hue variation.
        variation_scale_m: spatial scale of that variation, metres.
    """

    name: str
    id: int
    friction: float
    roughness_amplitude_m: float
    roughness_scale_m: float
    stone_density_per_m2: float
    root_density_per_m2: float
    color: tuple[float, float, float]
    texture_image: str
    texture_tile_m: float
    texture_contrast: float
    texture_octaves: int
    color_variation: float
    variation_scale_m: float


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
    def size_m(self) -> tuple[float, float]:
        """(size_x, size_y) of the area covered by the cells, metres."""
        h, w = self.heights.shape
        return w * self.resolution_m, h * self.resolution_m

    def _fractional_index(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        j = (np.asarray(x, np.float64) - self.origin_xy[0]) / self.resolution_m
        i = (np.asarray(y, np.float64) - self.origin_xy[1]) / self.resolution_m
        return i, j

    def height_at(self, x, y) -> np.ndarray:
        """Bilinear interpolation of ``heights`` at world (x, y); clamped at the map edges.

        Args:
            x, y: arrays of any (broadcastable) shape, metres.

        Returns:
            float64 array of the broadcast shape, metres.
        """
        return _bilinear(self.heights, *self._fractional_index(x, y))

    def class_at(self, x, y) -> np.ndarray:
        """Class id of the cell containing world (x, y) (nearest cell centre, clamped)."""
        i, j = self._fractional_index(x, y)
        h, w = self.class_map.shape
        ii = np.clip(np.rint(i).astype(np.int64), 0, h - 1)
        jj = np.clip(np.rint(j).astype(np.int64), 0, w - 1)
        return self.class_map[ii, jj]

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
        x = self.origin_xy[0] + j * self.resolution_m
        y = self.origin_xy[1] + i * self.resolution_m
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


def _bilinear(grid: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    h, w = grid.shape
    i = np.clip(i, 0.0, h - 1.0)
    j = np.clip(j, 0.0, w - 1.0)
    i0 = np.minimum(np.floor(i).astype(np.int64), max(h - 2, 0))
    j0 = np.minimum(np.floor(j).astype(np.int64), max(w - 2, 0))
    i1 = np.minimum(i0 + 1, h - 1)
    j1 = np.minimum(j0 + 1, w - 1)
    fi = i - i0
    fj = j - j0
    g = grid.astype(np.float64, copy=False)
    top = g[i0, j0] * (1 - fj) + g[i0, j1] * fj
    bottom = g[i1, j0] * (1 - fj) + g[i1, j1] * fj
    return top * (1 - fi) + bottom * fi


# ----------------------------------------------------------------------------- config


def load_world_config(name: str, conf_dir: str | Path | None = None) -> dict:
    """Read ``conf/world/<name>.yaml`` (or a path to a YAML file) without Hydra."""
    path = Path(name)
    if path.suffix not in (".yaml", ".yml"):
        base = Path(conf_dir) if conf_dir is not None else _default_conf_dir()
        path = base / f"{name}.yaml"
    if not path.is_file():
        raise FileNotFoundError(f"world config '{name}': no file {path}")
    with open(path) as f:
        cfg = yaml.safe_load(f) or {}
    if not isinstance(cfg, dict):
        raise WorldConfigError(f"world config file {path}: expected a mapping at top level")
    cfg.setdefault("name", path.stem)
    return cfg


def _default_conf_dir() -> Path:
    from trav_nets.configs import conf_dir

    return conf_dir() / "world"


_TOP_KEYS = set(DEFAULT_WORLD)
_CLASS_KEYS = set(DEFAULT_CLASSES["road"])
_STONE_KEYS = set(DEFAULT_WORLD["stones"])
_ROOT_KEYS = set(DEFAULT_WORLD["roots"])
_LAYER_KEYS = {
    "patches": {"type", "class", "fraction", "scale_m", "over"},
    "blobs": {
        "type",
        "class",
        "count",
        "radius_m",
        "center_m",
        "border_noise_m",
        "border_scale_m",
        "over",
    },
    "rect": {
        "type",
        "class",
        "center_m",
        "size_m",
        "yaw_deg",
        "border_noise_m",
        "border_scale_m",
        "over",
    },
    "strip": {"type", "class", "points_m", "width_m", "border_noise_m", "border_scale_m", "over"},
    "strips_x": {"type", "classes"},
    "strips_y": {"type", "classes"},
}
_OBSTACLE_KEYS = {
    "label", "kind", "rigid", "count", "clusters", "size_m", "tilt_deg", "rgba",
    "rgba_variation", "classes", "min_spacing_m", "sink_m", "crown",
}  # fmt: skip
_GEOM_SIZE_LEN = {"sphere": 1, "capsule": 2, "cylinder": 2, "box": 3, "ellipsoid": 3}


def resolve_world_config(config: Mapping) -> dict:
    """Fill in defaults and validate a world config; errors name the offending key.

    Returns:
        a plain (JSON-serialisable) dict with every key present.
    """
    cfg = C.to_plain(C.mapping(config, "<world>"))
    C.check_keys(cfg, _TOP_KEYS, "<world>")
    out = copy.deepcopy(DEFAULT_WORLD)
    for key in ("stones", "roots"):
        sub = C.mapping(cfg.pop(key, {}) or {}, key)
        C.check_keys(sub, _STONE_KEYS if key == "stones" else _ROOT_KEYS, key)
        out[key].update(sub)
    out.update(cfg)
    out["name"] = str(out["name"])
    C.vector(out["size_m"], "size_m", 2, lo=0.0)
    res = C.number(out["resolution_m"], "resolution_m", 0.0, lo_open=True)
    C.number(out["texture_resolution_m"], "texture_resolution_m", 0.0, lo_open=True)
    C.number(out["roughness_blend_m"], "roughness_blend_m", 0.0)
    for i, s in enumerate(out["size_m"]):
        if s < 2 * res:
            raise WorldConfigError(f"world config key 'size_m[{i}]': {s} m is under two cells")
    if not isinstance(out["zero_mean"], bool):
        raise WorldConfigError("world config key 'zero_mean': expected true or false")

    out["classes"] = _resolve_classes(out["classes"])
    names = set(out["classes"])
    _resolve_regions(out, names)
    for i, item in enumerate(C.sequence(out["relief"], "relief")):
        _check_relief_item(item, f"relief[{i}]")
    C.value_range(out["stones"]["height_m"], "stones.height_m", 0.0)
    C.value_range(out["stones"]["radius_m"], "stones.radius_m", 0.0, lo_open=True)
    C.value_range(out["stones"]["aspect"], "stones.aspect", 0.0, 1.0, lo_open=True)
    C.vector(out["stones"]["color"], "stones.color", 3, lo=0.0)
    C.number(out["stones"]["color_variation"], "stones.color_variation", 0.0)
    C.value_range(out["roots"]["height_m"], "roots.height_m", 0.0)
    C.value_range(out["roots"]["length_m"], "roots.length_m", 0.0, lo_open=True)
    C.number(out["roots"]["curvature"], "roots.curvature", 0.0)
    C.vector(out["roots"]["color"], "roots.color", 3, lo=0.0)
    out["obstacles"] = [
        _resolve_obstacle_item(item, f"obstacles[{i}]", names)
        for i, item in enumerate(C.sequence(out["obstacles"], "obstacles"))
    ]
    return out


def _resolve_classes(classes: Any) -> dict[str, dict]:
    # the built-ins are always there (ids mean the same in every world); the config overrides
    # their fields and may add classes
    classes = C.mapping(classes or {}, "classes")
    out: dict[str, dict] = {}
    for name in DEFAULT_CLASSES:
        classes.setdefault(name, {})
    for name, over in classes.items():
        key = f"classes.{name}"
        over = C.mapping(over or {}, key)
        base = copy.deepcopy(DEFAULT_CLASSES.get(name, {}))
        if not base and "id" not in over:
            raise WorldConfigError(f"world config key '{key}.id': a new class needs an id")
        base.update(over)
        missing = sorted(_CLASS_KEYS - set(base))
        if missing:
            raise WorldConfigError(f"world config key '{key}': new class misses keys {missing}")
        C.check_keys(base, _CLASS_KEYS, key)
        C.integer(base["id"], f"{key}.id", 0, 255)
        C.number(base["friction"], f"{key}.friction", 0.0)
        C.number(base["roughness_amplitude_m"], f"{key}.roughness_amplitude_m", 0.0)
        C.number(base["roughness_scale_m"], f"{key}.roughness_scale_m", 0.0)
        C.number(base["stone_density_per_m2"], f"{key}.stone_density_per_m2", 0.0)
        C.number(base["root_density_per_m2"], f"{key}.root_density_per_m2", 0.0)
        C.vector(base["color"], f"{key}.color", 3, lo=0.0)
        if base["texture_image"] not in TEXTURE_IMAGES:
            raise WorldConfigError(
                f"world config key '{key}.texture_image': expected one of {TEXTURE_IMAGES}, "
                f"got {base['texture_image']!r}"
            )
        C.number(base["texture_tile_m"], f"{key}.texture_tile_m", 0.0, lo_open=True)
        C.number(base["texture_contrast"], f"{key}.texture_contrast", 0.0)
        C.integer(base["texture_octaves"], f"{key}.texture_octaves", 1, 2)
        C.number(base["color_variation"], f"{key}.color_variation", 0.0)
        C.number(base["variation_scale_m"], f"{key}.variation_scale_m", 0.0)
        out[str(name)] = base
    ids = [c["id"] for c in out.values()]
    if len(set(ids)) != len(ids):
        raise WorldConfigError(f"world config key 'classes': ids must be unique, got {ids}")
    if not out:
        raise WorldConfigError("world config key 'classes': at least one class is needed")
    return out


def _check_class(name: Any, key: str, names: set[str]) -> None:
    if name not in names:
        raise WorldConfigError(
            f"world config key '{key}': unknown terrain class {name!r}; known: {sorted(names)}"
        )


def _resolve_regions(out: dict, names: set[str]) -> None:
    regions = C.mapping(out["regions"], "regions")
    C.check_keys(regions, {"background", "layers"}, "regions")
    regions.setdefault("background", "grass")
    regions.setdefault("layers", [])
    _check_class(regions["background"], "regions.background", names)
    for i, layer in enumerate(C.sequence(regions["layers"], "regions.layers")):
        key = f"regions.layers[{i}]"
        layer = C.mapping(layer, key)
        kind = layer.get("type")
        if kind not in _LAYER_KEYS:
            raise WorldConfigError(
                f"world config key '{key}.type': expected one of {sorted(_LAYER_KEYS)}, got {kind!r}"
            )
        C.check_keys(layer, _LAYER_KEYS[kind], key)
        if kind in ("strips_x", "strips_y"):
            seq = C.sequence(layer.get("classes"), f"{key}.classes")
            if not seq:
                raise WorldConfigError(f"world config key '{key}.classes': empty")
            for k, name in enumerate(seq):
                _check_class(name, f"{key}.classes[{k}]", names)
            continue
        _check_class(layer.get("class"), f"{key}.class", names)
        for k, name in enumerate(C.sequence(layer.get("over", []), f"{key}.over")):
            _check_class(name, f"{key}.over[{k}]", names)
        C.number(layer.get("border_noise_m", 0.0), f"{key}.border_noise_m", 0.0)
        C.number(layer.get("border_scale_m", 1.0), f"{key}.border_scale_m", 0.0)
        if kind == "patches":
            C.number(layer.get("fraction"), f"{key}.fraction", 0.0, 1.0)
            C.number(layer.get("scale_m", 2.0), f"{key}.scale_m", 0.0, lo_open=True)
        elif kind == "blobs":
            C.int_range(layer.get("count", 1), f"{key}.count")
            C.value_range(layer.get("radius_m"), f"{key}.radius_m", 0.0, lo_open=True)
            for k, c in enumerate(C.sequence(layer.get("center_m", []), f"{key}.center_m")):
                C.vector(c, f"{key}.center_m[{k}]", 2)
        elif kind == "rect":
            C.vector(layer.get("center_m"), f"{key}.center_m", 2)
            C.vector(layer.get("size_m"), f"{key}.size_m", 2, lo=0.0)
            C.number(layer.get("yaw_deg", 0.0), f"{key}.yaw_deg")
        elif kind == "strip":
            pts = C.sequence(layer.get("points_m"), f"{key}.points_m")
            if len(pts) < 2:
                raise WorldConfigError(f"world config key '{key}.points_m': needs >= 2 points")
            for k, p in enumerate(pts):
                C.vector(p, f"{key}.points_m[{k}]", 2)
            C.number(layer.get("width_m"), f"{key}.width_m", 0.0, lo_open=True)
    out["regions"] = regions


def _check_relief_item(item: Any, key: str) -> None:
    item = C.mapping(item, key)
    kind = item.get("type")
    if kind == "mix":
        C.check_keys(item, {"type", "choose", "options"}, key)
        opts = C.sequence(item.get("options"), f"{key}.options")
        lo, hi = C.int_range(item.get("choose", 1), f"{key}.choose", 0)
        if hi > len(opts):
            raise WorldConfigError(f"world config key '{key}.choose': {hi} > {len(opts)} options")
        for k, opt in enumerate(opts):
            _check_relief_item(opt, f"{key}.options[{k}]")
        return
    if kind not in GENERATORS:
        raise WorldConfigError(
            f"world config key '{key}.type': expected one of {sorted(GENERATORS) + ['mix']}, "
            f"got {kind!r}"
        )
    params = set(inspect.signature(GENERATORS[kind]).parameters) - {"shape", "resolution_m", "rng"}
    C.check_keys(item, params | {"type"}, key)


def _resolve_obstacle_item(item: Any, key: str, names: set[str]) -> dict:
    item = C.mapping(item, key)
    C.check_keys(item, _OBSTACLE_KEYS, key)
    kind = item.get("kind")
    if kind not in _GEOM_SIZE_LEN:
        raise WorldConfigError(
            f"world config key '{key}.kind': expected one of {sorted(_GEOM_SIZE_LEN)}, got {kind!r}"
        )
    n = _GEOM_SIZE_LEN[kind]
    out = {
        "label": str(item.get("label", kind)),
        "kind": kind,
        "rigid": item.get("rigid", True),
        "count": item.get("count", 0),
        "clusters": item.get("clusters"),
        "tilt_deg": item.get("tilt_deg", 0.0),
        "rgba": item.get("rgba", [0.5, 0.5, 0.5, 1.0]),
        "rgba_variation": item.get("rgba_variation", 0.05),
        "classes": item.get("classes", []),
        "min_spacing_m": item.get("min_spacing_m", 0.3),
        "sink_m": item.get("sink_m", 0.0),
        "crown": item.get("crown"),
    }
    if not isinstance(out["rigid"], bool):
        raise WorldConfigError(f"world config key '{key}.rigid': expected true or false")
    size = item.get("size_m")
    if isinstance(size, Mapping):
        C.check_keys(size, {"min", "max"}, f"{key}.size_m")
        lo = C.vector(size.get("min"), f"{key}.size_m.min", n, lo=0.0)
        hi = C.vector(size.get("max"), f"{key}.size_m.max", n, lo=0.0)
        for k in range(n):
            if lo[k] > hi[k] or lo[k] <= 0:
                raise WorldConfigError(
                    f"world config key '{key}.size_m': need 0 < min <= max, got {lo} / {hi}"
                )
        out["size_m"] = {"min": lo, "max": hi}
    else:
        v = C.vector(size, f"{key}.size_m", n, lo=0.0)
        if min(v) <= 0:
            raise WorldConfigError(f"world config key '{key}.size_m': sizes must be > 0")
        out["size_m"] = {"min": v, "max": v}
    C.int_range(out["count"], f"{key}.count")
    tilt = C.value_range(out["tilt_deg"], f"{key}.tilt_deg", 0.0, 90.0)
    if tilt[1] > 0 and kind not in ("capsule", "cylinder"):
        raise WorldConfigError(
            f"world config key '{key}.tilt_deg': only capsules and cylinders tilt"
        )
    C.vector(out["rgba"], f"{key}.rgba", 4, lo=0.0)
    C.number(out["rgba_variation"], f"{key}.rgba_variation", 0.0)
    for k, name in enumerate(C.sequence(out["classes"], f"{key}.classes")):
        _check_class(name, f"{key}.classes[{k}]", names)
    C.number(out["min_spacing_m"], f"{key}.min_spacing_m", 0.0)
    C.number(out["sink_m"], f"{key}.sink_m", 0.0)
    if out["clusters"] is not None:
        cl = C.mapping(out["clusters"], f"{key}.clusters")
        C.check_keys(cl, {"count", "radius_m", "members"}, f"{key}.clusters")
        C.int_range(cl.get("count", 1), f"{key}.clusters.count")
        C.value_range(cl.get("radius_m", 1.0), f"{key}.clusters.radius_m", 0.0, lo_open=True)
        C.int_range(cl.get("members", 10), f"{key}.clusters.members")
        out["clusters"] = {
            "count": cl.get("count", 1),
            "radius_m": cl.get("radius_m", 1.0),
            "members": cl.get("members", 10),
        }
    if out["crown"] is not None:
        cr = C.mapping(out["crown"], f"{key}.crown")
        C.check_keys(cr, {"radius_m", "rgba"}, f"{key}.crown")
        C.value_range(cr.get("radius_m", 0.3), f"{key}.crown.radius_m", 0.0, lo_open=True)
        C.vector(cr.get("rgba", [0.2, 0.45, 0.15, 1.0]), f"{key}.crown.rgba", 4, lo=0.0)
        if kind not in ("capsule", "cylinder"):
            raise WorldConfigError(f"world config key '{key}.crown': only on capsules/cylinders")
        out["crown"] = {
            "radius_m": cr.get("radius_m", 0.3),
            "rgba": cr.get("rgba", [0.2, 0.45, 0.15, 1.0]),
        }
    return out


# ----------------------------------------------------------------------------- generation


def _rng(seed: int, *stream: int) -> np.random.Generator:
    return np.random.default_rng([seed, *stream])


def generate_world(config: Mapping, seed: int) -> World:
    """Build a world from a config (see ``resolve_world_config``) and a seed, deterministically."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise WorldConfigError(f"world seed: expected an integer >= 0, got {seed!r}")
    seed = int(seed)
    cfg = resolve_world_config(config)
    res = float(cfg["resolution_m"])
    size_x, size_y = (float(s) for s in cfg["size_m"])
    shape = (int(round(size_y / res)), int(round(size_x / res)))
    origin = np.array([-shape[1] * res / 2 + res / 2, -shape[0] * res / 2 + res / 2])
    classes = [
        TerrainClass(name=name, **{**c, "color": tuple(float(v) for v in c["color"])})
        for name, c in cfg["classes"].items()
    ]
    by_name = {c.name: c for c in classes}

    macro = _relief(cfg["relief"], shape, res, seed)
    if cfg["zero_mean"]:
        macro -= np.float32(macro.mean(dtype=np.float64))
    class_map = _class_map(cfg["regions"], shape, res, origin, seed, by_name)
    rough = _roughness(class_map, classes, res, cfg["roughness_blend_m"], seed)
    stones = _draw_stones(class_map, classes, res, origin, cfg["stones"], seed)
    root_segments = _draw_roots(class_map, classes, res, origin, cfg["roots"], seed)
    features = np.zeros(shape, np.float64)
    stamp_stones(features, origin, res, stones)
    stamp_roots(features, origin, res, root_segments)
    heights = (macro.astype(np.float64) + rough + features).astype(np.float32)

    obstacles, obstacle_map = _place_obstacles(
        cfg["obstacles"], heights, class_map, res, origin, seed, by_name
    )
    from trav_nets.sim.texture import terrain_texture  # texture imports this module

    texture = terrain_texture(
        class_map,
        classes,
        resolution_m=res,
        texture_resolution_m=float(cfg["texture_resolution_m"]),
        rng=_rng(seed, _STREAM_TEXTURE),
        origin_xy=origin,
        stones=stones,
        root_segments=root_segments,
        stone_cfg=cfg["stones"],
        root_cfg=cfg["roots"],
    )
    return World(
        name=cfg["name"],
        seed=seed,
        resolution_m=res,
        origin_xy=origin,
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


def _relief(items: list, shape, res: float, seed: int) -> np.ndarray:
    total = np.zeros(shape, np.float32)
    for i, item in enumerate(items):
        rng = _rng(seed, _STREAM_RELIEF, i)
        total += _relief_item(item, shape, res, rng, f"relief[{i}]")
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


def _cell_xy(shape, res: float, origin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World cell-centre coordinates: (1, W) x and (H, 1) y."""
    x = origin[0] + np.arange(shape[1])[None, :] * res
    y = origin[1] + np.arange(shape[0])[:, None] * res
    return x, y


def _segment_distance(x, y, pts: np.ndarray, reach: float = math.inf) -> np.ndarray:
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


def _class_map(regions: dict, shape, res, origin, seed, by_name) -> np.ndarray:
    cmap = np.full(shape, by_name[regions["background"]].id, np.uint8)
    x, y = _cell_xy(shape, res, origin)
    for i, layer in enumerate(regions["layers"]):
        rng = _rng(seed, _STREAM_REGIONS, i)
        kind = layer["type"]
        if kind in ("strips_x", "strips_y"):
            names = layer["classes"]
            n_cells = shape[1] if kind == "strips_x" else shape[0]
            band = np.minimum(np.arange(n_cells) * len(names) // n_cells, len(names) - 1)
            ids = np.array([by_name[n].id for n in names], np.uint8)[band]
            cmap[:] = ids[None, :] if kind == "strips_x" else ids[:, None]
            continue
        eligible = np.ones(shape, bool)
        if layer.get("over"):
            eligible = np.isin(cmap, [by_name[n].id for n in layer["over"]])
        if kind == "patches":
            field_ = unit_noise(shape, layer.get("scale_m", 2.0) / res, rng)
            frac = float(layer["fraction"])
            vals = field_[eligible]
            if vals.size == 0 or frac <= 0:
                continue
            thresh = np.quantile(vals, 1.0 - frac) if frac < 1 else -np.inf
            inside = field_ > thresh
        else:
            sdf = _layer_sdf(layer, x, y, rng, shape, res, origin)
            noise_m = float(layer.get("border_noise_m", 0.0))
            if noise_m > 0:
                sdf = sdf + noise_m * unit_noise(shape, layer.get("border_scale_m", 1.0) / res, rng)
            inside = sdf < 0
        cmap[inside & eligible] = by_name[layer["class"]].id
    return cmap


def _layer_sdf(layer, x, y, rng, shape, res, origin) -> np.ndarray:
    """Signed distance (metres, < 0 inside) of a blob set / rectangle / strip."""
    kind = layer["type"]
    if kind == "blobs":
        lo, hi = C.value_range(layer["radius_m"], "radius_m")
        centres = layer.get("center_m") or []
        n_lo, n_hi = C.int_range(layer.get("count", 1), "count")
        n = len(centres) if centres else int(rng.integers(n_lo, n_hi + 1))
        sdf = np.full(shape, np.inf)
        half = np.array([shape[1] * res / 2, shape[0] * res / 2])
        for k in range(n):
            c = centres[k] if centres else rng.uniform(-0.9 * half, 0.9 * half)
            r = float(rng.uniform(lo, hi)) if hi > lo else lo
            sdf = np.minimum(sdf, np.hypot(x - c[0], y - c[1]) - r)
        return sdf
    if kind == "rect":
        cx, cy = layer["center_m"]
        sx, sy = layer["size_m"]
        a = math.radians(layer.get("yaw_deg", 0.0))
        u = (x - cx) * math.cos(a) + (y - cy) * math.sin(a)
        v = -(x - cx) * math.sin(a) + (y - cy) * math.cos(a)
        du = np.abs(u) - sx / 2
        dv = np.abs(v) - sy / 2
        outside = np.hypot(np.maximum(du, 0), np.maximum(dv, 0))
        return outside + np.minimum(np.maximum(du, dv), 0)
    # strip: a polyline rounded by Chaikin corner cutting (end points kept)
    pts = np.asarray(layer["points_m"], np.float64)
    for _ in range(3):
        if len(pts) < 3:
            break
        q = 0.75 * pts[:-1] + 0.25 * pts[1:]
        r = 0.25 * pts[:-1] + 0.75 * pts[1:]
        mid = np.stack([q, r], axis=1).reshape(-1, 2)[1:-1]
        pts = np.concatenate([pts[:1], mid, pts[-1:]])
    reach = float(layer["width_m"]) / 2 + 6.0 * float(layer.get("border_noise_m", 0.0)) + 2 * res
    return _segment_distance(x, y, pts, reach) - float(layer["width_m"]) / 2


def _roughness(class_map, classes, res, blend_m, seed) -> np.ndarray:
    """Per-class micro-roughness, blended across class borders over ``blend_m``."""
    shape = class_map.shape
    present = [c for c in classes if np.any(class_map == c.id)]
    if len(present) == 1:
        c = present[0]
        rng = _rng(seed, _STREAM_ROUGHNESS, c.id)
        return c.roughness_amplitude_m * unit_noise(shape, c.roughness_scale_m / res, rng)
    total = np.zeros(shape)
    weight = np.zeros(shape)
    sigma = blend_m / res
    for c in present:
        w = (class_map == c.id).astype(np.float64)
        if sigma > 0:
            w = ndimage.gaussian_filter(w, sigma, mode="nearest")
        if c.roughness_amplitude_m > 0:
            rng = _rng(seed, _STREAM_ROUGHNESS, c.id)
            total += w * c.roughness_amplitude_m * unit_noise(shape, c.roughness_scale_m / res, rng)
        weight += w
    return total / np.maximum(weight, 1e-12)


def _poisson_cells(class_map, c: TerrainClass, density: float, res, rng) -> np.ndarray:
    """Flat indices of Poisson(density * area) random cells of class ``c``."""
    cells = np.flatnonzero(class_map == c.id)
    if density <= 0 or cells.size == 0:
        return np.zeros(0, np.int64)
    n = int(rng.poisson(density * cells.size * res * res))
    return cells[rng.integers(0, cells.size, n)]


def _draw_stones(class_map, classes, res, origin, scfg, seed) -> np.ndarray:
    """(N, 6) float32 stones: x, y, height, radius_x, radius_y, yaw (centres on cell centres)."""
    h_range = C.value_range(scfg["height_m"], "stones.height_m")
    r_range = C.value_range(scfg["radius_m"], "stones.radius_m")
    a_range = C.value_range(scfg["aspect"], "stones.aspect")
    rows = []
    for c in classes:
        rng = _rng(seed, _STREAM_STONES, c.id)
        cells = _poisson_cells(class_map, c, c.stone_density_per_m2, res, rng)
        n = cells.size
        if n == 0:
            continue
        i, j = np.unravel_index(cells, class_map.shape)
        rx = rng.uniform(*r_range, n)
        rows.append(
            np.stack(
                [
                    origin[0] + j * res,
                    origin[1] + i * res,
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


def _draw_roots(class_map, classes, res, origin, rcfg, seed) -> np.ndarray:
    """(K, 6) float32 root segments: x0, y0, x1, y1, height, half_width.

    A root is a meandering chain of 10 cm segments with a constant height; its half width equals
    its height (a half-buried cylinder).
    """
    h_range = C.value_range(rcfg["height_m"], "roots.height_m")
    l_range = C.value_range(rcfg["length_m"], "roots.length_m")
    curv = float(rcfg["curvature"])
    seg_m = 0.1
    rows = []
    for c in classes:
        rng = _rng(seed, _STREAM_ROOTS, c.id)
        cells = _poisson_cells(class_map, c, c.root_density_per_m2, res, rng)
        for cell in cells:
            i, j = np.unravel_index(cell, class_map.shape)
            p = np.array([origin[0] + j * res, origin[1] + i * res])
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


def _window(field_shape, origin, res, x, y, reach):
    """Index window [i0, i1) x [j0, j1) of cells within ``reach`` metres of (x, y)."""
    j_c = (x - origin[0]) / res
    i_c = (y - origin[1]) / res
    k = reach / res
    i0, i1 = max(int(math.floor(i_c - k)), 0), min(int(math.ceil(i_c + k)) + 1, field_shape[0])
    j0, j1 = max(int(math.floor(j_c - k)), 0), min(int(math.ceil(j_c + k)) + 1, field_shape[1])
    return i0, i1, j0, j1


def stamp_stones(out: np.ndarray, origin, res: float, stones: np.ndarray) -> None:
    """Raise ``out`` (H, W) in place to the ellipsoidal caps of ``stones`` (maximum, not sum).

    ``origin`` is the world (x, y) of the centre of ``out[0, 0]``; works for any grid (the
    texture uses it at its own resolution).
    """
    for x, y, h, rx, ry, yaw in stones.astype(np.float64):
        i0, i1, j0, j1 = _window(out.shape, origin, res, x, y, max(rx, ry))
        if i0 >= i1 or j0 >= j1:
            continue
        dx = origin[0] + np.arange(j0, j1)[None, :] * res - x
        dy = origin[1] + np.arange(i0, i1)[:, None] * res - y
        u = dx * math.cos(yaw) + dy * math.sin(yaw)
        v = -dx * math.sin(yaw) + dy * math.cos(yaw)
        cap = h * np.sqrt(np.clip(1.0 - (u / rx) ** 2 - (v / ry) ** 2, 0.0, None))
        np.maximum(out[i0:i1, j0:j1], cap, out=out[i0:i1, j0:j1])


def stamp_roots(out: np.ndarray, origin, res: float, segments: np.ndarray) -> None:
    """Raise ``out`` in place to half-cylinder root segments (maximum, not sum)."""
    for x0, y0, x1, y1, h, w in segments.astype(np.float64):
        i0, i1, j0, j1 = _window(
            out.shape,
            origin,
            res,
            (x0 + x1) / 2,
            (y0 + y1) / 2,
            w + math.hypot(x1 - x0, y1 - y0) / 2,
        )
        if i0 >= i1 or j0 >= j1:
            continue
        gx = origin[0] + np.arange(j0, j1)[None, :] * res
        gy = origin[1] + np.arange(i0, i1)[:, None] * res
        d = _segment_distance(gx, gy, np.array([[x0, y0], [x1, y1]]))
        ridge = h * np.sqrt(np.clip(1.0 - (d / w) ** 2, 0.0, None))
        np.maximum(out[i0:i1, j0:j1], ridge, out=out[i0:i1, j0:j1])


# ----------------------------------------------------------------------------- obstacles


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


def _place_obstacles(items, heights, class_map, res, origin, seed, by_name):
    shape = heights.shape
    omap = np.zeros(shape, np.uint8)
    obstacles: list[Obstacle] = []
    placed: list[tuple[float, float, float, bool]] = []  # x, y, radius, rigid
    half = np.array([shape[1] * res / 2, shape[0] * res / 2])
    lo_xy, hi_xy = origin - res / 2, origin - res / 2 + 2 * half
    cx_grid = origin[0] + np.arange(shape[1]) * res
    cy_grid = origin[1] + np.arange(shape[0]) * res

    def class_ok(item, x, y) -> bool:
        if not item["classes"]:
            return True
        j = int(np.clip(round((x - origin[0]) / res), 0, shape[1] - 1))
        i = int(np.clip(round((y - origin[1]) / res), 0, shape[0] - 1))
        return class_map[i, j] in {by_name[n].id for n in item["classes"]}

    def try_place(item, rng, x, y) -> bool:
        kind = item["kind"]
        size = rng.uniform(item["size_m"]["min"], item["size_m"]["max"])
        tilt = math.radians(rng.uniform(*C.value_range(item["tilt_deg"], "tilt_deg")))
        yaw = float(rng.uniform(-math.pi, math.pi))
        r = _xy_radius(kind, size, tilt)
        rc = 0.0
        if item["crown"] is not None:
            rc = float(rng.uniform(*C.value_range(item["crown"]["radius_m"], "crown.radius_m")))
        if not class_ok(item, x, y):
            return False
        reach = max(r, rc + size[1] * math.sin(tilt) if rc else 0.0)
        if np.any(np.array([x, y]) - reach < lo_xy) or np.any(np.array([x, y]) + reach > hi_xy):
            return False
        spacing = item["min_spacing_m"]
        for px, py, pr, prigid in placed:
            # rigid geoms keep their spacing from everything; vegetation only avoids rigid geoms
            if (item["rigid"] or prigid) and math.hypot(x - px, y - py) < r + pr + (
                spacing if item["rigid"] and prigid else 0.0
            ):
                return False
        i0, i1, j0, j1 = _window(shape, origin, res, x, y, r)
        mask = _footprint(
            kind, size, yaw, tilt, x, y, cx_grid[None, j0:j1], cy_grid[i0:i1, None], res
        )
        ground = (
            float(heights[i0:i1, j0:j1][mask].min())
            if mask.any()
            else _bilinear(
                heights, np.array((y - origin[1]) / res), np.array((x - origin[0]) / res)
            ).item()
        )
        z = ground + _vertical_half(kind, size, tilt) - item["sink_m"]
        rgb = np.asarray(item["rgba"][:3]) * (1 + item["rgba_variation"] * rng.standard_normal(3))
        rgba = (*np.clip(rgb, 0.0, 1.0), item["rgba"][3])
        size3 = tuple(float(s) for s in size) + (0.0,) * (3 - len(size))
        obstacles.append(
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
        sub = omap[i0:i1, j0:j1]
        if item["rigid"]:
            sub[mask] = OBSTACLE_RIGID
        else:
            sub[mask & (sub != OBSTACLE_RIGID)] = OBSTACLE_COMPLIANT
        placed.append((float(x), float(y), r, item["rigid"]))
        if item["crown"] is not None:
            # a sapling's crown: an ellipsoid around the top of the stem, never colliding
            cr = item["crown"]
            axis = np.array(
                [math.sin(tilt) * math.cos(yaw), math.sin(tilt) * math.sin(yaw), math.cos(tilt)]
            )
            top = np.array([x, y, z]) + size[1] * axis
            tx, ty = float(top[0]), float(top[1])
            obstacles.append(
                Obstacle(
                    kind="ellipsoid",
                    pos=(tx, ty, float(top[2] + 0.6 * rc)),
                    size=(rc, rc, 1.3 * rc),
                    yaw=yaw,
                    rigid=False,
                    rgba=tuple(float(c) for c in cr["rgba"]),
                    label=item["label"],
                    quat=_yaw_tilt_quat(yaw, 0.0),
                )
            )
            i0, i1, j0, j1 = _window(shape, origin, res, tx, ty, rc)
            crown = _footprint(
                "sphere", (rc,), 0.0, 0.0, tx, ty, cx_grid[None, j0:j1], cy_grid[i0:i1, None], res
            )
            sub = omap[i0:i1, j0:j1]
            sub[crown & (sub != OBSTACLE_RIGID)] = OBSTACLE_COMPLIANT
        return True

    max_tries = 50
    for idx, item in enumerate(items):
        rng = _rng(seed, _STREAM_OBSTACLES, idx)
        if item["clusters"] is not None:
            cl = item["clusters"]
            n_cl = _draw_int(rng, cl["count"])
            for _ in range(n_cl):
                for _ in range(max_tries):
                    c = rng.uniform(lo_xy + 0.05 * 2 * half, hi_xy - 0.05 * 2 * half)
                    if class_ok(item, *c):
                        break
                else:
                    continue
                radius = float(rng.uniform(*C.value_range(cl["radius_m"], "radius_m")))
                members = _draw_int(rng, cl["members"])
                for _ in range(members):
                    off = rng.normal(0.0, radius / 2, 2)
                    norm = np.hypot(*off)
                    if norm > radius:
                        off *= radius / norm
                    try_place(item, rng, c[0] + off[0], c[1] + off[1])
        n = _draw_int(rng, item["count"])
        for _ in range(n):
            for _ in range(max_tries):
                x, y = rng.uniform(lo_xy, hi_xy)
                if try_place(item, rng, x, y):
                    break
    return obstacles, omap
