"""The recording format: names, schemas of the standard streams, and exact CSV/JSON I/O.

See docs/recordings.md for every field, unit and frame. Everything here is shared by the
writer, the reader, the validator and the importers so that there is one definition of
each stream.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from trav_nets.atomic import TMP_PREFIX, npz_bytes, write_bytes, write_text  # noqa: F401 (re-exported)

FORMAT_NAME = "trav_nets.recording"
FORMAT_VERSION = 1
RECORDING_JSON = "recording.json"
CALIBRATION_JSON = "calibration.json"
OLD_PREFIX = ".old-"
OUTCOMES = ("reached", "stuck", "capsized", "timeout", "unknown")
RGB_FORMATS = ("png", "jpg")
DEPTH_FORMATS = ("png16_mm", "npy_f16")
DEPTH_PNG_SCALE_M = 0.001  # one count of a png16_mm depth image, metres

# Driver names that recordings written by older versions carry in their segments, and the
# name each has now. Readers see only the new names (``normalise_segments``); the files on
# disk are never rewritten.
LEGACY_DRIVER_NAMES: dict[str, str] = {
    "straight_runs": "straight_segments",  # trav_nets 0.1.0
    "seed004_runs": "manta_thesis_trials",  # trav_nets 0.2.0, before papers had names
}


class RecordingError(ValueError):
    """A recording (or an input to one) is missing, malformed or inconsistent.

    Attributes:
        problems: the individual problems, each a line naming recording, item and issue.
    """

    def __init__(self, message: str, problems: list[str] | None = None):
        super().__init__(message)
        self.problems = list(problems) if problems else [message]


def check_fraction(value: object, name: str) -> float:
    """``value`` as a float if it is a fraction in [0, 1], else RecordingError naming ``name``.

    NaN, infinities, booleans and non-numbers are refused, never clamped.
    """
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok or not 0.0 <= float(value) <= 1.0:  # NaN fails both comparisons
        raise RecordingError(f"{name}={value!r}: expected a fraction in [0, 1]")
    return float(value)


def check_positive(value: object, name: str) -> float:
    """``value`` as a float if it is a finite number > 0, else RecordingError naming ``name``."""
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok or not 0.0 < float(value) < float("inf"):
        raise RecordingError(f"{name}={value!r}: expected a finite number > 0")
    return float(value)


@dataclass(frozen=True)
class StreamSchema:
    """Columns (without the leading ``t``), units and frame of a standard stream."""

    columns: tuple[str, ...]
    units: tuple[str, ...]
    frame: str
    description: str


STANDARD_STREAMS: dict[str, StreamSchema] = {
    "pose": StreamSchema(
        ("x", "y", "z", "qw", "qx", "qy", "qz"),
        ("m", "m", "m", "1", "1", "1", "1"),
        "world",
        "T_world_base from the best pose source (sim: exact); unit quaternion (w, x, y, z)",
    ),
    "odometry": StreamSchema(
        ("x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy", "wz"),
        ("m", "m", "m", "1", "1", "1", "1", "m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s"),
        "odom",
        "T_odom_base from wheel odometry (drifts) and the base-frame twist",
    ),
    "imu": StreamSchema(
        ("ax", "ay", "az", "wx", "wy", "wz"),
        ("m/s^2", "m/s^2", "m/s^2", "rad/s", "rad/s", "rad/s"),
        "imu",
        "specific force (reads +g up at rest) and angular velocity, in the imu frame",
    ),
    "wheels": StreamSchema(
        ("pos_fl", "pos_fr", "pos_rl", "pos_rr", "vel_fl", "vel_fr", "vel_rl", "vel_rr"),
        ("rad", "rad", "rad", "rad", "rad/s", "rad/s", "rad/s", "rad/s"),
        "base",
        "wheel angles and speeds, positive = driving forward",
    ),
    "bumper": StreamSchema(
        ("contact", "force_n"),
        ("1", "N"),
        "base",
        "contact 0/1 (force_n > calibration.bumper.force_threshold_n) and contact force",
    ),
    "cmd": StreamSchema(
        ("v", "omega"),
        ("m/s", "rad/s"),
        "base",
        "commanded forward speed and yaw rate",
    ),
    "motors": StreamSchema(
        ("cur_l", "cur_r", "vel_l", "vel_r"),
        ("A", "A", "m/s", "m/s"),
        "base",
        "left/right motor currents and wheel (track) speeds of a skid-steer robot (BorealTC)",
    ),
}

# Streams whose quaternion columns must have unit norm.
QUATERNION_STREAMS = ("pose", "odometry")
QUAT_NORM_TOL = 1e-3


def check_name(name: str, what: str = "recording name") -> str:
    """Return ``name`` if it is usable as a folder name, else raise RecordingError."""
    if not isinstance(name, str) or not name or name in (".", ".."):
        raise RecordingError(f"{what} {name!r}: expected a non-empty string")
    if "/" in name or "\\" in name or name.startswith(".") or name != name.strip():
        raise RecordingError(
            f"{what} {name!r}: expected no path separators, no leading '.' and no surrounding spaces"
        )
    return name


def normalise_segments(segments: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Segments with legacy driver names (``LEGACY_DRIVER_NAMES``) replaced by today's.

    Args:
        segments: recording.json ``segments`` (each a dict with an optional ``driver``).

    Returns:
        a new list; segments that needed no change are the same objects.
    """
    out = []
    for seg in segments:
        driver = seg.get("driver") if isinstance(seg, dict) else None
        if isinstance(driver, str) and driver in LEGACY_DRIVER_NAMES:
            seg = {**seg, "driver": LEGACY_DRIVER_NAMES[driver]}
        out.append(seg)
    return out


