"""Import BorealTC-style CSV folders (Husky A200 proprioception) as recordings.

Layout: ``SRC/<TERRAIN>/imu_NN.csv`` (columns ``time, wx, wy, wz, ax, ay, az``, 100 Hz, rad/s
and m/s^2) and ``SRC/<TERRAIN>/pro_NN.csv`` (``time, curL, curR, velL, velR``, about 6.5 Hz,
A and m/s). Each run NN becomes one recording ``borealtc-<terrain>-NN`` with streams ``imu``
and ``motors`` and ``meta.terrain = "<TERRAIN>"`` (the folder name exactly as it is: any name
works; the recording name lower-cases it and turns other characters than letters and digits
into ``-``).

Columns are found **by name** in each file's header row, in any order (other public IMU sets
in this layout order them differently); names match case-insensitively, surrounding spaces
ignored. Extra columns are ignored and reported in the notes; a missing one is an error naming
the file, the missing names and the header found.

Nothing is dropped silently: a run with only a ``pro_NN.csv`` is skipped, and every other
file or folder that is not part of a run (a README in the terrain folder, a LICENSE beside the
terrain folders) is ignored, each listed with its reason (``BorealImportResult.skipped`` and
``.ignored``; the CLI prints them).

**All files are read and checked before anything is written**: a missing, unreadable or corrupt
file (not UTF-8 text, a row with a missing value, text where a number belongs, no header), a
file whose timestamps have no plausible unit, or (without ``repair``) NaN/inf or
non-increasing samples raise a RecordingError naming the file, and no recording is written.
Each recording is then written atomically (``RecordingWriter``: a temporary folder renamed into
place once it validates).

The unit of each file's ``time`` column (s, ms, us or ns: robots export all four) is detected
from the median time step and the magnitude of the first timestamp (``detect_time_unit``), or
given (``time_unit``), converted to seconds, and recorded in ``meta.time_units``; a file for
which no unit (or not the given one) gives a plausible sample rate is refused with an error
naming the file and the column. The IMU's units are given, not guessed (``accel_unit`` m/s^2
or g, ``gyro_unit`` rad/s or deg/s) and converted; before anything is written the converted
values are checked (``plausible``: median |a| near g, angular rates and speeds of a ground
robot), and a file in another unit is refused naming the file, the columns and the option.
"""

from __future__ import annotations

import logging
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from trav_nets.recordings.bag.messages import load_robot_config
from trav_nets.recordings.format import (
    STANDARD_STREAMS,
    RecordingError,
    check_fraction,
    read_stream_csv,
)
from trav_nets.recordings.plausible import (
    EPOCH_RANGE_S,
    TIME_UNITS,
    accel_problems,
    magnitude_problems,
)
from trav_nets.recordings.targets import check_output_folder, check_recording_target
from trav_nets.recordings.validate import bad_rows
from trav_nets.recordings.writer import RecordingWriter

logger = logging.getLogger(__name__)

IMU_COLUMNS = ["time", "wx", "wy", "wz", "ax", "ay", "az"]
PRO_COLUMNS = ["time", "curL", "curR", "velL", "velR"]
# Husky A200 description, used when conf/robot/husky.yaml cannot be found.
HUSKY_FALLBACK = {
    "name": "husky",
    "wheel_radius_m": 0.1651,
    "track_m": 0.555,
    "wheelbase_m": 0.512,
    "mass_kg": 50.0,
    "footprint_m": [0.990, 0.670],
}
_RUN = re.compile(r"^(imu|pro)_(\d+)\.csv$", re.IGNORECASE)
# Sample rates a robot's IMU or motor controller plausibly has.
PLAUSIBLE_RATE_HZ = (1.0, 10_000.0)
# Nominal rates of the BorealTC files: the tie-break when two units give plausible rates.
NOMINAL_RATE_HZ = {"imu": 100.0, "pro": 6.5}
# A first timestamp that, converted, is a Unix time between 2000 and 2100
# (``plausible.EPOCH_RANGE_S``) is a wall-clock time, which tells the unit apart (the ranges of
# s, ms, us, ns do not overlap).
GRAVITY_M_S2 = 9.81  # calibration.json gravity_m_s2 of the recordings
STANDARD_GRAVITY_M_S2 = 9.80665  # one g of an accelerometer that reads in g
# The units the IMU file may be in (``accel_unit``, ``gyro_unit``), and the factor to SI.
ACCEL_UNITS: dict[str, float] = {"m/s^2": 1.0, "g": STANDARD_GRAVITY_M_S2}
GYRO_UNITS: dict[str, float] = {"rad/s": 1.0, "deg/s": math.pi / 180}


