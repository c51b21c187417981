"""Validation and explicit repair of recordings.

``validate_recording`` collects every problem (it does not stop at the first), each naming the
recording, the stream or file, and what is wrong, and raises one RecordingError listing them.
``repair_recording`` is the only place that removes data, and it says how much it removed.
"""

from __future__ import annotations

import datetime as _dt
import os
from collections.abc import Collection
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from trav_nets.recordings.format import (
    CALIBRATION_JSON,
    DEPTH_FORMATS,
    FORMAT_NAME,
    FORMAT_VERSION,
    OUTCOMES,
    QUAT_NORM_TOL,
    QUATERNION_STREAMS,
    RECORDING_JSON,
    RGB_FORMATS,
    STANDARD_STREAMS,
    RecordingError,
    check_fraction,
    dump_json,
    read_depth,
    read_json,
    read_rgb,
    read_stream_csv,
    read_text,
    write_stream_csv,
    write_text,
)
from trav_nets.recordings.headers import EXPECTED_PIXELS, FrameHeaderError, read_frame_header
from trav_nets.recordings.plausible import (
    camera_matrix_problems,
    gravity_problems,
    heights_problems,
    outside_problem,
    recording_problems,
    rigid_problems,
    segment_problems,
    time_span,
    truth_meta_problems,
)


class StreamCache(Protocol):
    """What ``validate_recording`` needs of an open recording (``reader.Recording``): its
    folder, and a place to keep the stream tables it parsed (so they are read once)."""

    path: Path

    def _cache_stream(self, name: str, data: np.ndarray) -> Any: ...


# what the problems that ``repair_recording`` fixes say (importers suggest repair for them only)
REPAIRABLE = ("sample(s) with NaN/inf values", ": timestamps not increasing at ")


def repairable(problems: list[str]) -> bool:
    """Whether any of ``problems`` is one that ``repair_recording`` fixes."""
    return any(phrase in p for p in problems for phrase in REPAIRABLE)


_RECORDING_KEYS = ("name", "source", "robot", "streams", "frames", "segments", "outcome")


