"""The ROS side of bag export and import: topics, frames, accepted message types, and the
builder of standard messages (ROS 2 CDR or ROS 1).

ROS quaternions are (x, y, z, w); recordings use (w, x, y, z).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from trav_nets.configs import load_robot_config as _load_robot_config
from trav_nets.geometry import matrix_to_quat
from trav_nets.recordings.format import RecordingError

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

TF_TOPIC = "/tf"


def load_robot_config(name: str, conf_dir: str | Path | None = None) -> dict[str, Any]:
    """Load ``<conf_dir>/robot/<name>.yaml`` as a plain dict (no Hydra needed)."""
    try:
        return _load_robot_config(name, conf_dir)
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


class Messages:
    """Builds and serialises standard messages for ROS 2 (CDR) or ROS 1."""

    def __init__(self, ros1: bool):
        from rosbags.typesys import Stores, get_typestore  # deferred: rosbags loads slowly

        self.ros1 = ros1
        self.store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
        if ros1 and "tf2_msgs/msg/TFMessage" not in self.store.types:
            from rosbags.typesys import get_types_from_msg  # deferred: as above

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


def to_ns(t: np.ndarray, label: str) -> np.ndarray:
    t = np.asarray(t, dtype=np.float64)
    if t.size and t.min() < 0:
        raise RecordingError(f"{label}: negative timestamps ({t.min()} s) cannot be ROS times")
    return np.rint(t * 1e9).astype(np.int64)
