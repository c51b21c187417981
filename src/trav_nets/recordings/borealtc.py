"""Import BorealTC-style CSV folders (Husky A200 proprioception) as recordings.

Layout: ``SRC/<TERRAIN>/imu_NN.csv`` (``time,wx,wy,wz,ax,ay,az``, 100 Hz, rad/s and m/s^2) and
``SRC/<TERRAIN>/pro_NN.csv`` (``time,curL,curR,velL,velR``, about 6.5 Hz, A and m/s). Each run
NN becomes one recording ``borealtc-<terrain>-NN`` with streams ``imu`` and ``motors`` and
``meta.terrain = "<TERRAIN>"``. Runs with only a ``pro_NN.csv`` are skipped and reported.

The unit of each file's ``time`` column (s, ms, us or ns: robots export all four) is detected
from the median time step and the magnitude of the first timestamp (``detect_time_unit``),
converted to seconds, and recorded in ``meta.time_units``; a file for which no unit gives a
plausible sample rate is refused with an error naming the file and the column.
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
from trav_nets.recordings.format import RecordingError, read_stream_csv
from trav_nets.recordings.targets import check_output_folder, check_recording_target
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
_RUN = re.compile(r"^(imu|pro)_(\d+)\.csv$")
# Seconds per unit of a CSV ``time`` column.
TIME_UNITS: dict[str, float] = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
# Sample rates a robot's IMU or motor controller plausibly has.
PLAUSIBLE_RATE_HZ = (1.0, 10_000.0)
# Nominal rates of the BorealTC files: the tie-break when two units give plausible rates.
NOMINAL_RATE_HZ = {"imu": 100.0, "pro": 6.5}
# Unix times of 2000-01-01 and 2100-01-01: a first timestamp in this range, once converted,
# is a wall-clock time, which tells the unit apart (the ranges of s, ms, us, ns do not overlap).
EPOCH_RANGE_S = (946_684_800.0, 4_102_444_800.0)


@dataclass
class BorealImportResult:
    """Recordings written, runs skipped (with why), and notes."""

    paths: list[Path] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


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
    if finite.size < 2:
        raise RecordingError(
            f"{label}: {finite.size} finite timestamp(s), need 2 to detect the time unit"
        )
    step = float(np.median(np.diff(finite)))
    if not step > 0:
        raise RecordingError(
            f"{label}: median time step {step!r} is not positive (timestamps not increasing)"
        )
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


def _read(path: Path, expected: list[str], kind: str) -> tuple[np.ndarray, str]:
    """The file's table with its ``time`` column in seconds, and the unit it was in."""
    header, data = read_stream_csv(path, "BorealTC import")
    if header != expected:
        raise RecordingError(f"BorealTC import: file {path}: header {header}, expected {expected}")
    unit, rate_hz = detect_time_unit(
        data[:, 0], NOMINAL_RATE_HZ[kind], f"BorealTC import: file {path}: column 'time'"
    )
    logger.info("%s: column 'time' in %s (%.4g Hz), converted to seconds", path, unit, rate_hz)
    if unit != "s":
        data = data.copy()
        data[:, 0] *= TIME_UNITS[unit]
    return data, unit


