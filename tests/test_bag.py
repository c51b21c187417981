"""ROS bag export/import: round trips through MCAP, sqlite3 and ROS 1, and bags from "real" robots."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from _recording_factory import TEST_ROBOT, drive_arrays, make_recording, pattern_depth, pattern_rgb
from trav_nets.geometry import make_transform, quat_to_matrix
from trav_nets.recordings import RecordingError, open_recording
from trav_nets.recordings.bag import export_bag, import_bag, load_robot_config, resolve_topics


@pytest.fixture(scope="module")
def source(tmp_path_factory) -> Path:
    return make_recording(tmp_path_factory.mktemp("src"))


def _assert_same_recording(a, b, exact_frames: bool = True):
    assert b.streams() == a.streams()
    for name in a.streams():
        sa, sb = a.stream(name), b.stream(name)
        assert np.array_equal(sa.values, sb.values), name  # float64 values travel exactly
        assert np.max(np.abs(sa.t - sb.t)) <= 0.6e-9, name  # ROS stamps are integer nanoseconds
        assert (sb.columns, sb.units, sb.frame) == (sa.columns, sa.units, sa.frame)
    assert len(b.frames) == len(a.frames)
    assert np.max(np.abs(b.frame_times - a.frame_times)) <= 0.6e-9
    for fa, fb in zip(a.frames, b.frames):
        if exact_frames:
            assert fb.rgb_path.read_bytes() == fa.rgb_path.read_bytes()
        assert np.array_equal(fb.rgb(), fa.rgb())
        da, db = fa.depth(), fb.depth()
        assert np.array_equal(np.isnan(da), np.isnan(db)) and np.array_equal(
            da[~np.isnan(da)], db[~np.isnan(db)]
        )
    assert b.calibration == a.calibration
    assert (b.segments, b.outcome, b.user_meta, b.robot, b.source) == (
        a.segments,
        a.outcome,
        a.user_meta,
        a.robot,
        a.source,
    )


@pytest.mark.parametrize(
    ("storage", "out_name"),
    [("mcap", "drive.mcap"), ("sqlite3", "drive_db3"), ("ros1", "drive.bag")],
)
def test_round_trip(source: Path, tmp_path: Path, storage: str, out_name: str):
    bag = export_bag(source, tmp_path / out_name, storage=storage)
    assert bag.is_file() == (storage != "sqlite3")
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".tmp")]
    result = import_bag(bag, tmp_path / "back", robot={"name": "ignored"})
    a, b = open_recording(source), open_recording(result.path)
    assert b.name == "r0000"
    _assert_same_recording(a, b)
    assert b.truth is None  # truth/ stays with the simulated recording
    assert b.meta["imported_from"]["bag"] == out_name


def test_round_trip_jpeg_and_float_depth(tmp_path: Path):
    src = make_recording(tmp_path / "src", rgb_format="jpg", depth_format="npy_f16")
    bag = export_bag(src, tmp_path / "d.mcap")
    b = open_recording(import_bag(bag, tmp_path / "back", robot=TEST_ROBOT).path)
    _assert_same_recording(open_recording(src), b)  # JPEG bytes pass through unchanged
    assert b.meta["frames"]["depth"]["format"] == "npy_f16"


@pytest.mark.parametrize("with_metadata", [True, False])
def test_compressed_png_export(source: Path, tmp_path: Path, with_metadata: bool):
    bag = export_bag(source, tmp_path / "c.mcap", compress_rgb=True)
    raw = export_bag(source, tmp_path / "r.mcap")
    assert bag.stat().st_size < raw.stat().st_size
    topics = None if with_metadata else {"metadata": "/not/there"}
    b = open_recording(import_bag(bag, tmp_path / "back", robot=TEST_ROBOT, topics=topics).path)
    a = open_recording(source)
    assert b.meta["frames"]["rgb"]["format"] == "png"
    assert all(
        fb.rgb_path.read_bytes() == fa.rgb_path.read_bytes() for fa, fb in zip(a.frames, b.frames)
    )


def test_bag_uses_standard_types_and_robot_topics(source: Path, tmp_path: Path):
    from rosbags.highlevel import AnyReader

    robot = dict(TEST_ROBOT)
    rec_topics = resolve_topics(robot, {"imu": "/sensors/imu"})
    bag = export_bag(source, tmp_path / "d.mcap", topics={"imu": "/sensors/imu"})
    with AnyReader([bag]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        counts = {c.topic: c.msgcount for c in reader.connections}
        imu = next(c for c in reader.connections if c.topic == "/sensors/imu")
        _, _, raw = next(reader.messages(connections=[imu]))
        msg = reader.deserialize(raw, imu.msgtype)
        odom = next(c for c in reader.connections if c.topic == "/odom")
        _, _, raw_odom = next(reader.messages(connections=[odom]))
        q_odom = reader.deserialize(raw_odom, odom.msgtype).pose.pose.orientation
        tf_conn = next(c for c in reader.connections if c.topic == "/tf")
        tf_at_2s = {}
        for _, ns, raw_tf in reader.messages(connections=[tf_conn]):
            if ns == 2_000_000_000:
                tr = reader.deserialize(raw_tf, tf_conn.msgtype).transforms[0]
                tf_at_2s[(tr.header.frame_id, tr.child_frame_id)] = [tr.transform.translation.x]
    assert types == {
        "/sensors/imu": "sensor_msgs/msg/Imu",
        "/odom": "nav_msgs/msg/Odometry",
        "/ground_truth/odom": "nav_msgs/msg/Odometry",
        "/joint_states": "sensor_msgs/msg/JointState",
        "/bumper": "geometry_msgs/msg/WrenchStamped",
        "/cmd_vel": "geometry_msgs/msg/TwistStamped",
        "/camera/color/image_raw": "sensor_msgs/msg/Image",
        "/camera/depth/image_raw": "sensor_msgs/msg/Image",
        "/camera/color/camera_info": "sensor_msgs/msg/CameraInfo",
        "/tf_static": "tf2_msgs/msg/TFMessage",
        "/tf": "tf2_msgs/msg/TFMessage",
        "/trav_nets/recording": "std_msgs/msg/String",
    }
    assert rec_topics["imu"] == "/sensors/imu"
    assert counts["/sensors/imu"] == 400 and counts["/camera/color/image_raw"] == 4
    assert msg.header.frame_id == "imu_link"
    assert msg.linear_acceleration.z == drive_arrays()["imu"][1][0, 2]
    assert msg.orientation_covariance[0] == -1.0
    assert (q_odom.x, q_odom.y, q_odom.z, q_odom.w) == (
        0.0,
        0.0,
        0.0,
        1.0,
    )  # ROS order (x, y, z, w)
    # /tf: odom -> base_link per odometry sample, map -> odom = T_world_base inv(T_odom_base) per pose
    assert counts["/tf"] == 201 + 201
    assert tf_at_2s[("odom", "base_link")][0] == pytest.approx(1.02)  # odometry x = 1.02 * 0.5 t
    assert tf_at_2s[("map", "odom")][0] == pytest.approx(1.0 - 1.02)  # pose x = 0.5 t


def test_export_refuses_overwrite(source: Path, tmp_path: Path):
    out = export_bag(source, tmp_path / "d.mcap")
    with pytest.raises(RecordingError, match=r"d.mcap already exists; pass overwrite=True"):
        export_bag(source, out)
    export_bag(source, out, overwrite=True)
    with pytest.raises(RecordingError, match="storage 'zip'"):
        export_bag(source, tmp_path / "e.mcap", storage="zip")


# ---------------------------------------------------------------- bags from real robots
class _BagBuilder:
    """Writes a ROS 2 bag the way a robot would (no trav_nets metadata), with raw rosbags types."""

    def __init__(self, path: Path):
        self.ts = get_typestore(Stores.ROS2_HUMBLE)
        self.T = self.ts.types
        self.w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.w.open()
        self.conns: dict[str, object] = {}
        self.items: list[tuple[int, str, object]] = []

    def header(self, ns: int, frame: str):
        return self.T["std_msgs/msg/Header"](
            stamp=self.T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
            frame_id=frame,
        )

    def vec(self, x, y, z):
        return self.T["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)

    def quat(self, x, y, z, w):
        return self.T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)

    def add(self, topic: str, ns: int, msg) -> None:
        self.items.append((ns, topic, msg))

    def close(self) -> None:
        for ns, topic, msg in sorted(self.items, key=lambda x: x[0]):
            if topic not in self.conns:
                self.conns[topic] = self.w.add_connection(topic, msg.__msgtype__, typestore=self.ts)
            self.w.write(self.conns[topic], ns, bytes(self.ts.serialize_cdr(msg, msg.__msgtype__)))
        self.w.close()


T0_NS = 1_700_000_000 * 10**9  # real bags use epoch time


def _real_bag(path: Path, imu_nan_at: tuple[int, ...] = ()) -> dict:
    """A bag like a Husky's: Imu, Odometry, JointState (6 joints, other order), Twist, bgr8 + 16UC1, tf chain."""
    b = _BagBuilder(path)
    T = b.T
    ref: dict = {"imu": [], "odom": [], "wheels": [], "cmd": []}
    for i in range(50):  # 100 Hz IMU, 0.5 s
        ns = T0_NS + i * 10_000_000
        a = [0.1 * i, -0.2, 9.8 + 0.01 * i]
        if i in imu_nan_at:
            a[2] = float("nan")
        w = [0.001 * i, 0.002, -0.003]
        b.add("/imu/data", ns, T["sensor_msgs/msg/Imu"](
            header=b.header(ns, "imu_link"), orientation=b.quat(0.0, 0.0, 0.0, 1.0), orientation_covariance=np.zeros(9),
            angular_velocity=b.vec(*w), angular_velocity_covariance=np.zeros(9),
            linear_acceleration=b.vec(*a), linear_acceleration_covariance=np.zeros(9)))  # fmt: skip
        ref["imu"].append([ns / 1e9, *a, *w])
    s = np.sin(0.3 / 2)
    for i in range(10):  # 20 Hz odometry, yawed by 0.3 rad: ROS (x, y, z, w) = (0, 0, s, c)
        ns = T0_NS + i * 50_000_000
        P = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=0.05 * i, y=0.0, z=0.0),
            orientation=b.quat(0.0, 0.0, s, np.cos(0.15)),
        )
        tw = T["geometry_msgs/msg/Twist"](linear=b.vec(1.0, 0.0, 0.0), angular=b.vec(0.0, 0.0, 0.1))
        b.add("/odom", ns, T["nav_msgs/msg/Odometry"](
            header=b.header(ns, "odom"), child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=P, covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=tw, covariance=np.zeros(36))))  # fmt: skip
        ref["odom"].append([ns / 1e9, 0.05 * i, 0, 0, np.cos(0.15), 0, 0, s, 1.0, 0, 0, 0, 0, 0.1])
        names = [
            "rear_right_wheel_joint",
            "arm_joint",
            "front_left_wheel_joint",
            "rear_left_wheel_joint",
            "pan_joint",
            "front_right_wheel_joint",
        ]
        pos = np.array([4.0, 9.0, 1.0, 3.0, 9.0, 2.0]) + i
        vel = np.array([40.0, 90.0, 10.0, 30.0, 90.0, 20.0])
        b.add(
            "/joint_states",
            ns + 1000,
            T["sensor_msgs/msg/JointState"](
                header=b.header(ns + 1000, ""),
                name=names,
                position=pos,
                velocity=vel,
                effort=np.zeros(0),
            ),
        )
        ref["wheels"].append([(ns + 1000) / 1e9, 1 + i, 2 + i, 3 + i, 4 + i, 10, 20, 30, 40])
        # unstamped Twist on /cmd_vel, as most robots publish it: log time is used
        b.add(
            "/cmd_vel",
            ns + 2000,
            T["geometry_msgs/msg/Twist"](
                linear=b.vec(0.7, 0.0, 0.0), angular=b.vec(0.0, 0.0, -0.2)
            ),
        )
        ref["cmd"].append([(ns + 2000) / 1e9, 0.7, -0.2])
    K = np.array([100.0, 0, 7.5, 0, 100.0, 5.5, 0, 0, 1])
    for i in range(3):  # 10 Hz camera; depth arrives 3 ms later; the last rgb image has no depth
        ns = T0_NS + i * 100_000_000
        bgr = np.zeros((12, 16, 3), np.uint8)
        bgr[..., 0] = 200  # blue
        bgr[..., 2] = 10 * i  # red
        b.add(
            "/camera/color/image_raw",
            ns,
            T["sensor_msgs/msg/Image"](
                header=b.header(ns, "camera_color_optical_frame"),
                height=12,
                width=16,
                encoding="bgr8",
                is_bigendian=0,
                step=48,
                data=bgr.ravel(),
            ),
        )
        b.add("/camera/color/camera_info", ns, T["sensor_msgs/msg/CameraInfo"](
            header=b.header(ns, "camera_color_optical_frame"), height=12, width=16, distortion_model="plumb_bob",
            d=np.array([0.1, 0, 0, 0, 0]), k=K, r=np.eye(3).ravel(), p=np.zeros(12), binning_x=0, binning_y=0,
            roi=T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)))  # fmt: skip
        if i < 2:
            mm = np.full((12, 16), 1000 + 100 * i, np.uint16)
            mm[0, 0] = 0
            b.add(
                "/camera/depth/image_raw",
                ns + 3_000_000,
                T["sensor_msgs/msg/Image"](
                    header=b.header(ns + 3_000_000, "camera_color_optical_frame"),
                    height=12,
                    width=16,
                    encoding="16UC1",
                    is_bigendian=0,
                    step=32,
                    data=mm.view(np.uint8).ravel(),
                ),
            )
    # tf chain base_link -> camera_link (x + 0.3, z + 0.2) -> optical frame (standard rotation)
    tr = T["geometry_msgs/msg/TransformStamped"]
    tfs = [
        tr(
            header=b.header(T0_NS, "base_link"),
            child_frame_id="camera_link",
            transform=T["geometry_msgs/msg/Transform"](
                translation=b.vec(0.3, 0.0, 0.2), rotation=b.quat(0.0, 0.0, 0.0, 1.0)
            ),
        ),
        tr(
            header=b.header(T0_NS, "camera_link"),
            child_frame_id="camera_color_optical_frame",
            transform=T["geometry_msgs/msg/Transform"](
                translation=b.vec(0.0, 0.0, 0.0), rotation=b.quat(-0.5, 0.5, -0.5, 0.5)
            ),
        ),
    ]
    b.add("/tf_static", T0_NS, T["tf2_msgs/msg/TFMessage"](transforms=tfs))
    b.add("/diagnostics", T0_NS, T["std_msgs/msg/String"](data="ok"))
    b.close()
    return {k: np.array(v) for k, v in ref.items()}


