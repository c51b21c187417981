"""Tiny hand-built camera recordings with a known answer, for the patch data and models.

A robot drives straight along +x at ``SPEED_M_S`` over flat ground (z = 0) that is one
terrain class before ``x = boundary_m`` and another after it (:data:`CLASSES`). Frames are
ray-cast exactly through a pinhole camera (:data:`CAMERA`): each ground pixel gets the colour
of its class with a fixed texture; pixels above the horizon are sky (no depth). The IMU
reads gravity on z plus noise whose amplitude is that of the class under the robot, so the
vibration cost of a patch is known from its class. ``truth/`` holds the class map.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trav_nets.geometry import PinholeCamera, make_transform, rpy_to_matrix
from trav_nets.recordings import RecordingWriter

SPEED_M_S = 0.4
IMU_RATE_HZ = 100.0
POSE_RATE_HZ = 50.0
FRAME_RATE_HZ = 2.0
#: class name -> (RGB colour of the ground, IMU noise std m/s^2)
CLASSES = {"grass": ((60, 140, 50), 0.3), "road": ((110, 110, 115), 1.2)}
ROBOT = {
    "name": "testbot",
    "track_m": 0.4,
    "wheelbase_m": 0.3,
    "wheel_width_m": 0.08,
    "wheel_radius_m": 0.1,
}
CAMERA = PinholeCamera.from_fovy(60.0, 128, 96)
#: camera 0.6 m above the ground between the wheels, looking forward 30 deg down
T_BASE_CAM = make_transform(
    rpy_to_matrix(-np.pi / 2 - np.radians(30.0), 0.0, -np.pi / 2), [0.1, 0.0, 0.6]
)
SKY = (150, 190, 240)


def class_at(x: np.ndarray, boundary_m: float) -> np.ndarray:
    """Class id (into :data:`CLASSES`) of ground at world x."""
    return (np.asarray(x) >= boundary_m).astype(np.int64)


def render(x_robot: float, boundary_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(rgb (H, W, 3) uint8, depth (H, W) float32 m, NaN = sky) of the robot at x_robot."""
    rays = CAMERA.rays().reshape(-1, 3)  # z = 1
    T = make_transform(np.eye(3), [x_robot, 0.0, 0.0]) @ T_BASE_CAM
    d = rays @ T[:3, :3].T
    o = T[:3, 3]
    hit = d[:, 2] < -1e-6
    s = np.where(hit, -o[2] / np.where(hit, d[:, 2], -1.0), np.nan)  # depth: rays have z = 1
    p = o + s[:, None] * d
    colours = np.array([c for c, _ in CLASSES.values()], dtype=np.float64)
    ids = class_at(np.nan_to_num(p[:, 0]), boundary_m)
    texture = 12.0 * np.sin(9.0 * np.nan_to_num(p[:, 0])) * np.cos(7.0 * np.nan_to_num(p[:, 1]))
    rgb = np.clip(colours[ids] + texture[:, None], 0, 255)
    rgb[~hit] = SKY
    h, w = CAMERA.height, CAMERA.width
    return rgb.reshape(h, w, 3).astype(np.uint8), s.reshape(h, w).astype(np.float32)


def write_patch_recording(
    out: Path,
    name: str,
    *,
    boundary_m: float,
    duration_s: float = 12.0,
    lighting: str = "uniform",
    world_seed: int = 0,
    seed: int = 0,
) -> Path:
    """One straight drive from x = 0 over the two classes (module docstring)."""
    rng = np.random.default_rng(seed)
    t_pose = np.arange(int(duration_s * POSE_RATE_HZ) + 1) / POSE_RATE_HZ
    pose = np.zeros((t_pose.size, 7))
    pose[:, 0] = SPEED_M_S * t_pose
    pose[:, 3] = 1.0
    t_imu = np.arange(int(duration_s * IMU_RATE_HZ) + 1) / IMU_RATE_HZ
    noise = np.array([n for _, n in CLASSES.values()])[class_at(SPEED_M_S * t_imu, boundary_m)]
    imu = np.zeros((t_imu.size, 6))
    imu[:, 2] = 9.81 + noise * rng.standard_normal(t_imu.size)
    res = 0.05
    xs = np.arange(-2.0, SPEED_M_S * duration_s + 12.0, res)
    ys = np.arange(-4.0, 4.0 + res / 2, res)
    class_map = np.tile(class_at(xs, boundary_m).astype(np.uint8), (ys.size, 1))
    flat = np.zeros(class_map.shape, np.float32)
    with RecordingWriter(
        out,
        name,
        robot=ROBOT,
        source="sim",
        meta={"lighting": {"mode": lighting}, "world": {"name": "two_class", "seed": world_seed}},
        created_utc="2026-01-01T00:00:00Z",
    ) as w:
        w.set_calibration(
            camera={
                "width": CAMERA.width,
                "height": CAMERA.height,
                "K": CAMERA.K.tolist(),
                "T_base_cam": T_BASE_CAM.tolist(),
                "rate_hz": FRAME_RATE_HZ,
            },
            imu={"T_base_imu": np.eye(4).tolist(), "rate_hz": IMU_RATE_HZ},
        )
        w.add_stream("pose", t_pose, pose, rate_hz=POSE_RATE_HZ)
        w.add_stream("imu", t_imu, imu, rate_hz=IMU_RATE_HZ)
        for t in np.arange(0.0, duration_s - 1e-9, 1.0 / FRAME_RATE_HZ):
            rgb, depth = render(SPEED_M_S * t, boundary_m)
            w.add_frame(float(t), rgb, depth)
        w.set_truth(
            heights=flat,
            heights_macro=flat,
            class_map=class_map,
            obstacle_map=np.zeros_like(class_map),
            resolution_m=res,
            origin_xy=(float(xs[0]), float(ys[0])),
            classes={i: n for i, n in enumerate(CLASSES)},
            world={"name": "two_class", "seed": world_seed},
        )
        w.set_outcome("reached")
    return out / name


def write_patch_recordings(out: Path, worlds: int = 4, duration_s: float = 12.0) -> list[Path]:
    """``worlds`` worlds (boundaries at different x), each driven under both lightings."""
    paths = []
    for k in range(worlds):
        for j, light in enumerate(("uniform", "nonuniform")):
            paths.append(
                write_patch_recording(
                    out,
                    f"two-class-{k:02d}-{light}",
                    boundary_m=2.5 + 0.4 * k,
                    duration_s=duration_s,
                    lighting=light,
                    world_seed=k,
                    seed=10 * k + j,
                )
            )
    return paths
