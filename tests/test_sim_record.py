"""Simulated recordings: determinism, drivers and their outcomes, the data-set runner
(naming, shards, resume, parallel workers) and the simulate.py entry point."""

from __future__ import annotations

import dataclasses
import filecmp
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from trav_nets.recordings import open_recording
from trav_nets.sim import (
    Obstacle,
    generate_world,
    load_world_config,
    recording_name,
    simulate_recording,
    simulate_recordings,
)

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def small_park():
    cfg = load_world_config("park")
    cfg["size_m"] = [10.0, 10.0]
    return cfg


def _streams_equal(a: Path, b: Path) -> None:
    for f in sorted((a / "streams").iterdir()):
        assert filecmp.cmp(f, b / "streams" / f.name, shallow=False), f.name


def test_same_seed_same_terrain_and_streams(tmp_path, small_park):
    kwargs = dict(
        seed=7,
        world=small_park,
        robot="pioneer3at",
        driver={"type": "random_goals", "goals": 5, "goal_distance_m": [1.5, 3.0]},
        duration_s=6.0,
        camera=False,
    )
    a = simulate_recording(tmp_path / "a", 0, **kwargs)
    b = simulate_recording(tmp_path / "b", 0, **kwargs)
    _streams_equal(a, b)
    ra, rb = open_recording(a), open_recording(b)
    for field in ("heights", "heights_macro", "class_map", "obstacle_map"):
        np.testing.assert_array_equal(getattr(ra.truth, field), getattr(rb.truth, field))
    assert ra.segments == rb.segments
    # Another index of the same data set is another drive.
    c = simulate_recording(tmp_path / "c", 1, **kwargs)
    rc = open_recording(c)
    assert not np.array_equal(rc.stream("pose").values[:50], ra.stream("pose").values[:50])


def test_streams_have_their_rates_and_consistent_values(tmp_path):
    rec = _goal_drive(tmp_path, [-9.0, 0.0, 0.0], 4.0, seed=1, goal_distance_m=5.0)
    for name, rate in {
        "imu": 200.0,
        "pose": 50.0,
        "wheels": 50.0,
        "odometry": 50.0,
        "bumper": 50.0,
        "cmd": 10.0,
    }.items():
        s = rec.stream(name)
        assert np.allclose(np.diff(s.t), 1.0 / rate), name
        assert len(s) == pytest.approx(4.0 * rate, abs=1), name
    pose = rec.stream("pose")
    wheels = rec.stream("wheels")
    # The mean wheel rotation (turning cancels between the sides) and the true path agree on the
    # distance driven, within slip and noise.
    true_dist = np.sum(np.linalg.norm(np.diff(pose.values[:, :2], axis=0), axis=1))
    rad = rec.robot["wheel_radius_m"]
    wheel_dist = np.mean(wheels.values[-1, :4] - wheels.values[0, :4]) * rad
    assert true_dist > 0.3
    assert wheel_dist == pytest.approx(true_dist, rel=0.1)
    # Odometry integrates the same wheels: it agrees with the true path on a straight drive.
    odo = rec.stream("odometry")
    assert np.linalg.norm(odo.values[-1, :2] - odo.values[0, :2]) == pytest.approx(
        true_dist, rel=0.1
    )


def _straight_world(obstacles=()):
    cfg = load_world_config("flat_test")
    cfg["size_m"] = [20.0, 6.0]
    world = generate_world(cfg, seed=3)
    return dataclasses.replace(world, obstacles=list(obstacles))


def _goal_drive(
    tmp_path, start_pose, duration_s, seed=0, robot="pioneer3at", obstacles=(), **driver
):
    """One goal-seeking drive on the flat strip world, without camera; returns the recording."""
    path = simulate_recording(
        tmp_path,
        0,
        seed=seed,
        world=_straight_world(obstacles),
        robot=robot,
        driver={"type": "goal_seeking", "start_pose": start_pose, **driver},
        duration_s=duration_s,
        camera=False,
    )
    return open_recording(path)


def test_goal_seeking_reaches_a_goal_on_flat_ground(tmp_path):
    rec = _goal_drive(tmp_path, [-8.0, 0.0, 0.3], 15.0, goal_distance_m=3.0, speed_m_s=0.4)
    assert [s["outcome"] for s in rec.segments] == ["reached"]
    seg = rec.segments[0]
    end = rec.T_world_base(seg["t_end"])[:2, 3]
    assert np.linalg.norm(end - np.array(seg["goal_xy"])) < 0.35
    assert rec.outcome == "reached"


def test_a_wall_gets_the_rover_stuck_and_fires_the_bumper(tmp_path):
    wall = Obstacle(
        kind="box",
        pos=(-6.0, 0.0, 0.2),
        size=(0.1, 2.0, 0.2),
        yaw=0.0,
        rigid=True,
        rgba=(0.6, 0.6, 0.6, 1),
        label="wall",
    )
    rec = _goal_drive(
        tmp_path, [-8.0, 0.0, 0.0], 12.0, obstacles=[wall], goal_distance_m=4.0, speed_m_s=0.4
    )
    assert rec.segments[0]["outcome"] == "stuck"
    bumper = rec.stream("bumper")
    assert bumper["contact"].max() == 1.0
    first_contact = bumper.t[np.argmax(bumper["contact"] > 0)]
    assert first_contact < rec.segments[0]["t_end"]


