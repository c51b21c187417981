"""Lazy reader of recordings: streams are parsed on first use, frames decoded on access."""

from __future__ import annotations

import json
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, overload

import numpy as np

from trav_nets.geometry import PinholeCamera, interpolate_poses, quat_to_matrix
from trav_nets.geometry.grid import Grid2D
from trav_nets.recordings.format import (
    CALIBRATION_JSON,
    FORMAT_NAME,
    RECORDING_JSON,
    TMP_PREFIX,
    RecordingError,
    normalise_segments,
    read_depth,
    read_json,
    read_rgb,
    read_stream_csv,
    read_text,
)
from trav_nets.recordings.validate import validate_recording


@dataclass(frozen=True)
class Stream:
    """One time-stamped stream.

    Attributes:
        name: stream name.
        t: (N,) float64 timestamps, seconds.
        values: (N, C) float64 values.
        columns: C column names; ``stream["az"]`` is ``values[:, columns.index("az")]``.
        units: C unit strings.
        frame: frame the values are expressed in.
    """

    name: str
    t: np.ndarray
    values: np.ndarray
    columns: tuple[str, ...]
    units: tuple[str, ...]
    frame: str

    def __getitem__(self, column: str | Sequence[str]) -> np.ndarray:
        """(N,) values of one column, or (N, k) for a list of columns."""
        if isinstance(column, str):
            return self.values[:, self._index(column)]
        return self.values[:, [self._index(c) for c in column]]

    def _index(self, column: str) -> int:
        try:
            return self.columns.index(column)
        except ValueError:
            raise KeyError(
                f"stream {self.name!r} has no column {column!r}; columns: {list(self.columns)}"
            ) from None

    def __len__(self) -> int:
        return self.t.shape[0]

    @property
    def duration_s(self) -> float:
        return float(self.t[-1] - self.t[0]) if len(self) > 1 else 0.0


@dataclass(frozen=True)
class Frame:
    """One camera frame; images are read from disk when ``rgb()`` / ``depth()`` are called."""

    index: int
    t: float
    rgb_path: Path
    depth_path: Path | None
    depth_format: str | None
    label: str

    def rgb(self) -> np.ndarray:
        """(H, W, 3) uint8 RGB."""
        return read_rgb(self.rgb_path, self.label)

    def depth(self) -> np.ndarray | None:
        """(H, W) float32 metres along the optical axis, NaN where there is no return; None without depth."""
        if self.depth_path is None:
            return None
        return read_depth(self.depth_path, self.depth_format or "png16_mm", self.label)


class FrameSequence(Sequence):
    """Lazy sequence of frames: ``len(frames)``, ``frames[i]``, iteration, ``frames.t``."""

    def __init__(self, rec_path: Path, label: str, info: dict[str, Any]):
        self._dir = rec_path / "frames"
        self._label = label
        self._count = int(info.get("count", 0))
        depth = info.get("depth")
        self._depth_format = depth.get("format") if depth else None
        self._rows: list[tuple[int, float, str, str]] | None = None

    def _load(self) -> list[tuple[int, float, str, str]]:
        if self._rows is None:
            rows: list[tuple[int, float, str, str]] = []
            if self._count:
                path = self._dir / "frames.csv"
                if not path.is_file():
                    raise RecordingError(f"{self._label}: frames file {path} is missing")
                lines = read_text(path, self._label).splitlines()
                if not lines or lines[0].strip() != "index,t,rgb,depth":
                    raise RecordingError(
                        f"{self._label}: {path} header must be 'index,t,rgb,depth'"
                    )
                for n, line in enumerate(lines[1:], start=2):
                    parts = line.split(",")
                    if len(parts) != 4:
                        raise RecordingError(
                            f"{self._label}: {path} line {n}: expected 4 fields, got {len(parts)}"
                        )
                    try:
                        rows.append((int(parts[0]), float(parts[1]), parts[2], parts[3]))
                    except ValueError as e:
                        raise RecordingError(f"{self._label}: {path} line {n}: {e}") from e
            self._rows = rows
        return self._rows

    def __len__(self) -> int:
        return len(self._load())

    @overload
    def __getitem__(self, i: int) -> Frame: ...
    @overload
    def __getitem__(self, i: slice) -> list[Frame]: ...
    def __getitem__(self, i):
        rows = self._load()
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(rows)))]
        index, t, rgb, depth = rows[i]
        return Frame(
            index=index,
            t=t,
            rgb_path=self._dir / rgb,
            depth_path=self._dir / depth if depth else None,
            depth_format=self._depth_format,
            label=f"{self._label}: frame {index}",
        )

    def __iter__(self) -> Iterator[Frame]:
        for i in range(len(self)):
            yield self[i]

    @property
    def t(self) -> np.ndarray:
        """(N,) frame timestamps, seconds."""
        return np.array([r[1] for r in self._load()], dtype=np.float64)


