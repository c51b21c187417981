"""Plausibility of a recording: units and clocks found from the data, and the things it names.

The format checks (``validate``) say whether a recording is well formed; these say whether its
numbers are in the units the format declares (docs/recordings.md, "Plausibility"). Each
function takes arrays or parsed JSON and returns a list of problems, each starting with the
``where`` it was given (recording, stream or file, field), then the unit expected, what was
found and, when one unit explains the reading, which (``in g? multiply by 9.81``).

The bounds are loose on purpose: they separate one unit from another (a factor 9.81, 57.3 or
1000), never a good recording from a slightly unusual one.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from trav_nets.recordings.format import STANDARD_STREAMS

# median |a| of the IMU within this factor of calibration gravity_m_s2: at rest |a| = g, and
# the vibration of a driving robot is zero-mean, so the median stays near g (BorealTC's Husky
# runs: 9.8 to 10.5 m/s^2); g units (|a| = 1), mm/s^2 (x 1000) and gravity-removed
# acceleration (|a| near 0) are all more than a factor 2 away
ACCEL_FACTOR = 2.0
# 99th percentile of the largest |angular rate| per sample: ground robots turn below about
# 4 rad/s (a Husky below 2, BorealTC's runs below 0.8); a tumbling robot may exceed it for a
# moment, not for 1% of a recording. A reading in deg/s exceeds it as soon as the robot
# turns faster than 10 deg/s (0.17 rad/s) for 1% of the recording.
ANGULAR_RATE_MAX_RAD_S = 10.0
# 99th percentile of |speed| (twist, commands, motor and wheel speeds, the pose's own speed,
# 90th percentile there for the jumps of a localiser): 72 km/h, above any field robot
SPEED_MAX_M_S = 20.0
# declared rate_hz vs the rate of the timestamps (median step, or mean over the span)
RATE_TOLERANCE = 1.5
# the median-step rate a standard stream may have; an IMU samples at 10 Hz or faster, so
# timestamps in ms of a 10 kHz IMU or slower give too low a rate
STREAM_RATE_HZ = {"imu": (10.0, 1e5)}
DEFAULT_STREAM_RATE_HZ = (0.5, 1e5)
# two clocks "overlap" within max(1 s, 10% of the reference span)
CLOCK_MARGIN_S = 1.0
CLOCK_MARGIN_FRACTION = 0.1
# a rigid transform: R^T R = I and det R = +1 within this; a sensor within 20 m of the base
RIGID_TOL = 1e-3
SENSOR_OFFSET_MAX_M = 20.0
# the principal point may lie this fraction of the image size outside it (a crop), no further
PRINCIPAL_POINT_MARGIN = 0.25
# calibration gravity_m_s2: from Ceres (0.28) to Jupiter (24.8); 9810 (mm/s^2) is refused
GRAVITY_RANGE_M_S2 = (0.1, 30.0)
# truth heights: relief (max - min) at most 10x the map's extent (a cliff is 1x); heights in
# mm show a relief 1000x too large, so they are found when the relief is > 1% of the extent
RELIEF_PER_EXTENT_MAX = 10.0
# Unix times of 2000-01-01 and 2100-01-01, seconds: a clock that reads this is wall-clock time
EPOCH_RANGE_S = (946_684_800.0, 4_102_444_800.0)
# seconds per unit of a time column
TIME_UNITS: dict[str, float] = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}

# (factor that turns a reading in a suspected unit into the expected one, the hint)
Hints = tuple[tuple[float, str], ...]
DEG_HINTS: Hints = ((math.pi / 180, "in deg/s? multiply by pi/180 = 0.01745"),)
SPEED_HINTS: Hints = ((1e-3, "in mm/s? multiply by 0.001"), (1 / 3.6, "in km/h? divide by 3.6"))
# a rate from timestamps in ms is 1000x too low
RATE_HINTS: Hints = tuple(
    (1 / s, f"timestamps in {u}? multiply t by {s:g}") for u, s in TIME_UNITS.items() if s < 1
)
# (stream, columns, what, unit, bound, hints) for the angular rates and speeds of the
# standard streams; wheel speeds need the wheel radius (``wheel_speed_problems``)
MAGNITUDE_BOUNDS: tuple[tuple[str, tuple[str, ...], str, float, Hints], ...] = (
    ("imu", ("wx", "wy", "wz"), "rad/s", ANGULAR_RATE_MAX_RAD_S, DEG_HINTS),
    ("odometry", ("wx", "wy", "wz"), "rad/s", ANGULAR_RATE_MAX_RAD_S, DEG_HINTS),
    ("odometry", ("vx", "vy", "vz"), "m/s", SPEED_MAX_M_S, SPEED_HINTS),
    ("cmd", ("omega",), "rad/s", ANGULAR_RATE_MAX_RAD_S, DEG_HINTS),
    ("cmd", ("v",), "m/s", SPEED_MAX_M_S, SPEED_HINTS),
    ("motors", ("vel_l", "vel_r"), "m/s", SPEED_MAX_M_S, SPEED_HINTS),
)


def is_number(x: object) -> bool:
    """A finite int or float (not a bool)."""
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def unit_hint(value: float, lo: float, hi: float, hints: Hints) -> str:
    """``"; <hint>"`` for each suspected unit under which ``value`` would lie in [lo, hi]."""
    return "".join(f"; {text}" for factor, text in hints if lo <= value * factor <= hi)


# ---------------------------------------------------------------- units of the values
def accel_problems(where: str, acc: np.ndarray, gravity_m_s2: float) -> list[str]:
    """The IMU's specific force against gravity.

    Args:
        where: names the stream, e.g. "recording 'r1': stream 'imu'".
        acc: (N, 3) ax, ay, az, m/s^2 (finite rows).
        gravity_m_s2: calibration.json ``gravity_m_s2``.
    """
    m = float(np.median(np.linalg.norm(acc, axis=1)))
    lo, hi = gravity_m_s2 / ACCEL_FACTOR, gravity_m_s2 * ACCEL_FACTOR
    if lo <= m <= hi:
        return []
    hints = ((gravity_m_s2, f"in g? multiply by {gravity_m_s2:g}"),)
    hints += ((1e-3, "in mm/s^2? multiply by 0.001"),)
    hint = unit_hint(m, lo, hi, hints)
    if m < lo:
        hint += "; or gravity removed? the format stores specific force, which reads +g up at rest"
    return [
        f"{where}: columns ax, ay, az: median |a| {m:.3g}, expected about {gravity_m_s2:g} "
        f"m/s^2 (calibration.json gravity_m_s2, within a factor {ACCEL_FACTOR:g}){hint}"
    ]


def bound_problem(
    where: str,
    columns: tuple[str, ...],
    x: np.ndarray,
    unit: str,
    bound: float,
    hints: Hints,
    why: str = "for a ground robot",
) -> list[str]:
    """``x`` (N, k) against ``bound``: the 99th percentile of the largest |value| per sample."""
    if x.size == 0:
        return []
    p99 = float(np.percentile(np.max(np.abs(x), axis=1), 99))
    if p99 <= bound:
        return []
    return [
        f"{where}: column(s) {', '.join(columns)}: 99th percentile of |value| {p99:.4g}, "
        f"expected {unit} (at most {bound:.4g} {unit} {why})"
        f"{unit_hint(p99, 0.0, bound, hints)}"
    ]


def magnitude_problems(where: str, name: str, columns: list[str], values: np.ndarray) -> list[str]:
    """The angular rates and speeds of standard stream ``name`` (``MAGNITUDE_BOUNDS``)."""
    problems = []
    for stream, cols, unit, bound, hints in MAGNITUDE_BOUNDS:
        if stream == name and set(cols) <= set(columns):
            x = values[:, [columns.index(c) for c in cols]]
            problems += bound_problem(where, cols, x, unit, bound, hints)
    return problems


def wheel_speed_problems(
    where: str, columns: list[str], values: np.ndarray, wheel_radius_m: Any
) -> list[str]:
    """Wheel speeds (rad/s) times ``robot.wheel_radius_m`` against ``SPEED_MAX_M_S``;
    nothing to check without a radius (> 0)."""
    cols = tuple(c for c in columns if c.startswith("vel_"))
    if not cols or not is_number(wheel_radius_m) or wheel_radius_m <= 0:
        return []
    x = values[:, [columns.index(c) for c in cols]]
    bound = SPEED_MAX_M_S / wheel_radius_m
    why = f"= {SPEED_MAX_M_S:g} m/s at robot.wheel_radius_m {wheel_radius_m:g}"
    return bound_problem(where, cols, x, "rad/s", bound, DEG_HINTS, why)


def path_speed_problems(where: str, t: np.ndarray, xyz: np.ndarray) -> list[str]:
    """The speed a pose stream's positions give (90th percentile of step length / step time):
    positions in mm make a walking robot faster than a plane."""
    if t.size < 2:
        return []
    speed = np.linalg.norm(np.diff(xyz, axis=0), axis=1) / np.diff(t)
    p90 = float(np.percentile(speed, 90))
    if p90 <= SPEED_MAX_M_S:
        return []
    hint = unit_hint(p90, 0.0, SPEED_MAX_M_S, ((1e-3, "positions in mm? multiply by 0.001"),))
    return [
        f"{where}: columns x, y, z: the positions move at {p90:.4g} m/s (90th percentile of "
        f"the steps), expected m (at most {SPEED_MAX_M_S:g} m/s for a ground robot){hint}"
    ]


# ---------------------------------------------------------------- rates and clocks
def median_rate_hz(t: np.ndarray) -> float:
    """1 / the median time step of (N >= 2,) increasing timestamps."""
    return 1.0 / float(np.median(np.diff(t)))


def declared_rate_problems(
    where: str, field: str, declared: Any, t: np.ndarray, subset: bool = False
) -> list[str]:
    """A declared ``rate_hz`` against timestamps ``t`` (N,), seconds.

    It must be a finite number >= 0 (0: unknown, only for a single sample) within a factor
    ``RATE_TOLERANCE`` of the median-step rate or of the mean rate over the span (a
    recording with pauses). ``subset``: ``t`` may be a subset of what the rate describes
    (frames are the camera images that had a depth image), so it may only be slower.
    """
    if declared is None:
        return []
    if not is_number(declared) or declared < 0:
        return [f"{where}: {field} {declared!r}: expected a finite number of Hz >= 0"]
    if t.size < 2:
        return []
    med, mean = median_rate_hz(t), (t.size - 1) / float(t[-1] - t[0])
    lo, hi = declared / RATE_TOLERANCE, declared * RATE_TOLERANCE
    if any(lo <= r <= hi for r in (med, mean)) or (subset and med <= hi):
        return []
    return [
        f"{where}: {field} {declared:g} Hz, but the timestamps give {med:.4g} Hz (median step "
        f"{1 / med:.4g} s; mean {mean:.4g} Hz), not within a factor {RATE_TOLERANCE:g}"
        f"{unit_hint(med, lo, hi, RATE_HINTS)}"
    ]


def stream_rate_problems(where: str, name: str, t: np.ndarray) -> list[str]:
    """The median-step rate of standard stream ``name`` against ``STREAM_RATE_HZ``."""
    if t.size < 2:
        return []
    lo, hi = STREAM_RATE_HZ.get(name, DEFAULT_STREAM_RATE_HZ)
    med = median_rate_hz(t)
    if lo <= med <= hi:
        return []
    return [
        f"{where}: the timestamps give {med:.4g} Hz (median step {1 / med:.4g} s), expected "
        f"seconds and {lo:g} Hz to {hi:g} Hz for a {name!r} stream"
        f"{unit_hint(med, lo, hi, RATE_HINTS)}"
    ]


def time_margin_s(span_s: float) -> float:
    """How far outside a time span another clock's times may lie: max(1 s, 10% of the span)."""
    return max(CLOCK_MARGIN_S, CLOCK_MARGIN_FRACTION * span_s)


