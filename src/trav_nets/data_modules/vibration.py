"""Recordings -> labelled vibration windows: the dataset builder of the proprioception family.

:func:`vibration_windows` reads every recording that has an ``imu`` stream (simulated,
imported from a bag, imported from BorealTC) into ``trav_nets.labels.RecordingSamples``
and cuts them with ``trav_nets.labels.label_windows`` (windows, labels, drop counts: see
``trav_nets.labels.vibration``). Per recording:

1. **One IMU rate.** A recording's IMU rate is its median sample step. When all recordings
   agree (within ``labels.vibration.RATE_TOLERANCE``, 1 %) that is the windows' rate;
   when they do not, ``rate_hz`` (``data.rate_hz``) must be given, else an error lists the
   recordings and their rates. IMU samples are used as recorded when every step is within
   1 % of ``1 / rate_hz``; otherwise the stream is interpolated linearly in time onto a
   uniform grid at ``rate_hz`` from its first sample, after a zero-phase low-pass
   (8th-order Butterworth at 0.9 x the new Nyquist frequency) when the rate goes down
   (``labels.imu_on_grid``).
2. **Channels** (``channels``): ``"imu"`` (ax, ay, az, wx, wy, wz), any other stream by
   name (``"motors"``: all its columns) or one column (``"odometry.vx"``), and
   ``"a_vertical"``: the gravity-removed vertical acceleration
   (``trav_nets.recordings.vertical_acceleration``), rotated into the world with the pose
   stream when there is one, else into the base frame with ``T_base_imu`` (which assumes
   the base level: BorealTC has no pose). Streams other than the IMU (motors at 6.5 Hz,
   wheels, odometry) are resampled onto the grid by time (``np.interp`` on their
   timestamps, never by row index).
3. **Class of each sample.** ``meta.terrain`` when the recording has it (BorealTC
   imports); else the truth class (``truth.class_at``) of the cell under the base position
   (pose stream, interpolated in time).
4. **Motion.** Horizontal speed and yaw rate: from the pose stream
   (``recordings.stats.base_speed``, the derivative of the heading); else from odometry
   (``hypot(vx, vy)``, ``wz``); else the yaw rate from the IMU (``wz`` rotated into the
   base) and the speed from ``motors`` (mean of the two sides), ``wheels`` (mean wheel
   speed times ``robot.wheel_radius_m``) or none (NaN).

Every stream a recording's samples are made from must cover a window in time, without
gaps, or the window is dropped and counted. Bad input (no imu stream, NaN or
non-increasing timestamps in a stream used, a missing channel or label source, a
recording shorter than one window) raises an error naming the recording and field.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml

from trav_nets.configs import conf_dir, find_config
from trav_nets.features import CMU_BAND_HZ, VIBRATION_COST_KINDS, vibration_cost
from trav_nets.labels import (
    DEFAULT_CHANNELS,
    DEFAULT_WINDOW_S,
    VERTICAL_CHANNEL,
    RecordingSamples,
    SpeedFit,
    VibrationWindows,
    fit_class_speed_normalisation,
    label_windows,
)
from trav_nets.labels.vibration import (
    IMU_COLUMNS,
    check_window_options,
    imu_on_grid,
    imu_rate_hz,
    resolve_rate_hz,
    yaw_rate_from_pose,
)
from trav_nets.recordings import Recording, RecordingError, open_recording, vertical_acceleration
from trav_nets.recordings.stats import base_speed


def checked_stream(rec: Recording, name: str, columns: Sequence[str]) -> np.ndarray:
    """(M, len(columns)) float64 values of a stream, after checking its timestamps (finite,
    increasing, at least two) and these columns (finite).

    Raises:
        RecordingError naming the recording, stream, column and row.
    """
    if not rec.has_stream(name):
        raise RecordingError(
            f"{rec.label}: stream {name!r} missing; the recording has streams {rec.streams()}"
        )
    s = rec.stream(name)
    if len(s) < 2:
        raise RecordingError(f"{rec.label}: stream {name!r} has {len(s)} sample(s), needs >= 2")
    bad_t = np.flatnonzero(~np.isfinite(s.t))
    if bad_t.size:
        raise RecordingError(f"{rec.label}: stream {name!r} timestamp not finite at row {bad_t[0]}")
    back = np.flatnonzero(np.diff(s.t) <= 0)
    if back.size:
        raise RecordingError(
            f"{rec.label}: stream {name!r} timestamps not increasing at row {back[0] + 1}"
        )
    values = s[list(columns)]
    for k, col in enumerate(columns):
        bad = np.flatnonzero(~np.isfinite(values[:, k]))
        if bad.size:
            raise RecordingError(
                f"{rec.label}: stream {name!r} column {col!r} is not finite at row {bad[0]} "
                f"(t = {s.t[bad[0]]:.6g} s)"
            )
    return values


def _parse_channel(rec: Recording, spec: str) -> tuple[str, tuple[str, ...]]:
    """(stream, columns) of a channel spec ``"stream"`` or ``"stream.column"``."""
    stream, _, column = spec.partition(".")
    if not rec.has_stream(stream):
        raise RecordingError(
            f"{rec.label}: channel {spec!r} needs stream {stream!r}; the recording has "
            f"streams {rec.streams()}"
        )
    columns = rec.stream(stream).columns
    if column and column not in columns:
        raise RecordingError(
            f"{rec.label}: channel {spec!r}: stream {stream!r} has no column {column!r}; "
            f"columns: {list(columns)}"
        )
    return stream, (column,) if column else tuple(columns)


def _vertical(rec: Recording, times: np.ndarray, acc: np.ndarray) -> np.ndarray:
    """(M,) gravity-removed vertical acceleration at ``times`` (module docstring)."""
    R_base_imu = rec.T_base_imu[:3, :3]
    g = rec.gravity_m_s2
    if rec.has_stream("pose"):
        xyz = checked_stream(rec, "pose", ("x", "y", "z"))
        quat = checked_stream(rec, "pose", ("qw", "qx", "qy", "qz"))
        return vertical_acceleration(times, acc, rec.stream("pose").t, xyz, quat, R_base_imu, g)
    level = np.tile([1.0, 0.0, 0.0, 0.0], (2, 1))
    return vertical_acceleration(times, acc, times[[0, -1]], np.zeros((2, 3)), level, R_base_imu, g)


def _channel_data(
    rec: Recording, channels: Sequence[str], times: np.ndarray, imu_values: np.ndarray
) -> tuple[np.ndarray, list[str], list[str], set[str]]:
    """(C, M) channel values at ``times``, their names and units, and the streams used."""
    rows, names, units, used = [], [], [], set()
    for spec in channels:
        if spec == VERTICAL_CHANNEL:
            rows.append(_vertical(rec, times, imu_values[:, :3]))
            names.append(VERTICAL_CHANNEL)
            units.append("m/s^2")
            used.update({"pose"} & set(rec.streams()))
            continue
        stream, columns = _parse_channel(rec, spec)
        s = rec.stream(stream)
        if stream == "imu":
            values = imu_values[:, [IMU_COLUMNS.index(c) for c in columns]]
        else:
            raw = checked_stream(rec, stream, columns)
            values = np.column_stack([np.interp(times, s.t, v) for v in raw.T])
            used.add(stream)
        rows.extend(values.T)
        names.extend(f"{stream}.{c}" for c in columns)
        units.extend(s.units[s.columns.index(c)] for c in columns)
    return np.asarray(rows), names, units, used


def _sample_classes(
    rec: Recording, times: np.ndarray
) -> tuple[np.ndarray, dict[int, str], set[str]]:
    """(M,) class ids at ``times``, id -> name, and the streams used."""
    terrain = rec.user_meta.get("terrain")
    if terrain is not None and str(terrain):
        return np.zeros(times.shape, dtype=np.int64), {0: str(terrain)}, set()
    truth = rec.truth
    if truth is None:
        raise RecordingError(
            f"{rec.label}: no label source: needs meta.terrain (BorealTC imports) or truth/ "
            "(simulated recordings) with a pose stream"
        )
    if not rec.has_stream("pose"):
        raise RecordingError(f"{rec.label}: truth labels need a 'pose' stream (base position)")
    t_pose = rec.stream("pose").t
    xy = checked_stream(rec, "pose", ("x", "y"))
    x, y = np.interp(times, t_pose, xy[:, 0]), np.interp(times, t_pose, xy[:, 1])
    return truth.class_at(x, y), dict(truth.classes), {"pose"}


def _motion(
    rec: Recording, times: np.ndarray, imu_values: np.ndarray
) -> tuple[np.ndarray, np.ndarray, str, set[str]]:
    """(M,) horizontal speed and yaw rate at ``times``, their source and the streams used."""
    if rec.has_stream("pose"):
        t_pose = rec.stream("pose").t
        xyz = checked_stream(rec, "pose", ("x", "y", "z"))
        quat = checked_stream(rec, "pose", ("qw", "qx", "qy", "qz"))
        speed = base_speed(t_pose, xyz, times)
        return speed, yaw_rate_from_pose(t_pose, quat, times), "pose", {"pose"}
    if rec.has_stream("odometry"):
        t_odo = rec.stream("odometry").t
        v = checked_stream(rec, "odometry", ("vx", "vy", "wz"))
        speed = np.interp(times, t_odo, np.hypot(v[:, 0], v[:, 1]))
        return speed, np.interp(times, t_odo, v[:, 2]), "odometry", {"odometry"}
    yaw_rate = imu_values[:, 3:6] @ rec.T_base_imu[2, :3]  # base z of the angular velocity
    speed, source, used = _speed_from_wheels(rec, times)
    return speed, yaw_rate, source, used


def _speed_from_wheels(rec: Recording, times: np.ndarray) -> tuple[np.ndarray, str, set[str]]:
    if rec.has_stream("motors"):
        v = checked_stream(rec, "motors", ("vel_l", "vel_r"))
        speed = np.abs(np.interp(times, rec.stream("motors").t, v.mean(axis=1)))
        return speed, "imu+motors", {"motors"}
    radius = rec.robot.get("wheel_radius_m")
    if rec.has_stream("wheels") and radius is not None:
        cols = ("vel_fl", "vel_fr", "vel_rl", "vel_rr")
        v = checked_stream(rec, "wheels", cols).mean(axis=1) * float(radius)
        return np.abs(np.interp(times, rec.stream("wheels").t, v)), "imu+wheels", {"wheels"}
    return np.full(times.shape, np.nan), "imu", set()


def recording_samples(
    rec: Recording, rate_hz: float, channels: Sequence[str] = DEFAULT_CHANNELS
) -> RecordingSamples:
    """One recording's channels, sample classes and motion on its grid at ``rate_hz``.

    Args:
        rec: an opened recording with an ``imu`` stream.
        rate_hz: the windows' rate, Hz.
        channels: channel specs (module docstring).

    Raises:
        RecordingError naming the recording and field.
    """
    imu = checked_stream(rec, "imu", IMU_COLUMNS)
    times, imu_values, _ = imu_on_grid(rec.stream("imu").t, imu, rate_hz)
    values, names, units, used = _channel_data(rec, channels, times, imu_values)
    sample_classes, class_names, used_classes = _sample_classes(rec, times)
    speed, yaw_rate, source, used_motion = _motion(rec, times, imu_values)
    streams = sorted({"imu"} | used | used_classes | used_motion)
    return RecordingSamples(
        name=rec.name,
        times=times,
        values=values,
        channels=tuple(names),
        units=tuple(units),
        sample_classes=sample_classes,
        class_names=class_names,
        speed_m_s=speed,
        yaw_rate_rad_s=yaw_rate,
        stream_times={s: rec.stream(s).t for s in streams},
        motion_source=source,
    )


def vibration_windows(
    recordings: Sequence[Recording | str | Path],
    *,
    window_s: float = DEFAULT_WINDOW_S,
    hop_s: float | None = None,
    rate_hz: float | None = None,
    channels: Sequence[str] = DEFAULT_CHANNELS,
    min_class_share: float = 0.75,
    max_yaw_rate: float | None = None,
) -> VibrationWindows:
    """Cut recordings into labelled windows (module docstring; ``trav_nets.labels.vibration``
    for the labels and the drops).

    Args:
        recordings: recordings (opened, or folders, opened and validated here), each with
            an ``imu`` stream.
        window_s: window length, seconds (T = round(window_s rate_hz) samples).
        hop_s: time between window starts, seconds; default ``window_s`` (no overlap).
        rate_hz: sample rate of the windows, Hz; default the recordings' common IMU rate.
        channels: channel specs (``"imu"``, ``"a_vertical"``, a stream, ``"stream.column"``).
        min_class_share: windows whose majority class covers less of them are dropped.
        max_yaw_rate: windows whose mean |yaw rate| exceeds this (rad/s) are dropped;
            None keeps them.

    Returns:
        The kept windows of all recordings, in recording and time order, with the drop
        counts.

    Raises:
        RecordingError naming the recording and field for bad recordings; ValueError for
        bad arguments, for a recording shorter than one window, and for recordings at
        different IMU rates without ``rate_hz``.
    """
    recs = [r if isinstance(r, Recording) else open_recording(r) for r in recordings]
    if not recs:
        raise ValueError("vibration_windows: no recordings given")
    if isinstance(channels, str) or not channels or len(set(channels)) != len(channels):
        raise ValueError(
            "vibration_windows: channels must be a non-empty list of distinct names, got "
            f"{channels!r}"
        )
    check_window_options(
        window_s, window_s if hop_s is None else hop_s, min_class_share, max_yaw_rate
    )
    for rec in recs:  # before the rates, so that a bad IMU stream is named first
        checked_stream(rec, "imu", IMU_COLUMNS)
    rates = [imu_rate_hz(rec.stream("imu").t) for rec in recs]
    rate = resolve_rate_hz([r.name for r in recs], rates, rate_hz)
    samples = [recording_samples(rec, rate, channels) for rec in recs]
    return label_windows(
        samples,
        rate_hz=rate,
        window_s=window_s,
        hop_s=hop_s,
        min_class_share=min_class_share,
        max_yaw_rate=max_yaw_rate,
    )


# ---------------------------------------------------------------------- speed normalisation file

#: keys of one fit in a speed normalisation file, after ``SpeedFit``'s fields
_FIT_FIELDS = (
    "a",
    "b",
    "reference_speed_m_s",
    "min_speed_m_s",
    "n_used",
    "n_excluded",
    "rms_log_residual",
)


@dataclass(frozen=True)
class SpeedNormalisation:
    """The measured speed normalisation of a robot's vibration cost (``conf/vibration/*.yaml``).

    Attributes:
        robot: the robot it was measured with.
        terrain_class: the class the fits were made on.
        cost: the cost kind chosen for the vibration target (one of ``fits``).
        fits: cost kind -> power law ``cost = a speed^b`` (``trav_nets.labels.SpeedFit``).
        speed_range_m_s: cost kind -> (slowest, fastest) mean speed of the fitted windows.
        band_hz: the band of ``"band_power"``, Hz.
        window_s: the windows' length, seconds.
        command: the command that measured it.
        path: the file read.
    """

    robot: str
    terrain_class: str
    cost: str
    fits: Mapping[str, SpeedFit]
    speed_range_m_s: Mapping[str, tuple[float, float]]
    band_hz: tuple[float, float]
    window_s: float
    command: str
    path: Path

    @property
    def fit(self) -> SpeedFit:
        """The fit of the chosen cost kind."""
        return self.fits[self.cost]


def _field(data: Mapping[str, Any], key: str, where: str, kind: type | tuple[type, ...]) -> Any:
    if key not in data:
        raise ValueError(f"{where}: missing key {key!r}")
    value = data[key]
    numeric = kind in (float, int) or kind == (float, int)
    if numeric and (isinstance(value, bool) or not isinstance(value, (int, float))):
        raise ValueError(f"{where}: {key!r} must be a number, got {value!r}")
    if numeric and not np.isfinite(value):
        raise ValueError(f"{where}: {key!r} must be finite, got {value!r}")
    if not numeric and not isinstance(value, kind):
        raise ValueError(
            f"{where}: {key!r} must be a {getattr(kind, '__name__', kind)}, got {value!r}"
        )
    return value


def _pair(data: Mapping[str, Any], key: str, where: str) -> tuple[float, float]:
    value = _field(data, key, where, list)
    if len(value) != 2 or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in value
    ):
        raise ValueError(f"{where}: {key!r} must be two numbers [lo, hi], got {value!r}")
    return float(value[0]), float(value[1])


def speed_normalisation_path(robot: str) -> Path:
    """``vibration/<robot>.yaml``, where a robot's measured normalisation is kept: the first
    in the config search path (a user's own folder first), else where ours would be."""
    return find_config("vibration", robot) or conf_dir() / "vibration" / f"{robot}.yaml"


def load_speed_normalisation(path_or_robot: str | Path) -> SpeedNormalisation:
    """Read a speed normalisation file (``trav-nets calibrate speed``).

    Args:
        path_or_robot: a ``.yaml`` file, or a robot name (``conf/vibration/<robot>.yaml``).

    Raises:
        FileNotFoundError naming the file (and the robots that have one); ValueError naming
        the file and the key that is missing or malformed.
    """
    p = Path(path_or_robot)
    if p.suffix not in (".yaml", ".yml"):
        p = speed_normalisation_path(str(path_or_robot))
    if not p.is_file():
        have = sorted(q.stem for q in p.parent.glob("*.yaml")) if p.parent.is_dir() else []
        raise FileNotFoundError(
            f"speed normalisation file {p} not found (robots with one: {have}); measure it "
            "with trav-nets calibrate speed RECORDINGS --robot NAME (docs/simulation.md)"
        )
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as e:
        raise ValueError(f"speed normalisation file {p}: not valid YAML ({e})") from None
    where = f"speed normalisation file {p}"
    if not isinstance(data, dict):
        raise ValueError(f"{where}: expected a mapping, got {type(data).__name__}")
    fits_raw = _field(data, "fits", where, dict)
    fits, ranges = {}, {}
    for kind, raw in fits_raw.items():
        at = f"{where}: fits.{kind}"
        if kind not in VIBRATION_COST_KINDS:
            raise ValueError(f"{at}: unknown cost kind; expected one of {VIBRATION_COST_KINDS}")
        if not isinstance(raw, dict):
            raise ValueError(f"{at}: expected a mapping, got {raw!r}")
        values = {k: _field(raw, k, at, (float, int)) for k in _FIT_FIELDS}
        fit = SpeedFit(**{k: int(v) if k.startswith("n_") else float(v) for k, v in values.items()})
        if fit.a <= 0 or fit.reference_speed_m_s <= 0:
            raise ValueError(f"{at}: 'a' and 'reference_speed_m_s' must be > 0")
        fits[kind] = fit
        ranges[kind] = _pair(raw, "speed_range_m_s", at)
    cost = _field(data, "cost", where, str)
    if cost not in fits:
        raise ValueError(f"{where}: 'cost' is {cost!r}, which has no entry in fits {list(fits)}")
    return SpeedNormalisation(
        robot=_field(data, "robot", where, str),
        terrain_class=_field(data, "terrain_class", where, str),
        cost=cost,
        fits=fits,
        speed_range_m_s=ranges,
        band_hz=_pair(data, "band_hz", where),
        window_s=float(_field(data, "window_s", where, (float, int))),
        command=str(data.get("command", "")),
        path=p,
    )


def speed_normalisation_yaml(
    *,
    robot: str,
    terrain_class: str,
    cost: str,
    fits: Mapping[str, SpeedFit],
    speed_range_m_s: Mapping[str, tuple[float, float]],
    band_hz: Sequence[float],
    window_s: float,
    command: str,
    header: str = "",
) -> str:
    """The text of a speed normalisation file (:func:`load_speed_normalisation` reads it)."""
    body = {
        "robot": robot,
        "terrain_class": terrain_class,
        "cost": cost,
        "window_s": float(window_s),
        "band_hz": [float(b) for b in band_hz],
        "command": command,
        "fits": {
            kind: {
                **{k: getattr(f, k) for k in _FIT_FIELDS},
                "speed_range_m_s": [float(v) for v in speed_range_m_s[kind]],
            }
            for kind, f in fits.items()
        },
    }
    text = yaml.safe_dump(body, sort_keys=False, default_flow_style=None, width=100)
    lines = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines())
    return lines + text