HUSKY_LIKE = {
    "name": "husky_test",
    "wheel_joints": TEST_ROBOT["wheel_joints"],
    "frames": TEST_ROBOT["frames"],
}


def test_import_real_robot_bag(tmp_path: Path):
    ref = _real_bag(tmp_path / "husky_run")
    result = import_bag(tmp_path / "husky_run", tmp_path / "recs", robot=HUSKY_LIKE)
    rec = open_recording(result.path)
    assert (
        rec.name == "husky_run" and rec.source == "ros2_bag" and rec.robot["name"] == "husky_test"
    )
    assert rec.streams() == ["odometry", "imu", "wheels", "cmd"]
    for name, key in (("imu", "imu"), ("odometry", "odom"), ("wheels", "wheels"), ("cmd", "cmd")):
        s = rec.stream(name)
        assert np.allclose(s.t, ref[key][:, 0], rtol=0, atol=1e-6), name
        assert np.allclose(s.values, ref[key][:, 1:], rtol=0, atol=1e-12), name
    # (x, y, z, w) -> (w, x, y, z): yaw 0.3 survives
    q = rec.stream("odometry")["qw", "qx", "qy", "qz"][0]
    assert np.allclose(quat_to_matrix(q)[:2, 0], [np.cos(0.3), np.sin(0.3)])
    # two frames paired with depth 3 ms later; the third (no depth) is reported, not silently lost
    assert len(rec.frames) == 2
    rgb = rec.frames[1].rgb()
    assert rgb.shape == (12, 16, 3) and rgb[0, 0].tolist() == [10, 0, 200]  # bgr8 -> RGB
    d = rec.frames[1].depth()
    assert np.isnan(d[0, 0]) and np.allclose(d[1:, 1:], 1.1)
    assert any(
        "1 of 3 rgb image(s) had no depth image within 0.02 s: skipped" in n for n in result.notes
    )
    assert any("topic /bumper (bumper) not in the bag" in n for n in result.notes)
    assert any(
        n.startswith("topics in the bag:") and "/diagnostics (std_msgs/msg/String)" in n
        for n in result.notes
    )
    assert any("topics ignored: /diagnostics" in n for n in result.notes)
    assert any("T_base_imu assumed identity" in n for n in result.notes)
    assert rec.meta["imported_from"]["notes"] == result.notes
    # calibration from CameraInfo and the composed tf chain
    cam = rec.calibration["camera"]
    assert (
        cam["K"] == [[100.0, 0.0, 7.5], [0.0, 100.0, 5.5], [0.0, 0.0, 1.0]] and cam["D"][0] == 0.1
    )
    R_opt = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # optical z = base x
    assert np.allclose(rec.T_base_cam, make_transform(R_opt, [0.3, 0.0, 0.2]), atol=1e-12)
    assert cam["rate_hz"] == pytest.approx(10.0)
    assert rec.calibration["imu"]["rate_hz"] == pytest.approx(100.0)


