"""Labelled windows of proprioception, and the speed normalisation of a vibration cost.

Pure functions on arrays (docs/architecture.md: labels do no I/O).
``trav_nets.data_modules.vibration.vibration_windows`` reads recordings into
:class:`RecordingSamples` (every recording with an ``imu`` stream: simulated, imported from
a bag or from BorealTC) and :func:`label_windows` cuts them:

- **Windows.** Each recording's samples are on a uniform grid at ``rate_hz``
  (:func:`imu_on_grid`: the IMU as recorded when it is uniform at that rate, else
  low-passed when the rate goes down and interpolated in time); a window is
  T = round(window_s rate_hz) consecutive samples, windows start every
  round(hop_s rate_hz) samples from the first.
- **Label.** Each sample carries a class id (BorealTC: the recording's ``meta.terrain``;
  simulated recordings: the truth class under the base position); a window gets the
  class that covers most of its samples (:func:`majority_class`).
- **Motion.** Each window records its mean horizontal speed and its mean |yaw rate|.

Nothing is dropped silently: a window is dropped for the first of :data:`DROP_REASONS`
that applies, counted in ``VibrationWindows.dropped`` and logged per recording:
``outside_streams`` (a stream the samples were made from does not cover the window in
time), ``stream_gap`` (such a stream has a step longer than :data:`MAX_GAP_PERIODS` of its
median step inside the window), ``outside_map`` (most samples are off the truth map),
``mixed_class`` (the majority class covers less than ``min_class_share`` of the samples),
``turning`` (mean |yaw rate| above ``max_yaw_rate``, when set). Bad input (a recording
shorter than one window, NaN in a kept window, channels that differ between recordings)
raises an error naming the recording and field.

**Speed normalisation.** A vibration cost grows with speed. On windows of one class the
fit is the power law ``cost = a speed^b``, fitted by least squares in log space
(``log cost = log a + b log speed``, :func:`fit_speed_power_law`);
:func:`speed_normalised_cost` returns ``cost (v_ref / speed)^b``: the cost the window
would have at the reference speed ``v_ref`` under that law (in the cost's units).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.signal

from trav_nets.geometry import quat_to_yaw

log = logging.getLogger(__name__)

DEFAULT_WINDOW_S = 1.7
VERTICAL_CHANNEL = "a_vertical"
DEFAULT_CHANNELS = ("imu", VERTICAL_CHANNEL)
#: relative difference of rates (and of IMU steps from 1 / rate) treated as equal
RATE_TOLERANCE = 0.01
#: a step longer than this many median steps of a stream is a gap
MAX_GAP_PERIODS = 2.5
DROP_REASONS = ("outside_streams", "stream_gap", "outside_map", "mixed_class", "turning")
IMU_COLUMNS = ("ax", "ay", "az", "wx", "wy", "wz")
#: class id of a sample off the truth map
OUTSIDE_MAP = -1


@dataclass(frozen=True)
class RecordingSamples:
    """One recording's samples on its uniform grid: what :func:`label_windows` cuts.

    Attributes:
        name: the recording's name (errors and ``VibrationWindows.recording_names``).
        times: (M,) float64 s, uniform at the windows' rate.
        values: (C, M) float64 channel values at ``times`` (NaN allowed where a stream
            does not cover a time: those windows are dropped as ``outside_streams``).
        channels: C channel names; units: C unit strings.
        sample_classes: (M,) int64 class id of each sample (:data:`OUTSIDE_MAP` off the map).
        class_names: class id -> name.
        speed_m_s: (M,) float64 horizontal speed (NaN where unknown).
        yaw_rate_rad_s: (M,) float64 yaw rate.
        stream_times: stream name -> (K,) increasing timestamps of every stream the
            samples were made from (windows must lie in their span, without gaps).
        motion_source: where speed and yaw rate came from (``"pose"``, ``"odometry"``,
            ``"imu+motors"``, ``"imu+wheels"``, ``"imu"``: no speed).
    """

    name: str
    times: np.ndarray
    values: np.ndarray
    channels: tuple[str, ...]
    units: tuple[str, ...]
    sample_classes: np.ndarray
    class_names: Mapping[int, str]
    speed_m_s: np.ndarray
    yaw_rate_rad_s: np.ndarray
    stream_times: Mapping[str, np.ndarray]
    motion_source: str


@dataclass(frozen=True)
class VibrationWindows:
    """Labelled windows of several recordings.

    Attributes:
        windows: (N, C, T) float32, the channels in SI units at ``rate_hz``.
        channels: C channel names (``"imu.ax"``, ..., ``"a_vertical"``).
        units: C unit strings.
        rate_hz: sample rate of the windows, Hz.
        window_s: T / rate_hz, seconds.
        class_names: K class names, sorted; ``labels`` index them.
        labels: (N,) int64 class ids.
        recording: (N,) int64 index into ``recording_names``.
        recording_names: the recordings, in the order given.
        motion_sources: per recording, where speed and yaw rate came from (``"pose"``,
            ``"odometry"``, ``"imu+motors"``, ``"imu+wheels"``, ``"imu"``: no speed).
        t_start: (N,) float64 s, time of each window's first sample.
        speed_m_s: (N,) float64 mean horizontal speed (NaN where no source has it).
        yaw_rate_rad_s: (N,) float64 mean |yaw rate|.
        dropped: {reason: windows dropped}, every reason of :data:`DROP_REASONS`.
    """

    windows: np.ndarray
    channels: tuple[str, ...]
    units: tuple[str, ...]
    rate_hz: float
    window_s: float
    class_names: tuple[str, ...]
    labels: np.ndarray
    recording: np.ndarray
    recording_names: tuple[str, ...]
    motion_sources: tuple[str, ...]
    t_start: np.ndarray
    speed_m_s: np.ndarray
    yaw_rate_rad_s: np.ndarray
    dropped: dict[str, int] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.labels.shape[0])

    def channel(self, name: str) -> np.ndarray:
        """(N, T) float32 view of one channel."""
        if name not in self.channels:
            raise KeyError(
                f"VibrationWindows: no channel {name!r}; channels: {list(self.channels)}"
            )
        return self.windows[:, self.channels.index(name)]

    @property
    def label_names(self) -> np.ndarray:
        """(N,) class name of each window."""
        return np.asarray(self.class_names, dtype=object)[self.labels]


# ---------------------------------------------------------------------- pure helpers


def imu_rate_hz(t: np.ndarray) -> float:
    """Rate of a stream from its median step, Hz. ``t``: (N >= 2,) increasing seconds."""
    return float(1.0 / np.median(np.diff(t)))


def resolve_rate_hz(
    names: Sequence[str], rates_hz: Sequence[float], rate_hz: float | None
) -> float:
    """The windows' rate: ``rate_hz`` when given, else the recordings' common IMU rate.

    Raises:
        ValueError listing the recordings and their rates when they disagree by more than
        :data:`RATE_TOLERANCE` and no ``rate_hz`` is given.
    """
    if rate_hz is not None:
        rate = float(rate_hz)
        if not np.isfinite(rate) or rate <= 0:
            raise ValueError(
                f"vibration windows: rate_hz must be a positive number, got {rate_hz!r}"
            )
        return rate
    lo, hi = min(rates_hz), max(rates_hz)
    if hi > lo * (1.0 + RATE_TOLERANCE):
        listed = ", ".join(f"{n!r} {r:.6g} Hz" for n, r in zip(names, rates_hz))
        raise ValueError(
            "vibration windows: the recordings' IMU rates differ "
            f"({listed}); set rate_hz (data.rate_hz) to resample them to one rate"
        )
    return float(round(float(np.median(rates_hz)), 6))


def imu_on_grid(
    t: np.ndarray, values: np.ndarray, rate_hz: float
) -> tuple[np.ndarray, np.ndarray, bool]:
    """IMU samples at ``rate_hz``: as recorded when uniform at that rate, else resampled.

    Args:
        t: (M,) increasing timestamps, seconds.
        values: (M, K) samples.
        rate_hz: the target rate, Hz.

    Returns:
        times (M',) seconds, values (M', K) float64 at those times, and whether the stream
        was resampled (uniform grid from ``t[0]``; low-passed first when the rate goes down).
    """
    steps = np.diff(t) * rate_hz
    if np.all(np.abs(steps - 1.0) <= RATE_TOLERANCE):
        return t, np.asarray(values, dtype=np.float64), False
    source_rate = imu_rate_hz(t)
    values = np.asarray(values, dtype=np.float64)
    if source_rate > rate_hz * (1.0 + RATE_TOLERANCE):
        sos = scipy.signal.butter(8, 0.45 * rate_hz, fs=source_rate, output="sos")
        padlen = min(3 * (2 * sos.shape[0] + 1), values.shape[0] - 1)
        values = scipy.signal.sosfiltfilt(sos, values, axis=0, padlen=padlen)
    n = int(np.floor((t[-1] - t[0]) * rate_hz + 1e-9)) + 1
    times = t[0] + np.arange(n) / rate_hz
    out = np.column_stack([np.interp(times, t, v) for v in values.T])
    return times, out, True


def window_starts(n_samples: int, window_samples: int, hop_samples: int) -> np.ndarray:
    """(W,) int64 first sample of each window that fits in ``n_samples``."""
    if n_samples < window_samples:
        return np.zeros(0, dtype=np.int64)
    return np.arange(0, n_samples - window_samples + 1, hop_samples, dtype=np.int64)


def majority_class(sample_classes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The class covering most samples of each window, and its share.

    Args:
        sample_classes: (W, T) int class ids per sample (:data:`OUTSIDE_MAP` counts as one).

    Returns:
        (W,) int64 majority ids (ties: the smallest id) and (W,) float64 shares in (0, 1].
    """
    ids = np.unique(sample_classes)
    counts = np.stack([(sample_classes == i).sum(axis=1) for i in ids], axis=1)
    best = counts.argmax(axis=1)
    share = counts.max(axis=1) / sample_classes.shape[1]
    return ids[best].astype(np.int64), share


