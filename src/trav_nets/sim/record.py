"""Simulate drives and write them as recordings.

``simulate_recording`` runs one drive (one world, one lighting, one driver) and writes one
recording. ``simulate_recordings`` runs many in worker processes. Recording ``i`` of a data
set with seed ``S`` is named ``<world>-s<S>-<i:05d>`` and everything random in it derives
from ``(S, i)`` only, so that separate machines can generate disjoint index ranges
(``start=``) of one data set independently. A rerun skips the recordings already complete in
the output folder: those whose stored generating config (``sim.resume``) is this run's and
that validate; any other folder of those names stops the run unless ``overwrite``. Worker
processes die with the parent, and the temporary folders of killed writers are removed by
the next run.
"""

from __future__ import annotations

import ctypes
import dataclasses
import json
import logging
import multiprocessing as mp
import os
import signal
import subprocess
import sys
import threading
import time
from collections import Counter
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from trav_nets.configs import load_robot_config, to_plain
from trav_nets.geometry import PinholeCamera
from trav_nets.recordings import RecordingWriter
from trav_nets.sim._config import SimulateArgumentError
from trav_nets.sim.drivers import DRIVERS, make_driver
from trav_nets.sim.model import LIGHTING_MODES, Lighting, ModelOptions, build_model
from trav_nets.sim.resume import (
    COMPLETE,
    MISSING,
    OutputConflictError,
    config_sha1,
    conflict_message,
    data_set_config,
    existing_state,
    generator_meta,
    recording_config,
    remove_stale_writer_folders,
)
from trav_nets.sim.rover import Rover
from trav_nets.sim.sensors import STREAM_COLUMNS, Sensors, stride_for
from trav_nets.sim.terrain import World, generate_world, load_world_config

log = logging.getLogger(__name__)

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