@dataclass
class BorealImportResult:
    """Recordings written, runs skipped and other files ignored (each with why), and notes."""

    paths: list[Path] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    ignored: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


@dataclass
class _Run:
    """One run's tables, read and checked, ready to write (internal).

    ``imu``: (N, 7) t, ax, ay, az, wx, wy, wz in s, m/s^2, rad/s; ``pro``: (M, 5) t, cur_l,
    cur_r, vel_l, vel_r; ``units``: file name -> unit of its time column; ``imu_rate_hz``: the
    median-step rate of the imu file.
    """

    terrain: str
    run_id: str
    files: dict[str, Path]
    imu: np.ndarray
    pro: np.ndarray | None
    units: dict[str, str]
    imu_rate_hz: float
    notes: list[str]


def detect_time_unit(t: np.ndarray, nominal_rate_hz: float, label: str) -> tuple[str, float]:
    """The unit of timestamps ``t`` and the sample rate it gives.

    A unit is plausible when the median time step, in that unit, is a rate within
    ``PLAUSIBLE_RATE_HZ``. Among plausible units, one under which the first timestamp is a
    Unix time between 2000 and 2100 is preferred (absolute clocks); otherwise the one whose rate
    is nearest (in ratio) to ``nominal_rate_hz``.

    Args:
        t: (N,) timestamps in an unknown unit (NaN/inf are ignored here).
        nominal_rate_hz: the rate the file is expected to have (the tie-break).
        label: names the file and column in errors.

    Returns:
        (unit, rate_hz): a key of ``TIME_UNITS`` and the median-step rate in it.

    Raises:
        RecordingError naming ``label`` when fewer than two timestamps are finite, the median
        step is not positive, or no unit gives a plausible rate.
    """
    finite = t[np.isfinite(t)]
    step = _median_step(finite, label, "detect the time unit")
    rates = {unit: 1.0 / (step * scale) for unit, scale in TIME_UNITS.items()}
    lo, hi = PLAUSIBLE_RATE_HZ
    plausible = [unit for unit, rate in rates.items() if lo <= rate <= hi]
    if not plausible:
        tried = ", ".join(f"{rate:.3g} Hz in {unit}" for unit, rate in rates.items())
        raise RecordingError(
            f"{label}: median time step {step:g} gives no plausible sample rate ({tried}; "
            f"expected {lo:g} Hz to {hi:g} Hz): not timestamps in s, ms, us or ns"
        )
    epoch = [
        u for u in plausible if EPOCH_RANGE_S[0] <= finite[0] * TIME_UNITS[u] <= EPOCH_RANGE_S[1]
    ]
    unit = min(epoch or plausible, key=lambda u: abs(math.log(rates[u] / nominal_rate_hz)))
    return unit, rates[unit]


def _median_step(finite: np.ndarray, label: str, purpose: str) -> float:
    """The median step of (N,) finite timestamps; RecordingError naming ``label`` when there
    are fewer than two (``purpose``: what they are needed for) or the step is not positive."""
    if finite.size < 2:
        raise RecordingError(f"{label}: {finite.size} finite timestamp(s), need 2 to {purpose}")
    step = float(np.median(np.diff(finite)))
    if not step > 0:
        raise RecordingError(
            f"{label}: median time step {step!r} is not positive (timestamps not increasing)"
        )
    return step