def windows_covered(t_stream: np.ndarray, w_first: np.ndarray, w_last: np.ndarray) -> np.ndarray:
    """(W,) bool: the stream's time span covers [w_first, w_last] (seconds)."""
    tol = 1e-9
    return (w_first >= t_stream[0] - tol) & (w_last <= t_stream[-1] + tol)


def windows_without_gap(
    t_stream: np.ndarray, w_first: np.ndarray, w_last: np.ndarray
) -> np.ndarray:
    """(W,) bool: no step of the stream longer than :data:`MAX_GAP_PERIODS` median steps
    overlaps [w_first, w_last]."""
    d = np.diff(t_stream)
    if d.size == 0:
        return np.ones(w_first.shape, dtype=bool)
    gap = np.flatnonzero(d > MAX_GAP_PERIODS * np.median(d))
    if gap.size == 0:
        return np.ones(w_first.shape, dtype=bool)
    gap_start, gap_end = t_stream[gap], t_stream[gap + 1]
    # gaps are sorted and disjoint: count those starting before the window ends minus
    # those that end before it starts
    before_end = np.searchsorted(gap_start, w_last, side="left")
    ended = np.searchsorted(gap_end, w_first, side="right")
    return before_end - ended <= 0


# ---------------------------------------------------------------------- windows