def recording_seeds(
    seed: int, index: int, recordings_per_world: int
) -> tuple[int, np.random.SeedSequence]:
    """World seed and the drive's seed sequence for recording ``index`` of data set ``seed``
    (recordings ``k * recordings_per_world ..`` share the world of ``k``)."""
    world_seed = int(
        np.random.SeedSequence([seed, index // recordings_per_world, 1]).generate_state(1)[0]
    )
    return world_seed, np.random.SeedSequence([seed, index, 2])


def world_name_of(world: str | Mapping[str, Any] | World) -> str:
    """The name recordings of ``world`` carry: the config name, its ``name`` key or the World's."""
    if isinstance(world, World):
        return world.name
    if isinstance(world, str):
        return world
    return str(to_plain(world).get("name", "world"))


def lighting_mode_for(policy: str, index: int, rng: np.random.Generator) -> str:
    """The lighting mode of recording ``index`` under a policy: a mode, ``alternate`` or ``random``."""
    if policy in LIGHTING_MODES:
        return policy
    if policy == "alternate":
        return LIGHTING_MODES[index % 2]
    if policy == "random":
        return LIGHTING_MODES[int(rng.integers(2))]
    raise SimulateArgumentError(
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
    world: str | Mapping[str, Any] | World,
    robot: str | Mapping[str, Any],
    driver: Mapping[str, Any],
    duration_s: float,
    camera: bool = True,
    lighting: str = "alternate",
    recordings_per_world: int = 1,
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
        recordings_per_world: consecutive recordings that share one world.
        physics: ``ModelOptions`` fields (timestep_s, visual_resolution_m, ...).
        overwrite: replace an existing recording of that name.

    Returns:
        The recording's folder; its recording.json ``meta.generator`` holds the generating
        config, its SHA-1 and the trav_nets version (``sim.resume``).
    """
    robot_cfg = load_robot_config(robot)
    driver_cfg = to_plain(driver)
    world_name = world_name_of(world)
    _check_budget(duration_s, recordings_per_world)
    world_seed, drive_seq = recording_seeds(seed, index, recordings_per_world)
    generator = generator_meta(
        recording_config(
            data_set_config(
                seed=seed,
                world=world,
                robot=robot_cfg,
                driver=driver_cfg,
                duration_s=duration_s,
                camera=camera,
                lighting=lighting,
                recordings_per_world=recordings_per_world,
                physics=physics,
            ),
            index,
            world_seed,
        )
    )
    rng_drive, rng_sensors, rng_light = (np.random.default_rng(s) for s in drive_seq.spawn(3))
    w, world_seed = _world_of(world, world_seed)
    light = Lighting.sample(lighting_mode_for(lighting, index, rng_light), rng_light)
    sim = _set_up(w, robot_cfg, driver_cfg, light, physics, rng_sensors, rng_drive)
    meta = {
        "world": {"name": world_name, "seed": world_seed},
        "dataset": {"seed": seed, "index": index, "recordings_per_world": recordings_per_world},
        "lighting": light.to_dict(),
        "driver": driver_cfg,
        "physics": dataclasses.asdict(sim.options),
        "duration_budget_s": duration_s,
        "generator": generator,
    }
    name = recording_name(world_name, seed, index)
    with _recording_writer(out_dir, name, robot_cfg, meta, overwrite) as writer:
        _record(writer, sim, camera, rng_light, duration_s, world_name, world_seed)
    return writer.final_path


def _check_budget(duration_s: float, recordings_per_world: int) -> None:
    """SimulateArgumentError for a drive budget <= 0 or fewer than one recording per world."""
    if duration_s <= 0:
        raise SimulateArgumentError(f"duration_s must be positive, got {duration_s}")
    if recordings_per_world < 1:
        raise SimulateArgumentError(
            f"recordings_per_world must be >= 1, got {recordings_per_world}"
        )


def _world_of(world: str | Mapping[str, Any] | World, world_seed: int) -> tuple[World, int]:
    """The world (generated from its config with ``world_seed`` unless given) and its seed."""
    if isinstance(world, World):
        return world, world.seed
    world_cfg = load_world_config(world) if isinstance(world, str) else to_plain(world)
    return generate_world(world_cfg, world_seed), world_seed


@dataclasses.dataclass
class _Simulation:
    """One recording's world, robot, model, rover, sensors and driver."""

    world: World
    robot: dict[str, Any]
    options: ModelOptions
    built: Any
    rover: Rover
    sensors: Sensors
    driver: Any


def _set_up(
    world: World,
    robot_cfg: dict[str, Any],
    driver_cfg: dict[str, Any],
    light: Lighting,
    physics: Mapping[str, Any] | None,
    rng_sensors: np.random.Generator,
    rng_drive: np.random.Generator,
) -> _Simulation:
    """Build the model of the robot on ``world``, its rover, sensors and driver."""
    options = ModelOptions.from_config(physics)
    built = build_model(world, robot_cfg, light, options)
    rover = Rover(built, world)
    sensors = Sensors(rover, robot_cfg["sensors"], options.timestep_s, rng_sensors)
    drv = make_driver(driver_cfg, rng_drive)
    return _Simulation(world, robot_cfg, options, built, rover, sensors, drv)


def _recording_writer(
    out_dir: str | Path,
    name: str,
    robot_cfg: Mapping[str, Any],
    meta: dict[str, Any],
    overwrite: bool,
) -> RecordingWriter:
    """The writer of recording ``name``: the robot's description and its camera's formats."""
    cam_cfg = robot_cfg["sensors"]["camera"]
    return RecordingWriter(
        out_dir,
        name,
        robot={k: robot_cfg[k] for k in ROBOT_DESCRIPTION_KEYS if k in robot_cfg},
        source="sim",
        meta=meta,
        overwrite=overwrite,
        rgb_format=str(cam_cfg["rgb_format"]),
        depth_format=str(cam_cfg["depth_format"]),
    )


def _record(
    writer: RecordingWriter,
    sim: _Simulation,
    camera: bool,
    rng_light: np.random.Generator,
    duration_s: float,
    world_name: str,
    world_seed: int,
) -> None:
    """Drive, then write the calibration, streams, segments, outcome and ground truth."""
    sensors_cfg = sim.robot["sensors"]
    cam_cfg = sensors_cfg["camera"]
    use_camera = bool(camera) and bool(cam_cfg["enabled"])
    built, drv = sim.built, sim.driver
    cam = _camera(built, sim.rover, cam_cfg, rng_light) if use_camera else None
    _drive(
        writer, sim.rover, sim.sensors, drv, cam, sensors_cfg, sim.options.timestep_s, duration_s
    )
    writer.set_calibration(
        camera=_camera_calibration(cam_cfg, built) if use_camera else None,
        imu={
            "T_base_imu": built.T_base_imu.tolist(),
            "rate_hz": float(sensors_cfg["imu"]["rate_hz"]),
        },
        gravity_m_s2=float(-built.model.opt.gravity[2]),
        bumper={"force_threshold_n": float(sim.robot["bumper"]["force_threshold_n"])},
    )
    _add_streams(writer, sim.sensors)
    writer.set_segments(drv.segments)
    writer.set_outcome(overall_outcome(drv.segments))
    _set_truth(writer, sim.world, world_name, world_seed)


def _add_streams(writer: RecordingWriter, sensors: Sensors) -> None:
    """Every sensor stream with its columns, units, frame and rate."""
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


def _set_truth(writer: RecordingWriter, w: World, world_name: str, world_seed: int) -> None:
    """The world's ground truth: heights, classes, obstacles and its config."""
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


def _camera(built: Any, rover: Rover, cam_cfg: Mapping[str, Any], rng: np.random.Generator):
    """The offscreen camera (MuJoCo's renderer is imported only when frames are rendered)."""
    from trav_nets.sim.render import Camera  # deferred: OpenGL context creation

    return Camera(
        built,
        rover.data,
        int(cam_cfg["width"]),
        int(cam_cfg["height"]),
        bool(cam_cfg["depth"]),
        rng,
    )


def _drive(
    writer: RecordingWriter,
    rover: Rover,
    sensors: Sensors,
    drv: Any,
    cam: Any,
    sensors_cfg: Mapping[str, Any],
    timestep_s: float,
    duration_s: float,
) -> None:
    """Step the physics for ``duration_s`` (or until the driver is done), sampling the
    sensors at every step and rendering a frame every camera period."""
    cmd_stride = stride_for(float(sensors_cfg["cmd"]["rate_hz"]), timestep_s, "cmd")
    friction_stride = max(1, int(round(0.02 / timestep_s)))
    cam_stride = 0
    if cam is not None:
        cam_stride = stride_for(float(sensors_cfg["camera"]["rate_hz"]), timestep_s, "camera")
    drv.start(rover)
    for k in range(int(round(duration_s / timestep_s))):
        if k % cmd_stride == 0:
            rover.command(*drv.command(rover))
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


def _camera_calibration(cam_cfg: Mapping[str, Any], built: Any) -> dict[str, Any]:
    pinhole = PinholeCamera.from_fovy(
        float(cam_cfg["fovy_deg"]), int(cam_cfg["width"]), int(cam_cfg["height"])
    )
    return {
        "width": pinhole.width,
        "height": pinhole.height,
        "K": pinhole.K.tolist(),
        "T_base_cam": built.T_base_cam.tolist(),
        "rate_hz": float(cam_cfg["rate_hz"]),
    }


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
    *,
    recordings: int,
    seed: int,
    world: str | Mapping[str, Any] | World,
    robot: str | Mapping[str, Any],
    driver: Mapping[str, Any],
    duration_s: float,
    camera: bool = True,
    lighting: str = "alternate",
    recordings_per_world: int = 1,
    physics: Mapping[str, Any] | None = None,
    start: int = 0,
    workers: int = 1,
    progress: bool = True,
    summary: bool = True,
    overwrite: bool = False,
) -> list[Path]:
    """Simulate recordings ``start .. start + recordings - 1`` of the data set ``seed``.

    A recording already in ``out_dir`` is skipped when it was made by this run's config (the
    SHA-1 in its ``meta.generator``) and validates. If any of the requested names holds a
    recording of another config, a damaged one or a folder that is not a recording, nothing is
    simulated and ``OutputConflictError`` names each with what differs (the config keys) or
    what is wrong, unless ``overwrite``. Temporary folders of writers that died on this host
    are removed first, with a log line. Failures of single recordings are collected and raised
    together at the end (the others are kept). The arguments are those of
    ``simulate_recording``, plus:

    Args:
        out_dir: folder of the data set (created).
        recordings: how many recordings, from index ``start``.
        start: first index (shards of one data set on several machines).
        workers: worker processes (spawned, killed with this process; 1 runs in this process).
        progress: show a progress bar.
        summary: print one line with counts and segment outcomes.
        overwrite: re-simulate the requested recordings that are of another config, damaged
            or not recordings (complete ones of this config are kept: they would come out the
            same); never touches other folders.

    Returns:
        Paths of all requested recordings (existing and new), in index order.

    Raises:
        SimulateArgumentError: an argument is not usable (named in the message).
        OutputConflictError: see above.
    """
    out_dir = _output_folder(out_dir)
    recordings, start, seed, workers, recordings_per_world = _checked_arguments(
        recordings, start, seed, workers, recordings_per_world, duration_s, lighting, driver
    )
    world_name = world_name_of(world)
    kwargs = {
        "seed": seed,
        "world": world if isinstance(world, str | World) else to_plain(world),
        "robot": robot if isinstance(robot, str) else to_plain(robot),
        "driver": to_plain(driver),
        "duration_s": duration_s,
        "camera": camera,
        "lighting": lighting,
        "recordings_per_world": recordings_per_world,
        "physics": to_plain(physics) if physics else None,
    }
    indices = list(range(start, start + recordings))
    paths = {i: out_dir / recording_name(world_name, seed, i) for i in indices}
    states = _existing_states(paths, data_set_config(**kwargs), seed, recordings_per_world)
    conflicts = _prepare_output(out_dir, paths, states, overwrite)
    todo = [i for i in indices if states[i][0] != COMPLETE]
    if camera and todo:
        choose_gl_backend()
    t0 = time.perf_counter()
    jobs = [(str(out_dir), i, {**kwargs, "overwrite": i in conflicts}) for i in todo]
    results = _run_jobs(jobs, workers, progress, f"simulating {world_name}")
    wall_s = time.perf_counter() - t0
    if summary:
        _print_summary(out_dir, list(paths.values()), len(indices) - len(todo), results, wall_s)
    _raise_failures(results, len(todo), world_name, seed)
    return [paths[i] for i in indices]


def _raise_failures(
    results: list[tuple[int, str, float, str]], attempted: int, world_name: str, seed: int
) -> None:
    """One RuntimeError naming every recording whose job failed, with its error."""
    failures = sorted((i, err) for i, _, _, err in results if err)
    if failures:
        lines = "\n".join(f"  {recording_name(world_name, seed, i)}: {err}" for i, err in failures)
        raise RuntimeError(
            f"{len(failures)} of {attempted} recordings failed (the others are written):\n{lines}"
        )


def _checked_arguments(
    recordings: Any,
    start: Any,
    seed: Any,
    workers: Any,
    recordings_per_world: Any,
    duration_s: Any,
    lighting: str,
    driver: Mapping[str, Any],
) -> tuple[int, int, int, int, int]:
    """The counts of :func:`simulate_recordings` as ints, or SimulateArgumentError (or the
    driver's or lighting's error) naming the first bad argument."""
    counts = (
        _integer("recordings", recordings, 0),
        _integer("start", start, 0),
        _integer("seed", seed, 0),
        _integer("workers", workers, 1),
        _integer("recordings_per_world", recordings_per_world, 1),
    )
    if isinstance(duration_s, bool) or not isinstance(duration_s, int | float) or duration_s <= 0:
        raise SimulateArgumentError(f"duration_s={duration_s!r}: expected a number > 0 (seconds)")
    lighting_mode_for(lighting, 0, np.random.default_rng(0))  # an unknown policy fails here
    if to_plain(driver).get("type") not in DRIVERS:
        make_driver(to_plain(driver), np.random.default_rng(0))  # the error lists the types
    return counts


def _existing_states(
    paths: Mapping[int, Path], base: dict[str, Any], seed: int, recordings_per_world: int
) -> dict[int, tuple[str, str]]:
    """Index -> ``sim.resume.existing_state`` of the folder each recording is to be in."""
    states = {}
    for i, path in paths.items():
        cfg = recording_config(base, i, recording_seeds(seed, i, recordings_per_world)[0])
        states[i] = existing_state(path, cfg, config_sha1(cfg))
    return states


def _prepare_output(
    out_dir: Path, paths: Mapping[int, Path], states: Mapping[int, tuple[str, str]], overwrite: bool
) -> list[int]:
    """Stop on folders of another config, damaged or not recordings (unless ``overwrite``);
    create ``out_dir`` and remove dead writers' folders. Returns the conflicting indices."""
    conflicts = [i for i in paths if states[i][0] not in (MISSING, COMPLETE)]
    if conflicts and not overwrite:
        raise OutputConflictError(
            conflict_message(out_dir, [(paths[i].name, *states[i]) for i in conflicts])
        )
    out_dir.mkdir(parents=True, exist_ok=True)
    remove_stale_writer_folders(out_dir)
    for i in conflicts:
        log.warning("%s: %s (%s): re-simulating it (overwrite)", paths[i].name, *states[i])
    return conflicts


def _integer(name: str, value: Any, minimum: int) -> int:
    """``value`` as an int >= ``minimum``, else SimulateArgumentError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise SimulateArgumentError(f"{name}={value!r}: expected an integer >= {minimum}")
    return int(value)


def _output_folder(out_dir: str | Path) -> Path:
    """``out_dir`` as a Path, refusing an existing file or a path below one."""
    out_dir = Path(out_dir)
    for p in (out_dir, *out_dir.parents):
        if p.exists():
            if not p.is_dir():
                below = "" if p == out_dir else f" (the output folder {out_dir} would be inside it)"
                raise SimulateArgumentError(
                    f"output folder {out_dir}: {p} is a file, not a folder{below}; "
                    "name a folder (it is created when missing)"
                )
            break
    return out_dir


def _run_jobs(
    jobs: list[tuple[str, int, dict[str, Any]]], workers: int, progress: bool, desc: str
) -> list[tuple[int, str, float, str]]:
    """Run ``_run_one`` on every job, in this process or in ``workers`` spawned processes
    (which die with this one, even when it is killed with SIGKILL)."""
    results: list[tuple[int, str, float, str]] = []
    workers = max(1, min(int(workers), len(jobs) or 1))
    bar = _progress_bar(len(jobs), desc) if progress and jobs else None
    if workers == 1:
        done = map(_run_one, jobs)
    else:
        pool = mp.get_context("spawn").Pool(
            workers, initializer=die_with_parent, initargs=(os.getpid(),)
        )
        done = pool.imap_unordered(_run_one, jobs)
    try:
        for res in done:
            results.append(res)
            if bar is not None:
                bar.update(1)
    finally:
        if workers > 1:
            pool.terminate()
            pool.join()
        if bar is not None:
            bar.close()
    return results


_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def die_with_parent(parent_pid: int) -> None:
    """Worker initializer: make this process die when ``parent_pid`` does.

    On Linux the kernel sends SIGKILL on the parent's death (``prctl(PR_SET_PDEATHSIG)``);
    elsewhere a daemon thread polls ``os.getppid()`` once a second. Either way a parent that
    is killed leaves no worker writing into the output folder.
    """
    if _set_parent_death_signal(signal.SIGKILL):
        if os.getppid() != parent_pid:  # the parent died before prctl took effect
            os._exit(1)
        return
    threading.Thread(target=_exit_when_orphaned, args=(parent_pid,), daemon=True).start()


def _set_parent_death_signal(sig: int) -> bool:
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _exit_when_orphaned(parent_pid: int, period_s: float = 1.0) -> None:
    while os.getppid() == parent_pid:
        time.sleep(period_s)
    os._exit(1)


def _progress_bar(total: int, desc: str) -> Any:
    from tqdm import tqdm  # deferred: only needed with progress=True

    return tqdm(total=total, desc=desc, unit="rec", file=sys.stderr)


def _print_summary(
    out_dir: Path, paths: list[Path], skipped: int, results: list, wall_s: float
) -> None:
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
