"""ROS bag import: any bag rosbags reads (ROS 1 ``.bag``, ROS 2 folders, bare ``.mcap`` /
``.db3`` files) into a recording.

Two passes: the first reads every chosen topic except the images' pixels (streams,
metadata, transforms, CameraInfo, image stamps); the second reads the images and writes the
frames, each rgb image paired with the depth image nearest in time. Bags written by
``export_bag`` carry their recording.json and calibration.json on the metadata topic; bags
from real robots get their calibration from CameraInfo and /tf_static.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from trav_nets.geometry import invert_transform, make_transform
from trav_nets.recordings.bag.messages import (
    ACCEPTED_TYPES,
    DEFAULT_WHEEL_JOINTS,
    METADATA_FORMAT,
    STREAM_TOPIC_PREFIX,
    resolve_frames,
    resolve_topics,
)
from trav_nets.recordings.format import (
    RecordingError,
    check_fraction,
    check_name,
    check_positive,
)
from trav_nets.recordings.targets import check_output_folder, check_recording_target
from trav_nets.recordings.writer import RecordingWriter


@dataclass
class ImportResult:
    """What an import wrote and what it noticed.

    Attributes:
        path: the recording folder written.
        notes: human-readable notes (topics missing from the bag, topics ignored, frames
            without depth, messages sorted, assumptions made); also in recording.json
            ``imported_from.notes``.
        repair_report: samples removed by ``repair=True`` per stream.
    """

    path: Path
    notes: list[str] = field(default_factory=list)
    repair_report: dict[str, dict[str, int]] = field(default_factory=dict)


def _stamp_ns(msg: Any, log_ns: int) -> int:
    header = getattr(msg, "header", None)
    if header is None:
        return int(log_ns)
    ns = int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)
    return ns if ns > 0 else int(log_ns)


def _wxyz(q: Any) -> list[float]:
    return [q.w, q.x, q.y, q.z]


def _decode_image(msg: Any, what: str) -> np.ndarray:
    """Raw sensor_msgs/Image -> (H, W, 3) uint8 RGB, or (H, W) float64 metres for depth."""
    h, w, enc, step = int(msg.height), int(msg.width), str(msg.encoding).lower(), int(msg.step)
    buf = np.asarray(msg.data, dtype=np.uint8)
    big = bool(msg.is_bigendian)
    channels = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "mono8": 1, "8uc1": 1, "8uc3": 3}
    if what == "rgb":
        if enc not in channels:
            raise RecordingError(
                f"image encoding {msg.encoding!r} not supported for rgb; expected one of {sorted(channels)}"
            )
        c = channels[enc]
        img = buf.reshape(h, step)[:, : w * c].reshape(h, w, c)
        if c == 1:
            return np.repeat(img, 3, axis=2)
        if enc.startswith("bgr") or enc == "8uc3":
            img = img[:, :, 2::-1]
        return np.ascontiguousarray(img[:, :, :3])
    if enc in ("16uc1", "mono16"):
        mm = np.frombuffer(buf.tobytes(), dtype=">u2" if big else "<u2").reshape(h, step // 2)[
            :, :w
        ]
        d = mm.astype(np.float64) * 0.001
        d[mm == 0] = np.nan
        return d
    if enc == "32fc1":
        return (
            np.frombuffer(buf.tobytes(), dtype=">f4" if big else "<f4")
            .reshape(h, step // 4)[:, :w]
            .astype(np.float64)
        )
    raise RecordingError(
        f"depth encoding {msg.encoding!r} not supported; expected 16UC1 (mm) or 32FC1 (m)"
    )


class _TfTree:
    """Static transforms, parent -> child edges, queried as T_a_b."""

    def __init__(self) -> None:
        self.parent: dict[str, tuple[str, np.ndarray]] = {}

    def add(self, parent: str, child: str, T_parent_child: np.ndarray) -> None:
        self.parent[child.lstrip("/")] = (parent.lstrip("/"), T_parent_child)

    def _to_root(self, frame: str) -> tuple[str, np.ndarray]:
        T = np.eye(4)
        seen = set()
        while frame in self.parent and frame not in seen:
            seen.add(frame)
            p, T_p_c = self.parent[frame]
            T = T_p_c @ T
            frame = p
        return frame, T

    def lookup(self, a: str, b: str) -> np.ndarray | None:
        """T_a_b, or None when a and b are not connected."""
        ra, T_ra_a = self._to_root(a.lstrip("/"))
        rb, T_rb_b = self._to_root(b.lstrip("/"))
        if ra != rb:
            return None
        return invert_transform(T_ra_a) @ T_rb_b


def import_bag(
    bag: str | Path,
    out_dir: str | Path,
    robot: dict[str, Any],
    *,
    name: str | None = None,
    topics: dict[str, str] | None = None,
    overwrite: bool = False,
    repair: bool = False,
    max_removed_fraction: float = 0.01,
    depth_tolerance_s: float = 0.02,
    bumper_threshold_n: float | None = None,
) -> ImportResult:
    """Read a ROS bag into a recording ``out_dir/<name>``.

    Args:
        bag: ROS 1 ``.bag`` file, ROS 2 bag folder, or bare ``.mcap`` / ``.db3`` file.
        out_dir: folder for the recording.
        robot: robot config (``topics``, ``frames``, ``wheel_joints`` and the description).
        name: recording name (default: the bag's metadata name, else the bag's file stem).
        topics: topic overrides.
        overwrite: replace an existing recording (only a recording folder written by
            trav_nets, never another folder: ``recordings.targets``).
        repair: remove NaN/inf and non-increasing samples (counted) instead of failing.
        max_removed_fraction: limit for ``repair``.
        depth_tolerance_s: a depth image pairs with the rgb image nearest in time within this.
        bumper_threshold_n: contact threshold on the bumper force (default: calibration
            ``bumper.force_threshold_n`` from the bag's metadata, else the robot config's
            ``bumper.force_threshold_n`` or ``bumper_force_threshold_n``, else 0).

    Raises:
        RecordingError: bag missing or unreadable, a topic with an unexpected message type, none
            of the robot's topics in the bag (the message lists those found), or the
            imported data fails validation (run again with repair=True to remove bad samples).
    """
    from rosbags.highlevel import AnyReader, AnyReaderError  # deferred: rosbags loads slowly
    from rosbags.typesys import Stores, get_typestore  # deferred: as above

    bag = Path(bag)
    expected = "expected a ROS 1 .bag file, a ROS 2 bag folder, or a .mcap / .db3 file"
    check_fraction(max_removed_fraction, "max_removed_fraction")
    check_positive(depth_tolerance_s, "depth_tolerance_s")
    if not bag.exists():
        raise RecordingError(f"bag {str(bag)!r}: not found")
    if bag.is_dir() and not (bag / "metadata.yaml").is_file():
        raise RecordingError(
            f"bag {str(bag)!r}: a folder without metadata.yaml, not a ROS 2 bag folder ({expected})"
        )
    check_output_folder(out_dir, "bag import: OUT_DIR")
    if name is not None:  # else the name comes from the bag, checked once it is read
        target = Path(out_dir) / check_name(name)
        check_recording_target(target, f"bag {str(bag)!r}: recording {name!r}", overwrite)
    try:
        reader = AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except (AnyReaderError, OSError, ValueError, KeyError) as e:
        raise RecordingError(
            f"bag {str(bag)!r}: cannot be read as a ROS 1/ROS 2 bag ({expected}): {e}"
        ) from e
    try:
        job = _BagImport(reader, bag, robot, topics)
        job.select_topics()
        job.read_messages()
        return job.write(
            out_dir,
            name=name,
            overwrite=overwrite,
            repair=repair,
            max_removed_fraction=max_removed_fraction,
            depth_tolerance_s=depth_tolerance_s,
            bumper_threshold_n=bumper_threshold_n,
        )
    finally:
        reader.close()


class _BagImport:
    """One import: choose topics, read the non-image messages (pass 1), write (pass 2 for images)."""

    def __init__(
        self, reader: Any, bag: Path, robot: dict[str, Any], topics: dict[str, str] | None
    ):
        self.reader = reader
        self.bag = bag
        self.label = f"bag {str(bag)!r}"
        self.ros1 = bag.suffix == ".bag"
        self.robot = robot
        self.notes: list[str] = []
        self.bag_topics = {c.topic: c.msgtype for c in reader.connections}
        config = robot
        exported = self._exported_robot(resolve_topics(robot, topics)["metadata"])
        if exported is not None:
            # a bag written by export_bag: topics, frames and joints of the robot it was exported with
            config = exported
            if exported.get("name") != robot.get("name"):
                self.notes.append(
                    f"topics, frames and wheel joints from the bag's metadata (robot "
                    f"{exported.get('name')!r}), not from robot {robot.get('name')!r}"
                )
        self.topics = resolve_topics(config, topics)
        self.frames = resolve_frames(config)
        self.joints = list(config.get("wheel_joints") or DEFAULT_WHEEL_JOINTS)
        self.chosen: dict[str, str] = {}  # key -> topic in the bag
        self.extra: dict[str, str] = {}  # user stream name -> topic
        # pass 1 results
        self.rows: dict[str, list[tuple[float, list[float]]]] = {}
        self.extra_columns: dict[str, list[str]] = {}
        self.metadata: dict[str, Any] = {}
        self.camera_info: Any = None
        self.tf = _TfTree()
        self.imu_frame: str | None = None
        self.stamps: dict[str, list[int]] = {"rgb": [], "depth": []}
        self.compressed_kind: str | None = None  # "png" or "jpg" for CompressedImage rgb

    def _messages(self, topics: set[str]) -> Iterator[tuple[Any, int, Any]]:
        conns = [c for c in self.reader.connections if c.topic in topics]
        if not conns:  # rosbags reads every topic when given no connections
            return
        for conn, log_ns, raw in self.reader.messages(connections=conns):
            yield conn, log_ns, self.reader.deserialize(raw, conn.msgtype)

    def _exported_robot(self, topic: str) -> dict[str, Any] | None:
        """The robot config stored by ``export_bag`` on the metadata topic, or None."""
        if self.bag_topics.get(topic) != "std_msgs/msg/String":
            return None
        for _, _, msg in self._messages({topic}):
            try:
                meta = json.loads(msg.data)
            except json.JSONDecodeError:
                return None
            if isinstance(meta, dict) and meta.get("format") == METADATA_FORMAT:
                robot = (meta.get("recording") or {}).get("robot")
                return robot if isinstance(robot, dict) else None
            return None
        return None

    def select_topics(self) -> None:
        """Pick the bag's topic for each key; check message types; note what is missing or unused."""
        listing = (
            ", ".join(f"{t} ({self.bag_topics[t]})" for t in sorted(self.bag_topics)) or "none"
        )
        missing = False
        for key, topic in self.topics.items():
            candidates = [topic, topic + "/compressed"] if key == "rgb" else [topic]
            found = [c for c in candidates if c in self.bag_topics]
            if not found:
                self.notes.append(f"topic {topic} ({key}) not in the bag")
                missing = True
                continue
            if self.bag_topics[found[0]] not in ACCEPTED_TYPES[key]:
                raise RecordingError(
                    f"{self.label}: topic {found[0]} ({key}) has type {self.bag_topics[found[0]]}, "
                    f"expected one of {ACCEPTED_TYPES[key]}"
                )
            self.chosen[key] = found[0]
        self.extra = {
            t[len(STREAM_TOPIC_PREFIX) :]: t
            for t in self.bag_topics
            if t.startswith(STREAM_TOPIC_PREFIX)
            and self.bag_topics[t] == "std_msgs/msg/Float64MultiArray"
        }
        if not set(self.chosen) - {"metadata", "tf_static", "camera_info"} and not self.extra:
            raise RecordingError(
                f"{self.label}: none of the robot's topics is in the bag; expected {self.topics}; "
                f"topics in the bag: {listing}. Set the robot config's `topics:` (or pass topic "
                "overrides) to these names."
            )
        ignored = sorted(
            set(self.bag_topics) - set(self.chosen.values()) - set(self.extra.values())
        )
        if ignored:
            self.notes.append(f"topics ignored: {', '.join(ignored)}")
        if missing:
            self.notes.append(f"topics in the bag: {listing}")

    def read_messages(self) -> None:
        """Pass 1: every chosen topic; images only for their stamps."""
        by_topic = {v: k for k, v in self.chosen.items()}
        extra_by_topic = {v: k for k, v in self.extra.items()}
        handlers = {
            "rgb": self._read_image_stamp,
            "depth": self._read_image_stamp,
            "metadata": lambda key, conn, msg, t: self._read_metadata(conn.topic, msg),
            "tf_static": self._read_tf_static,
            "camera_info": self._read_camera_info,
            "imu": self._read_imu,
            "odometry": self._read_pose,
            "pose": self._read_pose,
            "wheels": self._read_wheels,
            "bumper": self._read_bumper,
            "cmd": self._read_cmd,
        }
        self._skipped_joint_msgs = 0
        for conn, log_ns, msg in self._messages(set(by_topic) | set(extra_by_topic)):
            key = by_topic.get(conn.topic)
            if key is None:
                self._read_user_stream(extra_by_topic[conn.topic], msg)
            else:
                handlers[key](key, conn, msg, _stamp_ns(msg, log_ns))
        if self._skipped_joint_msgs:
            self._note_skipped_joint_messages()

    def _read_user_stream(self, sname: str, msg: Any) -> None:
        """A user stream: [t, values...], t exactly as recorded."""
        data = np.asarray(msg.data, dtype=np.float64)
        if msg.layout.dim:
            self.extra_columns.setdefault(sname, msg.layout.dim[0].label.split(",")[1:])
        self.rows.setdefault(sname, []).append((float(data[0]), data[1:].tolist()))

    def _read_image_stamp(self, key: str, conn: Any, msg: Any, ns: int) -> None:
        self.stamps[key].append(ns)
        if (
            key == "rgb"
            and self.compressed_kind is None
            and conn.msgtype.endswith("CompressedImage")
        ):
            head = np.asarray(msg.data[:4], dtype=np.uint8).tobytes()
            self.compressed_kind = "png" if head == b"\x89PNG" else "jpg"

    def _read_tf_static(self, key: str, conn: Any, msg: Any, ns: int) -> None:
        for tr in msg.transforms:
            p, q = tr.transform.translation, tr.transform.rotation
            T = make_transform(np.array(_wxyz(q)), [p.x, p.y, p.z])
            self.tf.add(tr.header.frame_id, tr.child_frame_id, T)

    def _read_camera_info(self, key: str, conn: Any, msg: Any, ns: int) -> None:
        self.camera_info = self.camera_info or msg

    def _read_imu(self, key: str, conn: Any, msg: Any, ns: int) -> None:
        self.imu_frame = self.imu_frame or msg.header.frame_id
        a, w = msg.linear_acceleration, msg.angular_velocity
        self.rows.setdefault("imu", []).append((ns / 1e9, [a.x, a.y, a.z, w.x, w.y, w.z]))

    def _read_pose(self, key: str, conn: Any, msg: Any, ns: int) -> None:
        stamped = conn.msgtype == "geometry_msgs/msg/PoseStamped"
        pose = msg.pose if stamped else msg.pose.pose
        p, q = pose.position, pose.orientation
        vals = [p.x, p.y, p.z, *_wxyz(q)]
        if key == "odometry":
            lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
            vals += [lin.x, lin.y, lin.z, ang.x, ang.y, ang.z]
        self.rows.setdefault(key, []).append((ns / 1e9, vals))

    def _read_wheels(self, key: str, conn: Any, msg: Any, ns: int) -> None:
        names = list(msg.name)
        if not all(j in names for j in self.joints):
            self._skipped_joint_msgs += 1
            return
        idx = [names.index(j) for j in self.joints]
        pos = np.asarray(msg.position, dtype=np.float64)
        vel = np.asarray(msg.velocity, dtype=np.float64)
        # an empty position/velocity array gives NaN, which the validator reports
        vals = [pos[i] if i < pos.size else np.nan for i in idx]
        vals += [vel[i] if i < vel.size else np.nan for i in idx]
        self.rows.setdefault("wheels", []).append((ns / 1e9, vals))

    def _read_bumper(self, key: str, conn: Any, msg: Any, ns: int) -> None:
        self.rows.setdefault("bumper", []).append((ns / 1e9, [msg.wrench.force.x]))

    def _read_cmd(self, key: str, conn: Any, msg: Any, ns: int) -> None:
        tw = msg.twist if conn.msgtype.endswith("TwistStamped") else msg
        self.rows.setdefault("cmd", []).append((ns / 1e9, [tw.linear.x, tw.angular.z]))

    def _note_skipped_joint_messages(self) -> None:
        topic = self.chosen["wheels"]
        if "wheels" not in self.rows:
            raise RecordingError(
                f"{self.label}: no JointState message on {topic} names all wheel joints "
                f"{self.joints}; set the robot config's `wheel_joints`"
            )
        self.notes.append(
            f"{self._skipped_joint_msgs} JointState message(s) on {topic} without all wheel "
            f"joints {self.joints}: skipped"
        )

    def _read_metadata(self, topic: str, msg: Any) -> None:
        try:
            meta = json.loads(msg.data)
        except json.JSONDecodeError as e:
            raise RecordingError(
                f"{self.label}: topic {topic} is not trav_nets metadata JSON: {e}"
            ) from e
        if isinstance(meta, dict) and meta.get("format") == METADATA_FORMAT:
            self.metadata = meta
        else:
            self.notes.append(f"topic {topic}: not {METADATA_FORMAT} JSON, ignored")

    def calibration(self, bumper_threshold_n: float | None) -> dict[str, Any]:
        """calibration.json: from the metadata when the bag has it, else CameraInfo + /tf_static."""
        cal = self.metadata.get("calibration")
        cal = dict(cal) if isinstance(cal, dict) else self._calibration_from_messages()
        if bumper_threshold_n is None:
            bumper = self.robot.get("bumper") if isinstance(self.robot.get("bumper"), dict) else {}
            default = bumper.get(
                "force_threshold_n", self.robot.get("bumper_force_threshold_n", 0.0)
            )
            bumper_threshold_n = float((cal.get("bumper") or {}).get("force_threshold_n", default))
        cal.setdefault("bumper", {"force_threshold_n": bumper_threshold_n})
        self.bumper_threshold_n = bumper_threshold_n
        return cal

    def _calibration_from_messages(self) -> dict[str, Any]:
        cal: dict[str, Any] = {"camera": None}
        base = self.frames["base"]
        ci = self.camera_info
        if ci is not None:
            K = np.asarray(
                ci.k if hasattr(ci, "k") else ci.K, dtype=np.float64
            )  # ROS 2 / ROS 1 names
            D = np.asarray(ci.d if hasattr(ci, "d") else ci.D, dtype=np.float64)
            cam_frame = ci.header.frame_id or self.frames["camera"]
            T_base_cam = self.tf.lookup(base, cam_frame)
            if T_base_cam is None:
                raise RecordingError(
                    f"{self.label}: no static transform {base} -> {cam_frame} (the CameraInfo frame) "
                    f"on {self.chosen.get('tf_static', self.topics['tf_static'])}; the camera pose on "
                    "the robot is needed to use the frames"
                )
            cal["camera"] = {
                "width": int(ci.width),
                "height": int(ci.height),
                "K": K.reshape(3, 3),
                "distortion_model": str(ci.distortion_model or "plumb_bob"),
                "D": D.tolist(),
                "T_base_cam": T_base_cam,
                "rate_hz": _rate_hz(np.array(self.stamps["rgb"]) / 1e9),
                "depth_scale_m": 0.001,
            }
            if D.size and np.any(D != 0):
                self.notes.append(
                    "camera has distortion D != 0: images are stored as recorded (not rectified)"
                )
        imu_frame = (self.imu_frame or self.frames["imu"]).lstrip("/")
        T_base_imu = self.tf.lookup(base, imu_frame)
        if T_base_imu is None:
            T_base_imu = np.eye(4)
            if "imu" in self.rows:
                self.notes.append(
                    f"no static transform {base} -> {imu_frame}: T_base_imu assumed identity"
                )
        imu_t = np.array([r[0] for r in self.rows.get("imu", [])])
        cal["imu"] = {"T_base_imu": T_base_imu, "rate_hz": _rate_hz(imu_t)}
        cal["gravity_m_s2"] = float(self.robot.get("gravity_m_s2", 9.81))
        return cal

    def write(
        self,
        out_dir: str | Path,
        *,
        name: str | None,
        overwrite: bool,
        repair: bool,
        max_removed_fraction: float,
        depth_tolerance_s: float,
        bumper_threshold_n: float | None,
    ) -> ImportResult:
        """Write the recording (pass 2 reads the images), validate it, and rename it into place."""
        rec_meta = self.metadata.get("recording") or {}
        calibration = self.calibration(bumper_threshold_n)
        frames_info = rec_meta.get("frames") or {}
        rgb_topic = self.chosen.get("rgb")
        rgb_fmt = (frames_info.get("rgb") or {}).get("format")
        if rgb_fmt is None:
            rgb_fmt = self.compressed_kind or "png"  # compressed bytes are kept as they are
        # None: decided by the first depth image's encoding
        depth_fmt = (frames_info.get("depth") or {}).get("format")
        name = check_name(name or rec_meta.get("name") or self.bag.stem)
        target = Path(check_output_folder(out_dir, "bag import: OUT_DIR")) / name
        check_recording_target(target, f"{self.label}: recording {name!r}", overwrite)
        writer = RecordingWriter(
            out_dir,
            name,
            robot=rec_meta.get("robot") or self.robot,
            source=rec_meta.get("source") or ("ros1_bag" if self.ros1 else "ros2_bag"),
            meta=rec_meta.get("meta") or {},
            overwrite=overwrite,
            rgb_format=rgb_fmt,
            depth_format=depth_fmt or "png16_mm",
            created_utc=rec_meta.get("created_utc"),
        )
        try:
            cal = dict(calibration)
            writer.set_calibration(
                camera=cal.pop("camera", None),
                imu=cal.pop("imu", None),
                gravity_m_s2=cal.pop("gravity_m_s2", 9.81),
                **cal,
            )
            self._write_streams(writer, rec_meta.get("streams") or {})
            if rgb_topic is not None and self.stamps["rgb"]:
                if calibration.get("camera") is None:
                    raise RecordingError(
                        f"{self.label}: images on {rgb_topic} but no camera calibration (no CameraInfo "
                        f"on {self.chosen.get('camera_info', self.topics['camera_info'])})"
                    )
                self._write_frames(writer, depth_tolerance_s, depth_fmt)
            if rec_meta.get("segments"):
                writer.set_segments(rec_meta["segments"])
            writer.set_outcome(rec_meta.get("outcome", "unknown"))
            writer.extra_fields["imported_from"] = {
                "bag": self.bag.name,
                "format": "ros1" if self.ros1 else "ros2",
                "notes": list(self.notes),
            }
            # again: the target may have changed while the bag was read
            check_recording_target(target, f"{self.label}: recording {name!r}", overwrite)
            path = writer.close_import(self.label, repair, max_removed_fraction)
        except BaseException:
            writer.abort()
            raise
        for sname, c in writer.repair_report.items():
            self.notes.append(
                f"repair: stream {sname!r}: removed {c['nonfinite']} NaN/inf and {c['nonincreasing']} "
                f"non-increasing sample(s), kept {c['kept']}"
            )
        return ImportResult(path=path, notes=self.notes, repair_report=writer.repair_report)

    def _write_streams(self, writer: RecordingWriter, declared: dict[str, Any]) -> None:
        standard = ("pose", "odometry", "imu", "wheels", "bumper", "cmd")
        order = list(declared) + [k for k in (*standard, *self.extra) if k not in declared]
        for sname in order:
            if sname not in self.rows:
                if sname in declared:
                    self.notes.append(
                        f"stream {sname!r} declared in the bag's metadata has no messages"
                    )
                continue
            t = np.array([r[0] for r in self.rows[sname]], dtype=np.float64)
            values = np.array([r[1] for r in self.rows[sname]], dtype=np.float64)
            back = int(np.sum(np.diff(t) < 0))
            if back:
                self.notes.append(
                    f"stream {sname!r}: {back} message(s) out of stamp order, sorted by stamp"
                )
                order_t = np.argsort(t, kind="stable")
                t, values = t[order_t], values[order_t]
            if sname == "bumper":
                force = values[:, 0]
                values = np.column_stack(
                    [(force > self.bumper_threshold_n).astype(np.float64), force]
                )
            info = declared.get(sname, {})
            columns = info.get("columns") or self.extra_columns.get(sname)
            units = info.get("units")
            if units is None and columns is not None and sname not in standard:
                units = [""] * len(columns)
                self.notes.append(f"stream {sname!r}: units unknown (no metadata), left empty")
            writer.add_stream(
                sname,
                t,
                values,
                columns=columns,
                units=units,
                frame=info.get("frame"),
                rate_hz=info.get("rate_hz"),
            )

    def _write_frames(self, writer: RecordingWriter, tol_s: float, depth_fmt: str | None) -> None:
        """Pass 2 over the image topics: pair depth with rgb by stamp, write frames in time order."""
        rgb_topic, depth_topic = self.chosen["rgb"], self.chosen.get("depth")
        rgb_ns = sorted(set(self.stamps["rgb"]))
        if len(rgb_ns) != len(self.stamps["rgb"]):
            self.notes.append(
                f"{len(self.stamps['rgb']) - len(rgb_ns)} rgb image(s) with a duplicated stamp: skipped"
            )
        wanted = self._pair_depth(rgb_ns, tol_s) if depth_topic else dict.fromkeys(rgb_ns)
        frames = _FrameAssembler(writer, wanted, depth_fmt)
        topics = {rgb_topic} | ({depth_topic} if depth_topic else set())
        for conn, log_ns, msg in self._messages(topics):
            ns = _stamp_ns(msg, log_ns)
            try:
                if conn.topic == depth_topic:
                    frames.add_depth(ns, msg)
                elif frames.wants_rgb(ns):
                    frames.add_rgb(ns, self._rgb(msg, conn.msgtype, writer.rgb_format))
            except RecordingError as e:
                raise RecordingError(f"{self.label}: topic {conn.topic} at {ns} ns: {e}") from e
            frames.flush()
        if frames.missing:
            raise RecordingError(
                f"{self.label}: {frames.missing} frame(s) could not be assembled in the second pass"
            )

    def _pair_depth(self, rgb_ns: list[int], tol_s: float) -> dict[int, int | None]:
        """rgb stamp -> the nearest depth stamp within ``tol_s``; rgb without one are left out."""
        if not self.stamps["depth"]:
            return dict.fromkeys(rgb_ns)
        d = np.array(sorted(set(self.stamps["depth"])), dtype=np.int64)
        wanted: dict[int, int | None] = {}
        for ns in rgb_ns:
            i = int(np.searchsorted(d, ns))
            j = min((k for k in (i - 1, i) if 0 <= k < d.size), key=lambda k: abs(int(d[k]) - ns))
            if abs(int(d[j]) - ns) <= tol_s * 1e9:
                wanted[ns] = int(d[j])
        if len(wanted) < len(rgb_ns):
            self.notes.append(
                f"{len(rgb_ns) - len(wanted)} of {len(rgb_ns)} rgb image(s) had no depth image "
                f"within {tol_s} s: skipped"
            )
        return wanted

    @staticmethod
    def _rgb(msg: Any, msgtype: str, rgb_format: str) -> np.ndarray | bytes:
        """Decoded RGB, or the compressed bytes unchanged when they already are ``rgb_format``."""
        if msgtype != "sensor_msgs/msg/CompressedImage":
            return _decode_image(msg, "rgb")
        data = np.asarray(msg.data, dtype=np.uint8).tobytes()
        kind = "jpg" if data[:3] == b"\xff\xd8\xff" else "png" if data[:4] == b"\x89PNG" else None
        if kind == rgb_format:
            return data
        img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
        if img is None:
            raise RecordingError(f"compressed image ({msg.format!r}) cannot be decoded")
        return np.ascontiguousarray(img[:, :, ::-1])