def test_import_bad_imu_needs_repair(tmp_path: Path):
    _real_bag(tmp_path / "run", imu_nan_at=(7,))
    with pytest.raises(
        RecordingError,
        match=r"(?s)imported data is invalid.*stream 'imu': 1 sample\(s\) with NaN.*--repair",
    ):
        import_bag(tmp_path / "run", tmp_path / "recs", robot=HUSKY_LIKE)
    assert list((tmp_path / "recs").iterdir()) == []  # nothing half-written
    result = import_bag(
        tmp_path / "run",
        tmp_path / "recs",
        robot=HUSKY_LIKE,
        repair=True,
        max_removed_fraction=0.05,
    )
    assert result.repair_report == {"imu": {"nonfinite": 1, "nonincreasing": 0, "kept": 49}}
    assert any("removed 1 NaN/inf and 0 non-increasing" in n for n in result.notes)
    assert len(open_recording(result.path).stream("imu")) == 49


def test_import_no_known_topics(tmp_path: Path):
    _real_bag(tmp_path / "run")
    robot = {"name": "other", "topics": {k: f"/robot2{v}" for k, v in resolve_topics({}).items()}}
    with pytest.raises(
        RecordingError,
        match=r"none of the robot's topics is in the bag.*topics in the bag: .*/imu/data \(sensor_msgs/msg/Imu\)",
    ):
        import_bag(tmp_path / "run", tmp_path / "recs", robot=robot)


