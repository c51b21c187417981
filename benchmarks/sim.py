"""Simulation speed: physics real-time factor, render frame rates, recordings per minute.

    python benchmarks/sim.py [--world park] [--seconds 20] [--skip-dataset] [--quick]

Prints a table. Physics is timed with the sensors sampling (as in a recording) and without;
rendering with and without shadows, RGB only and RGB + depth, on the world's visual surface
and, for reference in the same run, on the full-resolution surface (what rendering the
collision height field directly would cost). The last row times the default data set
(``conf/simulate.yaml``) end to end with its configured workers. ``--quick`` (``make bench``):
3 simulated seconds, a quarter of the frames, no data set.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from trav_nets.sim import (  # noqa: E402
    Lighting,
    ModelOptions,
    Rover,
    build_model,
    generate_world,
    load_robot_config,
    load_world_config,
)
from trav_nets.sim.render import Camera  # noqa: E402
from trav_nets.sim.sensors import Sensors  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def physics_rtf(world, robot, seconds: float, with_sensors: bool) -> float:
    built = build_model(world, robot, Lighting("uniform"))
    rover = Rover(built, world)
    x, y, yaw = world.sample_free_pose(np.random.default_rng(0), clearance_m=1.0)
    rover.place(x, y, yaw)
    sensors = (
        Sensors(rover, robot["sensors"], built.model.opt.timestep, np.random.default_rng(0))
        if with_sensors
        else None
    )
    dt = built.model.opt.timestep
    n = int(seconds / dt)
    t0 = time.perf_counter()
    for k in range(n):
        if k % 20 == 0:
            rover.command(0.4, 0.3 * np.sin(k * dt))
        if k % 4 == 0:
            rover.update_wheel_friction()
        rover.step()
        if sensors is not None:
            sensors.after_step()
    return seconds / (time.perf_counter() - t0)


def render_fps(
    world, robot, mode: str, depth: bool, visual_resolution_m: float, frames: int = 40
) -> float:
    built = build_model(
        world,
        robot,
        Lighting.sample(mode, np.random.default_rng(1)),
        ModelOptions(visual_resolution_m=visual_resolution_m),
    )
    rover = Rover(built, world)
    x, y, yaw = world.sample_free_pose(np.random.default_rng(0), clearance_m=1.0)
    rover.place(x, y, yaw)
    cam_cfg = robot["sensors"]["camera"]
    cam = Camera(
        built,
        rover.data,
        int(cam_cfg["width"]),
        int(cam_cfg["height"]),
        depth,
        np.random.default_rng(0),
    )
    cam.render()
    t0 = time.perf_counter()
    for _ in range(frames):
        rover.step(10)
        cam.render()
    fps = frames / (time.perf_counter() - t0)
    cam.close()
    return fps


def dataset_time() -> tuple[float, int]:
    out = Path(tempfile.mkdtemp(prefix="trav_nets_bench_"))
    try:
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, str(ROOT / "simulate.py"), f"out={out}", "progress=false"],
            check=True,
            cwd=ROOT,
        )
        wall = time.perf_counter() - t0
        runs = sum(1 for p in out.iterdir() if (p / "recording.json").is_file())
    finally:
        shutil.rmtree(out, ignore_errors=True)
    return wall, runs


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--world", default="park")
    ap.add_argument("--robot", default="pioneer3at")
    ap.add_argument(
        "--seconds", type=float, default=20.0, help="simulated seconds for the physics rows"
    )
    ap.add_argument("--skip-dataset", action="store_true", help="do not time the default data set")
    ap.add_argument("--quick", action="store_true", help="short runs, no data set (make bench)")
    args = ap.parse_args()
    frames = 40
    if args.quick:
        args.seconds, args.skip_dataset, frames = min(args.seconds, 3.0), True, 10

    robot = load_robot_config(args.robot)
    t0 = time.perf_counter()
    world = generate_world(load_world_config(args.world), seed=0)
    gen_s = time.perf_counter() - t0
    cam = robot["sensors"]["camera"]
    rows = [
        (
            "world generation",
            f"{gen_s:.2f} s",
            f"{args.world}: {world.heights.shape[1]}x{world.heights.shape[0]} cells, {len(world.obstacles)} obstacles",
        )
    ]
    bare = physics_rtf(world, robot, args.seconds, False)
    rows.append(("physics, no sensors", f"{bare:.0f}x real time", "target >= 30x"))
    sensed = physics_rtf(world, robot, args.seconds, True)
    rows.append(("physics + sensors", f"{sensed:.0f}x real time", "as in a recording"))
    summary = [
        {"figure": "physics + sensors", "value": sensed, "unit": "x real time",
         "reference": "physics, no sensors", "ratio": sensed / bare},
    ]  # fmt: skip
    fine = world.resolution_m
    for mode, shadows in (("uniform", "no shadows"), ("nonuniform", "shadows")):
        for depth in (False, True):
            label = f"render {'RGB+depth' if depth else 'RGB'}, {shadows}"
            fps = render_fps(world, robot, mode, depth, ModelOptions().visual_resolution_m, frames)
            ref = render_fps(world, robot, mode, depth, fine, frames=frames // 4)
            rows.append(
                (
                    label,
                    f"{fps:.1f} fps",
                    f"{cam['width']}x{cam['height']}; {ref:.1f} fps on the {fine * 100:.0f} cm surface ({fps / ref:.1f}x)",
                )
            )
            summary.append(
                {"figure": label, "value": fps, "unit": "fps",
                 "reference": f"the {fine * 100:.0f} cm surface", "ratio": fps / ref}
            )  # fmt: skip
    if not args.skip_dataset:
        wall, runs = dataset_time()
        rows.append(
            (
                "default data set",
                f"{wall:.0f} s",
                f"{runs} recordings ({runs / wall * 60:.1f} per minute), target < 180 s on 2 cores",
            )
        )
    width = max(len(r[0]) for r in rows)
    print(f"{'measure':<{width}}  {'value':>18}  notes")
    for name, value, note in rows:
        print(f"{name:<{width}}  {value:>18}  {note}")
    for row in summary:  # one line each for benchmarks/run_all.py
        print("SUMMARY " + json.dumps(row))


if __name__ == "__main__":
    main()