class _FrameAssembler:
    """Holds decoded images until both halves of the next frame (in time order) are there."""

    def __init__(self, writer: RecordingWriter, wanted: dict[int, int | None], depth_fmt):
        self.writer = writer
        self.wanted = wanted
        self.depth_fmt = depth_fmt
        self.todo = sorted(wanted)
        self.uses = Counter(v for v in wanted.values() if v is not None)
        self.rgb: dict[int, np.ndarray | bytes] = {}
        self.depth: dict[int, np.ndarray] = {}
        self.done = 0

    @property
    def missing(self) -> int:
        return len(self.todo) - self.done

    def wants_rgb(self, ns: int) -> bool:
        return (
            ns in self.wanted
            and ns not in self.rgb
            and (self.done == len(self.todo) or ns >= self.todo[self.done])
        )

    def add_rgb(self, ns: int, rgb: np.ndarray | bytes) -> None:
        self.rgb[ns] = rgb

    def add_depth(self, ns: int, msg: Any) -> None:
        if not self.uses.get(ns) or ns in self.depth:
            return
        if self.depth_fmt is None:
            # decided by the first depth image's encoding
            self.depth_fmt = "npy_f16" if str(msg.encoding).lower() == "32fc1" else "png16_mm"
            self.writer.depth_format = self.depth_fmt
        self.depth[ns] = _decode_image(msg, "depth")

    def flush(self) -> None:
        """Write the frames whose images are all there, in time order."""
        while self.done < len(self.todo):
            ns = self.todo[self.done]
            dns = self.wanted[ns]
            if ns not in self.rgb or (dns is not None and dns not in self.depth):
                return
            rgb = self.rgb.pop(ns)
            depth = self.depth.get(dns) if dns is not None else None
            if isinstance(rgb, bytes):
                self.writer.add_frame_encoded(ns / 1e9, rgb, depth)
            else:
                self.writer.add_frame(ns / 1e9, rgb, depth)
            self.done += 1
            if dns is not None:
                self.uses[dns] -= 1
                if self.uses[dns] == 0:
                    del self.depth[dns]


def _rate_hz(t: np.ndarray) -> float:
    return float((t.size - 1) / (t[-1] - t[0])) if t.size > 1 and t[-1] > t[0] else 0.0