def clock_name(t: float) -> str:
    """``" (a Unix time in ms)"`` when ``t`` reads as a wall-clock time in some unit, else ``""``."""
    for unit, scale in TIME_UNITS.items():
        if EPOCH_RANGE_S[0] <= t * scale <= EPOCH_RANGE_S[1]:
            return f" (a Unix time in {unit})"
    return ""


def _span(lo: float, hi: float) -> str:
    return f"{lo:.15g} s{clock_name(lo)} to {hi:.15g} s"


def stream_clock_problems(label: str, spans: dict[str, tuple[float, float]]) -> list[str]:
    """Streams whose time span (first, last) does not overlap the other streams' (within
    ``time_margin_s``): one stream on Unix time and the others from 0, or in another unit."""
    problems = []
    for name, (t0, t1) in spans.items():
        others = [s for n, s in spans.items() if n != name]
        if not others:
            continue
        lo, hi = min(s[0] for s in others), max(s[1] for s in others)
        m = time_margin_s(hi - lo)
        if t0 > hi + m or t1 < lo - m:
            problems.append(
                f"{label}: stream {name!r}: timestamps {_span(t0, t1)} do not overlap the "
                f"other streams' {_span(lo, hi)} (margin {m:g} s): another clock or unit?"
            )
    return problems