def given_time_unit_rate(t: np.ndarray, unit: str, label: str) -> float:
    """The median-step rate of timestamps ``t`` (N,) in the given ``unit``.

    Raises:
        RecordingError naming ``label`` and ``time_unit`` when the rate is not within
        ``PLAUSIBLE_RATE_HZ`` (the unit is not the file's), or as ``detect_time_unit``.
    """
    step = _median_step(t[np.isfinite(t)], label, "measure the sample rate")
    rate = 1.0 / (step * TIME_UNITS[unit])
    lo, hi = PLAUSIBLE_RATE_HZ
    if not lo <= rate <= hi:
        raise RecordingError(
            f"{label}: in {unit} (time_unit={unit!r}, --time-unit {unit}) the median step "
            f"{step:g} is {rate:.3g} Hz, expected {lo:g} Hz to {hi:g} Hz: not the file's unit? "
            "(time_unit='auto' detects it)"
        )
    return rate


@dataclass(frozen=True)
class CsvUnits:
    """The units of a BorealTC-style set's CSV files (``import_borealtc``'s options).

    Attributes:
        time: a key of ``TIME_UNITS``, or "auto" (``detect_time_unit``, per file).
        accel: a key of ``ACCEL_UNITS`` (ax, ay, az).
        gyro: a key of ``GYRO_UNITS`` (wx, wy, wz).
    """

    time: str = "auto"
    accel: str = "m/s^2"
    gyro: str = "rad/s"

    def check(self) -> CsvUnits:
        """``self``, or RecordingError naming the option with an unknown unit."""
        for name, value, known in (
            ("time_unit", self.time, ["auto", *TIME_UNITS]),
            ("accel_unit", self.accel, list(ACCEL_UNITS)),
            ("gyro_unit", self.gyro, list(GYRO_UNITS)),
        ):
            if value not in known:
                raise RecordingError(f"{name}={value!r}: expected one of {known}")
        return self

    def hint(self) -> str:
        """What to say when the values of a file are not in these units."""
        return (
            f"\nThe IMU file's units are given, not guessed: accel_unit={self.accel!r} "
            f"(--accel-unit, one of {list(ACCEL_UNITS)}), gyro_unit={self.gyro!r} "
            f"(--gyro-unit, one of {list(GYRO_UNITS)})."
        )


def column_indices(
    header: list[str], expected: list[str], label: str
) -> tuple[list[int], list[str]]:
    """Where each expected column is in ``header``, matched by name.

    Names match case-insensitively, surrounding spaces ignored, in any order.

    Args:
        header: the file's header names.
        expected: the columns needed, in the order wanted.
        label: names the file in errors.

    Returns:
        (indices into ``header`` in the order of ``expected``, the header names not used).

    Raises:
        RecordingError naming ``label``, the missing (or repeated) names and the header.
    """
    keys = [h.strip().lower() for h in header]
    repeated = sorted({h for h in keys if keys.count(h) > 1 and h in {e.lower() for e in expected}})
    if repeated:
        raise RecordingError(f"{label}: header {header} names column(s) {repeated} more than once")
    missing = [e for e in expected if e.lower() not in keys]
    if missing:
        raise RecordingError(
            f"{label}: header {header} lacks column(s) {missing}; expected "
            f"{expected} (by name, in any order)"
        )
    idx = [keys.index(e.lower()) for e in expected]
    extra = [h for i, h in enumerate(header) if i not in idx]
    return idx, extra


def _read(
    path: Path, expected: list[str], kind: str, time_unit: str
) -> tuple[np.ndarray, str, float, list[str]]:
    """The file's ``expected`` columns (in that order) with ``time`` in seconds, the unit
    ``time`` was in (``time_unit``, or detected for "auto"), the median-step rate, and the
    names of the columns not used."""
    label = f"BorealTC import: file {path}"
    try:
        header, data = read_stream_csv(path, "BorealTC import")
    except OSError as e:
        raise RecordingError(f"{label}: cannot be read ({e.strerror or e})") from e
    idx, extra = column_indices(header, expected, label)
    data = data[:, idx]
    tl = f"{label}: column 'time'"
    if time_unit == "auto":
        unit, rate_hz = detect_time_unit(data[:, 0], NOMINAL_RATE_HZ[kind], tl)
    else:
        unit, rate_hz = time_unit, given_time_unit_rate(data[:, 0], time_unit, tl)
    logger.info("%s: column 'time' in %s (%.4g Hz), converted to seconds", path, unit, rate_hz)
    if unit != "s":
        data[:, 0] *= TIME_UNITS[unit]
    return data, unit, rate_hz, extra


