"""The ``manta_thesis_trials`` driver (thesis section 3.1): one run per segment, goal 3 m ahead
along the start heading, 10 s limit, 0.2 m area of interest, steering within the Manta's
30 deg limit, configurable start constraints."""

from __future__ import annotations

import json

import numpy as np
import pytest

from trav_nets.recordings import validate_recording
from trav_nets.sim import Lighting, Rover, build_model, generate_world, load_robot_config
from trav_nets.sim.drivers import make_driver
from trav_nets.sim.record import simulate_recording

# Flat road, 12 m x 8 m at 4 cm: nothing on it stops the Manta.
FLAT = {
    "name": "flat_road",
    "size_m": [12.0, 8.0],
    "resolution_m": 0.04,
    "texture_resolution_m": 0.04,
    "relief": [],
    "regions": {"background": "road", "layers": []},
    "obstacles": [],
}


def _segments(tmp_path, driver, duration_s, world=FLAT, seed=0):
    path = simulate_recording(
        tmp_path,
        0,
        seed=seed,
        world=world,
        robot="manta",
        driver=driver,
        duration_s=duration_s,
        camera=False,
        lighting="uniform",
    )
    return path, json.loads((path / "recording.json").read_text())["segments"]


def test_a_trial_on_flat_ground_reaches_the_goal_3_m_ahead_in_about_3_s(tmp_path):
    yaw = 0.4
    _, segs = _segments(
        tmp_path,
        {"type": "manta_thesis_trials", "trials_per_recording": 1, "start_pose": [-3.0, -1.0, yaw]},
        duration_s=12.0,
    )
    (seg,) = segs
    assert seg["driver"] == "manta_thesis_trials" and seg["outcome"] == "reached"
    start, goal, end = (np.asarray(seg[k]) for k in ("start_xy", "goal_xy", "end_xy"))
    # the goal lies 3 m ahead along the (settled) start heading
    assert np.linalg.norm(goal - start) == pytest.approx(3.0, abs=1e-9)
    assert np.arctan2(*(goal - start)[::-1]) == pytest.approx(seg["start_yaw"], abs=1e-9)
    assert seg["start_yaw"] == pytest.approx(yaw, abs=0.01)
    # inside the 0.2 m area of interest; (3 - 0.2) m at 1 m/s plus the start-up: 2.8-3.6 s
    assert np.linalg.norm(end - goal) < 0.2
    assert 2.8 <= seg["t_end"] - seg["t_start"] <= 3.6
    assert seg["time_limit_s"] == 10.0 and seg["goal_radius_m"] == 0.2


def test_a_trial_too_slow_for_the_limit_times_out_at_10_s(tmp_path):
    # 0.2 m/s covers 2 m in 10 s: still moving (not stuck), the goal 3 m away not reached.
    _, segs = _segments(
        tmp_path,
        {
            "type": "manta_thesis_trials",
            "trials_per_recording": 1,
            "speed_m_s": 0.2,
            "start_pose": [-3.0, 0.0, 0.0],
        },
        duration_s=12.0,
    )
    (seg,) = segs
    assert seg["outcome"] == "timeout"
    assert seg["t_end"] - seg["t_start"] == pytest.approx(10.0, abs=0.11)
    assert 1.6 < seg["end_xy"][0] - seg["start_xy"][0] < 2.1


def test_trials_per_recording_from_random_starts_on_manta_thesis_poisson(tmp_path):
    path, segs = _segments(
        tmp_path,
        {"type": "manta_thesis_trials", "trials_per_recording": 3},
        3 * 10.6,
        world="manta_thesis_poisson",
        seed=1,
    )
    assert validate_recording(path) == []
    assert len(segs) == 3
    assert len({tuple(np.round(s["start_xy"], 3)) for s in segs}) == 3
    for s in segs:
        assert s["outcome"] in ("reached", "timeout", "stuck", "capsized", "unknown")
        assert s["t_end"] - s["t_start"] <= 10.0 + 0.11
        goal, start = np.asarray(s["goal_xy"]), np.asarray(s["start_xy"])
        assert np.linalg.norm(goal - start) == pytest.approx(3.0)
        assert np.all(np.abs(goal) <= 5.0 - 0.6)  # the goal is edge_margin_m inside the map


def test_steering_toward_a_goal_abeam_is_capped_at_the_30_deg_limit():
    world = generate_world(FLAT, seed=0)
    manta = load_robot_config("manta")
    rover = Rover(build_model(world, manta, Lighting("uniform")), world)
    drv = make_driver(
        {
            "type": "manta_thesis_trials",
            "trials_per_recording": 1,
            "settle_s": 0.0,
            "start_pose": [0.0, 0.0, 0.0],
        },
        np.random.default_rng(0),
    )
    drv.start(rover)
    drv.command(rover)  # opens the run
    drv.goal = np.array([0.0, 3.0])  # 90 deg to the left
    v, omega = drv.command(rover)
    assert v == 1.0
    assert omega == pytest.approx(v * np.tan(np.radians(30.0)) / manta["wheelbase_m"])
    drv.goal = np.array([3.0, -0.03])  # 0.01 rad to the right: heading_gain * error
    assert drv.command(rover)[1] == pytest.approx(2.0 * np.arctan2(-0.03, 3.0), rel=1e-3)


def test_start_constraints_are_keys_and_an_impossible_one_names_them(tmp_path):
    # a goal 20 m ahead never lies on a 12 m x 8 m map
    with pytest.raises(RuntimeError, match=r"start_draws.*goal_distance_m.*clearance_m 0.6"):
        _segments(
            tmp_path,
            {"type": "manta_thesis_trials", "goal_distance_m": 20.0, "start_draws": 20},
            11.0,
        )
    # no cell 4.5 m inside a map 8 m wide
    with pytest.raises(RuntimeError, match=r"clearance 4.5 m.*driver keys clearance_m"):
        _segments(tmp_path, {"type": "manta_thesis_trials", "clearance_m": 4.5}, 11.0)