def within_problem(
    where: str, what: str, span: tuple[float, float], ref: tuple[float, float], ref_name: str
) -> list[str]:
    """``span`` (first, last) must lie inside ``ref`` within ``time_margin_s``."""
    lo, hi = ref
    m = time_margin_s(hi - lo)
    if lo - m <= span[0] and span[1] <= hi + m:
        return []
    hints = tuple((s, f"{what} in {u}? multiply by {s:g}") for u, s in TIME_UNITS.items() if s < 1)
    hint = "".join(
        f"; {text}" for s, text in hints if lo - m <= span[0] * s and span[1] * s <= hi + m
    )
    return [
        f"{where}: {what} {_span(*span)} lie outside {ref_name} {_span(lo, hi)} "
        f"(margin {m:g} s): another clock or unit?{hint}"
    ]


def segment_problems(label: str, i: int, seg: dict, span: tuple[float, float] | None) -> list[str]:
    """Segment ``i``'s ``t_start`` <= ``t_end``, finite, inside the recording's time ``span``."""
    sl = f"{label}: recording.json segments[{i}]"
    try:
        t0, t1 = float(seg["t_start"]), float(seg["t_end"])
    except (KeyError, TypeError, ValueError):
        return [f"{sl} needs numeric t_start and t_end"]
    if not (math.isfinite(t0) and math.isfinite(t1)):
        return [f"{sl}: t_start {t0!r}, t_end {t1!r}: expected finite seconds"]
    if not t0 <= t1:
        return [f"{sl}: t_start {t0:g} after t_end {t1:g}"]
    if span is None:
        return []
    return within_problem(sl, "t_start to t_end", (t0, t1), span, "the recording's")