def test_import_wrong_type(tmp_path: Path):
    _real_bag(tmp_path / "run")
    with pytest.raises(
        RecordingError,
        match=r"topic /diagnostics \(imu\) has type std_msgs/msg/String, expected one of \('sensor_msgs/msg/Imu',\)",
    ):
        import_bag(
            tmp_path / "run", tmp_path / "recs", robot=HUSKY_LIKE, topics={"imu": "/diagnostics"}
        )


def test_import_missing_wheel_joints(tmp_path: Path):
    _real_bag(tmp_path / "run")
    robot = dict(HUSKY_LIKE, wheel_joints=["a", "b", "c", "d"])
    with pytest.raises(
        RecordingError, match=r"no JointState message on /joint_states names all wheel joints \['a'"
    ):
        import_bag(tmp_path / "run", tmp_path / "recs", robot=robot)


def test_import_not_a_bag(tmp_path: Path):
    with pytest.raises(RecordingError, match="not found"):
        import_bag(tmp_path / "nope.mcap", tmp_path / "recs", robot=HUSKY_LIKE)
    (tmp_path / "junk.mcap").write_bytes(b"garbage")
    with pytest.raises(RecordingError, match="cannot be read as a ROS 1/ROS 2 bag"):
        import_bag(tmp_path / "junk.mcap", tmp_path / "recs", robot=HUSKY_LIKE)