class Truth:
    """The ``truth/`` part of a simulated recording; arrays are loaded on first access.

    ``heights[i, j]`` is at world x = origin_x + j * resolution_m, y = origin_y + i * resolution_m.
    """

    def __init__(self, path: Path, label: str):
        self.path = path
        self._label = f"{label}: truth"
        info = read_json(path / "world.json", self._label)
        try:
            self.resolution_m = float(info["resolution_m"])
            self.origin_xy = (float(info["origin_xy"][0]), float(info["origin_xy"][1]))
            self.classes = {int(k): str(v) for k, v in info["classes"].items()}
        except (KeyError, TypeError, ValueError, IndexError) as e:
            raise RecordingError(
                f"{self._label}: {path / 'world.json'} needs resolution_m, origin_xy [x, y] and classes {{id: name}}: {e!r}"
            ) from e
        self.obstacles = info.get("obstacles", [])
        self.world = info.get("world", {})
        self._arrays: dict[str, np.ndarray] | None = None

    def _load(self) -> dict[str, np.ndarray]:
        if self._arrays is None:
            f = self.path / "world.npz"
            try:
                with np.load(f, allow_pickle=False) as z:
                    self._arrays = {k: z[k] for k in z.files}
            except (OSError, ValueError, EOFError) as e:
                raise RecordingError(f"{self._label}: {f} is missing or unreadable: {e}") from e
            for key in ("heights", "heights_macro", "class_map", "obstacle_map"):
                if key not in self._arrays:
                    raise RecordingError(f"{self._label}: {f} has no array {key!r}")
        return self._arrays

    @property
    def heights(self) -> np.ndarray:
        """(H, W) float32 terrain heights, metres."""
        return self._load()["heights"]

    @property
    def heights_macro(self) -> np.ndarray:
        """(H, W) float32 large-scale terrain heights (without micro-relief), metres."""
        return self._load()["heights_macro"]

    @property
    def class_map(self) -> np.ndarray:
        """(H, W) uint8 terrain-class ids."""
        return self._load()["class_map"]

    @property
    def obstacle_map(self) -> np.ndarray:
        """(H, W) uint8: 0 free, 1 rigid, 2 compliant."""
        return self._load()["obstacle_map"]

    @property
    def grid(self) -> Grid2D:
        """The truth arrays' grid (``trav_nets.geometry.Grid2D``)."""
        return Grid2D(self.resolution_m, self.origin_xy, self.class_map.shape)

    def cell_of(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Nearest cell (i, j) of world points and a mask of the points inside the map."""
        return self.grid.cell_of(x, y)

    def class_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Terrain-class id of the cell under world points (x, y); -1 outside the map. int64, shape of x."""
        i, j, inside = self.cell_of(x, y)
        return np.where(inside, self.class_map[i, j].astype(np.int64), -1)

    def height_at(self, x: np.ndarray, y: np.ndarray, macro: bool = False) -> np.ndarray:
        """Bilinearly interpolated terrain height (m) at world points; NaN outside the map."""
        h = self.heights_macro if macro else self.heights
        return self.grid.bilinear(h, x, y, outside="nan")


class Recording:
    """A recording on disk. Use ``open_recording(path)``.

    Attributes:
        path: the recording folder.
        meta: the recording.json dict.
        calibration: the calibration.json dict.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if self.path.name.startswith(TMP_PREFIX):
            raise RecordingError(
                f"recording folder {self.path}: a temporary, incomplete recording (writer not closed)"
            )
        if not (self.path / RECORDING_JSON).is_file():
            raise RecordingError(
                f"recording folder {self.path}: no {RECORDING_JSON} (not a recording, or incomplete)"
            )
        label = f"recording {self.path.name!r}"
        self.meta: dict[str, Any] = read_json(self.path / RECORDING_JSON, label)
        if not isinstance(self.meta, dict) or self.meta.get("format") != FORMAT_NAME:
            raise RecordingError(
                f"{label}: {self.path / RECORDING_JSON} field 'format' must be {FORMAT_NAME!r}"
            )
        self.name: str = str(self.meta.get("name", self.path.name))
        self.label = f"recording {self.name!r}"
        cal_path = self.path / CALIBRATION_JSON
        if not cal_path.is_file():
            raise RecordingError(f"{self.label}: calibration missing ({cal_path})")
        self.calibration: dict[str, Any] = read_json(cal_path, self.label)
        self._streams: dict[str, Stream] = {}

    def __repr__(self) -> str:
        return f"Recording({self.name!r}, path={str(self.path)!r})"

    @property
    def robot(self) -> dict[str, Any]:
        return self.meta.get("robot", {})

    @property
    def source(self) -> str:
        return self.meta.get("source", "unknown")

    @property
    def segments(self) -> list[dict[str, Any]]:
        """recording.json ``segments``, with legacy driver names normalised
        (``format.LEGACY_DRIVER_NAMES``: old ``straight_runs`` reads as ``straight_segments``)."""
        return normalise_segments(self.meta.get("segments", []))

    @property
    def outcome(self) -> str:
        return self.meta.get("outcome", "unknown")

    @property
    def user_meta(self) -> dict[str, Any]:
        """The free-form ``meta`` field of recording.json."""
        return self.meta.get("meta", {})

    def streams(self) -> list[str]:
        """Names of the streams this recording declares."""
        return list(self.meta.get("streams", {}))

    def has_stream(self, name: str) -> bool:
        return name in self.meta.get("streams", {})

    def stream(self, name: str) -> Stream:
        """Read (once, then cached) a stream by name."""
        if name in self._streams:
            return self._streams[name]
        info = self.meta.get("streams", {}).get(name)
        label = f"{self.label}: stream {name!r}"
        if info is None:
            raise RecordingError(f"{label} missing; the recording has streams {self.streams()}")
        header, data = read_stream_csv(self.path / info["file"], label)
        expected = ["t", *info["columns"]]
        if header != expected:
            raise RecordingError(
                f"{label}: file {info['file']} header {header}, recording.json declares {expected}"
            )
        return self._cache_stream(name, data)

    def _cache_stream(self, name: str, data: np.ndarray) -> Stream:
        info = self.meta["streams"][name]
        t, values = np.array(data[:, 0]), np.array(data[:, 1:])
        # cached and shared by every caller: read-only so that nobody edits them for the others
        t.setflags(write=False)
        values.setflags(write=False)
        s = Stream(
            name=name,
            t=t,
            values=values,
            columns=tuple(info["columns"]),
            units=tuple(info.get("units", [""] * len(info["columns"]))),
            frame=str(info.get("frame", "")),
        )
        self._streams[name] = s
        return s

    @cached_property
    def frames(self) -> FrameSequence:
        return FrameSequence(self.path, self.label, self.meta.get("frames", {}) or {})

    @property
    def frame_times(self) -> np.ndarray:
        """(N,) frame timestamps, seconds."""
        return self.frames.t

    @property
    def has_camera(self) -> bool:
        return self.calibration.get("camera") is not None

    def _camera_cal(self) -> dict[str, Any]:
        cam = self.calibration.get("camera")
        if cam is None:
            raise RecordingError(
                f"{self.label}: calibration has no camera (proprioception-only recording)"
            )
        return cam

    @property
    def camera(self) -> PinholeCamera:
        """The camera model, with the plumb_bob distortion ``calibration['camera']['D']``
        when it is not all zero."""
        return PinholeCamera.from_calibration(self._camera_cal())

    @property
    def T_base_cam(self) -> np.ndarray:
        """(4, 4) camera optical frame -> base."""
        return np.asarray(self._camera_cal()["T_base_cam"], dtype=np.float64)

    @property
    def T_base_imu(self) -> np.ndarray:
        """(4, 4) imu frame -> base (identity when not calibrated)."""
        imu = self.calibration.get("imu") or {}
        return np.asarray(imu.get("T_base_imu", np.eye(4)), dtype=np.float64)

    @property
    def gravity_m_s2(self) -> float:
        return float(self.calibration.get("gravity_m_s2", 9.81))

    @property
    def duration_s(self) -> float:
        """Span of all stream and frame timestamps, seconds."""
        t0, t1 = self.time_range()
        return t1 - t0

    def time_range(self) -> tuple[float, float]:
        """(first, last) timestamp over all streams and frames."""
        lo, hi = np.inf, -np.inf
        for name in self.streams():
            t = self.stream(name).t
            if t.size:
                lo, hi = min(lo, t[0]), max(hi, t[-1])
        ft = self.frame_times
        if ft.size:
            lo, hi = min(lo, ft[0]), max(hi, ft[-1])
        return (float(lo), float(hi)) if np.isfinite(lo) else (0.0, 0.0)

    def T_world_base(self, t: float | np.ndarray) -> np.ndarray:
        """Base pose from the pose stream, interpolated at ``t``: (4, 4) for a scalar, (N, 4, 4) for (N,)."""
        pose = self.stream("pose")
        scalar = np.ndim(t) == 0
        try:
            p, q = interpolate_poses(
                pose.t, pose["x", "y", "z"], pose["qw", "qx", "qy", "qz"], np.atleast_1d(t)
            )
        except ValueError as e:
            raise RecordingError(f"{self.label}: stream 'pose': {e}") from e
        T = np.zeros((p.shape[0], 4, 4))
        T[:, :3, :3] = quat_to_matrix(q)
        T[:, :3, 3] = p
        T[:, 3, 3] = 1.0
        return T[0] if scalar else T

    def T_world_cam(self, t: float | np.ndarray) -> np.ndarray:
        """Camera pose T_world_base(t) @ T_base_cam: (4, 4) or (N, 4, 4)."""
        return self.T_world_base(t) @ self.T_base_cam

    @cached_property
    def truth(self) -> Truth | None:
        """World truth (simulation only), or None."""
        if not (self.path / "truth").is_dir():
            return None
        return Truth(self.path / "truth", self.label)


def open_recording(path: str | Path, validate: bool = True) -> Recording:
    """Open a recording folder.

    Args:
        path: the recording folder (holding recording.json).
        validate: run ``validate_recording`` (quick frame checks: files present with a valid
            image signature; use ``validate_recording(path, decode_frames=True)`` to decode all).

    Raises:
        RecordingError naming the recording, item and problem.
    """
    rec = Recording(path)
    if validate:
        validate_recording(rec, decode_frames=False)
    return rec


def list_recordings(folder: str | Path, problems: list[str] | None = None) -> list[Path]:
    """Complete recordings in ``folder`` (or ``[folder]`` if it is one), sorted by name.

    Temporary ``.tmp-*`` / ``.old-*`` folders of writers are ignored. A sub-folder without
    recording.json is not silently skipped: its description is appended to ``problems`` when
    a list is given, else a warning is emitted.
    """
    folder = Path(folder)
    if not folder.exists():
        raise RecordingError(f"{folder}: does not exist")
    if not folder.is_dir():
        raise RecordingError(
            f"{folder}: is a file, expected a recording folder or a folder of recordings"
        )
    if (folder / RECORDING_JSON).is_file():
        return [folder]
    paths = []
    for sub in sorted(folder.iterdir()):
        if not sub.is_dir() or sub.name.startswith("."):
            continue
        if (sub / RECORDING_JSON).is_file():
            paths.append(sub)
        else:
            msg = f"{sub}: not a recording (no {RECORDING_JSON}), skipped"
            if problems is None:
                warnings.warn(msg, stacklevel=2)
            else:
                problems.append(msg)
    return paths


def diff_recordings(a: str | Path, b: str | Path, ignore_created_utc: bool = True) -> list[str]:
    """Relative paths of the files that differ between two recordings (byte comparison).

    For determinism checks: two runs with the same inputs give byte-identical files, except
    recording.json's ``created_utc`` (ignored by default) and ``name``.

    Returns:
        sorted relative paths present in only one of them or with different bytes; [] if equal.
    """
    a, b = Path(a), Path(b)
    fa = {p.relative_to(a).as_posix() for p in a.rglob("*") if p.is_file()}
    fb = {p.relative_to(b).as_posix() for p in b.rglob("*") if p.is_file()}
    out = sorted(fa ^ fb)
    for rel in sorted(fa & fb):
        da, db = (a / rel).read_bytes(), (b / rel).read_bytes()
        if da == db:
            continue
        if rel == RECORDING_JSON and ignore_created_utc:
            ja, jb = json.loads(da), json.loads(db)
            for j in (ja, jb):
                j.pop("created_utc", None)
                j.pop("name", None)
            if ja == jb:
                continue
        out.append(rel)
    return sorted(out)
