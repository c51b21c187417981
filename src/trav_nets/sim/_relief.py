"""Macro-relief generators: pure functions ``(shape, resolution_m, rng, **params) -> heights``.

Every generator returns an (H, W) float32 array in metres that the world builder sums.
Coordinates inside a generator are map-local: cell [i, j] is at ``x = j * resolution_m``,
``y = i * resolution_m`` (row index grows with +y). A parameter given as ``[min, max]`` is
drawn uniformly per instance (per bump, per step, ...); a scalar is used as is.
"""

from __future__ import annotations

import numpy as np
from scipy import fft, linalg, ndimage

from trav_nets.sim._config import (
    WorldConfigError,
    int_range,
    number,
    sequence,
    value_range,
    vector,
)

Shape = tuple[int, int]


def unit_noise(shape: Shape, sigma_px: float, rng: np.random.Generator) -> np.ndarray:
    """White Gaussian noise blurred by a Gaussian of ``sigma_px`` cells, zero mean, unit std.

    The blur is applied in the Fourier domain (periodic borders), so its cost does not grow
    with ``sigma_px``.

    Returns:
        (H, W) float64.
    """
    white = rng.standard_normal(shape)
    if sigma_px > 0:
        fy = np.fft.fftfreq(shape[0])[:, None]
        fx = np.fft.rfftfreq(shape[1])[None, :]
        transfer = np.exp(-2.0 * np.pi**2 * sigma_px**2 * (fx**2 + fy**2))
        white = np.fft.irfft2(np.fft.rfft2(white) * transfer, s=shape)
    white -= white.mean()
    std = white.std()
    if std > 0:
        white /= std
    return white


def _draw(rng: np.random.Generator, bounds: tuple[float, float]) -> float:
    lo, hi = bounds
    return lo if lo == hi else float(rng.uniform(lo, hi))


def _draw_count(rng: np.random.Generator, bounds: tuple[int, int]) -> int:
    lo, hi = bounds
    return lo if lo == hi else int(rng.integers(lo, hi + 1))