# ---------------------------------------------------------------- calibration
def rigid_problems(where: str, T: np.ndarray) -> list[str]:
    """(4, 4) ``T`` must be a rigid transform: orthonormal rotation with det +1, last row
    [0, 0, 0, 1], translation within ``SENSOR_OFFSET_MAX_M`` (metres, not mm)."""
    R, p = T[:3, :3], T[:3, 3]
    problems = []
    ortho = float(np.max(np.abs(R.T @ R - np.eye(3))))
    det = float(np.linalg.det(R))
    if ortho > RIGID_TOL:
        problems.append(
            f"{where}: rotation part not orthonormal (max |R^T R - I| {ortho:.3g} > {RIGID_TOL:g})"
        )
    elif abs(det - 1.0) > RIGID_TOL:
        problems.append(f"{where}: rotation part has det {det:.3g}, expected +1 (a reflection?)")
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0], rtol=0.0, atol=1e-9):
        problems.append(f"{where}: last row {T[3].tolist()}, expected [0, 0, 0, 1]")
    offset = float(np.linalg.norm(p))
    if offset > SENSOR_OFFSET_MAX_M:
        problems.append(
            f"{where}: translation {offset:.4g} from the base, expected m (at most "
            f"{SENSOR_OFFSET_MAX_M:g} m){unit_hint(offset, 0, SENSOR_OFFSET_MAX_M, ((1e-3, 'in mm? multiply by 0.001'),))}"
        )
    return problems