def _check_units(path: Path, stream: str, values: np.ndarray, hint: str) -> None:
    """The finite rows of a stream's ``values`` (N, C), standard columns, in SI units: an IMU
    reads about g, angular rates and speeds are those of a ground robot (``plausible``)."""
    values = values[np.all(np.isfinite(values), axis=1)]
    if values.shape[0] == 0:
        return
    where = f"BorealTC import: file {path}: stream {stream!r}"
    columns = list(STANDARD_STREAMS[stream].columns)
    problems = magnitude_problems(where, stream, columns, values)
    if stream == "imu":
        problems += accel_problems(where, values[:, :3], GRAVITY_M_S2)
    if problems:
        raise RecordingError("\n".join(problems) + (hint if stream == "imu" else ""))


def _check_samples(run: str, path: Path, stream: str, data: np.ndarray) -> None:
    """Without repair: NaN/inf or non-increasing samples are an error naming the file."""
    nonfinite, nonincreasing = bad_rows(data[:, 0], data[:, 1:])
    hint = "\nImport again with repair (--repair) to remove bad samples, with a count."
    if nonfinite.any():
        rows = np.flatnonzero(nonfinite)
        raise RecordingError(
            f"BorealTC run {run}: file {path}: stream {stream!r}: {rows.size} sample(s) with "
            f"NaN/inf values, first at data row {rows[0] + 1}{hint}"
        )
    if nonincreasing.any():
        rows = np.flatnonzero(nonincreasing)
        raise RecordingError(
            f"BorealTC run {run}: file {path}: stream {stream!r}: timestamps not increasing at "
            f"{rows.size} sample(s), first at data row {rows[0] + 1}{hint}"
        )


def find_runs(
    src_dir: str | Path, ignored: list[str] | None = None
) -> dict[str, dict[str, dict[str, Path]]]:
    """{terrain: {run id: {"imu": path, "pro": path}}} for the terrain folders under ``src_dir``
    (or ``src_dir`` itself when it holds the CSV files).

    Args:
        src_dir: the data set folder, or one terrain folder.
        ignored: when given, receives one line per file or folder that is not part of a run,
            with the reason.
    """
    src = Path(src_dir)
    if not src.is_dir():
        raise RecordingError(f"BorealTC source {src}: not a folder")
    ignored = [] if ignored is None else ignored
    entries = sorted(src.iterdir())
    if any(_RUN.match(p.name) and p.is_file() for p in entries):
        folders = [src]
    else:
        folders = [p for p in entries if p.is_dir()]
        ignored.extend(
            f"{p.name}: not a terrain folder, ignored" for p in entries if not p.is_dir()
        )
    runs: dict[str, dict[str, dict[str, Path]]] = {}
    for folder in folders:
        where = f"{folder.name}/"
        found = False
        for f in sorted(folder.iterdir()):
            m = _RUN.match(f.name)
            if m and f.is_file():
                runs.setdefault(folder.name, {}).setdefault(m.group(2), {})[m.group(1).lower()] = f
                found = True
            elif f.is_dir():
                ignored.append(f"{where}{f.name}/: a folder inside a terrain folder, ignored")
            else:
                ignored.append(f"{where}{f.name}: not an imu_NN.csv or pro_NN.csv file, ignored")
        if not found:
            ignored.append(f"{folder.name}/: no imu_NN.csv / pro_NN.csv files, ignored")
    if not runs:
        raise RecordingError(
            f"BorealTC source {src}: no imu_NN.csv / pro_NN.csv files in it or its sub-folders"
        )
    return runs