def yaw_rate_from_pose(pose_t: np.ndarray, quat: np.ndarray, times: np.ndarray) -> np.ndarray:
    """(len(times),) yaw rate (rad/s) of a pose stream at ``times``: the time derivative
    (``np.gradient``) of its unwrapped heading, interpolated linearly.

    Args:
        pose_t: (K >= 2,) increasing timestamps, s.
        quat: (K, 4) orientations T_world_base (w, x, y, z).
        times: query times, s (clamped to the stream's span).
    """
    yaw = np.unwrap(quat_to_yaw(np.asarray(quat, dtype=np.float64)))
    return np.interp(times, pose_t, np.gradient(yaw, pose_t))


@dataclass
class _Part:
    """Kept windows of one recording (internal)."""

    windows: np.ndarray
    class_names: np.ndarray
    t_start: np.ndarray
    speed: np.ndarray
    yaw_rate: np.ndarray
    dropped: dict[str, int]


def _check_samples(s: RecordingSamples, window_samples: int, rate_hz: float) -> None:
    m = s.times.shape[0]
    label = f"recording {s.name!r}"
    arrays = {"values": (len(s.channels), m), "sample_classes": (m,), "speed_m_s": (m,)}
    arrays["yaw_rate_rad_s"] = (m,)
    for key, shape in arrays.items():
        if np.shape(getattr(s, key)) != shape:
            raise ValueError(
                f"{label}: {key} has shape {np.shape(getattr(s, key))}, expected {shape} "
                f"({len(s.channels)} channels, {m} samples)"
            )
    if m < window_samples:
        span = float(s.times[-1] - s.times[0]) if m else 0.0
        raise ValueError(
            f"{label}: stream 'imu' spans {span:.4g} s ({m} samples at {rate_hz:g} Hz), "
            f"shorter than one window ({window_samples} samples = "
            f"{window_samples / rate_hz:.4g} s)"
        )