def test_load_robot_config(tmp_path: Path):
    (tmp_path / "robot").mkdir()
    (tmp_path / "robot" / "rover.yaml").write_text(
        "name: rover\nwheel_radius_m: 0.1\ntopics:\n  imu: /rover/imu\nwheel_joints: [a, b, c, d]\n"
    )
    robot = load_robot_config("rover", conf_dir=tmp_path)
    assert robot["wheel_radius_m"] == 0.1 and resolve_topics(robot)["imu"] == "/rover/imu"
    assert resolve_topics(robot)["odometry"] == "/odom"  # defaults fill the rest
    with pytest.raises(
        RecordingError,
        match=r"robot='husky': no robot config named 'husky' .*available: \['rover'\]",
    ):
        load_robot_config("husky", conf_dir=tmp_path)
    with pytest.raises(RecordingError, match="unknown keys"):
        resolve_topics({"topics": {"lidar": "/points"}})


def test_metadata_json_is_plain(source: Path, tmp_path: Path):
    """The metadata topic is readable by any tool: JSON with recording and calibration."""
    from rosbags.highlevel import AnyReader

    bag = export_bag(source, tmp_path / "d.mcap")
    with AnyReader([bag]) as reader:
        conn = next(c for c in reader.connections if c.topic == "/trav_nets/recording")
        _, _, raw = next(reader.messages(connections=[conn]))
        meta = json.loads(reader.deserialize(raw, conn.msgtype).data)
    assert meta["recording"]["segments"][1]["outcome"] == "stuck"
    assert meta["calibration"]["camera"]["width"] == 32
    assert np.array_equal(pattern_rgb(0), open_recording(source).frames[0].rgb())
    assert pattern_depth(0).shape == (24, 32)


