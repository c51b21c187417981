"""A kinematic stand-in for the physics simulator: straight runs over procedural heightmaps.

Writes recordings with the same layout as ``trav_nets.sim.simulate_recordings`` (one per
map, a 50 Hz ``pose`` stream, one ``straight_runs`` segment per run, ``truth/`` with the
map) from a rule-based rover instead of MuJoCo. It exists so that tests and laptops can
exercise the heightmap pipeline in seconds; it is not a model of any real robot and its
labels are not the simulator's.

The rover drives at constant speed along its heading and stops for good when

* the ground just ahead of a front wheel rises by more than ``climb_max_m`` over the wheel
  radius (a step or bar it cannot climb),
* the body pitch or roll estimated from the four wheel heights exceeds ``max_tilt_deg``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from trav_nets.geometry import yaw_to_quat
from trav_nets.recordings import RecordingWriter

ROBOT = {
    "name": "kinematic_rover",
    "wheel_radius_m": 0.1075,
    "track_m": 0.40,
    "wheelbase_m": 0.268,
    "footprint_m": [0.508, 0.497],
}


def procedural_heightmap(
    rng: np.random.Generator, size_cells: int, resolution_m: float, roughness: float = 1.0
) -> np.ndarray:
    """(size, size) float32 heights, metres: smooth noise, bumps, steps, bars and holes."""
    n = int(size_cells)
    yy, xx = np.mgrid[0:n, 0:n] * resolution_m
    h = ndimage.gaussian_filter(rng.normal(size=(n, n)), 0.4 / resolution_m)
    h = h / (np.abs(h).max() + 1e-9) * rng.uniform(0.0, 0.15) * roughness
    side = n * resolution_m
    for _ in range(rng.integers(3, 10)):  # bumps
        cx, cy, r = rng.uniform(0, side), rng.uniform(0, side), rng.uniform(0.1, 0.5)
        h += (
            rng.uniform(-0.15, 0.4)
            * roughness
            * np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2 * r * r))
        )
    for _ in range(rng.integers(3, 8)):  # steps and bars along random lines
        ang = rng.uniform(0, np.pi)
        d = (xx - rng.uniform(0, side)) * np.cos(ang) + (yy - rng.uniform(0, side)) * np.sin(ang)
        if rng.random() < 0.5:
            h += rng.uniform(0.02, 0.2) * roughness * np.sign(rng.normal()) * (d > 0)
        else:
            h += rng.uniform(0.02, 0.2) * roughness * (np.abs(d) < rng.uniform(0.02, 0.1))
    for _ in range(rng.integers(1, 5)):  # holes
        cx, cy, r = rng.uniform(0, side), rng.uniform(0, side), rng.uniform(0.1, 0.35)
        h -= rng.uniform(0.05, 0.3) * roughness * (((xx - cx) ** 2 + (yy - cy) ** 2) < r * r)
    return h.astype(np.float32)


def _height(h: np.ndarray, res: float, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return ndimage.map_coordinates(
        h, [np.asarray(y) / res, np.asarray(x) / res], order=1, mode="nearest"
    )


def kinematic_run(
    h: np.ndarray,
    res: float,
    x0: float,
    y0: float,
    yaw: float,
    *,
    speed_m_s: float,
    duration_s: float,
    rate_hz: float = 50.0,
    robot: dict[str, Any] = ROBOT,
    climb_max_m: float = 0.06,
    max_tilt_deg: float = 30.0,
) -> tuple[np.ndarray, bool]:
    """(T, 2) positions of one run (map frame, origin at cell [0, 0]) and whether it stalled."""
    steps = int(round(duration_s * rate_hz)) + 1
    c, s = np.cos(yaw), np.sin(yaw)
    half_l, half_w = robot["wheelbase_m"] / 2, robot["track_m"] / 2
    wheels = np.array([[half_l, half_w], [half_l, -half_w], [-half_l, half_w], [-half_l, -half_w]])
    r = robot["wheel_radius_m"]
    tan_tilt = np.tan(np.deg2rad(max_tilt_deg))
    xy = np.empty((steps, 2))
    p = np.array([x0, y0], dtype=np.float64)
    stalled = False
    for k in range(steps):
        xy[k] = p
        if stalled:
            continue
        q = p + speed_m_s / rate_hz * np.array([c, s])
        wx = q[0] + wheels[:, 0] * c - wheels[:, 1] * s
        wy = q[1] + wheels[:, 0] * s + wheels[:, 1] * c
        hw = _height(h, res, wx, wy)
        ahead = _height(h, res, wx[:2] + r * c, wy[:2] + r * s)
        pitch = (hw[:2].mean() - hw[2:].mean()) / (2 * half_l)
        roll = (hw[[0, 2]].mean() - hw[[1, 3]].mean()) / (2 * half_w)
        if np.any(ahead - hw[:2] > climb_max_m) or abs(pitch) > tan_tilt or abs(roll) > tan_tilt:
            stalled = True
            continue
        p = q
    return xy, stalled


def write_kinematic_recordings(
    out_dir: str | Path,
    maps: int = 4,
    seed: int = 0,
    *,
    size_m: float = 10.0,
    resolution_m: float = 0.02,
    runs_per_recording: int = 50,
    speed_m_s: float = 0.15,
    run_duration_s: float = 10.0,
    settle_s: float = 0.5,
    margin_m: float = 1.0,
    roughness: float = 1.0,
    climb_max_m: float = 0.06,
) -> list[Path]:
    """Write ``maps`` recordings named ``kin_<seed>_<i>`` (skips the ones already there)."""
    out_dir = Path(out_dir)
    paths = []
    n = int(round(size_m / resolution_m))
    for m in range(maps):
        name = f"kin_{seed:04d}_{m:04d}"
        if (out_dir / name / "recording.json").is_file():
            paths.append(out_dir / name)
            continue
        rng = np.random.default_rng([seed, m])
        h = procedural_heightmap(rng, n, resolution_m, roughness)
        t_all, xy_all, yaw_all, segments = [], [], [], []
        t = 0.0
        for _ in range(runs_per_recording):
            x0, y0 = rng.uniform(margin_m, size_m - margin_m - resolution_m, size=2)
            yaw = rng.uniform(-np.pi, np.pi)
            settle = np.arange(int(round(settle_s * 50)))
            t_all.append(t + settle / 50.0)
            xy_all.append(np.repeat([[x0, y0]], len(settle), axis=0))
            yaw_all.append(np.full(len(settle), yaw))
            t += len(settle) / 50.0
            xy, stalled = kinematic_run(
                h,
                resolution_m,
                x0,
                y0,
                yaw,
                speed_m_s=speed_m_s,
                duration_s=run_duration_s,
                climb_max_m=climb_max_m,
            )
            tt = t + np.arange(len(xy)) / 50.0
            segments.append(
                {
                    "t_start": t,
                    "t_end": t + run_duration_s,
                    "driver": "straight_runs",
                    "outcome": "stuck" if stalled else "reached",
                    "speed_m_s": speed_m_s,
                }
            )
            t_all.append(tt)
            xy_all.append(xy)
            yaw_all.append(np.full(len(xy), yaw))
            t = tt[-1] + 1.0 / 50.0
        t_arr = np.concatenate(t_all)
        xy = np.concatenate(xy_all)
        yaw = np.concatenate(yaw_all)
        z = _height(h, resolution_m, xy[:, 0], xy[:, 1])
        pose = np.column_stack([xy, z, yaw_to_quat(yaw)])
        zeros = np.zeros_like(h, dtype=np.uint8)
        with RecordingWriter(
            out_dir, name, robot=ROBOT, source="kinematic", meta={"generator": "kinematic"}
        ) as w:
            w.set_calibration(camera=None)
            w.add_stream("pose", t_arr, pose, rate_hz=50.0)
            w.set_segments(segments)
            w.set_truth(
                heights=h,
                heights_macro=h,
                class_map=zeros,
                obstacle_map=zeros,
                resolution_m=resolution_m,
                origin_xy=(0.0, 0.0),
                classes={0: "ground"},
                world={
                    "name": "kinematic_procedural",
                    "seed": [seed, m],
                    "config": {"size_m": size_m},
                },
            )
        paths.append(w.final_path)
    return paths
