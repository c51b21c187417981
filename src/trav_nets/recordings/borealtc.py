"""Import BorealTC-style CSV folders (Husky A200 proprioception) as recordings.

Layout: ``SRC/<TERRAIN>/imu_NN.csv`` (``time,wx,wy,wz,ax,ay,az``, 100 Hz, rad/s and m/s^2) and
``SRC/<TERRAIN>/pro_NN.csv`` (``time,curL,curR,velL,velR``, about 6.5 Hz, A and m/s). Each run
NN becomes one recording ``borealtc-<terrain>-NN`` with streams ``imu`` and ``motors`` and
``meta.terrain = "<TERRAIN>"``. Runs with only a ``pro_NN.csv`` are skipped and reported.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from trav_nets.recordings.bag.messages import load_robot_config
from trav_nets.recordings.format import RecordingError, read_stream_csv
from trav_nets.recordings.writer import RecordingWriter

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


@dataclass
class BorealImportResult:
    """Recordings written, runs skipped (with why), and notes."""

    paths: list[Path] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def _read(path: Path, expected: list[str]) -> np.ndarray:
    header, data = read_stream_csv(path, "BorealTC import")
    if header != expected:
        raise RecordingError(f"BorealTC import: file {path}: header {header}, expected {expected}")
    return data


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
        overwrite: replace existing recordings.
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
    for terrain, by_id in runs.items():
        for run_id, files in sorted(by_id.items()):
            if "imu" not in files:
                result.skipped.append(
                    f"{terrain}/pro_{run_id}.csv: no imu_{run_id}.csv, run skipped"
                )
                continue
            name = f"borealtc-{terrain.lower().replace('_', '-')}-{run_id}"
            imu = _read(files["imu"], IMU_COLUMNS)
            pro = _read(files["pro"], PRO_COLUMNS) if "pro" in files else None
            if pro is None:
                result.notes.append(
                    f"{terrain}/imu_{run_id}.csv: no pro_{run_id}.csv, recording has no motors stream"
                )
            meta = {
                "terrain": terrain,
                "dataset": "BorealTC",
                "run": run_id,
                "files": [f"{terrain}/{p.name}" for p in files.values()],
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
                path = w.close_import(
                    f"BorealTC run {terrain}/{run_id}", repair, max_removed_fraction
                )
            for sname, c in w.repair_report.items():
                result.notes.append(
                    f"{name}: repair removed {c['nonfinite']} NaN/inf and {c['nonincreasing']} non-increasing "
                    f"sample(s) from {sname!r}, kept {c['kept']}"
                )
            result.paths.append(path)
    return result
