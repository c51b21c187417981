"""Simulate drives and write them as recordings.

``simulate_recording`` runs one drive (one world, one lighting, one driver) and writes one
recording. ``simulate_recordings`` runs many in worker processes. Recording ``i`` of a data
set with seed ``S`` is named ``<world>-s<S>-<i:05d>`` and everything random in it derives
from ``(S, i)`` only, so that separate machines can generate disjoint index ranges
(``start=``) of one data set independently, and a rerun skips the recordings already
complete in the output folder.
"""

from __future__ import annotations

import dataclasses
import multiprocessing as mp
import os
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from trav_nets.configs import load_robot_config, to_plain
from trav_nets.geometry import PinholeCamera
from trav_nets.sim.drivers import make_driver
from trav_nets.sim.model import LIGHTING_MODES, Lighting, ModelOptions, build_model
from trav_nets.sim.rover import Rover
from trav_nets.sim.sensors import STREAM_COLUMNS, Sensors, stride_for
from trav_nets.sim.terrain import World, generate_world, load_world_config

_SEVERITY = ("capsized", "stuck", "timeout", "reached")

ROBOT_DESCRIPTION_KEYS = (
    "name",
    "mass_kg",
    "wheel_radius_m",
    "wheel_width_m",
    "track_m",
    "wheelbase_m",
    "footprint_m",
    "body_size_m",
    "ground_clearance_m",
    "max_speed_m_s",
    "wheel_joints",
    "topics",
    "frames",
)


def recording_name(world_name: str, seed: int, index: int) -> str:
    """Name of recording ``index`` of the data set with seed ``seed``."""
    return f"{world_name}-s{seed}-{index:05d}"


