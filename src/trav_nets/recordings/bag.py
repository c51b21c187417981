"""ROS bag export and import with ``rosbags``.

Export writes a recording as a ROS 2 bag (MCAP by default; sqlite3 and ROS 1 ``.bag`` for
tests and old tools) with standard message types on the topics of the robot config. Import
reads any bag rosbags reads (ROS 1 ``.bag``, ROS 2 directories, bare ``.mcap`` / ``.db3``
files) into a recording. A ``std_msgs/String`` on the metadata topic carries recording.json and
calibration.json, so recording -> bag -> recording restores segments, meta and calibration
exactly; bags from real robots, without it, get their calibration from CameraInfo and
/tf_static. ROS quaternions are (x, y, z, w); recordings use (w, x, y, z).
"""

from __future__ import annotations

import heapq
import json
import os
import shutil
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from trav_nets.geometry import invert_transform, make_transform, matrix_to_quat
from trav_nets.recordings.format import TMP_PREFIX, RecordingError, check_name
from trav_nets.recordings.reader import Recording, open_recording
from trav_nets.recordings.writer import RecordingWriter

DEFAULT_TOPICS: dict[str, str] = {
    "imu": "/imu/data",
    "odometry": "/odom",
    "pose": "/ground_truth/odom",
    "wheels": "/joint_states",
    "bumper": "/bumper",
    "cmd": "/cmd_vel",
    "rgb": "/camera/color/image_raw",
    "depth": "/camera/depth/image_raw",
    "camera_info": "/camera/color/camera_info",
    "tf_static": "/tf_static",
    "metadata": "/trav_nets/recording",
}
DEFAULT_FRAMES: dict[str, str] = {
    "base": "base_link",
    "odom": "odom",
    "world": "map",
    "camera": "camera_color_optical_frame",
    "imu": "imu_link",
}
DEFAULT_WHEEL_JOINTS = [
    "front_left_wheel_joint",
    "front_right_wheel_joint",
    "rear_left_wheel_joint",
    "rear_right_wheel_joint",
]
# Streams without a standard ROS message (e.g. motors, user streams) travel as
# std_msgs/Float64MultiArray [t, values...] on this prefix + stream name.
STREAM_TOPIC_PREFIX = "/trav_nets/stream/"
METADATA_FORMAT = "trav_nets.bag_metadata"

ACCEPTED_TYPES: dict[str, tuple[str, ...]] = {
    "imu": ("sensor_msgs/msg/Imu",),
    "odometry": ("nav_msgs/msg/Odometry",),
    "pose": ("nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped"),
    "wheels": ("sensor_msgs/msg/JointState",),
    "bumper": ("geometry_msgs/msg/WrenchStamped",),
    "cmd": ("geometry_msgs/msg/TwistStamped", "geometry_msgs/msg/Twist"),
    "rgb": ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage"),
    "depth": ("sensor_msgs/msg/Image",),
    "camera_info": ("sensor_msgs/msg/CameraInfo",),
    "tf_static": ("tf2_msgs/msg/TFMessage",),
    "metadata": ("std_msgs/msg/String",),
}
STORAGES = ("mcap", "sqlite3", "ros1")


# ---------------------------------------------------------------------------- robot config
def default_conf_dir() -> Path:
    """The repository's ``conf`` folder (``<repo>/conf`` next to ``src/``)."""
    import trav_nets

    return Path(trav_nets.__file__).resolve().parents[2] / "conf"


def load_robot_config(name: str, conf_dir: str | Path | None = None) -> dict[str, Any]:
    """Load ``<conf_dir>/robot/<name>.yaml`` as a plain dict (no Hydra needed)."""
    from omegaconf import OmegaConf

    robot_dir = Path(conf_dir or default_conf_dir()) / "robot"
    path = robot_dir / f"{name}.yaml"
    if not path.is_file():
        have = sorted(p.stem for p in robot_dir.glob("*.yaml")) if robot_dir.is_dir() else []
        raise RecordingError(f"robot={name!r}: no robot config {path}; robots available: {have}")
    cfg = OmegaConf.to_container(OmegaConf.load(path), resolve=True)
    if isinstance(cfg, dict) and "name" not in cfg and isinstance(cfg.get("robot"), dict):
        cfg = cfg["robot"]
    if not isinstance(cfg, dict):
        raise RecordingError(f"robot config {path}: expected a mapping")
    cfg.setdefault("name", name)
    return cfg


def resolve_topics(
    robot: dict[str, Any], overrides: dict[str, str] | None = None
) -> dict[str, str]:
    """Topic per key: defaults, then the robot config's ``topics``, then ``overrides``."""
    topics = dict(DEFAULT_TOPICS)
    topics.update(robot.get("topics") or {})
    topics.update(overrides or {})
    unknown = set(topics) - set(DEFAULT_TOPICS)
    if unknown:
        raise RecordingError(
            f"topics: unknown keys {sorted(unknown)}; expected keys {sorted(DEFAULT_TOPICS)}"
        )
    return topics


def resolve_frames(robot: dict[str, Any]) -> dict[str, str]:
    frames = dict(DEFAULT_FRAMES)
    frames.update(robot.get("frames") or {})
    return frames