def bad_rows(t: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows a repair would remove.

    Args:
        t: (N,) timestamps.
        values: (N, C) values.

    Returns:
        nonfinite: (N,) bool, rows with a NaN/inf timestamp or value.
        nonincreasing: (N,) bool, finite rows whose timestamp is not after the last kept one.
    """
    nonfinite = ~np.isfinite(t) | ~np.all(np.isfinite(values), axis=1)
    # a finite sample is kept when it is after every earlier finite sample: the last kept
    # timestamp is always the running maximum
    tf = np.where(nonfinite, -np.inf, t)
    prev_max = np.concatenate([[-np.inf], np.maximum.accumulate(tf)[:-1]]) if t.size else tf
    nonincreasing = ~nonfinite & (tf <= prev_max)
    return nonfinite, nonincreasing


def _check_stream(
    label: str, name: str, info: Any, path: Path, problems: list[str], repaired: bool = False
) -> np.ndarray | None:
    """Append the stream's problems; return its (N, 1 + C) table when it has none."""
    n_before = len(problems)
    sl = f"{label}: stream {name!r}"
    if not isinstance(info, dict) or not {"file", "columns"} <= set(info):
        problems.append(f"{sl}: recording.json entry must have 'file' and 'columns', got {info!r}")
        return None
    columns = list(info["columns"])
    units = info.get("units")
    if units is None or len(units) != len(columns):
        problems.append(
            f"{sl}: recording.json 'units' must list one unit per column ({len(columns)})"
        )
    schema = STANDARD_STREAMS.get(name)
    if schema is not None and tuple(columns) != schema.columns:
        problems.append(
            f"{sl}: columns {columns}, the standard stream {name!r} has {list(schema.columns)}"
        )
    data = _read_stream_table(sl, info, columns, path, problems)
    if data is None:
        return None
    _check_stream_values(sl, name, columns, data, problems, repaired)
    return data if len(problems) == n_before else None


def _read_stream_table(
    sl: str, info: dict, columns: list[str], path: Path, problems: list[str]
) -> np.ndarray | None:
    """The stream's non-empty table with the declared header, else None (problem appended)."""
    outside = outside_problem(f"{sl}: recording.json file", path, info["file"])
    if outside:
        problems.extend(outside)
        return None
    try:
        header, data = read_stream_csv(path / info["file"], sl)
    except RecordingError as e:
        problems.append(str(e))
        return None
    if header != ["t", *columns]:
        problems.append(
            f"{sl}: file {info['file']} header {header}, recording.json declares {['t', *columns]}"
        )
        return None
    if data.shape[0] == 0:
        problems.append(f"{sl}: file {info['file']} has no samples")
        return None
    return data


def _check_stream_values(
    sl: str, name: str, columns: list[str], data: np.ndarray, problems: list[str], repaired: bool
) -> None:
    """Finite values, increasing timestamps, unit quaternions, 0/1 bumper contact.

    ``repaired``: the samples a repair removes (``bad_rows``) are left out without a problem.
    """
    t, values = data[:, 0], data[:, 1:]
    nonfinite, nonincreasing = bad_rows(t, values)
    if nonfinite.any() and not repaired:
        rows = np.flatnonzero(nonfinite)
        cols = [
            c for c, bad in zip(["t", *columns], ~np.all(np.isfinite(data[rows]), axis=0)) if bad
        ]
        problems.append(
            f"{sl}: {rows.size} sample(s) with NaN/inf values (columns {cols}), first at index {rows[0]}"
        )
    if nonincreasing.any() and not repaired:
        rows = np.flatnonzero(nonincreasing)
        problems.append(
            f"{sl}: timestamps not increasing at {rows.size} sample(s), first at index {rows[0]}"
        )
    ok = ~(nonfinite | nonincreasing)
    if name not in STANDARD_STREAMS or not ok.any():
        return
    if name in QUATERNION_STREAMS:
        q = values[ok][:, 3:7]
        err = np.abs(np.linalg.norm(q, axis=1) - 1.0)
        if err.max() > QUAT_NORM_TOL:
            i = int(np.flatnonzero(ok)[np.argmax(err)])
            problems.append(
                f"{sl}: quaternion (qw, qx, qy, qz) not unit length at index {i} (|q| - 1 = {err.max():.3g})"
            )
    if name == "bumper":
        contact = values[ok][:, 0]
        if not np.all((contact == 0) | (contact == 1)):
            problems.append(f"{sl}: column 'contact' must be 0 or 1")


def _check_matrix(
    cl: str, section: dict, key: str, shape: tuple[int, int], where: str, problems: list[str]
) -> np.ndarray | None:
    """``section[key]`` as a finite float64 matrix of ``shape``, else None (problem appended)."""
    try:
        m = np.asarray(section[key], dtype=np.float64)
    except KeyError:
        problems.append(f"{cl}: {where}.{key} missing")
        return None
    except (TypeError, ValueError):
        problems.append(f"{cl}: {where}.{key} is not a numeric matrix")
        return None
    if m.shape != shape or not np.all(np.isfinite(m)):
        problems.append(
            f"{cl}: {where}.{key} must be a finite {shape[0]}x{shape[1]} matrix, got shape {m.shape}"
        )
        return None
    return m


def _check_transform(cl: str, section: dict, key: str, where: str, problems: list[str]) -> None:
    """``section[key]``: a finite 4x4 rigid transform (``plausible.rigid_problems``)."""
    T = _check_matrix(cl, section, key, (4, 4), where, problems)
    if T is not None:
        problems.extend(rigid_problems(f"{cl}: {where}.{key}", T))


def _check_calibration(
    label: str, rec_json: dict[str, Any], path: Path, problems: list[str]
) -> dict | None:
    cal_path = path / CALIBRATION_JSON
    if not cal_path.is_file():
        problems.append(f"{label}: calibration missing ({CALIBRATION_JSON} not found)")
        return None
    try:
        cal = read_json(cal_path, label)
    except RecordingError as e:
        problems.append(str(e))
        return None
    cl = f"{label}: {CALIBRATION_JSON}"
    if not isinstance(cal, dict):
        problems.append(f"{cl}: expected an object")
        return None
    if "imu" in rec_json.get("streams", {}):
        imu = cal.get("imu")
        if not isinstance(imu, dict):
            problems.append(f"{cl}: section 'imu' missing (the recording has an imu stream)")
        else:
            _check_transform(cl, imu, "T_base_imu", "imu", problems)
    problems.extend(gravity_problems(cl, cal.get("gravity_m_s2", 9.81)))
    frames = rec_json.get("frames")
    count = frames.get("count", 0) if isinstance(frames, dict) else 0
    count = count if isinstance(count, int) and count > 0 else 0
    _check_camera(cl, cal.get("camera"), count, problems)
    return cal


def _check_camera(cl: str, cam: Any, count: int, problems: list[str]) -> None:
    if cam is None:
        if count:
            problems.append(
                f"{cl}: camera calibration missing but the recording has {count} frames"
            )
        return
    if not isinstance(cam, dict):
        problems.append(f"{cl}: camera must be an object or null")
        return
    for key in ("width", "height"):
        if not isinstance(cam.get(key), int) or cam[key] <= 0:
            problems.append(f"{cl}: camera.{key} must be a positive integer, got {cam.get(key)!r}")
    K = _check_matrix(cl, cam, "K", (3, 3), "camera", problems)
    if K is not None:
        problems.extend(
            camera_matrix_problems(f"{cl}: camera.K", K, cam.get("width"), cam.get("height"))
        )
    _check_transform(cl, cam, "T_base_cam", "camera", problems)
    d = cam.get("D", [])
    if not isinstance(d, list) or not all(isinstance(v, (int, float)) for v in d):
        problems.append(f"{cl}: camera.D must be a list of numbers")


def _frame_formats(
    label: str, info: dict[str, Any], problems: list[str]
) -> tuple[int, str, str | None] | None:
    """(count, rgb format, depth format or None) of frames to check, else None."""
    count = info.get("count", 0)
    if not isinstance(count, int) or count < 0:
        problems.append(
            f"{label}: recording.json frames.count must be a non-negative integer, got {count!r}"
        )
        return None
    if count == 0:
        return None
    rgb_fmt = (info.get("rgb") or {}).get("format")
    if rgb_fmt not in RGB_FORMATS:
        problems.append(
            f"{label}: recording.json frames.rgb.format {rgb_fmt!r}, expected one of {RGB_FORMATS}"
        )
        return None
    depth_fmt = (info.get("depth") or {}).get("format") if info.get("depth") else None
    if info.get("depth") and depth_fmt not in DEPTH_FORMATS:
        problems.append(
            f"{label}: recording.json frames.depth.format {depth_fmt!r}, expected one of {DEPTH_FORMATS}"
        )
        return None
    return count, rgb_fmt, depth_fmt


def _frame_rows(label: str, path: Path, count: int, problems: list[str]) -> list[str] | None:
    """The rows of frames/frames.csv after its header, else None (problem appended)."""
    csv = path / "frames" / "frames.csv"
    if not csv.is_file():
        problems.append(
            f"{label}: frames file frames/frames.csv is missing ({count} frames declared)"
        )
        return None
    try:
        lines = read_text(csv, label).splitlines()
    except RecordingError as e:
        problems.append(str(e))
        return None
    if not lines or lines[0].strip() != "index,t,rgb,depth":
        problems.append(f"{label}: frames/frames.csv header must be 'index,t,rgb,depth'")
        return None
    rows = lines[1:]
    if len(rows) != count:
        problems.append(
            f"{label}: frames/frames.csv has {len(rows)} rows, recording.json frames.count is {count}"
        )
    return rows


def _check_frames(
    label: str,
    rec_json: dict[str, Any],
    cal: dict | None,
    path: Path,
    decode: bool,
    problems: list[str],
) -> np.ndarray:
    """Check frames.csv and the frame files; returns the (F,) frame times when every row has
    a finite time after the previous one (for the clock checks), else an empty array."""
    none = np.zeros(0)
    formats = _frame_formats(label, rec_json.get("frames") or {}, problems)
    if formats is None:
        return none
    count, rgb_fmt, depth_fmt = formats
    rows = _frame_rows(label, path, count, problems)
    if rows is None:
        return none
    cam = (cal or {}).get("camera") or {}
    expect_hw = (cam.get("height"), cam.get("width"))
    times: list[float] = []
    bad_files: list[str] = []
    for n, row in enumerate(rows):
        fl = f"{label}: frames/frames.csv row {n}"
        parsed = _parse_frame_row(fl, n, row, problems)
        if parsed is None:
            continue
        t, parts = parsed
        if not np.isfinite(t):
            problems.append(f"{fl}: timestamp {parts[1]} not finite")
        elif times and t <= times[-1]:
            problems.append(f"{label}: frame timestamps not increasing at frame {n}")
        else:
            times.append(t)
        for kind, rel, fmt in _frame_files(fl, parts, rgb_fmt, depth_fmt, problems):
            # the first frame is always decoded: sizes vs calibration
            problem = _check_frame_file(label, path, n, kind, rel, fmt, decode or n == 0, expect_hw)
            if problem:
                bad_files.append(problem)
    if bad_files:
        shown = "; ".join(bad_files[:5]) + (
            f"; ... ({len(bad_files) - 5} more)" if len(bad_files) > 5 else ""
        )
        problems.append(f"{label}: {len(bad_files)} missing or unreadable frame file(s): {shown}")
    return np.array(times) if len(times) == len(rows) else none


def _parse_frame_row(
    fl: str, n: int, row: str, problems: list[str]
) -> tuple[float, list[str]] | None:
    """(t, the 4 fields) of frames.csv row ``n``; None when it cannot be read."""
    parts = row.split(",")
    if len(parts) != 4:
        problems.append(f"{fl}: expected 4 fields index,t,rgb,depth, got {len(parts)}")
        return None
    try:
        index, t = int(parts[0]), float(parts[1])
    except ValueError:
        problems.append(f"{fl}: index/t not numbers: {row!r}")
        return None
    if index != n:
        problems.append(f"{fl}: index {index}, expected {n}")
    return t, parts


def _frame_files(
    fl: str, parts: list[str], rgb_fmt: str, depth_fmt: str | None, problems: list[str]
) -> list[tuple[str, str, str]]:
    """(kind, file name, format) of the files a frames.csv row names."""
    files = [("rgb", parts[2], rgb_fmt)]
    if depth_fmt is not None:
        files.append(("depth", parts[3], depth_fmt))
    elif parts[3]:
        problems.append(
            f"{fl}: depth file {parts[3]!r} listed but recording.json declares no depth"
        )
    return files


def _check_frame_file(
    label: str, path: Path, n: int, kind: str, rel: str, fmt: str, decode: bool, expect_hw
) -> str | None:
    """The problem with frame ``n``'s ``kind`` file (named ``rel`` in frames.csv), or None.

    Always: the file's header and structure (``headers.read_frame_header``: complete file,
    declared pixel format, size = calibration). With ``decode``: the full decode as well.
    """
    f = path / "frames" / rel
    if not rel:
        return f"frame {n}: {kind} file name empty"
    outside = outside_problem(f"frame {n}: {kind} file", path, rel, path / "frames")
    if outside:
        return outside[0]
    if not f.is_file():
        return f"frame {n}: {kind} file frames/{rel} missing"
    try:
        header = read_frame_header(f, fmt)
    except (FrameHeaderError, OSError) as e:
        return f"frame {n}: {kind} file frames/{rel} unreadable (not a complete {fmt} file: {e})"
    expected = EXPECTED_PIXELS[(kind, fmt)]
    if header.pixel not in expected:
        return (
            f"frame {n}: {kind} file frames/{rel} holds {header.pixel} pixels, recording.json "
            f"frames.{kind}.format {fmt!r} needs {' or '.join(expected)}"
        )
    if expect_hw[0] is not None and (header.height, header.width) != expect_hw:
        return (
            f"frame {n}: {kind} file frames/{rel} is {header.width}x{header.height}, "
            f"calibration camera is {expect_hw[1]}x{expect_hw[0]}"
        )
    if not decode:
        return None
    try:
        img = read_rgb(f, label) if kind == "rgb" else read_depth(f, fmt, label)
    except RecordingError as e:
        return f"frame {n}: {e}"
    if expect_hw[0] is not None and img.shape[:2] != expect_hw:
        return (
            f"frame {n}: {kind} file frames/{rel} is {img.shape[1]}x{img.shape[0]}, "
            f"calibration camera is {expect_hw[1]}x{expect_hw[0]}"
        )
    return None


_TRUTH_ARRAYS = {
    "heights": np.float32,
    "heights_macro": np.float32,
    "class_map": np.uint8,
    "obstacle_map": np.uint8,
}


def _check_truth(label: str, path: Path, problems: list[str]) -> None:
    truth = path / "truth"
    if not truth.is_dir():
        return
    tl = f"{label}: truth"
    try:
        info = read_json(truth / "world.json", tl)
        classes = {int(k) for k in info["classes"]}
    except RecordingError as e:
        problems.append(str(e))
        return
    except (KeyError, TypeError, ValueError) as e:
        problems.append(
            f"{tl}: truth/world.json needs resolution_m, origin_xy [x, y], classes {{id: name}}: {e!r}"
        )
        return
    meta = truth_meta_problems(f"{tl}: truth/world.json", info)
    if meta:
        problems.extend(meta)
        return
    try:
        with np.load(truth / "world.npz", allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError) as e:
        problems.append(f"{tl}: truth/world.npz missing or unreadable: {e}")
        return
    _check_truth_arrays(tl, arrays, classes, problems)
    for key in ("heights", "heights_macro"):
        a = arrays.get(key)
        if a is not None and a.ndim == 2:
            problems.extend(
                heights_problems(f"{tl}: truth/world.npz {key}", a, info["resolution_m"])
            )


def _check_truth_arrays(
    tl: str, arrays: dict[str, np.ndarray], classes: set[int], problems: list[str]
) -> None:
    shape = arrays.get("heights", np.zeros(0)).shape
    for key, dtype in _TRUTH_ARRAYS.items():
        a = arrays.get(key)
        if a is None:
            problems.append(f"{tl}: truth/world.npz has no array {key!r}")
        elif a.dtype != dtype or a.ndim != 2 or a.shape != shape:
            problems.append(
                f"{tl}: truth/world.npz {key} is {a.shape} {a.dtype}, expected {shape} {np.dtype(dtype)}"
            )
    for key in ("heights", "heights_macro"):
        a = arrays.get(key)
        if a is not None and a.dtype.kind == "f" and not np.all(np.isfinite(a)):
            problems.append(f"{tl}: truth/world.npz {key} has NaN/inf values")
    cm = arrays.get("class_map")
    if cm is not None and cm.dtype == np.uint8:
        unknown = set(np.unique(cm).tolist()) - classes
        if unknown:
            problems.append(
                f"{tl}: class_map holds ids {sorted(unknown)} not in world.json classes"
            )


def _read_recording_json(label: str, path: Path, problems: list[str]) -> dict | None:
    """recording.json with its format, version and fields checked; None when unusable."""
    try:
        rec_json = read_json(path / RECORDING_JSON, label)
    except RecordingError as e:
        problems.append(str(e))
        return None
    if not isinstance(rec_json, dict):
        problems.append(f"{label}: {RECORDING_JSON} must hold an object")
        return None
    if rec_json.get("format") != FORMAT_NAME:
        problems.append(
            f"{label}: {RECORDING_JSON} format {rec_json.get('format')!r}, expected {FORMAT_NAME!r}"
        )
    if rec_json.get("version") != FORMAT_VERSION:
        problems.append(
            f"{label}: {RECORDING_JSON} version {rec_json.get('version')!r}, this reader reads {FORMAT_VERSION}"
        )
    missing = [k for k in _RECORDING_KEYS if k not in rec_json]
    if missing:
        problems.append(f"{label}: {RECORDING_JSON} fields missing: {missing}")
    return rec_json


def _check_streams(
    label: str,
    rec_json: dict,
    path: Path,
    cache: StreamCache | None,
    problems: list[str],
    assume_repaired: Collection[str] = (),
) -> dict[str, np.ndarray]:
    """Check every declared stream; returns the (N, 1 + C) tables of those without problems
    (those in ``assume_repaired`` without the samples a repair removes)."""
    streams = rec_json.get("streams", {})
    if not isinstance(streams, dict):
        problems.append(f"{label}: {RECORDING_JSON} streams must be an object")
        streams = {}
    if not streams:
        problems.append(f"{label}: no streams declared")
    tables = {}
    for sname, info in streams.items():
        repaired = sname in assume_repaired
        data = _check_stream(label, sname, info, path, problems, repaired)
        if data is None:
            continue
        if repaired:
            nonfinite, nonincreasing = bad_rows(data[:, 0], data[:, 1:])
            data = data[~(nonfinite | nonincreasing)]
        elif cache is not None:
            cache._cache_stream(sname, data)  # open_recording(validate=True) parses once
        if data.shape[0]:
            tables[sname] = data
    return tables


def _check_segments(
    label: str, rec_json: dict, span: tuple[float, float] | None, problems: list[str]
) -> None:
    """Outcomes known; segment times finite, ordered and inside the recording's ``span``."""
    if rec_json.get("outcome", "unknown") not in OUTCOMES:
        problems.append(f"{label}: outcome {rec_json.get('outcome')!r}, expected one of {OUTCOMES}")
    for i, seg in enumerate(rec_json.get("segments") or []):
        if not isinstance(seg, dict):
            problems.append(f"{label}: segment {i} must be an object")
            continue
        if seg.get("outcome", "unknown") not in OUTCOMES:
            problems.append(
                f"{label}: segment {i} outcome {seg.get('outcome')!r}, expected one of {OUTCOMES}"
            )
        problems.extend(segment_problems(label, i, seg, span))


def validate_recording(
    rec: StreamCache | str | os.PathLike,
    decode_frames: bool = True,
    name: str | None = None,
    raise_on_error: bool = True,
    assume_repaired: Collection[str] = (),
) -> list[str]:
    """Check a recording against the format.

    Checks: recording.json format/version/fields; calibration present (imu section when there is
    an imu stream, camera when there are frames); every declared stream's file exists, has the
    declared header (the standard columns for standard names), holds numbers, is non-empty,
    has only finite values and strictly increasing timestamps (plus unit quaternions in pose and
    odometry, 0/1 bumper contact); frames.csv matches frames.count, frame times increase, every
    frame file exists and its header says it is a complete file of the declared format with
    the declared pixel format and the calibrated size (``headers.read_frame_header``; with
    ``decode_frames`` every frame is also decoded); segments and outcomes; truth arrays and
    classes. Then plausibility (``plausible``): paths inside the recording; the IMU reads
    about calibration gravity; angular rates, speeds and pose steps those of a ground robot;
    declared rates near the measured ones; streams, frames and segments on one clock; a
    camera matrix that projects, rigid transforms; truth resolution, origin and relief.

    Args:
        rec: a ``Recording`` (its parsed streams are kept in it) or a recording folder.
        decode_frames: decode every frame (slow on long recordings); otherwise frame files are
            checked from their headers (truncation, pixel format, size), and only frame 0 is
            decoded. Damage inside the compressed image data is found only by decoding.
        name: name used in messages (default: the folder's name).
        raise_on_error: raise RecordingError listing all problems; else return them.
        assume_repaired: streams whose NaN/inf and non-increasing samples are not reported
            (what ``repair_recording`` would remove): what a repair would leave wrong.

    Returns:
        the list of problems (empty when the recording is valid).
    """
    cache = None if isinstance(rec, (str, os.PathLike)) else rec
    path = Path(rec) if cache is None else Path(cache.path)
    label = f"recording {name or path.name!r}"
    problems: list[str] = []
    rec_json = _read_recording_json(label, path, problems)
    if rec_json is not None:
        tables = _check_streams(label, rec_json, path, cache, problems, assume_repaired)
        cal = _check_calibration(label, rec_json, path, problems)
        frame_t = _check_frames(label, rec_json, cal, path, decode_frames, problems)
        _check_segments(label, rec_json, time_span(tables, frame_t), problems)
        _check_truth(label, path, problems)
        problems.extend(recording_problems(label, rec_json, cal, tables, frame_t))
    if problems and raise_on_error:
        raise RecordingError(
            f"{label} is invalid ({len(problems)} problem(s)):\n  " + "\n  ".join(problems),
            problems,
        )
    return problems


def _order_hint(t: np.ndarray) -> str:
    """A hint when a stream's timestamps mostly run backwards: sorting, not removing, fixes it."""
    steps = np.diff(t[np.isfinite(t)])
    if steps.size and float(np.mean(steps < 0)) > 0.5:
        return (
            f"; {int(np.sum(steps < 0))} of its {steps.size} time steps go backwards: the "
            "stream looks time-reversed or unsorted, sort it by time instead"
        )
    return ""


def repair_recording(
    path: str | Path,
    streams: list[str] | None = None,
    max_removed_fraction: float = 0.01,
    dry_run: bool = False,
    name: str | None = None,
) -> dict[str, dict[str, int]]:
    """Remove bad samples from streams, explicitly and with a count.

    A sample is removed when its timestamp or any value is NaN/inf, or when its timestamp is not
    after the last kept sample's (duplicates, backward jumps). Files are rewritten atomically and
    the repair is logged in recording.json ``meta.repairs``. Nothing else is changed.

    Args:
        path: recording folder.
        streams: stream names to repair (default: all declared streams).
        max_removed_fraction: refuse (RecordingError, nothing written) when a stream would lose
            more than this fraction of its samples; such a stream needs a look, not a repair.
        dry_run: only count.
        name: name used in messages (default: the folder's name).

    Returns:
        {stream: {"nonfinite": n, "nonincreasing": m, "kept": k}} for each stream that had bad samples.
    """
    path = Path(path)
    check_fraction(max_removed_fraction, "max_removed_fraction")
    label = f"recording {name or path.name!r}"
    rec_json = read_json(path / RECORDING_JSON, label)
    declared = rec_json.get("streams", {})
    names = list(declared) if streams is None else list(streams)
    plans = {}
    for sname in names:
        if sname not in declared:
            raise RecordingError(
                f"{label}: stream {sname!r} missing; the recording has streams {list(declared)}"
            )
        info = declared[sname]
        header, data = read_stream_csv(path / info["file"], f"{label}: stream {sname!r}")
        nonfinite, nonincreasing = bad_rows(data[:, 0], data[:, 1:])
        removed = int(nonfinite.sum() + nonincreasing.sum())
        if removed == 0:
            continue
        if removed > max_removed_fraction * data.shape[0]:
            raise RecordingError(
                f"{label}: stream {sname!r}: repair would remove {removed} of {data.shape[0]} "
                f"samples ({int(nonfinite.sum())} not finite, {int(nonincreasing.sum())} not "
                f"after the previous kept time) > max_removed_fraction {max_removed_fraction}; "
                f"nothing changed{_order_hint(data[:, 0])}"
            )
        plans[sname] = (
            info,
            header,
            data[~(nonfinite | nonincreasing)],
            int(nonfinite.sum()),
            int(nonincreasing.sum()),
        )
    report = {
        s: {"nonfinite": nf, "nonincreasing": ni, "kept": int(kept.shape[0])}
        for s, (_, _, kept, nf, ni) in plans.items()
    }
    if dry_run or not plans:
        return report
    for _sname, (info, header, kept, _, _) in plans.items():
        write_stream_csv(path / info["file"], kept[:, 0], kept[:, 1:], header[1:])
    meta = rec_json.setdefault("meta", {})
    meta.setdefault("repairs", []).append(
        {
            "utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "removed": report,
        }
    )
    write_text(path / RECORDING_JSON, dump_json(rec_json))
    return report
