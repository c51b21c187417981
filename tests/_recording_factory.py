"""A small synthetic recording with every stream, frames with a test pattern, and truth.

The drive is hand-made so that tests know the answers: the robot drives along +x at
``SPEED_M_S`` from x = 0, level, yaw 0; the truth map (0.1 m cells centred at x = -1.0,
-0.9, ...) has class 0 ("grass") in the cells up to x = 0.9 and class 1 ("gravel") from the
cell centred at x = 1.0, so the boundary is at x = 0.95 m, t = 1.9 s. IMU samples are at
t = (i + 0.5) / 100 s; the vertical specific force is g plus a sine of amplitude
``AMPLITUDE[class]`` at ``FREQ_HZ`` (10 samples a period): 190 samples (19 periods) on grass,
210 (21 periods) on gravel, so the gravity-removed vertical acceleration has mean 0 and
standard deviation amplitude / sqrt(2) on each class, exactly.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trav_nets.recordings import RecordingWriter

G = 9.81
SPEED_M_S = 0.5
DURATION_S = 4.0  # x goes 0 -> 2 m: 2 s on grass, 2 s on gravel
IMU_RATE_HZ = 100.0
FREQ_HZ = 10.0
BOUNDARY_X_M = 0.95
AMPLITUDE = {0: 0.5, 1: 2.0}
CLASSES = {0: "grass", 1: "gravel"}
WIDTH, HEIGHT = 32, 24

TEST_ROBOT = {
    "name": "testbot",
    "wheel_radius_m": 0.11,
    "track_m": 0.4,
    "wheelbase_m": 0.3,
    "mass_kg": 12.0,
    "footprint_m": [0.5, 0.45],
    "topics": {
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
    },
    "frames": {
        "base": "base_link",
        "odom": "odom",
        "world": "map",
        "camera": "camera_color_optical_frame",
        "imu": "imu_link",
    },
    "wheel_joints": [
        "front_left_wheel_joint",
        "front_right_wheel_joint",
        "rear_left_wheel_joint",
        "rear_right_wheel_joint",
    ],
}

# Camera 0.3 m above base, looking forward: optical z = base x, optical x = -base y, optical y = -base z.
R_BASE_CAM = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
T_BASE_CAM = np.eye(4)
T_BASE_CAM[:3, :3] = R_BASE_CAM
T_BASE_CAM[:3, 3] = [0.2, 0.0, 0.3]
K = np.array([[20.0, 0.0, (WIDTH - 1) / 2], [0.0, 20.0, (HEIGHT - 1) / 2], [0.0, 0.0, 1.0]])


def pattern_rgb(index: int) -> np.ndarray:
    """(HEIGHT, WIDTH, 3) uint8: red = column ramp, green = row ramp, blue = frame index."""
    u, v = np.meshgrid(np.arange(WIDTH), np.arange(HEIGHT))
    return np.stack([u * 8 % 256, v * 10 % 256, np.full_like(u, index * 40 % 256)], axis=-1).astype(
        np.uint8
    )


def pattern_depth(index: int) -> np.ndarray:
    """(HEIGHT, WIDTH) float32 metres, a ramp with a hole (NaN = no return) in the corner."""
    u, v = np.meshgrid(np.arange(WIDTH), np.arange(HEIGHT))
    d = (1.0 + 0.05 * u + 0.1 * v + 0.25 * index).astype(np.float32)
    d[:2, :2] = np.nan
    return d


def drive_arrays() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Stream name -> (t, values) of the hand-made drive."""
    out = {}
    t_pose = np.arange(0.0, DURATION_S + 1e-9, 0.02)
    x = SPEED_M_S * t_pose
    zeros = np.zeros_like(t_pose)
    ones = np.ones_like(t_pose)
    out["pose"] = (t_pose, np.column_stack([x, zeros, zeros, ones, zeros, zeros, zeros]))
    odo = np.column_stack(
        [
            1.02 * x,
            zeros,
            zeros,
            ones,
            zeros,
            zeros,
            zeros,
            zeros + SPEED_M_S,
            zeros,
            zeros,
            zeros,
            zeros,
            zeros,
        ]
    )
    out["odometry"] = (t_pose, odo)
    t_imu = (np.arange(0, int(DURATION_S * IMU_RATE_HZ)) + 0.5) / IMU_RATE_HZ
    cls = (SPEED_M_S * t_imu >= BOUNDARY_X_M).astype(int)
    amp = np.where(cls == 1, AMPLITUDE[1], AMPLITUDE[0])
    az = G + amp * np.sin(2 * np.pi * FREQ_HZ * t_imu)
    z = np.zeros_like(t_imu)
    out["imu"] = (t_imu, np.column_stack([z + 0.01, z - 0.02, az, z, z, z + 0.001]))
    t_w = np.arange(0.0, DURATION_S + 1e-9, 0.05)
    pos = SPEED_M_S * t_w / TEST_ROBOT["wheel_radius_m"]
    vel = np.full_like(t_w, SPEED_M_S / TEST_ROBOT["wheel_radius_m"])
    out["wheels"] = (t_w, np.column_stack([pos, pos, pos, pos, vel, vel, vel, vel]))
    t_b = np.arange(0.0, DURATION_S + 1e-9, 0.1)
    force = np.where(t_b > 3.5, 12.5, 0.0)
    out["bumper"] = (t_b, np.column_stack([(force > 5.0).astype(float), force]))
    out["cmd"] = (t_b, np.column_stack([np.full_like(t_b, SPEED_M_S), np.zeros_like(t_b)]))
    return out