def import_borealtc(
    src_dir: str | Path,
    out_dir: str | Path,
    robot: dict[str, Any] | None = None,
    *,
    overwrite: bool = False,
    repair: bool = False,
    max_removed_fraction: float = 0.01,
    time_unit: str = "auto",
    accel_unit: str = "m/s^2",
    gyro_unit: str = "rad/s",
) -> BorealImportResult:
    """Write one recording per BorealTC run (every file read and checked first).

    Args:
        src_dir: the dataset folder (terrain sub-folders) or one terrain folder.
        out_dir: folder for the recordings.
        robot: robot description (default: conf/robot/husky.yaml, else a built-in Husky description).
        overwrite: replace existing recordings (only recording folders written by trav_nets:
            any other folder in the way is refused before anything is written).
        repair: remove NaN/inf and non-increasing samples (counted in the notes) instead of failing.
        max_removed_fraction: limit for ``repair``.
        time_unit: the unit of every file's ``time`` column (s, ms, us, ns), or "auto" to
            detect it per file (``detect_time_unit``).
        accel_unit: the unit of ax, ay, az: "m/s^2" or "g" (converted with 9.80665).
        gyro_unit: the unit of wx, wy, wz: "rad/s" or "deg/s".

    Raises:
        RecordingError naming the file: missing or unreadable, not a table of numbers, a
        column missing from its header, timestamps without a plausible unit (or not in
        ``time_unit``), values not in the given units (``plausible``), or (without repair)
        bad samples; or naming an option with an unknown unit. Nothing is written then.
    """
    check_fraction(max_removed_fraction, "max_removed_fraction")
    units = CsvUnits(time_unit, accel_unit, gyro_unit).check()
    result = BorealImportResult()
    if robot is None:
        try:
            robot = load_robot_config("husky")
        except RecordingError:
            robot = dict(HUSKY_FALLBACK)
            result.notes.append(
                "conf/robot/husky.yaml not found: built-in Husky A200 description used"
            )
    runs = find_runs(src_dir, result.ignored)
    out_dir = check_output_folder(out_dir, "import borealtc: OUT_DIR")
    names = _recording_names(runs)
    # every target is checked, and every file read, before anything is written
    for (terrain, run_id), name in names.items():
        check_recording_target(out_dir / name, f"BorealTC run {terrain}/{run_id}", overwrite)
    parsed: list[_Run] = []
    for terrain, by_id in runs.items():
        for run_id, files in sorted(by_id.items()):
            if "imu" not in files:
                result.skipped.append(f"{_where(files['pro'])}: no imu_{run_id}.csv, run skipped")
                continue
            parsed.append(_parse_run(terrain, run_id, files, repair, units))
    for run in parsed:
        result.notes.extend(run.notes)
        _write_run(
            run,
            names[run.terrain, run.run_id],
            out_dir,
            robot,
            result,
            overwrite=overwrite,
            repair=repair,
            max_removed_fraction=max_removed_fraction,
        )
    return result


def _where(path: Path) -> str:
    """``<TERRAIN>/<file>``: how notes and reports name a file."""
    return f"{path.parent.name}/{path.name}"


def recording_name(terrain: str, run_id: str) -> str:
    """``borealtc-<terrain>-<run id>``: the terrain lower-cased, other characters than letters
    and digits turned into ``-``."""
    slug = re.sub(r"[^a-z0-9]+", "-", terrain.lower()).strip("-") or "terrain"
    return f"borealtc-{slug}-{run_id}"