def _drop_reasons(
    s: RecordingSamples,
    w_times: np.ndarray,
    cls: np.ndarray,
    share: np.ndarray,
    yaw: np.ndarray,
    min_class_share: float,
    max_yaw_rate: float | None,
) -> np.ndarray:
    """(W,) index into :data:`DROP_REASONS` of each window's first failed check, -1 = kept."""
    first, last = w_times[:, 0], w_times[:, -1]
    covered = np.ones(first.shape, dtype=bool)
    no_gap = np.ones(first.shape, dtype=bool)
    for t in s.stream_times.values():
        covered &= windows_covered(t, first, last)
        no_gap &= windows_without_gap(t, first, last)
    turning = np.zeros(first.shape, bool) if max_yaw_rate is None else yaw > max_yaw_rate
    checks = [~covered, ~no_gap, cls == OUTSIDE_MAP, share < min_class_share, turning]
    reason = np.full(first.shape, -1, dtype=np.int64)
    for k in reversed(range(len(checks))):  # the first failing check wins
        reason[checks[k]] = k
    return reason


def _check_finite(s: RecordingSamples, windows: np.ndarray, t_start: np.ndarray) -> None:
    bad = np.argwhere(~np.isfinite(windows))
    if bad.size:
        k, c = bad[0][:2]
        raise ValueError(
            f"recording {s.name!r}: channel {s.channels[c]!r} is not finite in the window "
            f"starting at t = {t_start[k]:.6g} s"
        )


def _cut(
    s: RecordingSamples,
    window_samples: int,
    hop_samples: int,
    min_class_share: float,
    max_yaw_rate: float | None,
) -> _Part:
    idx = window_starts(s.times.shape[0], window_samples, hop_samples)[:, None]
    idx = idx + np.arange(window_samples)
    cls, share = majority_class(np.asarray(s.sample_classes)[idx])
    speed = np.asarray(s.speed_m_s, dtype=np.float64)[idx].mean(axis=1)
    yaw = np.abs(np.asarray(s.yaw_rate_rad_s, dtype=np.float64)[idx]).mean(axis=1)
    reason = _drop_reasons(s, s.times[idx], cls, share, yaw, min_class_share, max_yaw_rate)
    keep = reason < 0
    dropped = {r: int((reason == k).sum()) for k, r in enumerate(DROP_REASONS)}
    counts = {r: n for r, n in dropped.items() if n} or "none"
    log.info(
        "recording %r: %d windows (%s), dropped %s", s.name, keep.sum(), s.motion_source, counts
    )
    windows = np.transpose(np.asarray(s.values)[:, idx[keep]], (1, 0, 2))
    t_start = s.times[idx[keep, 0]]
    _check_finite(s, windows, t_start)
    unknown = sorted({int(i) for i in cls[keep]} - {int(i) for i in s.class_names})
    if unknown:
        raise ValueError(
            f"recording {s.name!r}: class ids {unknown} have no name in class_names "
            f"{dict(s.class_names)}"
        )
    names = [s.class_names[int(i)] for i in cls[keep]]
    return _Part(
        windows=np.ascontiguousarray(windows, dtype=np.float32),
        class_names=np.array(names, dtype=object),
        t_start=t_start,
        speed=speed[keep],
        yaw_rate=yaw[keep],
        dropped=dropped,
    )


def check_window_options(
    window_s: float, hop_s: float, min_class_share: float, max_yaw_rate: float | None
) -> None:
    """Raise ValueError naming the first bad windowing argument."""
    if not np.isfinite(window_s) or window_s <= 0:
        raise ValueError(f"vibration windows: window_s must be positive seconds, got {window_s!r}")
    if not np.isfinite(hop_s) or hop_s <= 0:
        raise ValueError(f"vibration windows: hop_s must be positive seconds, got {hop_s!r}")
    if not 0.0 <= min_class_share <= 1.0:
        raise ValueError(
            f"vibration windows: min_class_share must be in [0, 1], got {min_class_share!r}"
        )
    if max_yaw_rate is not None and not max_yaw_rate >= 0:
        raise ValueError(
            f"vibration windows: max_yaw_rate must be >= 0 rad/s or None, got {max_yaw_rate!r}"
        )


def _check_same_channels(samples: Sequence[RecordingSamples]) -> None:
    first = samples[0]
    for s in samples[1:]:
        if s.channels != first.channels or s.units != first.units:
            raise ValueError(
                f"recording {s.name!r}: channels {list(zip(s.channels, s.units))} differ from "
                f"recording {first.name!r}'s {list(zip(first.channels, first.units))}"
            )


