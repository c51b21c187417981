"""ROS bag export: a recording as a ROS 2 bag (MCAP by default; sqlite3, and ROS 1 ``.bag`` for
tests and old tools) with standard message types on the topics of the robot config.

A ``std_msgs/String`` on the metadata topic carries recording.json and calibration.json, so
recording -> bag -> recording (``bag.importer``) restores segments, meta and calibration
exactly. Messages of all streams and frames are merged in time order.
"""

from __future__ import annotations

import heapq
import json
import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from trav_nets.geometry import interpolate_poses, invert_transform, quat_to_matrix
from trav_nets.recordings.bag.messages import (
    DEFAULT_WHEEL_JOINTS,
    METADATA_FORMAT,
    STORAGES,
    STREAM_TOPIC_PREFIX,
    TF_TOPIC,
    Messages,
    resolve_frames,
    resolve_topics,
    to_ns,
)
from trav_nets.recordings.format import TMP_PREFIX, RecordingError
from trav_nets.recordings.reader import Recording, open_recording
from trav_nets.recordings.targets import check_bag_target, check_output_folder, replace_path

# (stamp ns, order among equal stamps, topic, message type, message factory)
Message = tuple[int, int, str, str, Any]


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
        overwrite: replace an existing output, when it is a ROS bag (file or ROS 2 bag
            folder) or an empty folder; anything else is refused (``recordings.targets``).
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
    check_output_folder(out.parent, "bag export: output folder")
    check_bag_target(out, "bag export", overwrite)
    out.parent.mkdir(parents=True, exist_ok=True)
    # write into a private folder next to the output, then rename: an interrupted export
    # leaves no bag at ``out``
    tmp_dir = out.parent / f"{TMP_PREFIX}export-{out.name}-{os.getpid()}"
    if tmp_dir.exists():
        shutil.rmtree(tmp_dir)
    tmp_dir.mkdir()
    msgs = Messages(ros1=storage == "ros1")
    try:
        single_mcap = storage == "mcap" and out.suffix == ".mcap"
        bag_path = tmp_dir / (out.stem if single_mcap else out.name)
        if storage == "ros1":
            from rosbags.rosbag1 import Writer as Writer1  # deferred: rosbags loads slowly

            with Writer1(bag_path) as writer:
                _write_messages(rec, topics, msgs, writer, compress_rgb)
        else:
            from rosbags.rosbag2 import StoragePlugin, Writer  # deferred: as above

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
        check_bag_target(out, "bag export", overwrite)  # again: it may have changed meanwhile
        replace_path(bag_path, out)
    finally:
        shutil.rmtree(tmp_dir, ignore_errors=True)
    return out


def _write_messages(
    rec: Recording,
    topic_overrides: dict[str, str] | None,
    msgs: Messages,
    writer: Any,
    compress_rgb: bool = False,
) -> None:
    """Every message of the recording, merged by stamp, through ``writer``."""
    topics = resolve_topics(rec.robot, topic_overrides)
    frames = resolve_frames(rec.robot)
    joints = list(rec.robot.get("wheel_joints") or DEFAULT_WHEEL_JOINTS)
    if len(joints) != 4:
        raise RecordingError(
            f"{rec.label}: robot wheel_joints must name 4 joints [fl, fr, rl, rr], got {joints}"
        )
    ns0 = int(to_ns(np.array([rec.time_range()[0]]), rec.label)[0])
    sources: list[Iterator[Message]] = [
        iter(_static_messages(rec, topics, frames, msgs, ns0)),
        iter(_tf_messages(rec, frames, msgs)),
    ]
    for order, name in enumerate(rec.streams(), start=2):
        sources.append(_stream_messages(rec, name, order, topics, frames, joints, msgs))
    if len(rec.frames):
        order = len(rec.streams()) + 2
        sources.append(_frame_messages(rec, order, topics, frames, msgs, compress_rgb))
    connections: dict[str, Any] = {}
    for ns, _, topic, typ, make in heapq.merge(*sources, key=lambda m: (m[0], m[1])):
        if topic not in connections:
            connections[topic] = writer.add_connection(topic, typ, typestore=msgs.store)
        writer.write(connections[topic], ns, msgs.serialize(make()))


def _static_messages(
    rec: Recording, topics: dict[str, str], frames: dict[str, str], msgs: Messages, ns0: int
) -> list[Message]:
    """Metadata and static transforms, at the first timestamp."""
    meta = {
        "format": METADATA_FORMAT,
        "version": 1,
        "recording": rec.meta,
        "calibration": rec.calibration,
    }
    edges = [(frames["base"], frames["imu"], rec.T_base_imu)]
    if rec.has_camera:
        edges.append((frames["base"], frames["camera"], rec.T_base_cam))
    return [
        (ns0, 0, topics["metadata"], "std_msgs/msg/String", lambda: msgs.string(json.dumps(meta))),
        (ns0, 1, topics["tf_static"], "tf2_msgs/msg/TFMessage", lambda: msgs.tf(ns0, edges)),
    ]