def find_runs(src_dir: str | Path) -> dict[str, dict[str, dict[str, Path]]]:
    """{terrain: {run id: {"imu": path, "pro": path}}} for the terrain folders under ``src_dir``
    (or ``src_dir`` itself when it holds the CSV files)."""
    src = Path(src_dir)
    if not src.is_dir():
        raise RecordingError(f"BorealTC source {src}: not a folder")
    folders = (
        [src]
        if any(_RUN.match(p.name) for p in src.iterdir())
        else sorted(p for p in src.iterdir() if p.is_dir())
    )
    runs: dict[str, dict[str, dict[str, Path]]] = {}
    for folder in folders:
        for f in sorted(folder.iterdir()):
            m = _RUN.match(f.name)
            if m:
                runs.setdefault(folder.name, {}).setdefault(m.group(2), {})[m.group(1)] = f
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
) -> BorealImportResult:
    """Write one recording per BorealTC run.

    Args:
        src_dir: the dataset folder (terrain sub-folders) or one terrain folder.
        out_dir: folder for the recordings.
        robot: robot description (default: conf/robot/husky.yaml, else a built-in Husky description).
        overwrite: replace existing recordings (only recording folders written by trav_nets:
            any other folder in the way is refused before anything is written).
        repair: remove NaN/inf and non-increasing samples (counted in the notes) instead of failing.
        max_removed_fraction: limit for ``repair``.

    Raises:
        RecordingError naming the file: wrong header, unreadable table, or (without repair) bad samples.
    """
    result = BorealImportResult()
    if robot is None:
        try:
            robot = load_robot_config("husky")
        except RecordingError:
            robot = dict(HUSKY_FALLBACK)
            result.notes.append(
                "conf/robot/husky.yaml not found: built-in Husky A200 description used"
            )
    runs = find_runs(src_dir)
    out_dir = check_output_folder(out_dir, "import borealtc: OUT_DIR")
    # every target is checked before anything is written
    for terrain, run_id in _imported_runs(runs):
        name = _recording_name(terrain, run_id)
        check_recording_target(out_dir / name, f"BorealTC run {terrain}/{run_id}", overwrite)
    options = {
        "overwrite": overwrite,
        "repair": repair,
        "max_removed_fraction": max_removed_fraction,
    }
    for terrain, by_id in runs.items():
        for run_id, files in sorted(by_id.items()):
            if "imu" not in files:
                result.skipped.append(
                    f"{terrain}/pro_{run_id}.csv: no imu_{run_id}.csv, run skipped"
                )
                continue
            _import_run(terrain, run_id, files, out_dir, robot, result, **options)
    return result


def _recording_name(terrain: str, run_id: str) -> str:
    return f"borealtc-{terrain.lower().replace('_', '-')}-{run_id}"


def _imported_runs(runs: dict[str, dict[str, dict[str, Path]]]) -> list[tuple[str, str]]:
    """(terrain, run id) of the runs that become recordings (those with an imu file)."""
    return [
        (t, r) for t, by_id in runs.items() for r, files in sorted(by_id.items()) if "imu" in files
    ]


def _import_run(
    terrain: str,
    run_id: str,
    files: dict[str, Path],
    out_dir: Path,
    robot: dict[str, Any],
    result: BorealImportResult,
    *,
    overwrite: bool,
    repair: bool,
    max_removed_fraction: float,
) -> None:
    """Write the recording of one run (with an imu file) and add to ``result``."""
    name = _recording_name(terrain, run_id)
    imu, imu_unit = _read(files["imu"], IMU_COLUMNS, "imu")
    units = {files["imu"].name: imu_unit}
    pro = None
    if "pro" in files:
        pro, units[files["pro"].name] = _read(files["pro"], PRO_COLUMNS, "pro")
    else:
        result.notes.append(
            f"{terrain}/imu_{run_id}.csv: no pro_{run_id}.csv, recording has no motors stream"
        )
    for fname, unit in units.items():
        if unit != "s":
            result.notes.append(
                f"{terrain}/{fname}: column 'time' is in {unit}, converted to seconds"
            )
    meta = {
        "terrain": terrain,
        "dataset": "BorealTC",
        "run": run_id,
        "files": [f"{terrain}/{p.name}" for p in files.values()],
        "time_units": units,
        "T_base_imu_note": "not published; identity assumed",
    }
    w = RecordingWriter(
        out_dir, name, robot=robot, source="borealtc", meta=meta, overwrite=overwrite
    )
    with w:
        w.set_calibration(
            camera=None, imu={"T_base_imu": np.eye(4), "rate_hz": 100.0}, gravity_m_s2=9.81
        )
        # imu_NN.csv is time,wx,wy,wz,ax,ay,az; the imu stream is ax,ay,az,wx,wy,wz
        w.add_stream("imu", imu[:, 0], imu[:, [4, 5, 6, 1, 2, 3]], rate_hz=100.0)
        if pro is not None:
            w.add_stream("motors", pro[:, 0], pro[:, 1:5], rate_hz=None)
        label = f"BorealTC run {terrain}/{run_id}"
        check_recording_target(out_dir / name, label, overwrite)  # changed meanwhile?
        path = w.close_import(label, repair, max_removed_fraction)
    for sname, c in w.repair_report.items():
        result.notes.append(
            f"{name}: repair removed {c['nonfinite']} NaN/inf and {c['nonincreasing']} non-increasing "
            f"sample(s) from {sname!r}, kept {c['kept']}"
        )
    result.paths.append(path)