def label_windows(
    samples: Sequence[RecordingSamples],
    *,
    rate_hz: float,
    window_s: float = DEFAULT_WINDOW_S,
    hop_s: float | None = None,
    min_class_share: float = 0.75,
    max_yaw_rate: float | None = None,
) -> VibrationWindows:
    """Cut recordings' samples into labelled windows (module docstring: labels and drops).

    Args:
        samples: one :class:`RecordingSamples` per recording, all at ``rate_hz`` with the
            same channels.
        rate_hz: their sample rate, Hz.
        window_s: window length, seconds (T = round(window_s rate_hz) samples).
        hop_s: time between window starts, seconds; default ``window_s`` (no overlap).
        min_class_share: windows whose majority class covers less of them are dropped.
        max_yaw_rate: windows whose mean |yaw rate| exceeds this (rad/s) are dropped;
            None keeps them.

    Returns:
        The kept windows of all recordings, in recording and time order, with the drop
        counts.

    Raises:
        ValueError naming the recording and field (too short, NaN in a kept window,
        channels that differ) or the argument.
    """
    samples = list(samples)
    if not samples:
        raise ValueError("vibration windows: no recordings given")
    hop_s = window_s if hop_s is None else hop_s
    check_window_options(window_s, hop_s, min_class_share, max_yaw_rate)
    rate = float(rate_hz)
    window_samples = max(2, int(round(window_s * rate)))
    hop_samples = max(1, int(round(hop_s * rate)))
    _check_same_channels(samples)
    for s in samples:
        _check_samples(s, window_samples, rate)
    parts = [_cut(s, window_samples, hop_samples, min_class_share, max_yaw_rate) for s in samples]
    names = np.concatenate([p.class_names for p in parts])
    class_names = tuple(sorted({str(n) for n in names}))
    ids = {n: i for i, n in enumerate(class_names)}
    dropped = {r: sum(p.dropped[r] for p in parts) for r in DROP_REASONS}
    log.info("vibration windows: %d kept, dropped %s", names.size, dropped)
    return VibrationWindows(
        windows=np.concatenate([p.windows for p in parts]),
        channels=tuple(samples[0].channels),
        units=tuple(samples[0].units),
        rate_hz=rate,
        window_s=window_samples / rate,
        class_names=class_names,
        labels=np.array([ids[str(n)] for n in names], dtype=np.int64),
        recording=np.concatenate(
            [np.full(p.t_start.shape, i, dtype=np.int64) for i, p in enumerate(parts)]
        ),
        recording_names=tuple(s.name for s in samples),
        motion_sources=tuple(s.motion_source for s in samples),
        t_start=np.concatenate([p.t_start for p in parts]),
        speed_m_s=np.concatenate([p.speed for p in parts]),
        yaw_rate_rad_s=np.concatenate([p.yaw_rate for p in parts]),
        dropped=dropped,
    )


# ---------------------------------------------------------------------- speed normalisation


@dataclass(frozen=True)
class SpeedFit:
    """The power law ``cost = a speed^b`` of one terrain class.

    Attributes:
        a: cost at 1 m/s, the cost's units.
        b: exponent (dimensionless).
        reference_speed_m_s: the speed :func:`speed_normalised_cost` refers costs to.
        min_speed_m_s: slower windows were left out of the fit and are not normalised.
        n_used: windows fitted.
        n_excluded: windows left out (too slow, non-positive or non-finite cost).
        rms_log_residual: RMS residual of ``log cost`` (natural log).
    """

    a: float
    b: float
    reference_speed_m_s: float
    min_speed_m_s: float
    n_used: int
    n_excluded: int
    rms_log_residual: float

    def predict(self, speed_m_s: np.ndarray) -> np.ndarray:
        """``a speed^b``, the class's expected cost at each speed."""
        return self.a * np.asarray(speed_m_s, dtype=np.float64) ** self.b