def truth_arrays() -> dict:
    """Truth maps: 4 m x 2 m at 0.1 m, origin (-1, -1); class 1 in cells centred at x >= 1 m."""
    res = 0.1
    origin = (-1.0, -1.0)
    h, w = 21, 41
    xs = origin[0] + np.arange(w) * res
    ys = origin[1] + np.arange(h) * res
    X, Y = np.meshgrid(xs, ys)
    heights = (0.01 * X + 0.02 * Y).astype(np.float32)
    class_map = (X >= BOUNDARY_X_M).astype(np.uint8)
    obstacle_map = np.zeros((h, w), np.uint8)
    obstacle_map[0, 0] = 1
    return {
        "heights": heights,
        "heights_macro": heights,
        "class_map": class_map,
        "obstacle_map": obstacle_map,
        "resolution_m": res,
        "origin_xy": origin,
        "classes": dict(CLASSES),
        "obstacles": [{"kind": "rock", "xy": [-1.0, -1.0]}],
        "world": {"name": "test_world", "seed": 7, "config": {"size_m": [4, 2]}},
    }


def make_recording(
    out_dir: str | Path,
    name: str = "r0000",
    n_frames: int = 4,
    with_depth: bool = True,
    with_truth: bool = True,
    rgb_format: str = "png",
    depth_format: str = "png16_mm",
    **writer_kwargs,
) -> Path:
    """Write the synthetic recording and return its folder."""
    writer_kwargs.setdefault("created_utc", "2026-01-01T00:00:00Z")
    w = RecordingWriter(
        out_dir,
        name,
        robot=TEST_ROBOT,
        source="sim",
        meta={"world": {"name": "test_world", "seed": 7}, "lighting": "noon"},
        rgb_format=rgb_format,
        depth_format=depth_format,
        **writer_kwargs,
    )
    with w:
        camera = {
            "width": WIDTH,
            "height": HEIGHT,
            "K": K,
            "D": [0.0] * 5,
            "T_base_cam": T_BASE_CAM,
            "rate_hz": 2.0,
        }
        w.set_calibration(
            camera=camera if n_frames else None,
            imu={"T_base_imu": np.eye(4), "rate_hz": IMU_RATE_HZ},
            gravity_m_s2=G,
            bumper={"force_threshold_n": 5.0},
        )
        rates = {
            "pose": 50.0,
            "odometry": 50.0,
            "imu": IMU_RATE_HZ,
            "wheels": 20.0,
            "bumper": 10.0,
            "cmd": 10.0,
        }
        for sname, (t, v) in drive_arrays().items():
            w.add_stream(sname, t, v, rate_hz=rates[sname])
        for i in range(n_frames):
            w.add_frame(0.5 * i + 0.25, pattern_rgb(i), pattern_depth(i) if with_depth else None)
        w.set_segments(
            [
                {
                    "t_start": 0.0,
                    "t_end": 2.0,
                    "driver": "straight",
                    "outcome": "reached",
                    "goal_xy": [1.0, 0.0],
                },
                {
                    "t_start": 2.0,
                    "t_end": DURATION_S,
                    "driver": "straight",
                    "outcome": "stuck",
                    "speed_m_s": SPEED_M_S,
                },
            ]
        )
        w.set_outcome("stuck")
        if with_truth:
            w.set_truth(**truth_arrays())
    return Path(out_dir) / name