def fit_speed_normalisation(
    recordings: Sequence[Recording | str | Path],
    *,
    robot: str,
    terrain_class: str | None = None,
    cost: str = "amplitude_distance",
    window_s: float = DEFAULT_WINDOW_S,
    min_speed_m_s: float = 0.05,
    reference_speed_m_s: float | None = None,
    command: str = "",
    path: Path | None = None,
) -> SpeedNormalisation:
    """Fit ``cost = a speed^b`` for every cost kind on one terrain class of a robot's drives.

    The recordings are cut into ``window_s`` windows of ``a_vertical``
    (:func:`vibration_windows`, labelled by ``meta.terrain`` or the simulator's truth), each
    window's cost computed (``trav_nets.features.vibration_cost``: amplitude distance, m/s^2;
    band power 1-30 Hz, (m/s^2)^2) and fitted on the windows' mean speed
    (``trav_nets.labels.fit_class_speed_normalisation``). :func:`speed_normalisation_yaml`
    writes the result as :func:`load_speed_normalisation` reads it.

    Args:
        recordings: the drives (folders or opened), each with an ``imu`` stream and a speed
            source (pose, odometry, motors or wheels), on the class at several speeds.
        robot: the robot's name, stored in the file.
        terrain_class: the class to fit on; None: the recordings' only class.
        cost: the cost kind the vibration target uses (one of ``VIBRATION_COST_KINDS``).
        window_s: window length, seconds.
        min_speed_m_s: slower windows are left out of the fits.
        reference_speed_m_s: the speed costs are normalised to; None: the fitted windows'
            median speed.
        command: the command that made it, stored in the file.
        path: where it will be written (``SpeedNormalisation.path``).

    Raises:
        ValueError naming the argument: an unknown cost kind or class, several classes and
        no ``terrain_class``, too few windows at different speeds; RecordingError naming
        the recording for a bad one.
    """
    if cost not in VIBRATION_COST_KINDS:
        raise ValueError(f"cost {cost!r}: expected one of {list(VIBRATION_COST_KINDS)}")
    w = vibration_windows(recordings, window_s=window_s, channels=(VERTICAL_CHANNEL,))
    present = sorted({w.class_names[k] for k in np.unique(w.labels)})
    if terrain_class is None:
        if len(present) != 1:
            raise ValueError(
                f"terrain class: the recordings' windows are of the classes {present}; name one"
            )
        terrain_class = present[0]
    if terrain_class not in present:
        raise ValueError(
            f"terrain class {terrain_class!r}: no window of it; the windows are of {present}"
        )
    a_v = torch.from_numpy(w.channel(VERTICAL_CHANNEL).astype(np.float64))
    mine = w.labels == w.class_names.index(terrain_class)
    fits, ranges = {}, {}
    for kind in VIBRATION_COST_KINDS:
        values = vibration_cost(a_v, w.rate_hz, kind).numpy()
        fits[kind] = fit_class_speed_normalisation(
            w,
            values,
            terrain_class,
            min_speed_m_s=min_speed_m_s,
            reference_speed_m_s=reference_speed_m_s,
        )
        used = mine & (w.speed_m_s >= min_speed_m_s) & (values > 0)
        ranges[kind] = (float(w.speed_m_s[used].min()), float(w.speed_m_s[used].max()))
    return SpeedNormalisation(
        robot=robot,
        terrain_class=terrain_class,
        cost=cost,
        fits=fits,
        speed_range_m_s=ranges,
        band_hz=tuple(float(b) for b in CMU_BAND_HZ),
        window_s=float(w.window_s),
        command=command,
        path=Path() if path is None else Path(path),
    )
