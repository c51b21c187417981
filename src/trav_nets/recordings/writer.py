"""Atomic writer of recordings.

Everything is written into ``<out_dir>/.tmp-<name>-<pid>@<host>/`` and renamed to
``<out_dir>/<name>`` by ``close()``, after the result has been validated. A process that dies
half-way leaves only a ``.tmp-*`` folder, which readers and ``list_recordings`` never accept;
the writer's pid and host in its name let ``stale_writer_folders`` tell such leftovers from
the folders of writers still running (on this machine or, on a shared disk, on another).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import os
import shutil
import socket
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from trav_nets.recordings.format import (
    CALIBRATION_JSON,
    DEPTH_FORMATS,
    DEPTH_PNG_SCALE_M,
    FORMAT_NAME,
    FORMAT_VERSION,
    OLD_PREFIX,
    OUTCOMES,
    RECORDING_JSON,
    RGB_FORMATS,
    STANDARD_STREAMS,
    TMP_PREFIX,
    RecordingError,
    check_name,
    dump_json,
    format_float,
    npz_bytes,
    to_jsonable,
    write_bytes,
    write_stream_csv,
    write_text,
)
from trav_nets.recordings.targets import check_recording_target
from trav_nets.recordings.validate import repair_recording, repairable, validate_recording

TRUTH_ARRAYS = {
    "heights": np.float32,
    "heights_macro": np.float32,
    "class_map": np.uint8,
    "obstacle_map": np.uint8,
}


def writer_tag() -> str:
    """``<pid>@<host>`` of this process: the suffix of its writers' temporary folders (a host
    name holds no ``@``, so the tag is read back from the right whatever the recording name)."""
    return f"{os.getpid()}@{socket.gethostname()}"


@dataclass(frozen=True)
class WriterFolder:
    """A temporary (``.tmp-``) or replaced (``.old-``) folder a writer left in ``out_dir``.

    Attributes:
        path: the folder.
        name: the recording it belongs to.
        pid: the writer's process id (None for a name without one).
        host: the writer's host name (None in the names older writers gave, ``.tmp-<name>-<pid>``).
        stale: the writer is known to be dead: on this host and its pid is not running.
        size_bytes: bytes of the files inside.
    """

    path: Path
    name: str
    pid: int | None
    host: str | None
    stale: bool
    size_bytes: int


def writer_folders(out_dir: str | Path) -> list[WriterFolder]:
    """The ``.tmp-*`` / ``.old-*`` writer folders in ``out_dir``, sorted by name.

    A folder is stale when its writer ran on this host and that process is gone (a zombie
    counts as gone); the folder of a live writer, of another host or without a readable
    pid is never stale, since its writer may still be using it.
    """
    out_dir = Path(out_dir)
    if not out_dir.is_dir():
        return []
    here = socket.gethostname()
    found = []
    for sub in sorted(out_dir.iterdir()):
        prefix = next((p for p in (TMP_PREFIX, OLD_PREFIX) if sub.name.startswith(p)), None)
        if prefix is None or not sub.is_dir() or sub.is_symlink():
            continue
        rest, host = sub.name[len(prefix) :], None
        if "@" in rest:
            rest, host = rest.rsplit("@", 1)
        name, _, pid_text = rest.rpartition("-")
        pid = int(pid_text) if pid_text.isdigit() and name else None
        stale = host == here and pid is not None and not _process_running(pid)
        found.append(WriterFolder(sub, name or rest, pid, host, stale, _folder_bytes(sub)))
    return found


def _process_running(pid: int) -> bool:
    """Whether process ``pid`` exists on this host and is not a zombie."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:  # no /proc (not Linux): kill(0) is all we know
        return True
    return stat.rpartition(")")[2].split()[0] != "Z"


def _folder_bytes(folder: Path) -> int:
    total = 0
    for root, _, files in os.walk(folder):
        for f in files:
            with contextlib.suppress(OSError):  # removed meanwhile
                total += os.lstat(os.path.join(root, f)).st_size
    return total


