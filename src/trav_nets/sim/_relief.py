"""Macro-relief generators: pure functions ``(shape, resolution_m, rng, **params) -> heights``.

Every generator returns an (H, W) float32 array in metres that the world builder sums.
Coordinates inside a generator are map-local: cell [i, j] is at ``x = j * resolution_m``,
``y = i * resolution_m`` (row index grows with +y). A parameter given as ``[min, max]`` is
drawn uniformly per instance (per bump, per step, ...); a scalar is used as is.
"""

from __future__ import annotations

import numpy as np

from trav_nets.sim._config import WorldConfigError, int_range, number, value_range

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


def _bars(shape, resolution_m, rng, count, size_range, width_m, length_m, direction_deg, sign):
    n = _draw_count(rng, int_range(count, "count"))
    s_range = size_range
    w_range = value_range(width_m, "width_m", 0.0, lo_open=True)
    x, y = _local_xy(shape, resolution_m)
    out = np.zeros(shape, np.float64)
    for _ in range(n):
        theta = _direction(rng, direction_deg, "direction_deg")
        cx, cy = _centre(rng, shape, resolution_m, 0.2)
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
) -> np.ndarray:
    """Straight raised bars of rectangular cross-section (rails, kerbs, beams).

    Args:
        height_m: bar height, metres.
        width_m: bar width across its axis, metres.
        length_m: bar length, metres; None: crossing the whole map.
        direction_deg: axis direction, degrees from +x; None draws it uniformly.
    """
    h_range = value_range(height_m, "height_m", 0.0)
    return _bars(shape, resolution_m, rng, count, h_range, width_m, length_m, direction_deg, +1)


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
) -> np.ndarray:
    """Straight trenches of rectangular cross-section (the negative of ``rails``)."""
    d_range = value_range(depth_m, "depth_m", 0.0)
    return _bars(shape, resolution_m, rng, count, d_range, width_m, length_m, direction_deg, -1)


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


GENERATORS = {
    "smooth_noise": smooth_noise,
    "slope": slope,
    "bumps": bumps,
    "steps": steps,
    "rails": rails,
    "ditches": ditches,
    "holes": holes,
}