def _recording_names(runs: dict[str, dict[str, dict[str, Path]]]) -> dict[tuple[str, str], str]:
    """(terrain, run id) -> recording name of the runs that become recordings (those with an
    imu file); two runs that would get one name are an error naming both folders."""
    names: dict[tuple[str, str], str] = {}
    by_name: dict[str, tuple[str, str]] = {}
    for terrain, by_id in runs.items():
        for run_id, files in sorted(by_id.items()):
            if "imu" not in files:
                continue
            name = recording_name(terrain, run_id)
            if name in by_name:
                other = by_name[name]
                raise RecordingError(
                    f"BorealTC import: runs {other[0]}/{other[1]} and {terrain}/{run_id} would "
                    f"both become recording {name!r} (terrain folder names that differ only in "
                    "case or punctuation); rename one folder"
                )
            by_name[name] = (terrain, run_id)
            names[terrain, run_id] = name
    return names


def _parse_run(
    terrain: str, run_id: str, files: dict[str, Path], repair: bool, csv_units: CsvUnits
) -> _Run:
    """Read and check one run's files (nothing written); the imu table becomes t, ax, ay, az,
    wx, wy, wz in SI units."""
    label = f"{terrain}/{run_id}"
    notes: list[str] = []
    tables: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    rates: dict[str, float] = {}
    for kind, expected in (("imu", IMU_COLUMNS), ("pro", PRO_COLUMNS)):
        if kind not in files:
            continue
        path = files[kind]
        tables[kind], units[path.name], rates[kind], extra = _read(
            path, expected, kind, csv_units.time
        )
        where = _where(path)
        if extra:
            notes.append(f"{where}: column(s) {extra} not used")
        if units[path.name] != "s":
            notes.append(f"{where}: column 'time' is in {units[path.name]}, converted to seconds")
        stream = "imu" if kind == "imu" else "motors"
        if kind == "imu":  # time,wx,wy,wz,ax,ay,az -> t,ax,ay,az,wx,wy,wz, SI units
            imu = tables["imu"][:, [0, 4, 5, 6, 1, 2, 3]]
            imu[:, 1:4] *= ACCEL_UNITS[csv_units.accel]
            imu[:, 4:7] *= GYRO_UNITS[csv_units.gyro]
            tables["imu"] = imu
        _check_units(path, stream, tables[kind][:, 1:], csv_units.hint())
        if not repair:
            _check_samples(label, path, stream, tables[kind])
    if "pro" not in files:
        notes.append(f"{_where(files['imu'])}: no pro_{run_id}.csv, recording has no motors stream")
    imu, pro = tables["imu"], tables.get("pro")
    return _Run(terrain, run_id, files, imu, pro, units, rates["imu"], notes)


def _write_run(
    run: _Run,
    name: str,
    out_dir: Path,
    robot: dict[str, Any],
    result: BorealImportResult,
    *,
    overwrite: bool,
    repair: bool,
    max_removed_fraction: float,
) -> None:
    """Write the recording of one parsed run and add it to ``result``."""
    meta = {
        "terrain": run.terrain,
        "dataset": "BorealTC",
        "run": run.run_id,
        "files": [f"{run.terrain}/{p.name}" for p in run.files.values()],
        "time_units": run.units,
        "T_base_imu_note": "not published; identity assumed",
    }
    w = RecordingWriter(
        out_dir, name, robot=robot, source="borealtc", meta=meta, overwrite=overwrite
    )
    with w:
        imu = {"T_base_imu": np.eye(4), "rate_hz": run.imu_rate_hz}
        w.set_calibration(camera=None, imu=imu, gravity_m_s2=GRAVITY_M_S2)
        w.add_stream("imu", run.imu[:, 0], run.imu[:, 1:], rate_hz=run.imu_rate_hz)
        if run.pro is not None:
            w.add_stream("motors", run.pro[:, 0], run.pro[:, 1:5], rate_hz=None)
        label = f"BorealTC run {run.terrain}/{run.run_id}"
        check_recording_target(out_dir / name, label, overwrite)  # changed meanwhile?
        path = w.close_import(label, repair, max_removed_fraction)
    for sname, c in w.repair_report.items():
        result.notes.append(
            f"{name}: repair removed {c['nonfinite']} NaN/inf and {c['nonincreasing']} non-increasing "
            f"sample(s) from {sname!r}, kept {c['kept']}"
        )
    result.paths.append(path)