def format_float(x: float) -> str:
    """Shortest text that reads back as exactly the same float64 (Python's repr)."""
    return repr(float(x))


def write_stream_csv(path: Path, t: np.ndarray, values: np.ndarray, columns: list[str]) -> None:
    """Write ``t`` (N,) and ``values`` (N, C) as CSV with header ``t,<columns>``.

    Floats use the shortest round-trip representation, so the same arrays always give the
    same bytes and reading gives the same float64 values back.
    """
    lines = [",".join(["t", *columns])]
    data = np.column_stack([t, values]).tolist()
    lines.extend(",".join(map(repr, row)) for row in data)
    write_text(path, "\n".join(lines) + "\n")


def read_text(path: Path, label: str) -> str:
    """The text of a UTF-8 file (a leading byte-order mark is dropped).

    Raises:
        RecordingError naming ``label``, the file, and the line and byte offset of the first
        byte that is not UTF-8 (a binary file, or text in another encoding).
    """
    data = path.read_bytes()
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        raise RecordingError(
            f"{label}: file {path} line {line}: not UTF-8 text (byte 0x{data[e.start]:02x} at "
            f"offset {e.start}: {e.reason})"
        ) from None


def read_stream_csv(path: Path, label: str) -> tuple[list[str], np.ndarray]:
    """Read a stream CSV; returns (header names, (N, 1 + C) float64 array).

    Raises:
        RecordingError naming ``label`` (e.g. "recording 'r1': stream 'imu'") and the
        problem when the file is missing, empty, not UTF-8 text (naming the line) or not a
        rectangular table of numbers.
    """
    if not path.is_file():
        raise RecordingError(f"{label}: file {path} is missing")
    lines = read_text(path, label).splitlines()
    header = lines[0].strip() if lines else ""
    if not header:
        raise RecordingError(f"{label}: file {path} is empty (expected a header 't,...')")
    names = header.split(",")
    try:
        data = np.loadtxt(lines[1:], delimiter=",", dtype=np.float64, ndmin=2)
    except ValueError as e:
        raise RecordingError(f"{label}: file {path} is not a table of numbers: {e}") from e
    if data.size == 0:
        data = np.zeros((0, len(names)))
    if data.shape[1] != len(names):
        raise RecordingError(
            f"{label}: file {path} has {data.shape[1]} values per row, header names {len(names)}"
        )
    return names, data


def to_jsonable(obj: Any) -> Any:
    """Convert numpy arrays/scalars (and tuples) inside ``obj`` to plain JSON types."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, Path):
        return str(obj)
    return obj


def dump_json(obj: Any) -> str:
    """Deterministic JSON text: insertion order kept, 2-space indent, lists of numbers (and
    matrices) on one line, trailing newline."""
    return _dump(to_jsonable(obj), 0) + "\n"


def _is_leaf_list(obj: Any) -> bool:
    return isinstance(obj, list) and all(
        not isinstance(v, (dict, list))
        or (isinstance(v, list) and all(not isinstance(w, (dict, list)) for w in v))
        for v in obj
    )


def _dump(obj: Any, level: int) -> str:
    pad, inner = "  " * level, "  " * (level + 1)
    if isinstance(obj, dict):
        if not obj:
            return "{}"
        items = [f"{inner}{json.dumps(str(k))}: {_dump(v, level + 1)}" for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(obj, list):
        if _is_leaf_list(obj):
            return json.dumps(obj, allow_nan=True, separators=(", ", ": "))
        items = [f"{inner}{_dump(v, level + 1)}" for v in obj]
        return "[\n" + ",\n".join(items) + "\n" + pad + "]"
    return json.dumps(obj, allow_nan=True)


def read_json(path: Path, label: str) -> Any:
    """Read a JSON file, raising RecordingError naming ``label`` and the file on failure."""
    if not path.is_file():
        raise RecordingError(f"{label}: file {path} is missing")
    text = read_text(path, label)
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise RecordingError(f"{label}: file {path} is not valid JSON: {e}") from e


def read_rgb(path: Path, label: str) -> np.ndarray:
    """(H, W, 3) uint8 RGB from a PNG/JPEG file; RecordingError naming the file if unreadable."""
    if not path.is_file():
        raise RecordingError(f"{label}: rgb file {path} is missing")
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise RecordingError(f"{label}: rgb file {path} is unreadable (not a valid image)")
    if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3:
        raise RecordingError(
            f"{label}: rgb file {path} holds {img.shape} {img.dtype}, expected (H, W, 3) uint8"
        )
    return np.ascontiguousarray(img[:, :, ::-1])


def read_depth(path: Path, fmt: str, label: str) -> np.ndarray:
    """(H, W) float32 depth in metres (NaN = no return) from a png16_mm or npy_f16 file."""
    if not path.is_file():
        raise RecordingError(f"{label}: depth file {path} is missing")
    if fmt == "png16_mm":
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise RecordingError(f"{label}: depth file {path} is unreadable (not a valid PNG)")
        if img.dtype != np.uint16 or img.ndim != 2:
            raise RecordingError(
                f"{label}: depth file {path} holds {img.shape} {img.dtype}, expected (H, W) uint16"
            )
        d = img.astype(np.float32) * np.float32(DEPTH_PNG_SCALE_M)
        d[img == 0] = np.nan
        return d
    try:
        arr = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as e:
        raise RecordingError(f"{label}: depth file {path} is unreadable: {e}") from e
    if arr.dtype != np.float16 or arr.ndim != 2:
        raise RecordingError(
            f"{label}: depth file {path} holds {arr.shape} {arr.dtype}, expected (H, W) float16"
        )
    return arr.astype(np.float32)
