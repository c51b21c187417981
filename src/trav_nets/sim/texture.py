"""Terrain colour texture: real photographs tinted per class, procedural variation, stones, roots.

The photographs are scikit-image's 512 x 512 grayscale ``grass``, ``gravel`` and ``brick``. They
ship inside the scikit-image wheel (``skimage/data/*.png``) and are read from there directly, so
no code path ever downloads anything; if a file is missing (an unusual install), that class falls
back to procedural noise with a warning.
"""

from __future__ import annotations

import importlib.util
import warnings
from functools import cache
from pathlib import Path

import cv2
import numpy as np

from trav_nets.geometry.grid import Grid2D
from trav_nets.sim._relief import unit_noise
from trav_nets.sim.stamping import stamp_roots, stamp_stones

# Light direction baked into stone/root shading: from the north-west, 45 degrees up. Only the
# small features get it; the scene lighting itself is the renderer's job.
_LIGHT = np.array([-0.5, 0.5, 0.7071])
_PHOTO_PX = 512


@cache
def load_photo(name: str) -> np.ndarray | None:
    """scikit-image's bundled photograph ``name`` as (512, 512) float32, zero mean, unit std.

    Returns None (with a warning) when the file is not in the installed scikit-image.
    """
    spec = importlib.util.find_spec("skimage")
    path = None
    if spec is not None and spec.submodule_search_locations:
        path = Path(next(iter(spec.submodule_search_locations))) / "data" / f"{name}.png"
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE) if path is not None else None
    if img is None:
        warnings.warn(
            f"texture photo '{name}' not found in scikit-image's data folder ({path}); "
            "using procedural noise instead",
            stacklevel=2,
        )
        return None
    img = img.astype(np.float32)
    img -= img.mean()
    img /= max(float(img.std()), 1e-6)
    img.setflags(write=False)
    return img


def _tiled(photo: np.ndarray, tile_px: float, shape, rng: np.random.Generator) -> np.ndarray:
    """The photo scaled to ``tile_px`` pixels per repetition and tiled over ``shape``, with a
    random offset and a random quarter-turn/flip."""
    k = int(rng.integers(4))
    img = np.rot90(photo, k)
    if rng.random() < 0.5:
        img = img[:, ::-1]
    n = max(int(round(tile_px)), 4)
    interp = cv2.INTER_AREA if n < _PHOTO_PX else cv2.INTER_LINEAR
    img = cv2.resize(np.ascontiguousarray(img), (n, n), interpolation=interp)
    oi, oj = rng.integers(0, 2 * n, 2)
    # mirrored repetition: seamless, unlike plain wrapping of a non-periodic photograph
    rows = (np.arange(shape[0]) + oi) % (2 * n)
    cols = (np.arange(shape[1]) + oj) % (2 * n)
    rows = np.where(rows < n, rows, 2 * n - 1 - rows)
    cols = np.where(cols < n, cols, 2 * n - 1 - cols)
    return img[rows[:, None], cols[None, :]]