def camera_matrix_problems(where: str, K: np.ndarray, width: Any, height: Any) -> list[str]:
    """(3, 3) ``K`` must project: fx, fy > 0, zeros below the diagonal, last row [0, 0, 1],
    the principal point inside the ``width`` x ``height`` image (``PRINCIPAL_POINT_MARGIN``)."""
    problems = []
    if not (K[0, 0] > 0 and K[1, 1] > 0):
        problems.append(f"{where}: fx {K[0, 0]:g}, fy {K[1, 1]:g}: expected > 0 pixels")
    if not np.allclose([K[1, 0], *K[2]], [0.0, 0.0, 0.0, 1.0], rtol=0.0, atol=1e-9):
        problems.append(
            f"{where}: rows {K[1].tolist()}, {K[2].tolist()}: expected [0, fy, cy], [0, 0, 1] "
            "(transposed?)"
        )
    if isinstance(width, int) and isinstance(height, int):
        for c, n, axis in ((K[0, 2], width, "cx"), (K[1, 2], height, "cy")):
            m = PRINCIPAL_POINT_MARGIN * n
            if not -m <= c <= n + m:
                problems.append(
                    f"{where}: {axis} {c:g} outside the {width}x{height} image (by more than "
                    f"{PRINCIPAL_POINT_MARGIN:g} of its size)"
                )
    return problems


def gravity_problems(where: str, g: Any) -> list[str]:
    """calibration.json ``gravity_m_s2`` within ``GRAVITY_RANGE_M_S2``."""
    lo, hi = GRAVITY_RANGE_M_S2
    if is_number(g) and lo <= g <= hi:
        return []
    return [f"{where}: gravity_m_s2 {g!r}: expected m/s^2, {lo:g} to {hi:g} (Earth: 9.81)"]


# ---------------------------------------------------------------- truth and paths
def truth_meta_problems(where: str, info: dict) -> list[str]:
    """truth/world.json: ``resolution_m`` a finite number > 0, ``origin_xy`` two finite numbers."""
    problems = []
    res = info.get("resolution_m")
    if not is_number(res) or res <= 0:
        problems.append(f"{where}: resolution_m {res!r}: expected a finite number of m > 0")
    xy = info.get("origin_xy")
    if not isinstance(xy, list) or len(xy) != 2 or not all(is_number(v) for v in xy):
        problems.append(f"{where}: origin_xy {xy!r}: expected [x, y], finite metres")
    return problems


def heights_problems(where: str, heights: np.ndarray, resolution_m: float) -> list[str]:
    """(H, W) truth heights, metres: relief at most ``RELIEF_PER_EXTENT_MAX`` x the extent."""
    if heights.size == 0 or not np.all(np.isfinite(heights)):
        return []
    relief = float(np.max(heights) - np.min(heights))
    extent = max(heights.shape) * resolution_m
    if relief <= RELIEF_PER_EXTENT_MAX * extent:
        return []
    return [
        f"{where}: relief {relief:.4g} over a map {extent:.4g} m across, expected m (at most "
        f"{RELIEF_PER_EXTENT_MAX:g}x the extent){unit_hint(relief, 0, RELIEF_PER_EXTENT_MAX * extent, ((1e-3, 'in mm? multiply by 0.001'),))}"
    ]


def outside_problem(where: str, root: Path, rel: Any, base: Path | None = None) -> list[str]:
    """A path that recording.json or frames.csv names, relative to ``base`` (default the
    recording folder ``root``), must be relative and, symlinks resolved, lie inside ``root``."""
    if not isinstance(rel, str) or not rel:
        return [f"{where}: path {rel!r}: expected a relative path inside the recording"]
    if Path(rel).is_absolute() or ".." in Path(rel).parts:
        return [
            f"{where}: path {rel!r} points outside the recording (absolute or with '..'): "
            "expected a path relative to the recording folder"
        ]
    target = ((base or root) / rel).resolve()
    if not target.is_relative_to(root.resolve()):
        return [f"{where}: path {rel!r} resolves to {target}, outside the recording (a symlink?)"]
    return []


