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
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from trav_nets.geometry import (
    interpolate_poses,
    invert_transform,
    make_transform,
    matrix_to_quat,
    quat_to_matrix,
)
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
def load_robot_config(name: str, conf_dir: str | Path | None = None) -> dict[str, Any]:
    """Load ``<conf_dir>/robot/<name>.yaml`` as a plain dict (no Hydra needed)."""
    from trav_nets.configs import load_robot_config as load

    try:
        return load(name, conf_dir)
    except (FileNotFoundError, ValueError) as err:
        raise RecordingError(f"robot={name!r}: {err}") from err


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
    compress_rgb: bool = False,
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
        compress_rgb: also PNG recordings put their image files unchanged on
            ``<rgb>/compressed`` (sensor_msgs/CompressedImage, format "png") instead of raw
            rgb8 Images, for smaller bags. JPEG recordings always do this.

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
                _write_messages(rec, topics, msgs, writer, compress_rgb)
        else:
            from rosbags.rosbag2 import StoragePlugin, Writer

            plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
            with Writer(bag_path, version=9, storage_plugin=plugin) as writer:
                _write_messages(rec, topics, msgs, writer, compress_rgb)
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
    rec: Recording,
    topic_overrides: dict[str, str] | None,
    msgs: _Messages,
    writer: Any,
    compress_rgb: bool = False,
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
    sources.append(iter(_tf_messages(rec, frames, msgs)))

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
            if fmt == "jpg" or compress_rgb:
                yield (
                    ns,
                    order,
                    topics["rgb"] + "/compressed",
                    "sensor_msgs/msg/CompressedImage",
                    (
                        lambda ns=ns, f=f: msgs.compressed(
                            ns,
                            frames["camera"],
                            f.rgb_path.read_bytes(),
                            "jpeg" if fmt == "jpg" else "png",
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


TF_TOPIC = "/tf"


def _tf_messages(
    rec: Recording, frames: dict[str, str], msgs: _Messages
) -> list[tuple[int, int, str, str, Any]]:
    """The moving frames on /tf, as REP 105 wants them (map -> odom -> base_link), so that
    RViz and Foxglove place the robot: odom -> base_link from the odometry stream and
    map -> odom = T_world_base @ inv(T_odom_base) at the pose samples; with only one of the two
    streams, its transform straight to base_link."""
    out: list[tuple[int, int, str, str, Any]] = []
    has_pose, has_odom = rec.has_stream("pose"), rec.has_stream("odometry")
    if not (has_pose or has_odom):
        return out

    def poses(name: str) -> tuple[np.ndarray, np.ndarray]:
        s = rec.stream(name)
        T = np.zeros((len(s), 4, 4))
        T[:, :3, :3] = quat_to_matrix(s["qw", "qx", "qy", "qz"])
        T[:, :3, 3] = s["x", "y", "z"]
        T[:, 3, 3] = 1.0
        return s.t, T

    def add(t: np.ndarray, parent: str, child: str, T: np.ndarray) -> None:
        ns = _to_ns(t, f"{rec.label}: /tf")
        for n, M in zip(ns.tolist(), T):
            out.append(
                (
                    n,
                    1,
                    TF_TOPIC,
                    "tf2_msgs/msg/TFMessage",
                    lambda n=n, M=M: msgs.tf(n, [(parent, child, M)]),
                )
            )

    if has_odom:
        t_odom, T_odom_base = poses("odometry")
        add(t_odom, frames["odom"], frames["base"], T_odom_base)
    if has_pose:
        t_pose, T_world_base = poses("pose")
        if has_odom:
            o = rec.stream("odometry")
            inside = (t_pose >= o.t[0]) & (t_pose <= o.t[-1])
            p, q = interpolate_poses(
                o.t, o["x", "y", "z"], o["qw", "qx", "qy", "qz"], t_pose[inside]
            )
            T_odom = np.zeros((p.shape[0], 4, 4))
            T_odom[:, :3, :3] = quat_to_matrix(q)
            T_odom[:, :3, 3] = p
            T_odom[:, 3, 3] = 1.0
            add(
                t_pose[inside],
                frames["world"],
                frames["odom"],
                T_world_base[inside] @ invert_transform(T_odom),
            )
        else:
            add(t_pose, frames["world"], frames["base"], T_world_base)
    out.sort(key=lambda m: m[0])
    return out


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
            ``bumper.force_threshold_n`` or ``bumper_force_threshold_n``, else 0).

    Raises:
        RecordingError: bag missing or unreadable, a topic with an unexpected message type, none
            of the robot's topics in the bag (the message lists those found), or the
            imported data fails validation (run again with repair=True to remove bad samples).
    """
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.typesys import Stores, get_typestore

    bag = Path(bag)
    if not bag.exists():
        raise RecordingError(f"bag {str(bag)!r}: not found")
    try:
        reader = AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except (AnyReaderError, OSError, ValueError, KeyError) as e:
        raise RecordingError(f"bag {str(bag)!r}: cannot be read as a ROS 1/ROS 2 bag: {e}") from e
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
        skipped_joint_msgs = 0
        for conn, log_ns, msg in self._messages(set(by_topic) | set(extra_by_topic)):
            key = by_topic.get(conn.topic)
            if key is None:  # a user stream: [t, values...], t exactly as recorded
                sname = extra_by_topic[conn.topic]
                data = np.asarray(msg.data, dtype=np.float64)
                if msg.layout.dim:
                    self.extra_columns.setdefault(sname, msg.layout.dim[0].label.split(",")[1:])
                self.rows.setdefault(sname, []).append((float(data[0]), data[1:].tolist()))
                continue
            t = _stamp_ns(msg, log_ns) / 1e9
            if key in ("rgb", "depth"):
                self.stamps[key].append(_stamp_ns(msg, log_ns))
                if (
                    key == "rgb"
                    and self.compressed_kind is None
                    and conn.msgtype.endswith("CompressedImage")
                ):
                    head = np.asarray(msg.data[:4], dtype=np.uint8).tobytes()
                    self.compressed_kind = "png" if head == b"\x89PNG" else "jpg"
            elif key == "metadata":
                self._read_metadata(conn.topic, msg)
            elif key == "tf_static":
                for tr in msg.transforms:
                    p, q = tr.transform.translation, tr.transform.rotation
                    T = make_transform(np.array(_wxyz(q)), [p.x, p.y, p.z])
                    self.tf.add(tr.header.frame_id, tr.child_frame_id, T)
            elif key == "camera_info":
                self.camera_info = self.camera_info or msg
            elif key == "imu":
                self.imu_frame = self.imu_frame or msg.header.frame_id
                a, w = msg.linear_acceleration, msg.angular_velocity
                self.rows.setdefault("imu", []).append((t, [a.x, a.y, a.z, w.x, w.y, w.z]))
            elif key in ("odometry", "pose"):
                stamped = conn.msgtype == "geometry_msgs/msg/PoseStamped"
                pose = msg.pose if stamped else msg.pose.pose
                p, q = pose.position, pose.orientation
                vals = [p.x, p.y, p.z, *_wxyz(q)]
                if key == "odometry":
                    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
                    vals += [lin.x, lin.y, lin.z, ang.x, ang.y, ang.z]
                self.rows.setdefault(key, []).append((t, vals))
            elif key == "wheels":
                names = list(msg.name)
                if not all(j in names for j in self.joints):
                    skipped_joint_msgs += 1
                    continue
                idx = [names.index(j) for j in self.joints]
                pos = np.asarray(msg.position, dtype=np.float64)
                vel = np.asarray(msg.velocity, dtype=np.float64)
                # an empty position/velocity array gives NaN, which the validator reports
                vals = [pos[i] if i < pos.size else np.nan for i in idx]
                vals += [vel[i] if i < vel.size else np.nan for i in idx]
                self.rows.setdefault("wheels", []).append((t, vals))
            elif key == "bumper":
                self.rows.setdefault("bumper", []).append((t, [msg.wrench.force.x]))
            elif key == "cmd":
                tw = msg.twist if conn.msgtype.endswith("TwistStamped") else msg
                self.rows.setdefault("cmd", []).append((t, [tw.linear.x, tw.angular.z]))
        if skipped_joint_msgs:
            topic = self.chosen["wheels"]
            if "wheels" not in self.rows:
                raise RecordingError(
                    f"{self.label}: no JointState message on {topic} names all wheel joints "
                    f"{self.joints}; set the robot config's `wheel_joints`"
                )
            self.notes.append(
                f"{skipped_joint_msgs} JointState message(s) on {topic} without all wheel joints "
                f"{self.joints}: skipped"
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
        writer = RecordingWriter(
            out_dir,
            check_name(name or rec_meta.get("name") or self.bag.stem),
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
            try:
                path = writer.close(repair=repair, max_removed_fraction=max_removed_fraction)
            except RecordingError as e:
                hint = (
                    ""
                    if repair
                    else "\nImport again with repair (--repair) to remove bad samples, with a count."
                )
                raise RecordingError(
                    f"{self.label}: imported data is invalid: {e}{hint}", e.problems
                ) from e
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
        # rgb stamp -> depth stamp (None without a depth topic)
        wanted: dict[int, int | None] = {ns: None for ns in rgb_ns}
        if depth_topic is not None and self.stamps["depth"]:
            d = np.array(sorted(set(self.stamps["depth"])), dtype=np.int64)
            wanted = {}
            for ns in rgb_ns:
                i = int(np.searchsorted(d, ns))
                j = min(
                    (k for k in (i - 1, i) if 0 <= k < d.size), key=lambda k: abs(int(d[k]) - ns)
                )
                if abs(int(d[j]) - ns) <= tol_s * 1e9:
                    wanted[ns] = int(d[j])
            if len(wanted) < len(rgb_ns):
                self.notes.append(
                    f"{len(rgb_ns) - len(wanted)} of {len(rgb_ns)} rgb image(s) had no depth image "
                    f"within {tol_s} s: skipped"
                )
        todo = sorted(wanted)
        uses = Counter(v for v in wanted.values() if v is not None)
        pending_rgb: dict[int, np.ndarray | bytes] = {}
        pending_depth: dict[int, np.ndarray] = {}
        done = 0

        def flush() -> None:
            nonlocal done
            while done < len(todo):
                ns = todo[done]
                dns = wanted[ns]
                if ns not in pending_rgb or (dns is not None and dns not in pending_depth):
                    return
                rgb = pending_rgb.pop(ns)
                depth = pending_depth.get(dns) if dns is not None else None
                if isinstance(rgb, bytes):
                    writer.add_frame_encoded(ns / 1e9, rgb, depth)
                else:
                    writer.add_frame(ns / 1e9, rgb, depth)
                done += 1
                if dns is not None:
                    uses[dns] -= 1
                    if uses[dns] == 0:
                        del pending_depth[dns]

        for conn, log_ns, msg in self._messages(
            {rgb_topic} | ({depth_topic} if depth_topic else set())
        ):
            ns = _stamp_ns(msg, log_ns)
            try:
                if conn.topic == depth_topic:
                    if uses.get(ns) and ns not in pending_depth:
                        if depth_fmt is None:
                            depth_fmt = (
                                "npy_f16" if str(msg.encoding).lower() == "32fc1" else "png16_mm"
                            )
                            writer.depth_format = depth_fmt
                        pending_depth[ns] = _decode_image(msg, "depth")
                elif (
                    ns in wanted
                    and ns not in pending_rgb
                    and (done == len(todo) or ns >= todo[done])
                ):
                    pending_rgb[ns] = self._rgb(msg, conn.msgtype, writer.rgb_format)
            except RecordingError as e:
                raise RecordingError(f"{self.label}: topic {conn.topic} at {ns} ns: {e}") from e
            flush()
        if done < len(todo):
            raise RecordingError(
                f"{self.label}: {len(todo) - done} frame(s) could not be assembled in the second pass"
            )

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


def _rate_hz(t: np.ndarray) -> float:
    return float((t.size - 1) / (t[-1] - t[0])) if t.size > 1 and t[-1] > t[0] else 0.0