# ---------------------------------------------------------------------------- messages
class _Messages:
    """Builds and serialises standard messages for ROS 2 (CDR) or ROS 1."""

    def __init__(self, ros1: bool):
        from rosbags.typesys import Stores, get_typestore

        self.ros1 = ros1
        self.store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
        if ros1 and "tf2_msgs/msg/TFMessage" not in self.store.types:
            from rosbags.typesys import get_types_from_msg

            # the Noetic store lacks tf2_msgs; its definition is one line
            self.store.register(
                get_types_from_msg(
                    "geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"
                )
            )
        self.T = self.store.types

    def serialize(self, msg: Any) -> bytes:
        if self.ros1:
            return bytes(self.store.serialize_ros1(msg, msg.__msgtype__))
        return bytes(self.store.serialize_cdr(msg, msg.__msgtype__))

    def header(self, ns: int, frame_id: str) -> Any:
        stamp = self.T["builtin_interfaces/msg/Time"](
            sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000)
        )
        H = self.T["std_msgs/msg/Header"]
        return (
            H(seq=0, stamp=stamp, frame_id=frame_id)
            if self.ros1
            else H(stamp=stamp, frame_id=frame_id)
        )

    def vec(self, x: float, y: float, z: float) -> Any:
        return self.T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))

    def quat_wxyz(self, q: np.ndarray) -> Any:
        return self.T["geometry_msgs/msg/Quaternion"](
            x=float(q[1]), y=float(q[2]), z=float(q[3]), w=float(q[0])
        )

    def imu(self, ns: int, frame: str, v: np.ndarray) -> Any:
        cov = np.zeros(9)
        no_orientation = cov.copy()
        no_orientation[0] = -1.0  # REP 145: no orientation estimate
        return self.T["sensor_msgs/msg/Imu"](
            header=self.header(ns, frame),
            orientation=self.quat_wxyz(np.array([1.0, 0.0, 0.0, 0.0])),
            orientation_covariance=no_orientation,
            angular_velocity=self.vec(*v[3:6]),
            angular_velocity_covariance=cov,
            linear_acceleration=self.vec(*v[0:3]),
            linear_acceleration_covariance=cov.copy(),
        )

    def odometry(self, ns: int, frame: str, child: str, v: np.ndarray) -> Any:
        T = self.T
        twist = v[7:13] if v.shape[0] >= 13 else np.zeros(6)
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=float(v[0]), y=float(v[1]), z=float(v[2])),
            orientation=self.quat_wxyz(v[3:7]),
        )
        return T["nav_msgs/msg/Odometry"](
            header=self.header(ns, frame),
            child_frame_id=child,
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=T["geometry_msgs/msg/Twist"](
                    linear=self.vec(*twist[0:3]), angular=self.vec(*twist[3:6])
                ),
                covariance=np.zeros(36),
            ),
        )

    def joint_state(self, ns: int, frame: str, names: list[str], v: np.ndarray) -> Any:
        return self.T["sensor_msgs/msg/JointState"](
            header=self.header(ns, frame),
            name=list(names),
            position=np.asarray(v[0:4], dtype=np.float64),
            velocity=np.asarray(v[4:8], dtype=np.float64),
            effort=np.zeros(0),
        )

    def wrench(self, ns: int, frame: str, force_n: float) -> Any:
        return self.T["geometry_msgs/msg/WrenchStamped"](
            header=self.header(ns, frame),
            wrench=self.T["geometry_msgs/msg/Wrench"](
                force=self.vec(force_n, 0, 0), torque=self.vec(0, 0, 0)
            ),
        )

    def twist_stamped(self, ns: int, frame: str, v: float, omega: float) -> Any:
        return self.T["geometry_msgs/msg/TwistStamped"](
            header=self.header(ns, frame),
            twist=self.T["geometry_msgs/msg/Twist"](
                linear=self.vec(v, 0, 0), angular=self.vec(0, 0, omega)
            ),
        )

    def image(self, ns: int, frame: str, arr: np.ndarray, encoding: str) -> Any:
        h, w = arr.shape[:2]
        data = np.ascontiguousarray(arr)
        return self.T["sensor_msgs/msg/Image"](
            header=self.header(ns, frame),
            height=h,
            width=w,
            encoding=encoding,
            is_bigendian=0,
            step=data.strides[0],
            data=np.frombuffer(data.tobytes(), dtype=np.uint8),
        )

    def compressed(self, ns: int, frame: str, data: bytes, fmt: str) -> Any:
        return self.T["sensor_msgs/msg/CompressedImage"](
            header=self.header(ns, frame), format=fmt, data=np.frombuffer(data, dtype=np.uint8)
        )

    def camera_info(self, ns: int, frame: str, cam: dict[str, Any]) -> Any:
        K = np.asarray(cam["K"], dtype=np.float64)
        P = np.hstack([K, np.zeros((3, 1))])
        fields = {
            "d": np.asarray(cam.get("D", []), dtype=np.float64),
            "k": K.ravel(),
            "r": np.eye(3).ravel(),
            "p": P.ravel(),
        }
        if self.ros1:
            fields = {k.upper(): v for k, v in fields.items()}
        roi = self.T["sensor_msgs/msg/RegionOfInterest"](
            x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
        )
        return self.T["sensor_msgs/msg/CameraInfo"](
            header=self.header(ns, frame),
            height=int(cam["height"]),
            width=int(cam["width"]),
            distortion_model=str(cam.get("distortion_model", "plumb_bob")),
            binning_x=0,
            binning_y=0,
            roi=roi,
            **fields,
        )

    def tf(self, ns: int, edges: list[tuple[str, str, np.ndarray]]) -> Any:
        T = self.T
        transforms = []
        for parent, child, M in edges:
            transforms.append(
                T["geometry_msgs/msg/TransformStamped"](
                    header=self.header(ns, parent),
                    child_frame_id=child,
                    transform=T["geometry_msgs/msg/Transform"](
                        translation=self.vec(*M[:3, 3]),
                        rotation=self.quat_wxyz(matrix_to_quat(M[:3, :3])),
                    ),
                )
            )
        return T["tf2_msgs/msg/TFMessage"](transforms=transforms)

    def string(self, text: str) -> Any:
        return self.T["std_msgs/msg/String"](data=text)

    def multiarray(self, label: str, row: np.ndarray) -> Any:
        T = self.T
        dim = T["std_msgs/msg/MultiArrayDimension"](
            label=label, size=row.shape[0], stride=row.shape[0]
        )
        return T["std_msgs/msg/Float64MultiArray"](
            layout=T["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0),
            data=np.asarray(row, dtype=np.float64),
        )


def _to_ns(t: np.ndarray, label: str) -> np.ndarray:
    t = np.asarray(t, dtype=np.float64)
    if t.size and t.min() < 0:
        raise RecordingError(f"{label}: negative timestamps ({t.min()} s) cannot be ROS times")
    return np.rint(t * 1e9).astype(np.int64)


# ---------------------------------------------------------------------------- export
def export_bag(
    recording: Recording | str | Path,
    out: str | Path,
    *,
    topics: dict[str, str] | None = None,
    storage: str = "mcap",
    overwrite: bool = False,
) -> Path:
    """Write a recording as a ROS bag.

    Args:
        recording: a Recording or a recording folder (validated on open).
        out: output path. With storage "mcap" a name ending in ``.mcap`` gives one MCAP file
            (what Foxglove and ``ros2 bag`` open); any other name a ROS 2 bag folder
            (metadata.yaml + .mcap). "sqlite3" writes a ROS 2 bag folder with a .db3 file;
            "ros1" writes a ROS 1 ``.bag`` file.
        topics: topic overrides on top of the recording's robot config.
        storage: "mcap", "sqlite3" or "ros1".
        overwrite: replace an existing output.

    Returns:
        the output path.
    """
    rec = recording if isinstance(recording, Recording) else open_recording(recording)
    if storage not in STORAGES:
        raise RecordingError(f"bag export: storage {storage!r}, expected one of {STORAGES}")
    out = Path(out)
    if out.exists() and not overwrite:
        raise RecordingError(
            f"bag export: {out} already exists; pass overwrite=True (--overwrite) to replace it"
        )
    out.parent.mkdir(parents=True, exist_ok=True)
    # write into a private folder next to the output, then rename: an interrupted export
    # leaves no bag at ``out``
    tmp_dir = out.parent / f"{TMP_PREFIX}export-{out.name}-{os.getpid()}"
    if tmp_dir.exists():
        shutil.rmtree(tmp_dir)
    tmp_dir.mkdir()
    msgs = _Messages(ros1=storage == "ros1")
    try:
        single_mcap = storage == "mcap" and out.suffix == ".mcap"
        bag_path = tmp_dir / (out.stem if single_mcap else out.name)
        if storage == "ros1":
            from rosbags.rosbag1 import Writer as Writer1

            with Writer1(bag_path) as writer:
                _write_messages(rec, topics, msgs, writer)
        else:
            from rosbags.rosbag2 import StoragePlugin, Writer

            plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
            with Writer(bag_path, version=9, storage_plugin=plugin) as writer:
                _write_messages(rec, topics, msgs, writer)
            if single_mcap:
                inner = sorted(bag_path.glob("*.mcap"))
                if len(inner) != 1:
                    raise RecordingError(
                        f"bag export: expected one .mcap file in {bag_path}, found {inner}"
                    )
                bag_path = inner[0]
        if out.exists():
            shutil.rmtree(out) if out.is_dir() else out.unlink()
        os.replace(bag_path, out)
    finally:
        shutil.rmtree(tmp_dir, ignore_errors=True)
    return out


def _write_messages(
    rec: Recording, topic_overrides: dict[str, str] | None, msgs: _Messages, writer: Any
) -> None:
    topics = resolve_topics(rec.robot, topic_overrides)
    frames = resolve_frames(rec.robot)
    joints = list(rec.robot.get("wheel_joints") or DEFAULT_WHEEL_JOINTS)
    if len(joints) != 4:
        raise RecordingError(
            f"{rec.label}: robot wheel_joints must name 4 joints [fl, fr, rl, rr], got {joints}"
        )
    connections: dict[str, Any] = {}

    def connection(topic: str, msgtype: str) -> Any:
        if topic not in connections:
            connections[topic] = writer.add_connection(topic, msgtype, typestore=msgs.store)
        return connections[topic]

    sources: list[Iterator[tuple[int, int, str, str, Any]]] = []
    t_first = rec.time_range()[0]
    ns0 = int(_to_ns(np.array([t_first]), rec.label)[0])

    # metadata and static transforms first, at the first timestamp
    meta = {
        "format": METADATA_FORMAT,
        "version": 1,
        "recording": rec.meta,
        "calibration": rec.calibration,
    }
    static = [
        (ns0, 0, topics["metadata"], "std_msgs/msg/String", lambda: msgs.string(json.dumps(meta)))
    ]
    edges = [(frames["base"], frames["imu"], rec.T_base_imu)]
    if rec.has_camera:
        edges.append((frames["base"], frames["camera"], rec.T_base_cam))
    static.append(
        (ns0, 1, topics["tf_static"], "tf2_msgs/msg/TFMessage", lambda: msgs.tf(ns0, edges))
    )
    sources.append(iter(static))

    def stream_source(name: str, order: int) -> Iterator[tuple[int, int, str, str, Any]]:
        s = rec.stream(name)
        ns = _to_ns(s.t, f"{rec.label}: stream {name!r}")
        v = s.values
        if name == "imu":
            topic, typ = topics["imu"], "sensor_msgs/msg/Imu"
            make = lambda i: msgs.imu(ns[i], frames["imu"], v[i])  # noqa: E731
        elif name == "odometry":
            topic, typ = topics["odometry"], "nav_msgs/msg/Odometry"
            make = lambda i: msgs.odometry(ns[i], frames["odom"], frames["base"], v[i])  # noqa: E731
        elif name == "pose":
            topic, typ = topics["pose"], "nav_msgs/msg/Odometry"
            make = lambda i: msgs.odometry(ns[i], frames["world"], frames["base"], v[i])  # noqa: E731
        elif name == "wheels":
            topic, typ = topics["wheels"], "sensor_msgs/msg/JointState"
            make = lambda i: msgs.joint_state(ns[i], frames["base"], joints, v[i])  # noqa: E731
        elif name == "bumper":
            topic, typ = topics["bumper"], "geometry_msgs/msg/WrenchStamped"
            make = lambda i: msgs.wrench(ns[i], frames["base"], v[i, 1])  # noqa: E731
        elif name == "cmd":
            topic, typ = topics["cmd"], "geometry_msgs/msg/TwistStamped"
            make = lambda i: msgs.twist_stamped(ns[i], frames["base"], v[i, 0], v[i, 1])  # noqa: E731
        else:
            topic, typ = STREAM_TOPIC_PREFIX + name, "std_msgs/msg/Float64MultiArray"
            label = ",".join(["t", *s.columns])
            make = lambda i: msgs.multiarray(label, np.concatenate([[s.t[i]], v[i]]))  # noqa: E731
        for i in range(len(s)):
            yield int(ns[i]), order, topic, typ, (lambda i=i: make(i))

    for order, name in enumerate(rec.streams(), start=2):
        sources.append(stream_source(name, order))

    def frame_source(order: int) -> Iterator[tuple[int, int, str, str, Any]]:
        cam = rec.calibration["camera"]
        fmt = (rec.meta["frames"].get("rgb") or {}).get("format", "png")
        dfmt = (rec.meta["frames"].get("depth") or {}).get("format")
        for f in rec.frames:
            ns = int(_to_ns(np.array([f.t]), f.label)[0])
            yield (
                ns,
                order,
                topics["camera_info"],
                "sensor_msgs/msg/CameraInfo",
                (lambda ns=ns: msgs.camera_info(ns, frames["camera"], cam)),
            )
            if fmt == "jpg":
                yield (
                    ns,
                    order,
                    topics["rgb"] + "/compressed",
                    "sensor_msgs/msg/CompressedImage",
                    (
                        lambda ns=ns, f=f: msgs.compressed(
                            ns, frames["camera"], f.rgb_path.read_bytes(), "jpeg"
                        )
                    ),
                )
            else:
                yield (
                    ns,
                    order,
                    topics["rgb"],
                    "sensor_msgs/msg/Image",
                    (lambda ns=ns, f=f: msgs.image(ns, frames["camera"], f.rgb(), "rgb8")),
                )
            if f.depth_path is not None:
                yield (
                    ns,
                    order,
                    topics["depth"],
                    "sensor_msgs/msg/Image",
                    (
                        lambda ns=ns, f=f: _depth_message(
                            msgs, ns, frames["camera"], f.depth_path, dfmt
                        )
                    ),
                )

    if len(rec.frames):
        sources.append(frame_source(len(rec.streams()) + 2))
    for ns, _, topic, typ, make in heapq.merge(*sources, key=lambda m: (m[0], m[1])):
        writer.write(connection(topic, typ), ns, msgs.serialize(make()))


def _depth_message(msgs: _Messages, ns: int, frame: str, path: Path, fmt: str | None) -> Any:
    if fmt == "png16_mm":
        mm = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if mm is None or mm.dtype != np.uint16:
            raise RecordingError(f"depth file {path}: unreadable or not uint16")
        return msgs.image(ns, frame, mm.astype("<u2"), "16UC1")
    d = np.load(path, allow_pickle=False).astype("<f4")
    return msgs.image(ns, frame, d, "32FC1")


# ---------------------------------------------------------------------------- import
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
        overwrite: replace an existing recording.
        repair: remove NaN/inf and non-increasing samples (counted) instead of failing.
        max_removed_fraction: limit for ``repair``.
        depth_tolerance_s: a depth image pairs with the rgb image nearest in time within this.
        bumper_threshold_n: contact threshold on the bumper force (default: calibration
            ``bumper.force_threshold_n`` from the bag's metadata, else the robot config's
            ``bumper_force_threshold_n``, else 0).

    Raises:
        RecordingError: bag missing or unreadable, a topic with an unexpected message type, none
            of the robot's topics in the bag (the message lists those found), or the
            imported data fails validation (run again with repair=True to remove bad samples).
    """
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.typesys import Stores, get_typestore

    bag = Path(bag)
    label = f"bag {str(bag)!r}"
    if not bag.exists():
        raise RecordingError(f"{label}: not found")
    ros1 = bag.suffix == ".bag"
    topics_map = resolve_topics(robot, topics)
    frames = resolve_frames(robot)
    joints = list(robot.get("wheel_joints") or DEFAULT_WHEEL_JOINTS)
    notes: list[str] = []
    try:
        reader = AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except (AnyReaderError, OSError, ValueError, KeyError) as e:
        raise RecordingError(f"{label}: cannot be read as a ROS 1/ROS 2 bag: {e}") from e
    try:
        bag_topics = {c.topic: c.msgtype for c in reader.connections}
        exported_robot = _exported_robot(reader, topics_map["metadata"])
        if exported_robot is not None:
            # a bag written by export_bag: its topics, frames and joints are those of the
            # robot config it was exported with
            topics_map = resolve_topics(exported_robot, topics)
            frames = resolve_frames(exported_robot)
            joints = list(exported_robot.get("wheel_joints") or DEFAULT_WHEEL_JOINTS)
            if exported_robot.get("name") != robot.get("name"):
                notes.append(
                    f"topics, frames and wheel joints from the bag's metadata (robot {exported_robot.get('name')!r}), "
                    f"not from robot {robot.get('name')!r}"
                )
        listing = ", ".join(f"{t} ({bag_topics[t]})" for t in sorted(bag_topics)) or "none"
        chosen: dict[str, str] = {}
        for key, topic in topics_map.items():
            candidates = [topic, topic + "/compressed"] if key == "rgb" else [topic]
            found = [c for c in candidates if c in bag_topics]
            if not found:
                notes.append(f"topic {topic} ({key}) not in the bag")
                continue
            top = found[0]
            if bag_topics[top] not in ACCEPTED_TYPES[key]:
                raise RecordingError(
                    f"{label}: topic {top} ({key}) has type {bag_topics[top]}, expected one of {ACCEPTED_TYPES[key]}"
                )
            chosen[key] = top
        extra_streams = {
            t[len(STREAM_TOPIC_PREFIX) :]: t
            for t in bag_topics
            if t.startswith(STREAM_TOPIC_PREFIX)
        }
        data_keys = set(chosen) - {"metadata", "tf_static", "camera_info"}
        if not data_keys and not extra_streams:
            raise RecordingError(
                f"{label}: none of the robot's topics is in the bag; expected "
                f"{ {k: v for k, v in topics_map.items()} }; topics in the bag: {listing}. "
                "Set the robot config's `topics:` (or pass topics overrides) to these names."
            )
        used = set(chosen.values()) | set(extra_streams.values())
        ignored = sorted(set(bag_topics) - used)
        if ignored:
            notes.append(f"topics ignored: {', '.join(ignored)}")
        if any(n.endswith("not in the bag") for n in notes):
            notes.append(f"topics in the bag: {listing}")
        return _read_and_write(
            reader, bag, label, ros1, robot, chosen, extra_streams, frames, joints, notes, out_dir, name,
            overwrite, repair, max_removed_fraction, depth_tolerance_s, bumper_threshold_n,
        )  # fmt: skip
    finally:
        reader.close()


def _exported_robot(reader: Any, topic: str) -> dict[str, Any] | None:
    """The robot config stored by ``export_bag`` on the metadata topic, or None."""
    conns = [
        c for c in reader.connections if c.topic == topic and c.msgtype == "std_msgs/msg/String"
    ]
    if not conns:  # rosbags reads every topic when given no connections
        return None
    for conn, _, raw in reader.messages(connections=conns):
        try:
            meta = json.loads(reader.deserialize(raw, conn.msgtype).data)
        except json.JSONDecodeError:
            return None
        if isinstance(meta, dict) and meta.get("format") == METADATA_FORMAT:
            robot = (meta.get("recording") or {}).get("robot")
            return robot if isinstance(robot, dict) else None
        return None
    return None


def _read_and_write(
    reader, bag, label, ros1, robot, chosen, extra_streams, frames, joints, notes, out_dir, name,
    overwrite, repair, max_removed_fraction, depth_tolerance_s, bumper_threshold_n,
) -> ImportResult:  # fmt: skip
    by_topic = {v: k for k, v in chosen.items()}
    extra_by_topic = {v: k for k, v in extra_streams.items()}
    rows: dict[str, list[tuple[int, list[float]]]] = {}
    metadata: dict[str, Any] | None = None
    camera_info: Any = None
    tf = _TfTree()
    imu_frame = None
    rgb_stamps: list[int] = []
    depth_stamps: list[int] = []
    skipped_joint_msgs = 0
    extra_columns: dict[str, list[str]] = {}

    conns = [c for c in reader.connections if c.topic in by_topic or c.topic in extra_by_topic]
    image_keys = {"rgb", "depth"}
    # rosbags reads every topic when given no connections; there is at least one here
    for conn, log_ns, raw in reader.messages(connections=conns):
        key = by_topic.get(conn.topic)
        msg = reader.deserialize(raw, conn.msgtype)
        if key in image_keys:
            (rgb_stamps if key == "rgb" else depth_stamps).append(_stamp_ns(msg, log_ns))
            continue
        if key is None:
            sname = extra_by_topic[conn.topic]
            data = np.asarray(msg.data, dtype=np.float64)
            if msg.layout.dim:
                extra_columns.setdefault(sname, msg.layout.dim[0].label.split(",")[1:])
            rows.setdefault(sname, []).append((int(round(data[0] * 1e9)), data[1:].tolist()))
            continue
        ns = _stamp_ns(msg, log_ns)
        if key == "metadata":
            try:
                metadata = json.loads(msg.data)
            except json.JSONDecodeError as e:
                raise RecordingError(
                    f"{label}: topic {conn.topic} is not trav_nets metadata JSON: {e}"
                ) from e
            if not isinstance(metadata, dict) or metadata.get("format") != METADATA_FORMAT:
                notes.append(f"topic {conn.topic}: not {METADATA_FORMAT} JSON, ignored")
                metadata = None
        elif key == "tf_static":
            for tr in msg.transforms:
                q = tr.transform.rotation
                p = tr.transform.translation
                tf.add(
                    tr.header.frame_id,
                    tr.child_frame_id,
                    make_transform(np.array(_wxyz(q)), [p.x, p.y, p.z]),
                )
        elif key == "camera_info":
            if camera_info is None:
                camera_info = msg
        elif key == "imu":
            imu_frame = imu_frame or msg.header.frame_id
            a, w = msg.linear_acceleration, msg.angular_velocity
            rows.setdefault("imu", []).append((ns, [a.x, a.y, a.z, w.x, w.y, w.z]))
        elif key in ("odometry", "pose"):
            if conn.msgtype == "geometry_msgs/msg/PoseStamped":
                p, q = msg.pose.position, msg.pose.orientation
                tw = None
            else:
                p, q = msg.pose.pose.position, msg.pose.pose.orientation
                tw = msg.twist.twist
            vals = [p.x, p.y, p.z, *_wxyz(q)]
            if key == "odometry":
                vals += [
                    tw.linear.x,
                    tw.linear.y,
                    tw.linear.z,
                    tw.angular.x,
                    tw.angular.y,
                    tw.angular.z,
                ]
            rows.setdefault(key, []).append((ns, vals))
        elif key == "wheels":
            names = list(msg.name)
            if not all(j in names for j in joints):
                skipped_joint_msgs += 1
                continue
            idx = [names.index(j) for j in joints]
            pos = np.asarray(msg.position, dtype=np.float64)
            vel = np.asarray(msg.velocity, dtype=np.float64)
            vals = [pos[i] if i < pos.size else np.nan for i in idx] + [
                vel[i] if i < vel.size else np.nan for i in idx
            ]
            rows.setdefault("wheels", []).append((ns, vals))
        elif key == "bumper":
            rows.setdefault("bumper", []).append((ns, [msg.wrench.force.x]))
        elif key == "cmd":
            tw = msg.twist if conn.msgtype.endswith("TwistStamped") else msg
            rows.setdefault("cmd", []).append((ns, [tw.linear.x, tw.angular.z]))
    if skipped_joint_msgs:
        notes.append(
            f"{skipped_joint_msgs} JointState message(s) on {chosen['wheels']} without all wheel joints {joints}: skipped"
        )
    if "wheels" in chosen and "wheels" not in rows and skipped_joint_msgs:
        raise RecordingError(
            f"{label}: no JointState message on {chosen['wheels']} names all wheel joints {joints}; "
            "set the robot config's `wheel_joints`"
        )

    meta_rec = (metadata or {}).get("recording") or {}
    meta_cal = (metadata or {}).get("calibration")
    rec_name = check_name(name or meta_rec.get("name") or bag.stem)
    declared = meta_rec.get("streams", {})
    # ---- calibration
    if meta_cal is not None:
        calibration = meta_cal
    else:
        calibration = _calibration_from_messages(
            label, camera_info, tf, frames, imu_frame, robot, rgb_stamps, rows, notes
        )
    if bumper_threshold_n is None:
        robot_bumper = robot.get("bumper") if isinstance(robot.get("bumper"), dict) else {}
        bumper_threshold_n = float(
            (calibration.get("bumper") or {}).get(
                "force_threshold_n",
                robot_bumper.get("force_threshold_n", robot.get("bumper_force_threshold_n", 0.0)),
            )
        )
    calibration.setdefault("bumper", {"force_threshold_n": bumper_threshold_n})

    frames_info = meta_rec.get("frames") or {}
    rgb_fmt = (frames_info.get("rgb") or {}).get("format")
    depth_fmt = (frames_info.get("depth") or {}).get("format")
    rgb_topic, depth_topic = chosen.get("rgb"), chosen.get("depth")
    if rgb_fmt is None and rgb_topic is not None:
        rgb_fmt = "jpg" if rgb_topic.endswith("/compressed") else "png"
    if depth_fmt is None and depth_topic is not None:
        depth_fmt = None  # decided from the first depth image's encoding

    writer = RecordingWriter(
        out_dir,
        rec_name,
        robot=meta_rec.get("robot") or robot,
        source=meta_rec.get("source") or ("ros1_bag" if ros1 else "ros2_bag"),
        meta=meta_rec.get("meta") or {},
        overwrite=overwrite,
        rgb_format=rgb_fmt or "png",
        depth_format=depth_fmt or "png16_mm",
        created_utc=meta_rec.get("created_utc"),
        validate=True,
    )
    try:
        cal = dict(calibration)
        writer.set_calibration(
            camera=cal.pop("camera", None),
            imu=cal.pop("imu", None),
            gravity_m_s2=cal.pop("gravity_m_s2", 9.81),
            **cal,
        )
        order = list(declared) + [
            k for k in ("pose", "odometry", "imu", "wheels", "bumper", "cmd") if k not in declared
        ]
        order += [k for k in extra_streams if k not in order]
        for sname in order:
            if sname not in rows:
                if sname in declared:
                    notes.append(f"stream {sname!r} declared in the bag's metadata has no messages")
                continue
            samples = rows[sname]
            ns = np.array([s[0] for s in samples], dtype=np.int64)
            vals = np.array([s[1] for s in samples], dtype=np.float64)
            if np.any(np.diff(ns) < 0):
                notes.append(
                    f"stream {sname!r}: {int(np.sum(np.diff(ns) < 0))} message(s) out of stamp order, sorted by stamp"
                )
                perm = np.argsort(ns, kind="stable")
                ns, vals = ns[perm], vals[perm]
            t = ns / 1e9
            if sname == "bumper":
                vals = np.column_stack(
                    [(vals[:, 0] > bumper_threshold_n).astype(np.float64), vals[:, 0]]
                )
            info = declared.get(sname, {})
            columns = info.get("columns") or extra_columns.get(sname)
            units = info.get("units")
            if (
                units is None
                and columns is not None
                and sname not in ("pose", "odometry", "imu", "wheels", "bumper", "cmd")
            ):
                units = [""] * len(columns)
                notes.append(f"stream {sname!r}: units unknown (no metadata), left empty")
            writer.add_stream(
                sname,
                t,
                vals,
                columns=columns,
                units=units,
                frame=info.get("frame"),
                rate_hz=info.get("rate_hz"),
            )
        if rgb_topic is not None and rgb_stamps:
            if writer._calibration.get("camera") is None:
                raise RecordingError(
                    f"{label}: images on {rgb_topic} but no camera calibration "
                    f"(no CameraInfo on {chosen.get('camera_info', 'the camera_info topic')})"
                )
            _import_frames(
                reader,
                writer,
                label,
                chosen,
                rgb_stamps,
                depth_stamps,
                depth_tolerance_s,
                depth_fmt,
                notes,
            )
        if meta_rec.get("segments"):
            writer.set_segments(meta_rec["segments"])
        writer.set_outcome(meta_rec.get("outcome", "unknown"))
        writer.extra_fields["imported_from"] = {
            "bag": bag.name,
            "format": "ros1" if ros1 else "ros2",
            "notes": list(notes),
        }
        try:
            path = writer.close(repair=repair, max_removed_fraction=max_removed_fraction)
        except RecordingError as e:
            hint = (
                ""
                if repair
                else "\nRun the import again with repair (--repair) to remove bad samples, with a count."
            )
            raise RecordingError(f"{label}: imported data is invalid: {e}{hint}", e.problems) from e
    except BaseException:
        writer.abort()
        raise
    for sname, counts in writer.repair_report.items():
        notes.append(
            f"repair: stream {sname!r}: removed {counts['nonfinite']} NaN/inf and {counts['nonincreasing']} "
            f"non-increasing sample(s), kept {counts['kept']}"
        )
    return ImportResult(path=path, notes=notes, repair_report=writer.repair_report)


def _calibration_from_messages(
    label, camera_info, tf, frames, imu_frame, robot, rgb_stamps, rows, notes
) -> dict:
    cal: dict[str, Any] = {"camera": None}
    if camera_info is not None:
        K = np.asarray(
            getattr(camera_info, "k", None) if hasattr(camera_info, "k") else camera_info.K,
            dtype=np.float64,
        )
        D = np.asarray(
            getattr(camera_info, "d", None) if hasattr(camera_info, "d") else camera_info.D,
            dtype=np.float64,
        )
        cam_frame = camera_info.header.frame_id or frames["camera"]
        T_base_cam = tf.lookup(frames["base"], cam_frame)
        if T_base_cam is None:
            raise RecordingError(
                f"{label}: no static transform {frames['base']} -> {cam_frame} (camera frame of CameraInfo) "
                "on the tf_static topic; the camera pose on the robot is needed to use the frames"
            )
        rate = (
            (len(rgb_stamps) - 1) / ((rgb_stamps[-1] - rgb_stamps[0]) / 1e9)
            if len(rgb_stamps) > 1
            else 0.0
        )
        cal["camera"] = {
            "width": int(camera_info.width),
            "height": int(camera_info.height),
            "K": K.reshape(3, 3),
            "distortion_model": str(camera_info.distortion_model or "plumb_bob"),
            "D": D.tolist(),
            "T_base_cam": T_base_cam,
            "rate_hz": rate,
            "depth_scale_m": 0.001,
        }
        if D.size and np.any(D != 0):
            notes.append(
                "camera has distortion D != 0: images are stored as recorded (not rectified)"
            )
    imu_frame = (imu_frame or frames["imu"]).lstrip("/")
    T_base_imu = tf.lookup(frames["base"], imu_frame)
    if T_base_imu is None:
        T_base_imu = np.eye(4)
        if "imu" in rows:
            notes.append(
                f"no static transform {frames['base']} -> {imu_frame}: T_base_imu assumed identity"
            )
    imu_rows = rows.get("imu", [])
    rate = (
        (len(imu_rows) - 1) / ((imu_rows[-1][0] - imu_rows[0][0]) / 1e9)
        if len(imu_rows) > 1
        else 0.0
    )
    cal["imu"] = {"T_base_imu": T_base_imu, "rate_hz": rate}
    cal["gravity_m_s2"] = float(robot.get("gravity_m_s2", 9.81))
    return cal


def _import_frames(
    reader, writer, label, chosen, rgb_stamps, depth_stamps, tol_s, depth_fmt, notes
) -> None:
    """Second pass over the image topics: pair depth with rgb by stamp and write frames in time order."""
    rgb_sorted = sorted(set(rgb_stamps))
    if len(rgb_sorted) != len(rgb_stamps):
        notes.append(
            f"{len(rgb_stamps) - len(rgb_sorted)} rgb image(s) with a duplicated stamp: skipped"
        )
    depth_topic = chosen.get("depth")
    pair: dict[int, int] = {}
    if depth_topic is not None and depth_stamps:
        d = np.array(sorted(set(depth_stamps)), dtype=np.int64)
        for ns in rgb_sorted:
            i = int(np.searchsorted(d, ns))
            best = min((j for j in (i - 1, i) if 0 <= j < d.size), key=lambda j: abs(d[j] - ns))
            if abs(int(d[best]) - ns) <= tol_s * 1e9:
                pair[ns] = int(d[best])
        unpaired = len(rgb_sorted) - len(pair)
        if unpaired:
            notes.append(
                f"{unpaired} of {len(rgb_sorted)} rgb image(s) had no depth image within {tol_s} s: skipped"
            )
        wanted = pair
    else:
        wanted = {ns: None for ns in rgb_sorted}
    pending_rgb: dict[int, Any] = {}
    pending_depth: dict[int, np.ndarray] = {}
    todo = sorted(wanted)
    next_i = 0
    seen_rgb: set[int] = set()
    conns = [c for c in reader.connections if c.topic in (chosen.get("rgb"), depth_topic)]
    needed_depth = set(v for v in wanted.values() if v is not None)

    def flush() -> None:
        nonlocal next_i
        while next_i < len(todo):
            ns = todo[next_i]
            dns = wanted[ns]
            if ns not in pending_rgb or (dns is not None and dns not in pending_depth):
                return
            rgb = pending_rgb.pop(ns)
            depth = pending_depth.get(dns) if dns is not None else None
            if isinstance(rgb, bytes):
                writer.add_frame_encoded(ns / 1e9, rgb, depth)
            else:
                writer.add_frame(ns / 1e9, rgb, depth)
            next_i += 1
            if dns is not None and all(wanted[x] != dns for x in todo[next_i:]):
                pending_depth.pop(dns, None)

    for conn, log_ns, raw in reader.messages(connections=conns):
        msg = reader.deserialize(raw, conn.msgtype)
        ns = _stamp_ns(msg, log_ns)
        if conn.topic == depth_topic:
            if ns in needed_depth and ns not in pending_depth:
                enc = str(msg.encoding).lower()
                if depth_fmt is None:
                    depth_fmt = "npy_f16" if enc == "32fc1" else "png16_mm"
                    writer.depth_format = depth_fmt
                try:
                    pending_depth[ns] = _decode_image(msg, "depth")
                except RecordingError as e:
                    raise RecordingError(f"{label}: topic {conn.topic}: {e}") from e
        elif ns in wanted and ns not in seen_rgb:
            seen_rgb.add(ns)
            if conn.msgtype == "sensor_msgs/msg/CompressedImage":
                data = bytes(np.asarray(msg.data, dtype=np.uint8).tobytes())
                kind = (
                    "jpg"
                    if data[:3] == b"\xff\xd8\xff"
                    else "png"
                    if data[:4] == b"\x89PNG"
                    else None
                )
                if kind == writer.rgb_format:
                    pending_rgb[ns] = data
                else:
                    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
                    if img is None:
                        raise RecordingError(
                            f"{label}: topic {conn.topic}: compressed image at {ns} ns cannot be decoded"
                        )
                    pending_rgb[ns] = np.ascontiguousarray(img[:, :, ::-1])
            else:
                try:
                    pending_rgb[ns] = _decode_image(msg, "rgb")
                except RecordingError as e:
                    raise RecordingError(f"{label}: topic {conn.topic}: {e}") from e
        flush()
    flush()
    if next_i < len(todo):
        raise RecordingError(
            f"{label}: {len(todo) - next_i} frame(s) could not be assembled (images missing in the second pass)"
        )
