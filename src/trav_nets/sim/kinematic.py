"""A kinematic stand-in for the physics simulator: straight segments over procedural relief.

Writes recordings with the same layout as ``trav_nets.sim.simulate_recordings`` (a pose
stream at the robot's pose rate, one ``straight_segments`` segment per straight drive,
``truth/`` with the map, ``source: kinematic``) from a rule-based rover instead of MuJoCo.
The world is the macro relief of a world config (``conf/world``, drawn by the same
``_relief`` generators and random streams as ``generate_world``; no terrain classes, stones
or obstacles), the rover's dimensions come from its robot config (``conf/robot``) and the
drive from the ``straight_segments`` driver config (``conf/driver``). It exists so that tests
and laptops can exercise the heightmap pipeline in seconds; its labels are not the
simulator's.

The rover drives at constant speed along its heading and stops for good when

* the ground just ahead of a front wheel rises by more than ``CLIMB_MAX_M`` over the wheel
  radius (a step or bar it cannot climb),
* the body pitch or roll estimated from the four wheel heights exceeds ``MAX_TILT_DEG``.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from trav_nets.configs import load_robot_config, to_plain
from trav_nets.geometry import Grid2D, yaw_to_quat
from trav_nets.recordings import RecordingWriter
from trav_nets.sim.drivers import driver_defaults
from trav_nets.sim.record import ROBOT_DESCRIPTION_KEYS, recording_seeds
from trav_nets.sim.terrain import relief
from trav_nets.sim.world_config import load_world_config, resolve_world_config

__all__ = ["kinematic_segment", "write_kinematic_recordings"]

DRIVER = "straight_segments"
# The stand-in's two rules (it has no physics to decide).
CLIMB_MAX_M = 0.06
MAX_TILT_DEG = 30.0


def kinematic_segment(
    grid: Grid2D,
    heights: np.ndarray,
    x0: float,
    y0: float,
    yaw: float,
    *,
    robot: Mapping[str, Any],
    speed_m_s: float,
    duration_s: float,
    rate_hz: float,
) -> tuple[np.ndarray, bool]:
    """One straight segment of the stand-in rover.

    Args:
        grid: the grid of ``heights``.
        heights: (H, W) heights, metres.
        x0, y0, yaw: start pose in the world, metres and radians.
        robot: robot config (``wheel_radius_m``, ``track_m``, ``wheelbase_m``).
        speed_m_s: commanded speed.
        duration_s: segment duration, seconds.
        rate_hz: pose rate.

    Returns:
        (T, 2) world positions at ``rate_hz`` (T = round(duration_s * rate_hz) + 1) and
        whether the rover stalled.
    """
    steps = int(round(duration_s * rate_hz)) + 1
    c, s = np.cos(yaw), np.sin(yaw)
    half_l, half_w = float(robot["wheelbase_m"]) / 2, float(robot["track_m"]) / 2
    wheels = np.array([[half_l, half_w], [half_l, -half_w], [-half_l, half_w], [-half_l, -half_w]])
    r = float(robot["wheel_radius_m"])
    tan_tilt = np.tan(np.deg2rad(MAX_TILT_DEG))
    step_xy = speed_m_s / rate_hz * np.array([c, s])
    # The drive is a straight line until the first stall, so every candidate position is
    # judged at once: q_n = start + n * step for n = 1 .. steps (the last one is judged too).
    q = np.array([x0, y0]) + np.arange(1, steps + 1)[:, None] * step_xy
    wx = q[:, :1] + wheels[None, :, 0] * c - wheels[None, :, 1] * s
    wy = q[:, 1:] + wheels[None, :, 0] * s + wheels[None, :, 1] * c
    hw = grid.bilinear(heights, wx, wy)
    ahead = grid.bilinear(heights, wx[:, :2] + r * c, wy[:, :2] + r * s)
    pitch = (hw[:, :2].mean(axis=1) - hw[:, 2:].mean(axis=1)) / (2 * half_l)
    roll = (hw[:, [0, 2]].mean(axis=1) - hw[:, [1, 3]].mean(axis=1)) / (2 * half_w)
    bad = (
        np.any(ahead - hw[:, :2] > CLIMB_MAX_M, axis=1)
        | (np.abs(pitch) > tan_tilt)
        | (np.abs(roll) > tan_tilt)
    )
    first_bad = int(np.argmax(bad)) + 1 if bad.any() else steps + 1
    n = np.minimum(np.arange(steps), first_bad - 1)
    return np.array([x0, y0]) + n[:, None] * step_xy, bool(bad.any())


def write_kinematic_recordings(
    out_dir: str | Path,
    *,
    recordings: int,
    seed: int,
    world: str | Mapping[str, Any],
    robot: str | Mapping[str, Any],
    driver: Mapping[str, Any],
    progress: bool = False,
) -> list[Path]:
    """Write recordings ``0 .. recordings - 1`` of the kinematic data set ``seed``.

    Recording ``i`` is named ``kin_<seed:04d>_<i:04d>``; those already complete in
    ``out_dir`` are skipped. Recording ``i`` drives on the relief of ``world`` drawn with the
    world seed of ``simulate_recordings`` (one world per recording).

    Args:
        out_dir: folder of the data set (created).
        recordings: how many recordings.
        seed: data-set seed.
        world: world config name (``conf/world``) or composed mapping (``size_m`` and
            ``resolution_m`` may be overridden in it).
        robot: robot config name (``conf/robot``) or mapping.
        driver: ``straight_segments`` driver parameters (``speed_m_s``,
            ``segment_duration_s``, ``settle_s``, ``segments_per_recording``,
            ``edge_margin_m``); missing keys come from ``conf/driver/straight_segments.yaml``.
        progress: print one line per recording written.

    Returns:
        the recordings' folders, in index order.
    """
    out_dir = Path(out_dir)
    world_cfg = resolve_world_config(
        load_world_config(world) if isinstance(world, str) else to_plain(world)
    )
    robot_cfg = load_robot_config(robot)
    drive = {**driver_defaults(DRIVER), **to_plain(dict(driver))}
    if drive.get("type", DRIVER) != DRIVER:
        raise ValueError(
            f"kinematic recordings: driver.type {drive['type']!r}, only {DRIVER!r} is supported"
        )
    paths = []
    for index in range(int(recordings)):
        name = f"kin_{seed:04d}_{index:04d}"
        if not (out_dir / name / "recording.json").is_file():
            _write_one(out_dir, name, seed, index, world_cfg, robot_cfg, drive)
            if progress:
                print(f"kinematic recording {out_dir / name}", file=sys.stderr, flush=True)
        paths.append(out_dir / name)
    return paths


def _drive(
    grid: Grid2D,
    heights: np.ndarray,
    rng: np.random.Generator,
    robot: Mapping[str, Any],
    drive: Mapping[str, Any],
    rate_hz: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
    """All segments of one recording: (N,) t, (N, 2) xy, (N,) yaw and the segments."""
    speed = float(drive["speed_m_s"])
    duration_s = float(drive["segment_duration_s"])
    margin = float(drive["edge_margin_m"]) + 1.0  # as the physics driver's start poses
    x_lo, x_hi, y_lo, y_hi = grid.centre_extent_m
    settle = np.arange(int(round(float(drive["settle_s"]) * rate_hz)))
    t_all, xy_all, yaw_all, segments = [], [], [], []
    t = 0.0
    for _ in range(int(drive["segments_per_recording"])):
        x0 = rng.uniform(x_lo + margin, x_hi - margin)
        y0 = rng.uniform(y_lo + margin, y_hi - margin)
        yaw = rng.uniform(-np.pi, np.pi)
        t_all.append(t + settle / rate_hz)
        xy_all.append(np.repeat([[x0, y0]], len(settle), axis=0))
        yaw_all.append(np.full(len(settle), yaw))
        t += len(settle) / rate_hz
        xy, stalled = kinematic_segment(
            grid,
            heights,
            x0,
            y0,
            yaw,
            robot=robot,
            speed_m_s=speed,
            duration_s=duration_s,
            rate_hz=rate_hz,
        )
        tt = t + np.arange(len(xy)) / rate_hz
        segments.append(
            {
                "t_start": t,
                "t_end": t + duration_s,
                "driver": DRIVER,
                "outcome": "stuck" if stalled else "reached",
                "speed_m_s": speed,
            }
        )
        t_all.append(tt)
        xy_all.append(xy)
        yaw_all.append(np.full(len(xy), yaw))
        t = tt[-1] + 1.0 / rate_hz
    return np.concatenate(t_all), np.concatenate(xy_all), np.concatenate(yaw_all), segments


def _write_one(
    out_dir: Path,
    name: str,
    seed: int,
    index: int,
    world_cfg: dict[str, Any],
    robot_cfg: dict[str, Any],
    drive: dict[str, Any],
) -> Path:
    world_seed, drive_seq = recording_seeds(seed, index, 1)
    grid = Grid2D.centred(world_cfg["size_m"], world_cfg["resolution_m"])
    h = relief(world_cfg["relief"], grid.shape, grid.resolution_m, world_seed)
    if world_cfg["zero_mean"]:
        h -= np.float32(h.mean(dtype=np.float64))
    rate_hz = float(robot_cfg["sensors"]["pose"]["rate_hz"])
    rng = np.random.default_rng(drive_seq)
    t, xy, yaw, segments = _drive(grid, h, rng, robot_cfg, drive, rate_hz)
    z = grid.bilinear(h, xy[:, 0], xy[:, 1])
    pose = np.column_stack([xy, z, yaw_to_quat(yaw)])
    zeros = np.zeros(grid.shape, dtype=np.uint8)
    robot_desc = {k: robot_cfg[k] for k in ROBOT_DESCRIPTION_KEYS if k in robot_cfg}
    meta = {
        "generator": "kinematic",
        "world": {"name": world_cfg["name"], "seed": world_seed},
        "dataset": {"seed": seed, "index": index},
        "driver": drive,
    }
    with RecordingWriter(out_dir, name, robot=robot_desc, source="kinematic", meta=meta) as w:
        w.set_calibration(camera=None)
        w.add_stream("pose", t, pose, rate_hz=rate_hz)
        w.set_segments(segments)
        w.set_truth(
            heights=h,
            heights_macro=h,
            class_map=zeros,
            obstacle_map=zeros,
            resolution_m=grid.resolution_m,
            origin_xy=grid.origin_xy,
            classes={0: "ground"},
            world={"name": world_cfg["name"], "seed": world_seed, "config": world_cfg},
        )
    return w.final_path
