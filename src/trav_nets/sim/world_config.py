"""World configs: the schema (built-in terrain classes, defaults of every key) and validation.

``resolve_world_config`` fills in the defaults and checks every key of a
``conf/world/<name>.yaml`` (or an equivalent mapping), with errors that name the key; the
generator (``trav_nets.sim.terrain``) only ever sees resolved configs. See docs/world.md.
"""

from __future__ import annotations

import copy
import inspect
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from trav_nets.configs import find_config, group_names
from trav_nets.sim import _config as C
from trav_nets.sim._config import WorldConfigError
from trav_nets.sim._relief import GENERATORS

__all__ = [
    "DEFAULT_CLASSES",
    "DEFAULT_WORLD",
    "TEXTURE_IMAGES",
    "TerrainClass",
    "WorldConfigError",
    "load_world_config",
    "resolve_world_config",
]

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


# Optional keys of region layers and obstacle items, with the value used when a key is absent.
# (They are not written into the resolved config, so recordings' truth/world.json keep the
# config as the user wrote it.)
LAYER_DEFAULTS: dict[str, Any] = {
    "over": [],
    "border_noise_m": 0.0,
    "border_scale_m": 1.0,
    "scale_m": 2.0,
    "count": 1,
    "center_m": [],
    "yaw_deg": 0.0,
}
OBSTACLE_DEFAULTS: dict[str, Any] = {
    "rigid": True,
    "count": 0,
    "clusters": None,
    "tilt_deg": 0.0,
    "rgba": [0.5, 0.5, 0.5, 1.0],
    "rgba_variation": 0.05,
    "classes": [],
    "min_spacing_m": 0.3,
    "sink_m": 0.0,
    "crown": None,
}
CLUSTER_DEFAULTS: dict[str, Any] = {"count": 1, "radius_m": 1.0, "members": 10}
CROWN_DEFAULTS: dict[str, Any] = {"radius_m": 0.3, "rgba": [0.2, 0.45, 0.15, 1.0]}


def layer_value(layer: Mapping[str, Any], key: str) -> Any:
    """``layer[key]``, or its default from ``LAYER_DEFAULTS``."""
    return layer.get(key, LAYER_DEFAULTS[key])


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


def load_world_config(name: str, conf_dir: str | Path | None = None) -> dict:
    """Read ``world/<name>.yaml`` from the config search path (or a path to a YAML file).

    ``conf_dir`` is a folder of world files to read instead (``<conf>/world``).
    """
    path = Path(name)
    if path.suffix not in (".yaml", ".yml") and conf_dir is not None:
        path = Path(conf_dir) / f"{name}.yaml"
    elif path.suffix not in (".yaml", ".yml"):
        found = find_config("world", name)
        if found is None:
            raise FileNotFoundError(
                f"world config '{name}': no file world/{name}.yaml in the config search path; "
                f"available: {group_names('world')}"
            )
        path = found
    if not path.is_file():
        raise FileNotFoundError(f"world config '{name}': no file {path}")
    with open(path) as f:
        cfg = yaml.safe_load(f) or {}
    if not isinstance(cfg, dict):
        raise WorldConfigError(f"world config file {path}: expected a mapping at top level")
    cfg.setdefault("name", path.stem)
    return cfg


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
    regions.setdefault("background", DEFAULT_WORLD["regions"]["background"])
    regions.setdefault("layers", [])
    _check_class(regions["background"], "regions.background", names)
    for i, layer in enumerate(C.sequence(regions["layers"], "regions.layers")):
        _check_layer(C.mapping(layer, f"regions.layers[{i}]"), f"regions.layers[{i}]", names)
    out["regions"] = regions


def _check_layer(layer: dict, key: str, names: set[str]) -> None:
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
        return
    _check_class(layer.get("class"), f"{key}.class", names)
    for k, name in enumerate(C.sequence(layer_value(layer, "over"), f"{key}.over")):
        _check_class(name, f"{key}.over[{k}]", names)
    C.number(layer_value(layer, "border_noise_m"), f"{key}.border_noise_m", 0.0)
    C.number(layer_value(layer, "border_scale_m"), f"{key}.border_scale_m", 0.0)
    _LAYER_CHECKS[kind](layer, key)


def _check_patches(layer: dict, key: str) -> None:
    C.number(layer.get("fraction"), f"{key}.fraction", 0.0, 1.0)
    C.number(layer_value(layer, "scale_m"), f"{key}.scale_m", 0.0, lo_open=True)


def _check_blobs(layer: dict, key: str) -> None:
    C.int_range(layer_value(layer, "count"), f"{key}.count")
    C.value_range(layer.get("radius_m"), f"{key}.radius_m", 0.0, lo_open=True)
    for k, c in enumerate(C.sequence(layer_value(layer, "center_m"), f"{key}.center_m")):
        C.vector(c, f"{key}.center_m[{k}]", 2)