def test_a_rover_on_its_roof_is_capsized():
    import mujoco

    from trav_nets.sim import Lighting, Rover, build_model, load_robot_config, make_driver

    world = _straight_world()
    rover = Rover(build_model(world, load_robot_config("pioneer3at"), Lighting("uniform")), world)
    driver = make_driver(
        {"type": "straight_segments", "start_pose": [-8.0, 0.0, 0.0], "segments_per_recording": 1},
        np.random.default_rng(0),
    )
    driver.start(rover)
    q = rover.built.free_qpos
    rover.data.qpos[q + 2] += 0.4
    rover.data.qpos[q + 3 : q + 7] = (0.0, 1.0, 0.0, 0.0)  # rolled by 180 degrees
    mujoco.mj_forward(rover.model, rover.data)
    for _ in range(400):  # 2 s: settle, then the run starts upside down
        rover.command(*driver.command(rover))
        rover.step()
        if driver.segments:
            break
    assert rover.tilt_deg() > 120
    assert [s["outcome"] for s in driver.segments] == ["capsized"]


def test_straight_segments_driver_gives_one_segment_per_straight_drive(tmp_path):
    path = simulate_recording(
        tmp_path,
        0,
        seed=2,
        world=_straight_world(),
        robot="pioneer3at",
        driver={
            "type": "straight_segments",
            "segments_per_recording": 4,
            "segment_duration_s": 2.0,
            "speed_m_s": 0.15,
        },
        duration_s=30.0,
        camera=False,
    )
    rec = open_recording(path)
    segs = rec.segments
    assert len(segs) == 4
    assert all(s["outcome"] == "reached" for s in segs)
    pose = rec.stream("pose")
    for s in segs:
        inside = (pose.t >= s["t_start"]) & (pose.t <= s["t_end"])
        xy = pose.values[inside, :2]
        advance = (xy[-1] - xy[0]) @ np.array([np.cos(s["start_yaw"]), np.sin(s["start_yaw"])])
        assert advance == pytest.approx(0.15 * (s["t_end"] - s["t_start"]), rel=0.15)


def test_runner_names_shards_resumes_and_runs_in_parallel(tmp_path, small_park, capsys):
    kwargs = dict(
        world=small_park,
        robot="pioneer3at",
        driver={"type": "random_goals", "goals": 3},
        duration_s=2.0,
        camera=False,
        progress=False,
    )
    first = simulate_recordings(tmp_path, recordings=2, seed=5, start=0, workers=2, **kwargs)
    assert [p.name for p in first] == [recording_name("park", 5, i) for i in (0, 1)]
    # A second shard of the same data set, and a rerun that only fills what is missing.
    simulate_recordings(tmp_path, recordings=1, seed=5, start=2, **kwargs)
    mtimes = {p.name: (p / "recording.json").stat().st_mtime_ns for p in first}
    capsys.readouterr()
    again = simulate_recordings(tmp_path, recordings=3, seed=5, start=0, **kwargs)
    assert "3 already complete" in capsys.readouterr().out
    assert {p.name: (p / "recording.json").stat().st_mtime_ns for p in again[:2]} == mtimes
    # Parallel workers give the same recordings as a single process.
    single = simulate_recordings(tmp_path / "single", recordings=2, seed=5, workers=1, **kwargs)
    for p, q in zip(first, single):
        _streams_equal(p, q)


def test_simulate_py_writes_recordings_and_prints_a_summary(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    res = subprocess.run(
        [
            sys.executable,
            str(ROOT / "simulate.py"),
            "world=flat_test",
            "recordings=1",
            "duration_s=2",
            "seed=3",
            f"out={tmp_path}",
            "camera=false",
            "workers=1",
            "progress=false",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    assert "1 recordings in" in res.stdout
    names = [p.name for p in tmp_path.iterdir() if not p.name.startswith(".")]
    assert names == [recording_name("flat_test", 3, 0)]
    meta = json.loads((tmp_path / names[0] / "recording.json").read_text())
    assert meta["source"] == "sim"


def test_bad_arguments_name_what_is_wrong(tmp_path):
    with pytest.raises(ValueError, match="driver.type"):
        simulate_recording(
            tmp_path,
            0,
            seed=0,
            world="flat_test",
            robot="pioneer3at",
            driver={"type": "teleport"},
            duration_s=1.0,
            camera=False,
        )
    with pytest.raises(FileNotFoundError, match="no robot config named 'rover9000'"):
        simulate_recording(
            tmp_path,
            0,
            seed=0,
            world="flat_test",
            robot="rover9000",
            driver={"type": "random_goals"},
            duration_s=1.0,
        )
    with pytest.raises(ValueError, match="rate_hz=30"):
        from trav_nets.sim.sensors import stride_for

        stride_for(30.0, 0.005, "imu")
    assert not any(p.name.startswith(".tmp") for p in tmp_path.iterdir())


def test_robots_are_config_the_husky_drives_too(tmp_path):
    rec = _goal_drive(
        tmp_path, [-8.0, 0.0, 0.0], 5.0, robot="husky", goal_distance_m=6.0, speed_m_s=0.8
    )
    assert rec.robot["name"] == "husky"
    assert len(rec.stream("imu")) == pytest.approx(
        5.0 * 100, abs=1
    )  # the Husky's IMU runs at 100 Hz
    pose = rec.stream("pose")
    late = pose.t > 2.0
    speed = np.linalg.norm(pose.values[late][-1, :2] - pose.values[late][0, :2]) / (
        pose.t[late][-1] - pose.t[late][0]
    )
    assert speed == pytest.approx(0.8, rel=0.1)


def test_no_opengl_gives_a_clear_error(monkeypatch):
    from trav_nets.sim import record

    monkeypatch.delenv("TRAV_NETS_GL_CHECKED", raising=False)
    monkeypatch.setattr(record, "_probe_gl", lambda backend: False)
    with pytest.raises(
        RuntimeError, match="neither MUJOCO_GL=egl nor MUJOCO_GL=osmesa.*camera=false"
    ):
        record.choose_gl_backend()