def _stream_messages(
    rec: Recording,
    name: str,
    order: int,
    topics: dict[str, str],
    frames: dict[str, str],
    joints: list[str],
    msgs: Messages,
) -> Iterator[Message]:
    """One stream's messages: standard types for the standard streams, else
    std_msgs/Float64MultiArray ``[t, values...]`` on ``STREAM_TOPIC_PREFIX + name``."""
    s = rec.stream(name)
    ns = to_ns(s.t, f"{rec.label}: stream {name!r}")
    v = s.values
    standard = {
        "imu": ("sensor_msgs/msg/Imu", lambda i: msgs.imu(ns[i], frames["imu"], v[i])),
        "odometry": (
            "nav_msgs/msg/Odometry",
            lambda i: msgs.odometry(ns[i], frames["odom"], frames["base"], v[i]),
        ),
        "pose": (
            "nav_msgs/msg/Odometry",
            lambda i: msgs.odometry(ns[i], frames["world"], frames["base"], v[i]),
        ),
        "wheels": (
            "sensor_msgs/msg/JointState",
            lambda i: msgs.joint_state(ns[i], frames["base"], joints, v[i]),
        ),
        "bumper": (
            "geometry_msgs/msg/WrenchStamped",
            lambda i: msgs.wrench(ns[i], frames["base"], v[i, 1]),
        ),
        "cmd": (
            "geometry_msgs/msg/TwistStamped",
            lambda i: msgs.twist_stamped(ns[i], frames["base"], v[i, 0], v[i, 1]),
        ),
    }
    if name in standard:
        topic = topics[name]
        typ, make = standard[name]
    else:
        topic, typ = STREAM_TOPIC_PREFIX + name, "std_msgs/msg/Float64MultiArray"
        label = ",".join(["t", *s.columns])

        def make(i: int) -> Any:
            return msgs.multiarray(label, np.concatenate([[s.t[i]], v[i]]))

    for i in range(len(s)):
        yield int(ns[i]), order, topic, typ, (lambda i=i: make(i))


def _frame_messages(
    rec: Recording,
    order: int,
    topics: dict[str, str],
    frames: dict[str, str],
    msgs: Messages,
    compress_rgb: bool,
) -> Iterator[Message]:
    """CameraInfo, rgb (raw, or compressed for JPEG recordings and ``compress_rgb``) and
    depth of every frame."""
    cam = rec.calibration["camera"]
    fmt = (rec.meta["frames"].get("rgb") or {}).get("format", "png")
    dfmt = (rec.meta["frames"].get("depth") or {}).get("format")
    compressed = fmt == "jpg" or compress_rgb
    kind = "jpeg" if fmt == "jpg" else "png"
    cam_frame = frames["camera"]
    for f in rec.frames:
        ns = int(to_ns(np.array([f.t]), f.label)[0])
        yield (
            ns,
            order,
            topics["camera_info"],
            "sensor_msgs/msg/CameraInfo",
            (lambda ns=ns: msgs.camera_info(ns, cam_frame, cam)),
        )
        if compressed:
            yield (
                ns,
                order,
                topics["rgb"] + "/compressed",
                "sensor_msgs/msg/CompressedImage",
                (lambda ns=ns, f=f: msgs.compressed(ns, cam_frame, f.rgb_path.read_bytes(), kind)),
            )
        else:
            yield (
                ns,
                order,
                topics["rgb"],
                "sensor_msgs/msg/Image",
                (lambda ns=ns, f=f: msgs.image(ns, cam_frame, f.rgb(), "rgb8")),
            )
        if f.depth_path is not None:
            yield (
                ns,
                order,
                topics["depth"],
                "sensor_msgs/msg/Image",
                (lambda ns=ns, f=f: _depth_message(msgs, ns, cam_frame, f.depth_path, dfmt)),
            )


def _tf_messages(
    rec: Recording, frames: dict[str, str], msgs: Messages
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
        ns = to_ns(t, f"{rec.label}: /tf")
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


def _depth_message(msgs: Messages, ns: int, frame: str, path: Path, fmt: str | None) -> Any:
    if fmt == "png16_mm":
        mm = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if mm is None or mm.dtype != np.uint16:
            raise RecordingError(f"depth file {path}: unreadable or not uint16")
        return msgs.image(ns, frame, mm.astype("<u2"), "16UC1")
    d = np.load(path, allow_pickle=False).astype("<f4")
    return msgs.image(ns, frame, d, "32FC1")