def test_round_trip_motors_and_user_streams(tmp_path: Path):
    """Streams without a standard message travel as Float64MultiArray, timestamps exactly."""
    from trav_nets.recordings import RecordingWriter

    t = np.cumsum(np.full(30, 1 / 6.5))  # not whole nanoseconds
    with RecordingWriter(
        tmp_path / "src",
        "boreal",
        robot={"name": "husky"},
        source="borealtc",
        meta={"terrain": "ICE"},
    ) as w:
        w.set_calibration(imu={})
        w.add_stream("motors", t, np.column_stack([t, 2 * t, -t, 0.5 * t]))
        w.add_stream(
            "temps",
            t,
            t[:, None] ** 2,
            columns=["motor_c"],
            units=["degC"],
            frame="base",
            rate_hz=6.5,
        )
    bag = export_bag(tmp_path / "src" / "boreal", tmp_path / "b.mcap")
    a = open_recording(tmp_path / "src" / "boreal")
    b = open_recording(import_bag(bag, tmp_path / "back", robot={"name": "husky"}).path)
    for name in ("motors", "temps"):
        assert np.array_equal(a.stream(name).t, b.stream(name).t)
        assert np.array_equal(a.stream(name).values, b.stream(name).values)
        assert b.stream(name).units == a.stream(name).units
    assert b.user_meta == {"terrain": "ICE"} and b.source == "borealtc"


@pytest.mark.parametrize(("storage", "out_name"), [("mcap", "d.mcap"), ("ros1", "d.bag")])
def test_import_without_metadata_uses_camera_info_and_tf(
    source: Path, tmp_path: Path, storage: str, out_name: str
):
    """What a bag from another tool gives: calibration from CameraInfo (ROS 1: K/D, ROS 2: k/d) and /tf_static."""
    bag = export_bag(source, tmp_path / out_name, storage=storage)
    result = import_bag(bag, tmp_path / "back", robot=TEST_ROBOT, topics={"metadata": "/not/there"})
    a, b = open_recording(source), open_recording(result.path)
    assert b.source == ("ros1_bag" if storage == "ros1" else "ros2_bag") and b.segments == []
    assert np.allclose(b.T_base_cam, a.T_base_cam, atol=1e-12)
    assert (
        np.array_equal(b.camera.K, a.camera.K)
        and b.calibration["camera"]["D"] == a.calibration["camera"]["D"]
    )
    assert b.calibration["camera"]["rate_hz"] == pytest.approx(2.0)
    assert b.calibration["imu"]["rate_hz"] == pytest.approx(100.0)
    for name in a.streams():
        assert np.array_equal(a.stream(name).values, b.stream(name).values), name
    assert np.array_equal(b.frames[3].rgb(), a.frames[3].rgb())
    assert any("topics ignored: " in n and "/trav_nets/recording" in n for n in result.notes)