def _seeds(seed: int, index: int, runs_per_world: int) -> tuple[int, np.random.SeedSequence]:
    """World seed and the drive's seed sequence for recording ``index``."""
    world_seed = int(
        np.random.SeedSequence([seed, index // runs_per_world, 1]).generate_state(1)[0]
    )
    return world_seed, np.random.SeedSequence([seed, index, 2])


def lighting_mode_for(policy: str, index: int, rng: np.random.Generator) -> str:
    """The lighting mode of recording ``index`` under a policy: a mode, ``alternate`` or ``random``."""
    if policy in LIGHTING_MODES:
        return policy
    if policy == "alternate":
        return LIGHTING_MODES[index % 2]
    if policy == "random":
        return LIGHTING_MODES[int(rng.integers(2))]
    raise ValueError(
        f"lighting '{policy}' unknown; expected one of {(*LIGHTING_MODES, 'alternate', 'random')}"
    )


def overall_outcome(segments: list[dict[str, Any]]) -> str:
    """The worst segment outcome (capsized > stuck > timeout > reached); ``unknown`` without segments."""
    seen = {s["outcome"] for s in segments}
    for outcome in _SEVERITY:
        if outcome in seen:
            return outcome
    return "unknown"


def simulate_recording(
    out_dir: str | Path,
    index: int,
    *,
    seed: int,
    world: str | Mapping[str, Any],
    robot: str | Mapping[str, Any],
    driver: Mapping[str, Any],
    duration_s: float,
    camera: bool = True,
    lighting: str = "alternate",
    runs_per_world: int = 1,
    physics: Mapping[str, Any] | None = None,
    overwrite: bool = False,
) -> Path:
    """Simulate recording ``index`` of the data set ``seed`` and write it into ``out_dir``.

    Args:
        out_dir: folder of the data set.
        index: recording index within the data set.
        seed: data-set seed.
        world: world config name (``conf/world``), mapping, or an already generated ``World``.
        robot: robot config name (``conf/robot``) or mapping.
        driver: driver config (``type`` plus its parameters, ``conf/driver``).
        duration_s: simulated time budget of the drive, seconds.
        camera: render RGB and depth frames (the robot's camera config gives size and rate).
        lighting: ``uniform``, ``nonuniform``, ``alternate`` (by index) or ``random``.
        runs_per_world: consecutive recordings that share one world.
        physics: ``ModelOptions`` fields (timestep_s, visual_resolution_m, ...).
        overwrite: replace an existing recording of that name.

    Returns:
        The recording's folder.
    """
    from trav_nets.recordings import RecordingWriter

    robot_cfg = load_robot_config(robot)
    driver_cfg = to_plain(driver)
    given_world = world if isinstance(world, World) else None
    if given_world is None:
        world_cfg = load_world_config(world) if isinstance(world, str) else to_plain(world)
        world_name = world if isinstance(world, str) else str(world_cfg.get("name", "world"))
    else:
        world_name = given_world.name
    if duration_s <= 0:
        raise ValueError(f"duration_s must be positive, got {duration_s}")
    if runs_per_world < 1:
        raise ValueError(f"runs_per_world must be >= 1, got {runs_per_world}")
    world_seed, drive_seq = _seeds(seed, index, runs_per_world)
    rng_drive, rng_sensors, rng_light = (np.random.default_rng(s) for s in drive_seq.spawn(3))
    if given_world is None:
        w = generate_world(world_cfg, world_seed)
    else:
        w, world_seed = given_world, given_world.seed
    mode = lighting_mode_for(lighting, index, rng_light)
    light = Lighting.sample(mode, rng_light)
    options = ModelOptions.from_config(physics)
    built = build_model(w, robot_cfg, light, options)
    rover = Rover(built, w)
    sensors_cfg = robot_cfg["sensors"]
    sensors = Sensors(rover, sensors_cfg, options.timestep_s, rng_sensors)
    drv = make_driver(driver_cfg, rng_drive)
    cam_cfg = sensors_cfg["camera"]
    use_camera = bool(camera) and bool(cam_cfg.get("enabled", True))
    name = recording_name(world_name, seed, index)

    meta = {
        "world": {"name": world_name, "seed": world_seed},
        "dataset": {"seed": seed, "index": index, "runs_per_world": runs_per_world},
        "lighting": light.to_dict(),
        "driver": driver_cfg,
        "physics": dataclasses.asdict(options),
        "duration_budget_s": duration_s,
    }
    robot_desc = {k: robot_cfg[k] for k in ROBOT_DESCRIPTION_KEYS if k in robot_cfg}
    writer = RecordingWriter(
        out_dir,
        name,
        robot=robot_desc,
        source="sim",
        meta=meta,
        overwrite=overwrite,
        rgb_format=str(cam_cfg.get("rgb_format", "png")),
        depth_format=str(cam_cfg.get("depth_format", "png16_mm")),
    )
    cam = None
    with writer:
        cmd_stride = stride_for(float(sensors_cfg["cmd"]["rate_hz"]), options.timestep_s, "cmd")
        friction_stride = max(1, int(round(0.02 / options.timestep_s)))
        cam_stride = 0
        if use_camera:
            from trav_nets.sim.render import Camera

            cam_stride = stride_for(float(cam_cfg["rate_hz"]), options.timestep_s, "camera")
            cam = Camera(
                built,
                rover.data,
                int(cam_cfg["width"]),
                int(cam_cfg["height"]),
                bool(cam_cfg.get("depth", True)),
                rng_light,
            )
        drv.start(rover)
        n_steps = int(round(duration_s / options.timestep_s))
        for k in range(n_steps):
            if k % cmd_stride == 0:
                v, omega = drv.command(rover)
                rover.command(v, omega)
                if drv.done:
                    break
            if k % friction_stride == 0:
                rover.update_wheel_friction()
            rover.step()
            sensors.after_step()
            if cam_stride and (k + 1) % cam_stride == 0:
                rgb, depth = cam.render()
                writer.add_frame(rover.t, rgb, depth)
        drv.finish(rover)
        if cam is not None:
            cam.close()

        pinhole = PinholeCamera.from_fovy(
            float(cam_cfg["fovy_deg"]), int(cam_cfg["width"]), int(cam_cfg["height"])
        )
        camera_cal = (
            {
                "width": pinhole.width,
                "height": pinhole.height,
                "K": pinhole.K.tolist(),
                "T_base_cam": built.T_base_cam.tolist(),
                "rate_hz": float(cam_cfg["rate_hz"]),
            }
            if use_camera
            else None
        )
        writer.set_calibration(
            camera=camera_cal,
            imu={
                "T_base_imu": built.T_base_imu.tolist(),
                "rate_hz": float(sensors_cfg["imu"]["rate_hz"]),
            },
            gravity_m_s2=float(-built.model.opt.gravity[2]),
            bumper={"force_threshold_n": float(robot_cfg["bumper"]["force_threshold_n"])},
        )
        for stream, (t, values) in sensors.streams().items():
            columns, units, frame = STREAM_COLUMNS[stream]
            writer.add_stream(
                stream,
                t,
                values,
                columns=columns,
                units=units,
                frame=frame,
                rate_hz=sensors.buffers[stream].rate_hz,
            )
        writer.set_segments(drv.segments)
        writer.set_outcome(overall_outcome(drv.segments))
        writer.set_truth(
            heights=w.heights,
            heights_macro=w.heights_macro,
            class_map=w.class_map,
            obstacle_map=w.obstacle_map,
            resolution_m=w.resolution_m,
            origin_xy=np.asarray(w.origin_xy).tolist(),
            classes={int(k): v for k, v in w.class_names().items()},
            obstacles=[dataclasses.asdict(o) for o in w.obstacles],
            world={"name": world_name, "seed": world_seed, "config": w.config},
        )
    return writer.final_path


# -- many recordings -----------------------------------------------------------------------


def _probe_gl(backend: str) -> bool:
    """True when MuJoCo can create an offscreen context with this backend (in a subprocess)."""
    code = "import mujoco; c = mujoco.GLContext(16, 16); c.make_current(); c.free()"
    env = {**os.environ, "MUJOCO_GL": backend}
    try:
        res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return res.returncode == 0


def choose_gl_backend() -> str:
    """Pick ``MUJOCO_GL``: the user's choice, else EGL, else OSMesa; fail clearly if neither works."""
    if os.environ.get("TRAV_NETS_GL_CHECKED") and os.environ.get("MUJOCO_GL"):
        return os.environ["MUJOCO_GL"]
    requested = os.environ.get("MUJOCO_GL")
    for backend in dict.fromkeys([b for b in (requested, "egl", "osmesa") if b]):
        if _probe_gl(backend):
            os.environ["MUJOCO_GL"] = backend
            os.environ["TRAV_NETS_GL_CHECKED"] = "1"
            return backend
    raise RuntimeError(
        "no offscreen OpenGL for MuJoCo: neither MUJOCO_GL=egl nor MUJOCO_GL=osmesa works on this machine. "
        "Install Mesa's EGL (libegl1) or OSMesa (`apt-get install -y libosmesa6`), or simulate without the camera (camera=false)."
    )


def _run_one(job: tuple[str, int, dict[str, Any]]) -> tuple[int, str, float, str]:
    out_dir, index, kwargs = job
    t0 = time.perf_counter()
    try:
        path = simulate_recording(out_dir, index, **kwargs)
    except Exception as err:  # reported with the recording's index, the data set goes on
        return index, "", time.perf_counter() - t0, f"{type(err).__name__}: {err}"
    return index, str(path), time.perf_counter() - t0, ""


def simulate_recordings(
    out_dir: str | Path,
    runs: int,
    seed: int = 0,
    *,
    world: str | Mapping[str, Any] = "park",
    robot: str | Mapping[str, Any] = "pioneer3at",
    driver: Mapping[str, Any] | None = None,
    duration_s: float = 60.0,
    camera: bool = True,
    lighting: str = "alternate",
    runs_per_world: int = 1,
    physics: Mapping[str, Any] | None = None,
    start: int = 0,
    workers: int = 1,
    progress: bool = True,
    summary: bool = True,
) -> list[Path]:
    """Simulate recordings ``start .. start + runs - 1`` of the data set ``seed`` into ``out_dir``.

    Recordings already complete in ``out_dir`` are skipped. Failures of single recordings
    are collected and raised together at the end (the others are kept).

    Returns:
        Paths of all requested recordings (existing and new), in index order.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if runs < 0 or start < 0:
        raise ValueError(f"runs and start must be >= 0, got runs={runs}, start={start}")
    if isinstance(world, World):
        world_name = world.name
    else:
        world_name = world if isinstance(world, str) else str(to_plain(world).get("name", "world"))
    driver = to_plain(driver) if driver is not None else {"type": "random_goals", "goals": 1000}
    kwargs = {
        "seed": seed,
        "world": world if isinstance(world, str | World) else to_plain(world),
        "robot": robot if isinstance(robot, str) else to_plain(robot),
        "driver": driver,
        "duration_s": duration_s,
        "camera": camera,
        "lighting": lighting,
        "runs_per_world": runs_per_world,
        "physics": to_plain(physics) if physics else None,
    }
    indices = list(range(start, start + runs))
    paths = {i: out_dir / recording_name(world_name, seed, i) for i in indices}
    todo = [i for i in indices if not (paths[i] / "recording.json").is_file()]
    skipped = len(indices) - len(todo)
    if camera and todo:
        choose_gl_backend()
    jobs = [(str(out_dir), i, kwargs) for i in todo]
    results: list[tuple[int, str, float, str]] = []
    t0 = time.perf_counter()
    bar = None
    if progress and todo:
        from tqdm import tqdm

        bar = tqdm(total=len(todo), desc=f"simulating {world_name}", unit="rec", file=sys.stderr)
    workers = max(1, min(int(workers), len(todo) or 1))
    if workers == 1:
        for job in jobs:
            results.append(_run_one(job))
            if bar:
                bar.update(1)
    else:
        ctx = mp.get_context("spawn")
        with ctx.Pool(workers) as pool:
            for res in pool.imap_unordered(_run_one, jobs):
                results.append(res)
                if bar:
                    bar.update(1)
    if bar:
        bar.close()
    failures = [(i, err) for i, _, _, err in results if err]
    if summary:
        _print_summary(
            out_dir, [paths[i] for i in indices], skipped, results, time.perf_counter() - t0
        )
    if failures:
        lines = "\n".join(
            f"  {recording_name(world_name, seed, i)}: {err}" for i, err in sorted(failures)
        )
        raise RuntimeError(
            f"{len(failures)} of {len(todo)} recordings failed (the others are written):\n{lines}"
        )
    return [paths[i] for i in indices]


def _print_summary(
    out_dir: Path, paths: list[Path], skipped: int, results: list, wall_s: float
) -> None:
    import json

    outcomes: Counter[str] = Counter()
    frames = 0
    sim_s = 0.0
    for p in paths:
        meta_path = p / "recording.json"
        if not meta_path.is_file():
            continue
        meta = json.loads(meta_path.read_text())
        for seg in meta.get("segments", []):
            outcomes[seg.get("outcome", "unknown")] += 1
        frames += int((meta.get("frames") or {}).get("count", 0) or 0)
        sim_s += float(meta.get("duration_s", 0.0) or 0.0)
    new = sum(1 for r in results if not r[3])
    print(
        f"{len(paths)} recordings in {out_dir} ({new} new, {skipped} already complete) in {wall_s:.1f} s; "
        f"{frames} frames; segment outcomes: {dict(sorted(outcomes.items()))}",
        flush=True,
    )