def fit_speed_power_law(
    cost: np.ndarray,
    speed_m_s: np.ndarray,
    *,
    min_speed_m_s: float = 0.05,
    reference_speed_m_s: float | None = None,
) -> SpeedFit:
    """Fit ``cost = a speed^b`` by least squares on ``log cost = log a + b log speed``.

    Args:
        cost: (N,) costs of windows of one terrain class (positive).
        speed_m_s: (N,) their mean speeds.
        min_speed_m_s: windows slower than this are left out (counted in ``n_excluded``).
        reference_speed_m_s: speed costs are normalised to; default the median speed of
            the fitted windows.

    Returns:
        The fit.

    Raises:
        ValueError when fewer than two windows remain or their speeds are all equal.
    """
    cost = np.asarray(cost, dtype=np.float64).reshape(-1)
    speed = np.asarray(speed_m_s, dtype=np.float64).reshape(-1)
    if cost.shape != speed.shape:
        raise ValueError(
            f"fit_speed_power_law: cost {cost.shape} and speed_m_s {speed.shape} differ in length"
        )
    use = np.isfinite(cost) & np.isfinite(speed) & (cost > 0) & (speed >= min_speed_m_s)
    lv, lc = np.log(speed[use]), np.log(cost[use])
    if lv.size < 2 or np.ptp(lv) == 0:
        raise ValueError(
            f"fit_speed_power_law: needs >= 2 windows at different speeds >= {min_speed_m_s} "
            f"m/s with a positive cost; {lv.size} of {cost.size} qualify"
        )
    design = np.column_stack([np.ones_like(lv), lv])
    (log_a, b), *_ = np.linalg.lstsq(design, lc, rcond=None)
    residual = lc - design @ np.array([log_a, b])
    n_excluded = int(cost.size - lv.size)
    if n_excluded:
        log.info("fit_speed_power_law: %d of %d windows left out", n_excluded, cost.size)
    ref = float(np.median(speed[use])) if reference_speed_m_s is None else reference_speed_m_s
    if not np.isfinite(ref) or ref <= 0:
        raise ValueError(f"fit_speed_power_law: reference_speed_m_s must be > 0, got {ref!r}")
    return SpeedFit(
        a=float(np.exp(log_a)),
        b=float(b),
        reference_speed_m_s=float(ref),
        min_speed_m_s=float(min_speed_m_s),
        n_used=int(lv.size),
        n_excluded=n_excluded,
        rms_log_residual=float(np.sqrt(np.mean(residual**2))),
    )


def speed_normalised_cost(cost: np.ndarray, speed_m_s: np.ndarray, fit: SpeedFit) -> np.ndarray:
    """The cost each window would have at ``fit.reference_speed_m_s``: ``cost (v_ref /
    speed)^b``.

    Args:
        cost: (N,) costs.
        speed_m_s: (N,) mean speeds of the windows.
        fit: the power law (:func:`fit_speed_power_law`).

    Returns:
        (N,) float64, the cost's units; NaN where the speed is below ``fit.min_speed_m_s``
        or not finite (the fit says nothing there).
    """
    cost = np.asarray(cost, dtype=np.float64)
    speed = np.asarray(speed_m_s, dtype=np.float64)
    if cost.shape != speed.shape:
        raise ValueError(
            f"speed_normalised_cost: cost {cost.shape} and speed_m_s {speed.shape} differ in shape"
        )
    ok = np.isfinite(speed) & (speed >= fit.min_speed_m_s)
    safe = np.where(ok, speed, 1.0)
    return np.where(ok, cost * (fit.reference_speed_m_s / safe) ** fit.b, np.nan)


def fit_class_speed_normalisation(
    windows: VibrationWindows,
    cost: np.ndarray,
    class_name: str,
    *,
    min_speed_m_s: float = 0.05,
    reference_speed_m_s: float | None = None,
) -> SpeedFit:
    """Fit the speed power law on the windows of one terrain class.

    Args:
        windows: the windows (their ``speed_m_s`` and labels are used).
        cost: (N,) a cost per window (``trav_nets.features.vibration_cost``).
        class_name: the class to fit on (one of ``windows.class_names``).
        min_speed_m_s, reference_speed_m_s: as :func:`fit_speed_power_law`.
    """
    cost = np.asarray(cost, dtype=np.float64)
    if cost.shape != (len(windows),):
        raise ValueError(
            f"fit_class_speed_normalisation: cost has shape {cost.shape}, expected "
            f"({len(windows)},), one per window"
        )
    if class_name not in windows.class_names:
        raise ValueError(
            f"fit_class_speed_normalisation: class_name {class_name!r} not among the windows' "
            f"classes {list(windows.class_names)}"
        )
    mine = windows.labels == windows.class_names.index(class_name)
    return fit_speed_power_law(
        cost[mine],
        windows.speed_m_s[mine],
        min_speed_m_s=min_speed_m_s,
        reference_speed_m_s=reference_speed_m_s,
    )