def encode_depth(depth_m: np.ndarray, fmt: str) -> np.ndarray:
    """Depth (H, W) metres -> stored array: uint16 mm (0 = no return) or float16 metres (NaN = none).

    Non-finite, non-positive and (for png16_mm) out-of-range (> 65.535 m) depths become
    "no return".
    """
    d = np.asarray(depth_m, dtype=np.float64)
    valid = np.isfinite(d) & (d > 0)
    if fmt == "png16_mm":
        mm = np.rint(np.where(valid, d, 0.0) / DEPTH_PNG_SCALE_M)
        mm[(mm > 65535) | ~valid] = 0
        return mm.astype(np.uint16)
    return np.where(valid, d, np.nan).astype(np.float16)


class RecordingWriter:
    """Write one recording atomically.

    Example:
        with RecordingWriter(out_dir, "r0001", robot=robot, source="sim") as w:
            w.set_calibration(camera=cam, imu={"T_base_imu": T, "rate_hz": 200.0})
            w.add_stream("imu", t, values, rate_hz=200.0)
            w.add_frame(t0, rgb, depth)
        # renamed to out_dir/r0001 on leaving the block; removed on an exception

    Args:
        out_dir: folder that will hold the recording folder.
        name: recording (folder) name.
        robot: robot description (name, wheel_radius_m, track_m, wheelbase_m, mass_kg, footprint_m, ...).
        source: where the data comes from: "sim", "ros2_bag", "ros1_bag", "borealtc", ...
        meta: free-form metadata (world name/seed, lighting, sim parameters).
        overwrite: replace an existing recording of that name (atomically, on close).
        rgb_format: "png" (lossless) or "jpg".
        depth_format: "png16_mm" (uint16 millimetres) or "npy_f16" (float16 metres).
        jpeg_quality: JPEG quality 0-100 when rgb_format is "jpg".
        created_utc: ISO-8601 creation time; default now. Pass a fixed value for byte-identical
            recording.json files from identical inputs.
        validate: validate the finished recording before it is renamed into place.
    """

    def __init__(
        self,
        out_dir: str | Path,
        name: str,
        robot: dict[str, Any],
        source: str = "sim",
        meta: dict[str, Any] | None = None,
        *,
        overwrite: bool = False,
        rgb_format: str = "png",
        depth_format: str = "png16_mm",
        jpeg_quality: int = 95,
        created_utc: str | None = None,
        validate: bool = True,
    ):
        self.name = check_name(name)
        self.out_dir = Path(out_dir)
        self.final_path = self.out_dir / self.name
        if not isinstance(robot, dict) or "name" not in robot:
            raise RecordingError(
                f"recording {name!r}: robot must be a dict with at least 'name', got {robot!r}"
            )
        if rgb_format not in RGB_FORMATS:
            raise RecordingError(
                f"recording {name!r}: rgb_format {rgb_format!r}, expected one of {RGB_FORMATS}"
            )
        if depth_format not in DEPTH_FORMATS:
            raise RecordingError(
                f"recording {name!r}: depth_format {depth_format!r}, expected one of {DEPTH_FORMATS}"
            )
        self.overwrite = overwrite
        self._check_target()
        self.robot = to_jsonable(dict(robot))
        self.source = str(source)
        self.meta = to_jsonable(dict(meta or {}))
        self.rgb_format = rgb_format
        self.depth_format = depth_format
        self.jpeg_quality = int(jpeg_quality)
        self.created_utc = created_utc or _dt.datetime.now(_dt.timezone.utc).strftime(
            "%Y-%m-%dT%H:%M:%SZ"
        )
        self.validate = validate
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.tmp_path = self.out_dir / f"{TMP_PREFIX}{self.name}-{writer_tag()}"
        if self.tmp_path.exists():
            shutil.rmtree(self.tmp_path)  # left by an earlier writer of this process that died
        (self.tmp_path / "streams").mkdir(parents=True)
        self._streams: dict[str, dict[str, Any]] = {}
        self._calibration: dict[str, Any] | None = None
        self._frames: list[tuple[int, float, str, str]] = []
        self._frame_shape: tuple[int, int] | None = None
        self._frame_has_depth: bool | None = None
        self._segments: list[dict[str, Any]] = []
        self._outcome = "unknown"
        self._has_truth = False
        self._closed = False
        self.repair_report: dict[str, dict[str, int]] = {}
        self.extra_fields: dict[
            str, Any
        ] = {}  # further top-level recording.json fields (e.g. imported_from)

    # ------------------------------------------------------------------ helpers
    def _label(self) -> str:
        return f"recording {self.name!r}"

    def _check_target(self) -> None:
        # overwrite replaces a recording written by trav_nets, never another folder or a file
        check_recording_target(self.final_path, self._label(), self.overwrite)

    def _check_open(self) -> None:
        if self._closed:
            raise RecordingError(f"{self._label()}: the writer is already closed")

    # ------------------------------------------------------------------ content
    def set_calibration(
        self,
        camera: dict[str, Any] | None = None,
        imu: dict[str, Any] | None = None,
        gravity_m_s2: float = 9.81,
        **extra: Any,
    ) -> None:
        """Set calibration.json.

        Args:
            camera: {"width", "height", "K" (3x3), "T_base_cam" (4x4), optional "distortion_model"
                (default "plumb_bob"), "D" (default 5 zeros), "rate_hz", "depth_scale_m"
                (default 0.001)} or None for a recording without camera.
            imu: {"T_base_imu" (4x4), "rate_hz"}; T_base_imu defaults to identity.
            gravity_m_s2: magnitude of gravity.
            **extra: further sections, e.g. ``bumper={"force_threshold_n": 5.0}``.
        """
        self._check_open()
        label = f"{self._label()}: calibration"
        cal: dict[str, Any] = {}
        if camera is not None:
            camera = dict(camera)
            for key in ("width", "height", "K", "T_base_cam"):
                if key not in camera:
                    raise RecordingError(f"{label}: camera field {key!r} missing")
            _check_matrix(camera["K"], (3, 3), f"{label}: camera.K")
            _check_matrix(camera["T_base_cam"], (4, 4), f"{label}: camera.T_base_cam")
            camera.setdefault("distortion_model", "plumb_bob")
            camera.setdefault("D", [0.0] * 5)
            camera.setdefault("depth_scale_m", DEPTH_PNG_SCALE_M)
            camera["width"], camera["height"] = int(camera["width"]), int(camera["height"])
        cal["camera"] = camera
        imu = dict(imu or {})
        imu.setdefault("T_base_imu", np.eye(4))
        _check_matrix(imu["T_base_imu"], (4, 4), f"{label}: imu.T_base_imu")
        cal["imu"] = imu
        cal["gravity_m_s2"] = float(gravity_m_s2)
        cal.update(extra)
        self._calibration = to_jsonable(cal)

    def add_stream(
        self,
        name: str,
        t: np.ndarray,
        values: np.ndarray,
        columns: list[str] | None = None,
        units: list[str] | None = None,
        frame: str | None = None,
        rate_hz: float | None = None,
    ) -> None:
        """Write a time-stamped stream to ``streams/<name>.csv``.

        Args:
            name: stream name; the standard names (pose, odometry, imu, wheels, bumper, cmd,
                motors) have fixed columns, units and frame, filled in when omitted.
            t: (N,) float64 timestamps, seconds, strictly increasing.
            values: (N, C) float64 values.
            columns, units: C names and unit strings (required for non-standard streams).
            frame: frame the values are expressed in.
            rate_hz: nominal rate; default (N - 1) / duration.
        """
        self._check_open()
        check_name(name, "stream name")
        label = f"{self._label()}: stream {name!r}"
        if name in self._streams:
            raise RecordingError(f"{label}: added twice")
        t = np.asarray(t, dtype=np.float64)
        values = np.asarray(values, dtype=np.float64)
        if values.ndim == 1:
            values = values[:, None]
        if t.ndim != 1 or values.ndim != 2 or values.shape[0] != t.shape[0]:
            raise RecordingError(
                f"{label}: expected t (N,) and values (N, C), got {t.shape} and {values.shape}"
            )
        schema = STANDARD_STREAMS.get(name)
        if schema is not None:
            if columns is not None and tuple(columns) != schema.columns:
                raise RecordingError(
                    f"{label}: columns {list(columns)}, expected {list(schema.columns)}"
                )
            columns = list(schema.columns)
            units = list(units) if units is not None else list(schema.units)
            frame = frame if frame is not None else schema.frame
        if columns is None or units is None:
            raise RecordingError(
                f"{label}: columns and units are required for a non-standard stream"
            )
        columns, units = [str(c) for c in columns], [str(u) for u in units]
        if len(columns) != values.shape[1] or len(units) != values.shape[1]:
            raise RecordingError(
                f"{label}: values have {values.shape[1]} columns but {len(columns)} column names "
                f"and {len(units)} units were given"
            )
        if len(set(columns)) != len(columns) or "t" in columns:
            raise RecordingError(f"{label}: column names {columns} must be unique and not 't'")
        if rate_hz is None:
            span = float(t[-1] - t[0]) if t.size > 1 else 0.0
            rate_hz = (t.size - 1) / span if span > 0 else 0.0
        rel = f"streams/{name}.csv"
        write_stream_csv(self.tmp_path / rel, t, values, columns)
        self._streams[name] = {
            "file": rel,
            "columns": columns,
            "units": units,
            "frame": frame if frame is not None else "",
            "rate_hz": float(rate_hz),
        }

    def add_frame(self, t: float, rgb: np.ndarray, depth: np.ndarray | None = None) -> int:
        """Write one camera frame now; returns its index.

        Args:
            t: timestamp, seconds (strictly increasing over frames).
            rgb: (H, W, 3) uint8 RGB.
            depth: (H, W) float depth along the optical axis, metres; non-finite or <= 0 means
                no return. Either every frame has depth or none has.
        """
        self._check_open()
        label = f"{self._label()}: frame {len(self._frames)}"
        rgb = np.asarray(rgb)
        if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
            raise RecordingError(
                f"{label}: rgb must be (H, W, 3) uint8, got {rgb.shape} {rgb.dtype}"
            )
        params = [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality] if self.rgb_format == "jpg" else []
        ok, buf = cv2.imencode(f".{self.rgb_format}", np.ascontiguousarray(rgb[:, :, ::-1]), params)
        if not ok:
            raise RecordingError(f"{label}: could not encode rgb as {self.rgb_format}")
        return self._write_frame(t, buf.tobytes(), rgb.shape[:2], depth, label)

    def add_frame_encoded(self, t: float, rgb_bytes: bytes, depth: np.ndarray | None = None) -> int:
        """Like ``add_frame`` but with the RGB image already encoded in this writer's rgb_format.

        Used by importers to keep JPEG bytes from a bag unchanged (no second lossy encoding).
        """
        self._check_open()
        label = f"{self._label()}: frame {len(self._frames)}"
        img = cv2.imdecode(np.frombuffer(rgb_bytes, np.uint8), cv2.IMREAD_UNCHANGED)
        sig = b"\x89PNG" if self.rgb_format == "png" else b"\xff\xd8\xff"
        if img is None or img.ndim != 3 or img.shape[2] != 3 or not rgb_bytes.startswith(sig):
            raise RecordingError(f"{label}: rgb bytes are not a 3-channel {self.rgb_format} image")
        return self._write_frame(t, bytes(rgb_bytes), img.shape[:2], depth, label)

    def _write_frame(
        self,
        t: float,
        rgb_bytes: bytes,
        shape: tuple[int, int],
        depth: np.ndarray | None,
        label: str,
    ) -> int:
        index = len(self._frames)
        if self._frame_shape is None:
            self._frame_shape = tuple(shape)
            self._frame_has_depth = depth is not None
        elif tuple(shape) != self._frame_shape:
            raise RecordingError(
                f"{label}: rgb shape {tuple(shape)}, earlier frames {self._frame_shape}"
            )
        if (depth is not None) != self._frame_has_depth:
            raise RecordingError(
                f"{label}: depth given for some frames only (frame 0 set the rule)"
            )
        t = float(t)
        if not np.isfinite(t) or (self._frames and t <= self._frames[-1][1]):
            prev = self._frames[-1][1] if self._frames else None
            raise RecordingError(
                f"{label}: timestamp {t!r} not finite or not after the previous {prev!r}"
            )
        depth_stored = None
        if depth is not None:
            depth = np.asarray(depth)
            if depth.shape != self._frame_shape:
                raise RecordingError(f"{label}: depth shape {depth.shape}, rgb {self._frame_shape}")
            depth_stored = encode_depth(depth, self.depth_format)
        frames_dir = self.tmp_path / "frames"
        rgb_rel = f"rgb/{index:06d}.{self.rgb_format}"
        (frames_dir / "rgb").mkdir(parents=True, exist_ok=True)
        (frames_dir / rgb_rel).write_bytes(rgb_bytes)
        depth_rel = ""
        if depth_stored is not None:
            (frames_dir / "depth").mkdir(parents=True, exist_ok=True)
            if self.depth_format == "png16_mm":
                depth_rel = f"depth/{index:06d}.png"
                ok, buf = cv2.imencode(".png", depth_stored)
                if not ok:
                    raise RecordingError(f"{label}: could not encode depth as 16-bit PNG")
                (frames_dir / depth_rel).write_bytes(buf.tobytes())
            else:
                depth_rel = f"depth/{index:06d}.npy"
                np.save(frames_dir / depth_rel, depth_stored, allow_pickle=False)
        self._frames.append((index, t, rgb_rel, depth_rel))
        return index

    def set_segments(self, segments: list[dict[str, Any]]) -> None:
        """Set the drive's segments: dicts with t_start, t_end, driver, outcome (+ free fields)."""
        self._check_open()
        out = []
        for i, seg in enumerate(segments):
            seg = dict(seg)
            label = f"{self._label()}: segment {i}"
            for key in ("t_start", "t_end"):
                if key not in seg:
                    raise RecordingError(f"{label}: field {key!r} missing")
            seg.setdefault("index", i)
            seg.setdefault("driver", "unknown")
            seg.setdefault("outcome", "unknown")
            if seg["outcome"] not in OUTCOMES:
                raise RecordingError(
                    f"{label}: outcome {seg['outcome']!r}, expected one of {OUTCOMES}"
                )
            if not float(seg["t_start"]) <= float(seg["t_end"]):
                raise RecordingError(
                    f"{label}: t_start {seg['t_start']} after t_end {seg['t_end']}"
                )
            ordered = {k: seg.pop(k) for k in ("index", "t_start", "t_end", "driver", "outcome")}
            ordered.update(seg)
            out.append(ordered)
        self._segments = to_jsonable(out)

    def set_outcome(self, outcome: str) -> None:
        """Set the overall outcome: one of reached, stuck, capsized, timeout, unknown."""
        self._check_open()
        if outcome not in OUTCOMES:
            raise RecordingError(
                f"{self._label()}: outcome {outcome!r}, expected one of {OUTCOMES}"
            )
        self._outcome = outcome

    def update_meta(self, **fields: Any) -> None:
        """Add or replace fields of the free-form ``meta`` dict."""
        self._check_open()
        self.meta.update(to_jsonable(fields))

    def set_truth(
        self,
        heights: np.ndarray,
        heights_macro: np.ndarray,
        class_map: np.ndarray,
        obstacle_map: np.ndarray,
        resolution_m: float,
        origin_xy: tuple[float, float],
        classes: dict[int, str],
        obstacles: list[Any] | None = None,
        world: dict[str, Any] | None = None,
    ) -> None:
        """Write ``truth/`` (simulation only).

        Args:
            heights, heights_macro: (H, W) terrain heights, metres; ``heights[i, j]`` is at
                world x = origin_x + j * resolution_m, y = origin_y + i * resolution_m.
            class_map: (H, W) terrain-class ids (keys of ``classes``).
            obstacle_map: (H, W) 0 free, 1 rigid, 2 compliant.
            resolution_m: cell size, metres.
            origin_xy: world coordinates of the centre of cell [0, 0].
            classes: class id -> class name.
            obstacles: free-form obstacle descriptions.
            world: {"name", "seed", "config"}.
        """
        self._check_open()
        label = f"{self._label()}: truth"
        arrays = {
            "heights": heights,
            "heights_macro": heights_macro,
            "class_map": class_map,
            "obstacle_map": obstacle_map,
        }
        shape = np.shape(heights)
        out = {}
        for key, dtype in TRUTH_ARRAYS.items():
            a = np.asarray(arrays[key])
            if a.ndim != 2 or a.shape != shape:
                raise RecordingError(
                    f"{label}: {key} has shape {a.shape}, expected 2-D {shape} like heights"
                )
            if np.issubdtype(dtype, np.integer) and a.size and (a.min() < 0 or a.max() > 255):
                raise RecordingError(f"{label}: {key} values outside uint8 range [0, 255]")
            out[key] = a.astype(dtype)
        unknown = set(np.unique(out["class_map"]).tolist()) - {int(k) for k in classes}
        if unknown:
            raise RecordingError(
                f"{label}: class_map holds ids {sorted(unknown)} missing from classes {classes}"
            )
        (self.tmp_path / "truth").mkdir(exist_ok=True)
        write_bytes(self.tmp_path / "truth" / "world.npz", npz_bytes(out))
        info = {
            "resolution_m": float(resolution_m),
            "origin_xy": [float(origin_xy[0]), float(origin_xy[1])],
            "classes": {
                str(int(k)): str(v) for k, v in sorted(classes.items(), key=lambda kv: int(kv[0]))
            },
            "obstacles": obstacles or [],
            "world": world or {},
        }
        write_text(self.tmp_path / "truth" / "world.json", dump_json(info))
        self._has_truth = True

    # ------------------------------------------------------------------ finish
    def recording_json(self) -> dict[str, Any]:
        """The recording.json content as it will be written."""
        frames: dict[str, Any] = {"count": len(self._frames), "rgb": None, "depth": None}
        if self._frames:
            frames["rgb"] = {"format": self.rgb_format}
            if self._frame_has_depth:
                frames["depth"] = {"format": self.depth_format}
        return {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "name": self.name,
            "source": self.source,
            "created_utc": self.created_utc,
            "robot": self.robot,
            "streams": self._streams,
            "frames": frames,
            "segments": self._segments,
            "outcome": self._outcome,
            "truth": self._has_truth,
            "meta": self.meta,
            **to_jsonable(self.extra_fields),
        }

    def close(self, repair: bool = False, max_removed_fraction: float = 0.01) -> Path:
        """Finish the recording: write the index files, validate, rename into place.

        Args:
            repair: before validating, remove bad stream samples with ``repair_recording``
                (the counts are in ``self.repair_report`` and in recording.json meta.repairs).
            max_removed_fraction: passed to ``repair_recording``.

        Returns:
            the final recording folder ``out_dir/name``.

        Raises:
            RecordingError: calibration not set, the recording fails validation (the temporary
                folder is then removed), or the target exists and overwrite is False.
        """
        self._check_open()
        if self._calibration is None:
            self.abort()
            raise RecordingError(
                f"{self._label()}: set_calibration() was never called (calibration missing)"
            )
        try:
            if self._frames:
                lines = ["index,t,rgb,depth"]
                lines += [f"{i},{format_float(t)},{r},{d}" for i, t, r, d in self._frames]
                write_text(self.tmp_path / "frames" / "frames.csv", "\n".join(lines) + "\n")
            write_text(self.tmp_path / CALIBRATION_JSON, dump_json(self._calibration))
            write_text(self.tmp_path / RECORDING_JSON, dump_json(self.recording_json()))
            if repair:
                self.repair_report = repair_recording(
                    self.tmp_path, max_removed_fraction=max_removed_fraction, name=self.name
                )
            if self.validate:
                validate_recording(self.tmp_path, decode_frames=False, name=self.name)
            self._check_target()
            if self.final_path.exists():
                old = self.out_dir / f"{OLD_PREFIX}{self.name}-{writer_tag()}"
                os.replace(self.final_path, old)
                os.replace(self.tmp_path, self.final_path)
                shutil.rmtree(old)
            else:
                try:
                    os.replace(self.tmp_path, self.final_path)
                except OSError as e:  # another process renamed its recording into place first
                    raise RecordingError(
                        f"{self._label()}: cannot rename into {self.final_path} ({e}); "
                        "was it written by another process at the same time?"
                    ) from e
        except BaseException:
            self.abort()
            raise
        self._closed = True
        return self.final_path

    def close_import(self, what: str, repair: bool, max_removed_fraction: float) -> Path:
        """``close`` for importers: a validation failure names the import (``what``) and, without
        ``repair``, says how to remove the bad samples when repair would fix some."""
        try:
            return self.close(repair=repair, max_removed_fraction=max_removed_fraction)
        except RecordingError as e:
            hint = (
                "\nImport again with repair (--repair) to remove bad samples, with a count."
                if not repair and repairable(e.problems)
                else ""
            )
            raise RecordingError(f"{what}: imported data is invalid: {e}{hint}", e.problems) from e

    def abort(self) -> None:
        """Remove the temporary folder; nothing is left behind."""
        self._closed = True
        if self.tmp_path.exists():
            shutil.rmtree(self.tmp_path, ignore_errors=True)

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:
            self.abort()
        elif not self._closed:
            self.close()


def _check_matrix(m: Any, shape: tuple[int, int], label: str) -> None:
    a = np.asarray(m, dtype=np.float64)
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise RecordingError(
            f"{label}: expected a finite {shape[0]}x{shape[1]} matrix, got shape {a.shape}"
        )