def _check_rect(layer: dict, key: str) -> None:
    C.vector(layer.get("center_m"), f"{key}.center_m", 2)
    C.vector(layer.get("size_m"), f"{key}.size_m", 2, lo=0.0)
    C.number(layer_value(layer, "yaw_deg"), f"{key}.yaw_deg")


def _check_strip(layer: dict, key: str) -> None:
    pts = C.sequence(layer.get("points_m"), f"{key}.points_m")
    if len(pts) < 2:
        raise WorldConfigError(f"world config key '{key}.points_m': needs >= 2 points")
    for k, p in enumerate(pts):
        C.vector(p, f"{key}.points_m[{k}]", 2)
    C.number(layer.get("width_m"), f"{key}.width_m", 0.0, lo_open=True)


_LAYER_CHECKS = {
    "patches": _check_patches,
    "blobs": _check_blobs,
    "rect": _check_rect,
    "strip": _check_strip,
}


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
    _dry_run_relief(item, key)


#: the small grid each relief item is generated on once while its config is checked
_DRY_RUN_SHAPE, _DRY_RUN_RESOLUTION_M = (64, 64), 0.05


def _dry_run_relief(item: dict, key: str) -> None:
    """Generate ``item`` on a small grid, so that its values are checked before a world is
    (the generators check their own parameters, naming them)."""
    params = {k: v for k, v in item.items() if k != "type"}
    rng = np.random.default_rng(0)
    try:
        GENERATORS[item["type"]](_DRY_RUN_SHAPE, _DRY_RUN_RESOLUTION_M, rng, **params)
    except WorldConfigError as e:
        raise WorldConfigError(f"{key} ({item['type']}): {e}") from None


def _resolve_obstacle_item(item: Any, key: str, names: set[str]) -> dict:
    item = C.mapping(item, key)
    C.check_keys(item, _OBSTACLE_KEYS, key)
    kind = item.get("kind")
    if kind not in _GEOM_SIZE_LEN:
        raise WorldConfigError(
            f"world config key '{key}.kind': expected one of {sorted(_GEOM_SIZE_LEN)}, got {kind!r}"
        )
    out = {"label": str(item.get("label", kind)), "kind": kind}
    out.update({k: item.get(k, v) for k, v in OBSTACLE_DEFAULTS.items()})
    if not isinstance(out["rigid"], bool):
        raise WorldConfigError(f"world config key '{key}.rigid': expected true or false")
    out["size_m"] = _resolve_size(item.get("size_m"), f"{key}.size_m", _GEOM_SIZE_LEN[kind])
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
        out["clusters"] = _resolve_clusters(out["clusters"], f"{key}.clusters")
    if out["crown"] is not None:
        out["crown"] = _resolve_crown(out["crown"], f"{key}.crown")
        if kind not in ("capsule", "cylinder"):
            raise WorldConfigError(f"world config key '{key}.crown': only on capsules/cylinders")
    return out


def _resolve_size(size: Any, key: str, n: int) -> dict[str, list[float]]:
    """``size_m``: n numbers, or ``{min, max}`` of n numbers each, all > 0."""
    if isinstance(size, Mapping):
        C.check_keys(size, {"min", "max"}, key)
        lo = C.vector(size.get("min"), f"{key}.min", n, lo=0.0)
        hi = C.vector(size.get("max"), f"{key}.max", n, lo=0.0)
        for k in range(n):
            if lo[k] > hi[k] or lo[k] <= 0:
                raise WorldConfigError(
                    f"world config key '{key}': need 0 < min <= max, got {lo} / {hi}"
                )
        return {"min": lo, "max": hi}
    v = C.vector(size, key, n, lo=0.0)
    if min(v) <= 0:
        raise WorldConfigError(f"world config key '{key}': sizes must be > 0")
    return {"min": v, "max": v}


def _resolve_clusters(clusters: Any, key: str) -> dict[str, Any]:
    cl = C.mapping(clusters, key)
    C.check_keys(cl, set(CLUSTER_DEFAULTS), key)
    out = {k: cl.get(k, v) for k, v in CLUSTER_DEFAULTS.items()}
    C.int_range(out["count"], f"{key}.count")
    C.value_range(out["radius_m"], f"{key}.radius_m", 0.0, lo_open=True)
    C.int_range(out["members"], f"{key}.members")
    return out


def _resolve_crown(crown: Any, key: str) -> dict[str, Any]:
    cr = C.mapping(crown, key)
    C.check_keys(cr, set(CROWN_DEFAULTS), key)
    out = {k: cr.get(k, v) for k, v in CROWN_DEFAULTS.items()}
    C.value_range(out["radius_m"], f"{key}.radius_m", 0.0, lo_open=True)
    C.vector(out["rgba"], f"{key}.rgba", 4, lo=0.0)
    return out
