"""The kinematic stand-in: valid recordings in seconds, relief from the world config, robot
dimensions from the robot config, and its two stall rules checked on hand-made maps."""

from __future__ import annotations

import numpy as np
import pytest

from trav_nets.configs import load_robot_config
from trav_nets.geometry import Grid2D
from trav_nets.recordings import list_recordings, open_recording
from trav_nets.sim import load_world_config, write_kinematic_recordings
from trav_nets.sim.kinematic import CLIMB_MAX_M, kinematic_segment
from trav_nets.sim.terrain import relief
from trav_nets.sim.world_config import resolve_world_config

ROBOT = load_robot_config("pioneer3at")


def _tiny_world() -> dict:
    return {**load_world_config("heightmap_mix"), "size_m": [4.0, 4.0], "resolution_m": 0.04}


def test_writes_valid_recordings_with_the_physics_layout(tmp_path):
    paths = write_kinematic_recordings(
        tmp_path,
        recordings=2,
        seed=3,
        world=_tiny_world(),
        robot="pioneer3at",
        driver={"segments_per_recording": 6, "segment_duration_s": 4.0},
    )
    assert [p.name for p in paths] == ["kin_0003_0000", "kin_0003_0001"]
    assert list_recordings(tmp_path) == paths
    rec = open_recording(paths[0])  # validates
    assert rec.source == "kinematic"
    assert rec.robot["wheelbase_m"] == ROBOT["wheelbase_m"]
    segs = rec.segments
    assert len(segs) == 6
    assert {s["driver"] for s in segs} == {"straight_segments"}
    assert {s["outcome"] for s in segs} <= {"reached", "stuck"}
    pose = rec.stream("pose")
    assert np.median(np.diff(pose.t)) == pytest.approx(1.0 / ROBOT["sensors"]["pose"]["rate_hz"])
    # the truth grid is the world's (centred on the origin), its heights the world's relief
    truth = rec.truth
    grid = Grid2D.centred([4.0, 4.0], 0.04)
    assert truth.origin_xy == pytest.approx(grid.origin_xy)
    cfg = resolve_world_config(_tiny_world())
    expected = relief(cfg["relief"], grid.shape, 0.04, rec.meta["meta"]["world"]["seed"])
    expected -= np.float32(expected.mean(dtype=np.float64))
    np.testing.assert_array_equal(truth.heights, expected)
    # poses stand on the map: z is the height under the base
    np.testing.assert_allclose(pose["z"], truth.height_at(pose["x"], pose["y"]), atol=1e-9)


def test_same_seed_same_recordings_and_existing_ones_are_kept(tmp_path):
    kwargs = dict(
        seed=1, world=_tiny_world(), robot="pioneer3at", driver={"segments_per_recording": 3}
    )
    a = write_kinematic_recordings(tmp_path / "a", recordings=1, **kwargs)[0]
    b = write_kinematic_recordings(tmp_path / "b", recordings=1, **kwargs)[0]
    np.testing.assert_array_equal(open_recording(a).stream("pose").values,
                                  open_recording(b).stream("pose").values)  # fmt: skip
    mtime = (a / "recording.json").stat().st_mtime_ns
    write_kinematic_recordings(tmp_path / "a", recordings=1, **kwargs)
    assert (a / "recording.json").stat().st_mtime_ns == mtime


def _step_map(step_m: float) -> tuple[Grid2D, np.ndarray]:
    grid = Grid2D(0.02, (0.0, 0.0), (50, 200))
    x, _ = grid.cell_centres()
    heights = np.where(x >= 2.0, step_m, 0.0) * np.ones((50, 1))
    return grid, heights


def test_a_step_higher_than_the_climb_limit_stalls_the_rover_in_front_of_it():
    grid, heights = _step_map(0.10)
    xy, stalled = kinematic_segment(
        grid, heights, 0.5, 0.5, 0.0, robot=ROBOT, speed_m_s=0.15, duration_s=20.0, rate_hz=50.0
    )
    assert stalled
    # The point one wheel radius ahead of the front wheel sees the step between the last
    # cell centre below it (1.98 m) and the first above (2.0 m): the bilinear ramp crosses
    # CLIMB_MAX_M at 1.98 + 0.02 * CLIMB_MAX_M / 0.10, give or take one 3 mm step.
    front = xy[-1, 0] + ROBOT["wheelbase_m"] / 2 + ROBOT["wheel_radius_m"]
    assert front == pytest.approx(1.98 + 0.02 * CLIMB_MAX_M / 0.10, abs=0.15 / 50 + 1e-9)
    assert xy[-1, 1] == pytest.approx(0.5)


def test_a_low_step_is_climbed_and_the_drive_is_straight_at_the_commanded_speed():
    grid, heights = _step_map(0.03)
    xy, stalled = kinematic_segment(
        grid, heights, 0.5, 0.5, 0.0, robot=ROBOT, speed_m_s=0.15, duration_s=10.0, rate_hz=50.0
    )
    assert not stalled
    assert xy.shape == (501, 2)
    np.testing.assert_allclose(xy[:, 0], 0.5 + 0.15 * np.arange(501) / 50.0, atol=1e-12)


def test_a_side_slope_beyond_the_tilt_limit_stalls_at_once():
    grid = Grid2D(0.02, (0.0, 0.0), (100, 100))
    _, y = grid.cell_centres()
    heights = np.tan(np.deg2rad(35.0)) * y * np.ones((1, 100))  # 35 deg roll for heading +x
    xy, stalled = kinematic_segment(
        grid, heights, 0.5, 1.0, 0.0, robot=ROBOT, speed_m_s=0.15, duration_s=2.0, rate_hz=50.0
    )
    assert stalled
    np.testing.assert_array_equal(xy, np.tile([0.5, 1.0], (len(xy), 1)))


def test_only_the_straight_segments_driver_is_supported(tmp_path):
    with pytest.raises(ValueError, match="only 'straight_segments'"):
        write_kinematic_recordings(
            tmp_path,
            recordings=1,
            seed=0,
            world=_tiny_world(),
            robot="pioneer3at",
            driver={"type": "random_goals"},
        )