def _coarse_noise(shape, sigma_px: float, rng: np.random.Generator) -> np.ndarray:
    """Unit-std smooth noise over ``shape``, computed on a coarser grid when the scale allows."""
    factor = int(max(1, min(8, sigma_px // 3)))
    small = (max(shape[0] // factor, 2), max(shape[1] // factor, 2))
    n = unit_noise(small, sigma_px / factor, rng).astype(np.float32)
    if factor > 1:
        n = cv2.resize(n, (shape[1], shape[0]), interpolation=cv2.INTER_LINEAR)
    return n


def class_layer(cls, shape, texture_resolution_m: float, rng: np.random.Generator) -> np.ndarray:
    """(Ht, Wt, 3) float32 RGB in [0, 1]-ish of one terrain class over the whole texture."""
    color = np.asarray(cls.color, np.float32)
    lum = np.zeros(shape, np.float32)
    photo = load_photo(cls.texture_image) if cls.texture_image != "none" else None
    if photo is not None and cls.texture_contrast > 0:
        tile_px = cls.texture_tile_m / texture_resolution_m
        lum = _tiled(photo, tile_px, shape, rng)
        if cls.texture_octaves > 1:
            # a second tiling at an incommensurate scale hides the repetition of one photograph
            lum = 0.8 * lum + 0.6 * _tiled(photo, tile_px * 1.37, shape, rng)
    elif cls.texture_contrast > 0:
        lum = unit_noise(shape, 0.02 / texture_resolution_m, rng).astype(np.float32)
    sigma_px = max(cls.variation_scale_m / texture_resolution_m, 1.0)
    bright = _coarse_noise(shape, sigma_px, rng)
    tint = _coarse_noise(shape, sigma_px * 1.5, rng)
    grain = rng.standard_normal(shape).astype(np.float32)
    v = cls.color_variation
    out = np.empty((*shape, 3), np.float32)
    tint_dir = np.array([0.6, -0.2, -0.6], np.float32)  # warmer / cooler
    base = (1.0 + cls.texture_contrast * lum) * (1.0 + v * bright) + 0.02 * grain
    for ch in range(3):
        out[..., ch] = color[ch] * base * (1.0 + 0.5 * v * tint_dir[ch] * tint)
    return out


def _shade(field: np.ndarray, px_m: float) -> np.ndarray:
    """Lambertian shading of a small height field (H, W) metres under ``_LIGHT``."""
    gy, gx = np.gradient(field, px_m)
    norm = np.sqrt(gx * gx + gy * gy + 1.0)
    # texture rows grow with +y, so the gradient is already in world axes
    return (-gx * _LIGHT[0] - gy * _LIGHT[1] + _LIGHT[2]) / norm / _LIGHT[2]


def terrain_texture(
    class_map: np.ndarray,
    classes,
    resolution_m: float,
    texture_resolution_m: float,
    rng: np.random.Generator,
    origin_xy=None,
    stones: np.ndarray | None = None,
    root_segments: np.ndarray | None = None,
    stone_cfg: dict | None = None,
    root_cfg: dict | None = None,
) -> np.ndarray:
    """Colour texture of a world.

    Args:
        class_map: (H, W) uint8 class ids.
        classes: the ``TerrainClass`` list.
        resolution_m: cell size of ``class_map``, metres.
        texture_resolution_m: texture pixel size, metres.
        rng: the texture's random stream.
        origin_xy: (2,) world (x, y) of the centre of cell [0, 0]; None: the map is centred.
        stones: (N, 6) stones as in ``World.stones`` (world frame).
        root_segments: (K, 6) as in ``World.root_segments``.
        stone_cfg, root_cfg: the resolved ``stones`` / ``roots`` config (colours).

    Returns:
        (Ht, Wt, 3) uint8 RGB, Ht = round(H * resolution_m / texture_resolution_m); row 0 is the
        south (min y) edge, as in ``class_map``.
    """
    h, w = class_map.shape
    ht = max(int(round(h * resolution_m / texture_resolution_m)), 1)
    wt = max(int(round(w * resolution_m / texture_resolution_m)), 1)
    px = texture_resolution_m
    # nearest cell of each texture pixel
    ii = np.minimum(((np.arange(ht) + 0.5) * px / resolution_m).astype(np.int64), h - 1)
    jj = np.minimum(((np.arange(wt) + 0.5) * px / resolution_m).astype(np.int64), w - 1)
    cmap_t = class_map[ii[:, None], jj[None, :]]

    rgb = np.zeros((ht, wt, 3), np.float32)
    wsum = np.zeros((ht, wt), np.float32)
    blur_px = max(0.03 / px, 0.5)  # soft but still crisp class borders (~3 cm)
    for cls in classes:
        # each class draws from its own stream so adding a class keeps the others' looks
        crng = np.random.default_rng([int(rng.integers(2**32)), cls.id])
        mask = (cmap_t == cls.id).astype(np.float32)
        if not mask.any():
            continue
        wgt = cv2.GaussianBlur(mask, (0, 0), blur_px, borderType=cv2.BORDER_REPLICATE)
        rgb += wgt[..., None] * class_layer(cls, (ht, wt), px, crng)
        wsum += wgt
    rgb /= np.maximum(wsum, 1e-6)[..., None]

    # Stones and roots, drawn on the texture's own grid from their world-frame description.
    if origin_xy is None:
        origin_xy = -np.array([w * resolution_m, h * resolution_m]) / 2 + resolution_m / 2
    # texture pixel [0, 0] is centred half a pixel inside the corner of cell [0, 0]
    tex_grid = Grid2D(px, np.asarray(origin_xy, np.float64) - resolution_m / 2 + px / 2, (ht, wt))
    frng = np.random.default_rng(int(rng.integers(2**32)))
    if stones is not None and len(stones):
        sh = np.zeros((ht, wt), np.float64)
        stamp_stones(sh, tex_grid, stones)
        scfg = stone_cfg or {}
        scol = np.asarray(scfg.get("color", [0.5, 0.48, 0.45]), np.float32)
        var = float(scfg.get("color_variation", 0.12))
        rock = 1.0 + var * _coarse_noise((ht, wt), 0.06 / px, frng)
        _overlay(rgb, sh, scol, rock, px)
    if root_segments is not None and len(root_segments):
        rh = np.zeros((ht, wt), np.float64)
        stamp_roots(rh, tex_grid, root_segments)
        rcol = np.asarray((root_cfg or {}).get("color", [0.33, 0.22, 0.13]), np.float32)
        bark = 1.0 + 0.1 * frng.standard_normal((ht, wt)).astype(np.float32)
        _overlay(rgb, rh, rcol, bark, px)
    return (np.clip(rgb, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def _overlay(rgb: np.ndarray, feat: np.ndarray, color: np.ndarray, var: np.ndarray, px: float):
    """Paint raised features (stones, roots) with shading and a dark contact rim, in place."""
    inside = feat > 0
    if not inside.any():
        return
    shade = np.clip(_shade(feat, px), 0.35, 1.4).astype(np.float32)
    near = cv2.dilate(inside.astype(np.uint8), np.ones((3, 3), np.uint8), iterations=2) > 0
    rim = near & ~inside
    rgb[rim] *= 0.55  # contact shadow around the feature
    col = color[None, :] * (var[inside] * shade[inside])[:, None]
    rgb[inside] = col