def _local_xy(shape: Shape, resolution_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Map-local cell-centre coordinates, (1, W) x and (H, 1) y, metres."""
    x = (np.arange(shape[1]) * resolution_m)[None, :]
    y = (np.arange(shape[0]) * resolution_m)[:, None]
    return x, y


def _direction(rng: np.random.Generator, direction_deg, key: str) -> float:
    if direction_deg is None:
        return float(rng.uniform(0.0, 2.0 * np.pi))
    return np.deg2rad(_draw(rng, value_range(direction_deg, key)))


def _centre(rng: np.random.Generator, shape: Shape, resolution_m: float, margin: float):
    """A random point in the inner part of the map (``margin`` fraction kept off each edge)."""
    sx = (shape[1] - 1) * resolution_m
    sy = (shape[0] - 1) * resolution_m
    return rng.uniform(margin * sx, (1 - margin) * sx), rng.uniform(margin * sy, (1 - margin) * sy)


def smooth_noise(
    shape: Shape,
    resolution_m: float,
    rng: np.random.Generator,
    *,
    amplitude_m=0.1,
    scale_m=2.0,
) -> np.ndarray:
    """Random noise blurred by a Gaussian (thesis 004, section 3.2).

    Args:
        amplitude_m: standard deviation of the result, metres.
        scale_m: sigma of the Gaussian blur, metres (relief wavelengths ~ 2*pi*scale_m).
    """
    amp = _draw(rng, value_range(amplitude_m, "amplitude_m", 0.0))
    scale = _draw(rng, value_range(scale_m, "scale_m", 0.0))
    return (amp * unit_noise(shape, scale / resolution_m, rng)).astype(np.float32)


def slope(
    shape: Shape,
    resolution_m: float,
    rng: np.random.Generator,
    *,
    angle_deg=10.0,
    direction_deg=None,
    length_m=None,
) -> np.ndarray:
    """An inclined plane rising towards ``direction_deg`` (from +x, counter-clockwise).

    Args:
        angle_deg: inclination, degrees (< 90).
        direction_deg: uphill direction, degrees; None draws it uniformly.
        length_m: None for a plane over the whole map; otherwise a ramp of this horizontal
            length, centred at a random point, with flat ground on both sides.
    """
    angle = np.deg2rad(_draw(rng, value_range(angle_deg, "angle_deg", 0.0, 89.0)))
    theta = _direction(rng, direction_deg, "direction_deg")
    x, y = _local_xy(shape, resolution_m)
    cx, cy = _centre(rng, shape, resolution_m, 0.3)
    along = (x - cx) * np.cos(theta) + (y - cy) * np.sin(theta)
    if length_m is not None:
        half = 0.5 * _draw(rng, value_range(length_m, "length_m", 0.0, lo_open=True))
        along = np.clip(along, -half, half)
    z = np.tan(angle) * along
    return (z - z.mean()).astype(np.float32)


def bumps(
    shape: Shape,
    resolution_m: float,
    rng: np.random.Generator,
    *,
    count=10,
    height_m=(0.05, 0.2),
    radius_m=(0.3, 1.0),
    shape_profile="gaussian",
    negative_fraction=0.0,
) -> np.ndarray:
    """Round bumps (or dents) summed on the map.

    Args:
        count: number of bumps (int or [min, max]).
        height_m: peak height, metres.
        radius_m: Gaussian sigma (``gaussian``) or base radius (``dome``, ``cone``), metres.
        shape_profile: ``gaussian`` | ``dome`` (ellipsoidal cap, e.g. rocks) | ``cone``.
        negative_fraction: probability that a bump is a dent (negative height).
    """
    if shape_profile not in ("gaussian", "dome", "cone"):
        raise WorldConfigError(
            f"world config key 'shape_profile': expected gaussian|dome|cone, got {shape_profile!r}"
        )
    n = _draw_count(rng, int_range(count, "count"))
    h_range = value_range(height_m, "height_m", 0.0)
    r_range = value_range(radius_m, "radius_m", 0.0, lo_open=True)
    neg = number(negative_fraction, "negative_fraction", 0.0, 1.0)
    out = np.zeros(shape, np.float64)
    reach = 3.0 if shape_profile == "gaussian" else 1.0
    for _ in range(n):
        # Centres on cell centres, so that the peak sampled on the grid is the configured height.
        ci = int(rng.integers(0, shape[0]))
        cj = int(rng.integers(0, shape[1]))
        h = _draw(rng, h_range) * (-1.0 if rng.random() < neg else 1.0)
        r = _draw(rng, r_range)
        k = int(np.ceil(reach * r / resolution_m))
        i0, i1 = max(ci - k, 0), min(ci + k + 1, shape[0])
        j0, j1 = max(cj - k, 0), min(cj + k + 1, shape[1])
        di = (np.arange(i0, i1) - ci)[:, None] * resolution_m
        dj = (np.arange(j0, j1) - cj)[None, :] * resolution_m
        d2 = (di**2 + dj**2) / r**2
        if shape_profile == "gaussian":
            prof = np.exp(-0.5 * d2)
        elif shape_profile == "dome":
            prof = np.sqrt(np.clip(1.0 - d2, 0.0, None))
        else:
            prof = np.clip(1.0 - np.sqrt(d2), 0.0, None)
        out[i0:i1, j0:j1] += h * prof
    return out.astype(np.float32)


def steps(
    shape: Shape,
    resolution_m: float,
    rng: np.random.Generator,
    *,
    count=1,
    height_m=(0.05, 0.3),
    direction_deg=None,
) -> np.ndarray:
    """Straight step edges: ground on the far side of each line is raised by ``height_m``.

    Args:
        count: number of step edges.
        height_m: step height, metres.
        direction_deg: direction in which the step goes up; None draws it uniformly.
    """
    n = _draw_count(rng, int_range(count, "count"))
    h_range = value_range(height_m, "height_m", 0.0)
    x, y = _local_xy(shape, resolution_m)
    out = np.zeros(shape, np.float64)
    for _ in range(n):
        theta = _direction(rng, direction_deg, "direction_deg")
        cx, cy = _centre(rng, shape, resolution_m, 0.2)
        h = _draw(rng, h_range)
        out += h * (((x - cx) * np.cos(theta) + (y - cy) * np.sin(theta)) > 0)
    return out.astype(np.float32)


def _bars(
    shape, resolution_m, rng, count, size_range, width_m, length_m, direction_deg, center_m, sign
):
    n = _draw_count(rng, int_range(count, "count"))
    s_range = size_range
    w_range = value_range(width_m, "width_m", 0.0, lo_open=True)
    if center_m is not None:
        # relative to the map centre, which is world (0, 0) (worlds are centred on the origin)
        ox, oy = vector(center_m, "center_m", 2)
        fixed = (ox + (shape[1] - 1) * resolution_m / 2, oy + (shape[0] - 1) * resolution_m / 2)
    x, y = _local_xy(shape, resolution_m)
    out = np.zeros(shape, np.float64)
    for _ in range(n):
        theta = _direction(rng, direction_deg, "direction_deg")
        cx, cy = fixed if center_m is not None else _centre(rng, shape, resolution_m, 0.2)
        s = _draw(rng, s_range)
        w = _draw(rng, w_range)
        along = (x - cx) * np.cos(theta) + (y - cy) * np.sin(theta)
        across = -(x - cx) * np.sin(theta) + (y - cy) * np.cos(theta)
        inside = np.abs(across) < 0.5 * w
        if length_m is not None:
            length = _draw(rng, value_range(length_m, "length_m", 0.0, lo_open=True))
            inside &= np.abs(along) <= 0.5 * length
        # Overlapping bars do not add up: a crossing of two rails is as high as the higher one.
        out = np.maximum(out, s * inside) if sign > 0 else np.minimum(out, -s * inside)
    return out.astype(np.float32)


def rails(
    shape: Shape,
    resolution_m: float,
    rng: np.random.Generator,
    *,
    count=1,
    height_m=(0.05, 0.25),
    width_m=(0.05, 0.3),
    length_m=None,
    direction_deg=None,
    center_m=None,
) -> np.ndarray:
    """Straight raised bars of rectangular cross-section (rails, kerbs, beams, walls).

    Args:
        height_m: bar height, metres.
        width_m: bar width across its axis, metres.
        length_m: bar length, metres; None: crossing the whole map.
        direction_deg: axis direction, degrees from +x; None draws it uniformly.
        center_m: [x, y] of every bar's centre relative to the map centre (world (0, 0)),
            metres; None draws a centre per bar in the inner 60 % of the map.
    """
    h_range = value_range(height_m, "height_m", 0.0)
    return _bars(
        shape, resolution_m, rng, count, h_range, width_m, length_m, direction_deg, center_m, +1
    )


def ditches(
    shape: Shape,
    resolution_m: float,
    rng: np.random.Generator,
    *,
    count=1,
    depth_m=(0.1, 0.4),
    width_m=(0.2, 0.6),
    length_m=None,
    direction_deg=None,
    center_m=None,
) -> np.ndarray:
    """Straight trenches of rectangular cross-section (the negative of ``rails``)."""
    d_range = value_range(depth_m, "depth_m", 0.0)
    return _bars(
        shape, resolution_m, rng, count, d_range, width_m, length_m, direction_deg, center_m, -1
    )


def holes(
    shape: Shape,
    resolution_m: float,
    rng: np.random.Generator,
    *,
    count=3,
    depth_m=(0.15, 0.5),
    radius_m=(0.2, 0.6),
) -> np.ndarray:
    """Round pits with vertical walls and a flat bottom ``depth_m`` below the surroundings.

    Overlapping holes do not get deeper: the result is the minimum, not the sum.
    """
    n = _draw_count(rng, int_range(count, "count"))
    d_range = value_range(depth_m, "depth_m", 0.0)
    r_range = value_range(radius_m, "radius_m", 0.0, lo_open=True)
    x, y = _local_xy(shape, resolution_m)
    out = np.zeros(shape, np.float64)
    for _ in range(n):
        cx, cy = _centre(rng, shape, resolution_m, 0.1)
        d = _draw(rng, d_range)
        r = _draw(rng, r_range)
        out = np.minimum(out, -d * (((x - cx) ** 2 + (y - cy) ** 2) <= r * r))
    return out.astype(np.float32)


def crossing_walls(
    shape: Shape,
    resolution_m: float,
    rng: np.random.Generator,
    *,
    directions_deg=(45.0, 135.0),
    height_m=0.2,
    width_m=0.1,
    length_m=None,
    center_m=(0.0, 0.0),
) -> np.ndarray:
    """Straight walls through one point, one per direction: an X for two (thesis 004, Fig. 12).

    Where the walls cross, the height is the higher wall's, not the sum.

    Args:
        directions_deg: axis direction of each wall, degrees from +x (list).
        height_m: wall height, metres (a [min, max] is drawn per wall).
        width_m: wall width across its axis, metres.
        length_m: wall length, metres; None: across the whole map.
        center_m: [x, y] of the crossing relative to the map centre (world (0, 0)), metres.
    """
    dirs = sequence(directions_deg, "directions_deg")
    if not dirs:
        raise WorldConfigError("world config key 'directions_deg': needs at least one direction")
    h_range = value_range(height_m, "height_m", 0.0)
    out = np.zeros(shape, np.float32)
    for k, d in enumerate(dirs):
        a = number(d, f"directions_deg[{k}]")
        wall = _bars(shape, resolution_m, rng, 1, h_range, width_m, length_m, a, center_m, +1)
        out = np.maximum(out, wall)
    return out


POISSON_RECIPES = ("solve_2d", "solve_1d", "elementwise")


def poisson_field(shape: Shape, noise: np.ndarray, recipe: str = "solve_2d") -> np.ndarray:
    """The discrete Poisson matrix "divided by" a matrix of random numbers (thesis 004, 3.2).

    ``T`` is the tridiagonal matrix of the 1-D discrete Poisson equation (2 on the diagonal,
    -1 next to it: MATLAB's ``gallery('tridiag', n)``, thesis Figure 10), ``A`` the 2-D
    five-point one on the (H, W) grid with zero (Dirichlet) borders (4 and -1:
    ``gallery('poisson', n)``), ``R`` the noise.

    Args:
        shape: (H, W) cells.
        noise: (H, W) float64 ``R``, standard normal.
        recipe: ``solve_2d``: ``A \\ R(:)`` reshaped to (H, W), the Poisson equation with a
            random source (an isotropic relief, power ~ f^-4); ``solve_1d``: ``T \\ R``
            (each column a twice-integrated random walk: ridges along y); ``elementwise``:
            ``T ./ R`` (H x W; zero off the three diagonals: one diagonal streak).

    Returns:
        (H, W) float64, arbitrary units.
    """
    h, w = shape
    if recipe == "elementwise":
        i, j = np.indices(shape)
        tri = np.where(i == j, 2.0, np.where(np.abs(i - j) == 1, -1.0, 0.0))
        return tri / noise
    if recipe == "solve_1d":
        bands = np.zeros((3, h))
        bands[0, 1:] = bands[2, :-1] = -1.0
        bands[1] = 2.0
        return linalg.solve_banded((1, 1), bands, noise)
    if recipe == "solve_2d":
        # A is diagonalised by the type-I sine transform; its eigenvalues are the sums of
        # those of T along each axis, 2 - 2 cos(pi k / (n + 1)), k = 1 .. n.
        lam_y = 2.0 - 2.0 * np.cos(np.pi * np.arange(1, h + 1) / (h + 1))
        lam_x = 2.0 - 2.0 * np.cos(np.pi * np.arange(1, w + 1) / (w + 1))
        spec = fft.dstn(noise, type=1) / (lam_y[:, None] + lam_x[None, :])
        return fft.idstn(spec, type=1)
    raise WorldConfigError(
        f"world config key 'recipe': expected one of {list(POISSON_RECIPES)}, got {recipe!r}"
    )


def poisson_blur(
    shape: Shape,
    resolution_m: float,
    rng: np.random.Generator,
    *,
    recipe="solve_2d",
    height_range_m=1.0,
    sigma_px=3.0,
) -> np.ndarray:
    """The Manta thesis's terrain: discrete Poisson matrix divided by normal noise, grey-scaled, blurred.

    The thesis's MatLab recipe (section 3.2): the Poisson field of ``poisson_field`` (``recipe``)
    min-max normalised to a [0, 1] grey-scale image (``mat2gray``), blurred by a Gaussian of
    ``sigma_px`` cells (``imgaussfilt``: kernel 2 ceil(2 sigma) + 1 wide, replicated borders),
    and extruded so that grey 1 is ``height_range_m`` above grey 0. The blur keeps the result
    inside [0, ``height_range_m``] but narrows its range (little for ``solve_2d``, to about
    2 % for ``elementwise``, whose spikes it smears out). The noise is one standard normal per
    cell, drawn row by row from ``rng``.

    Args:
        recipe: ``solve_2d`` | ``solve_1d`` | ``elementwise`` (see ``poisson_field``).
        height_range_m: height of grey 1 above grey 0, metres (the thesis does not give it).
        sigma_px: blur sigma, cells (the thesis's 3 at 512 x 512 cells over 10 m: 5.9 cm).

    Returns:
        (H, W) float32 heights in [0, height_range_m], metres.
    """
    if recipe not in POISSON_RECIPES:
        raise WorldConfigError(
            f"world config key 'recipe': expected one of {list(POISSON_RECIPES)}, got {recipe!r}"
        )
    top = _draw(rng, value_range(height_range_m, "height_range_m", 0.0))
    sigma = number(sigma_px, "sigma_px", 0.0)
    field = poisson_field(shape, rng.standard_normal(shape), recipe)
    lo, hi = float(field.min()), float(field.max())
    grey = (field - lo) / (hi - lo) if hi > lo else np.zeros(shape)
    if sigma > 0:
        grey = ndimage.gaussian_filter(grey, sigma, mode="nearest", truncate=2.0)
    return (top * grey).astype(np.float32)


GENERATORS = {
    "smooth_noise": smooth_noise,
    "slope": slope,
    "bumps": bumps,
    "steps": steps,
    "rails": rails,
    "ditches": ditches,
    "holes": holes,
    "crossing_walls": crossing_walls,
    "poisson_blur": poisson_blur,
}