# ---------------------------------------------------------------- a whole recording
def time_span(tables: dict[str, np.ndarray], frame_t: np.ndarray) -> tuple[float, float] | None:
    """(first, last) time over the streams' (N, 1 + C) tables and the frame times; None if none."""
    firsts = [float(d[0, 0]) for d in tables.values()] + [float(t) for t in frame_t[:1]]
    lasts = [float(d[-1, 0]) for d in tables.values()] + [float(t) for t in frame_t[-1:]]
    return (min(firsts), max(lasts)) if firsts else None


def stream_problems(
    where: str, name: str, info: dict, data: np.ndarray, gravity_m_s2: Any, robot: Any
) -> list[str]:
    """Rates, units and magnitudes of one stream that passed the format checks.

    Args:
        where: names the stream, e.g. "recording 'r1': stream 'imu'".
        name: the stream's name; the unit checks apply to the standard streams.
        info: its recording.json entry (``columns``, ``rate_hz``).
        data: (N, 1 + C) its table, t first.
        gravity_m_s2: calibration.json ``gravity_m_s2`` (the IMU check is skipped when it is
            not plausible: that is reported on its own).
        robot: recording.json ``robot`` (``wheel_radius_m`` for the wheel speeds).
    """
    t, values, columns = data[:, 0], data[:, 1:], list(info["columns"])
    problems = declared_rate_problems(where, "recording.json rate_hz", info.get("rate_hz"), t)
    if name not in STANDARD_STREAMS:
        return problems
    problems += stream_rate_problems(where, name, t)
    problems += magnitude_problems(where, name, columns, values)
    if name == "imu" and not gravity_problems("", gravity_m_s2):
        problems += accel_problems(where, values[:, :3], float(gravity_m_s2))
    if name == "wheels" and isinstance(robot, dict):
        problems += wheel_speed_problems(where, columns, values, robot.get("wheel_radius_m"))
    if name in ("pose", "odometry"):
        problems += path_speed_problems(where, t, values[:, :3])
    return problems


def recording_problems(
    label: str,
    rec_json: dict,
    cal: dict | None,
    tables: dict[str, np.ndarray],
    frame_t: np.ndarray,
) -> list[str]:
    """The plausibility of a recording: every stream (``stream_problems``), the clocks of the
    streams and the frames, and the rates calibration.json declares.

    Args:
        label: "recording '<name>'".
        rec_json: recording.json.
        cal: calibration.json, or None when unusable.
        tables: (N, 1 + C) tables of the streams that passed the format checks.
        frame_t: (F,) frame times (the rows of frames.csv that could be read).
    """
    cal = cal if isinstance(cal, dict) else {}
    declared = rec_json.get("streams") or {}
    g, robot = cal.get("gravity_m_s2", 9.81), rec_json.get("robot")
    problems = []
    for name, data in tables.items():
        where = f"{label}: stream {name!r}"
        problems += stream_problems(where, name, declared[name], data, g, robot)
    problems += stream_clock_problems(label, {n: (d[0, 0], d[-1, 0]) for n, d in tables.items()})
    span = time_span(tables, np.zeros(0))
    if span is not None and frame_t.size:
        where = f"{label}: frames/frames.csv"
        problems += within_problem(
            where, "frame times", (frame_t[0], frame_t[-1]), span, "the streams'"
        )
    cl = f"{label}: calibration.json"
    if isinstance(cal.get("imu"), dict) and "imu" in tables:
        rate = cal["imu"].get("rate_hz")
        problems += declared_rate_problems(f"{cl} imu", "rate_hz", rate, tables["imu"][:, 0])
    if isinstance(cal.get("camera"), dict) and frame_t.size:
        rate = cal["camera"].get("rate_hz")
        problems += declared_rate_problems(f"{cl} camera", "rate_hz", rate, frame_t, subset=True)
    return problems
