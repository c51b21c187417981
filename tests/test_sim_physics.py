"""Physics sanity of the simulated rover: checked against physical expectations
(gravity, commanded speed, walls, bumpers, vegetation, the terrain's vibration signal)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from trav_nets.geometry import quat_to_matrix
from trav_nets.sim import (
    Lighting,
    Obstacle,
    Rover,
    build_model,
    generate_world,
    load_robot_config,
    load_world_config,
)
from trav_nets.sim.sensors import Sensors

G = 9.81
DT = 0.005


@pytest.fixture(scope="module")
def robot():
    return load_robot_config("pioneer3at")


@pytest.fixture(scope="module")
def flat_world():
    """Four 5 m strips along x: road [-10, -5], grass [-5, 0], concrete [0, 5], gravel [5, 10]."""
    cfg = load_world_config("flat_test")
    cfg["size_m"] = [20.0, 6.0]
    return generate_world(cfg, seed=3)


def _rover(world, robot, obstacles=()):
    if obstacles:
        world = dataclasses.replace(world, obstacles=list(obstacles))
    built = build_model(world, robot, Lighting("uniform"))
    return Rover(built, world)


def _drive(rover, v, omega, seconds, record=None):
    """Drive with a constant command; ``record(rover)`` after every physics step."""
    rover.command(v, omega)
    for k in range(int(round(seconds / DT))):
        if k % 4 == 0:
            rover.update_wheel_friction()
        rover.step()
        if record is not None:
            record(rover)


def test_accelerometer_reads_g_at_rest(flat_world, robot):
    rover = _rover(flat_world, robot)
    rover.place(-7.5, 0.0, 0.3)
    _drive(rover, 0.0, 0.0, 1.5)
    adr = rover.built.sensor_adr["accel"][0]
    samples = []
    _drive(rover, 0.0, 0.0, 1.0, lambda r: samples.append(r.data.sensordata[adr : adr + 3].copy()))
    acc = np.mean(samples, axis=0)
    assert abs(np.linalg.norm(acc) - G) / G < 0.005
    # The specific force points up in the IMU frame on level ground.
    assert acc[2] > 0.99 * G

    # The recorded IMU (noise and bias included) also averages to g within 0.5 %.
    sensors = Sensors(rover, robot["sensors"], DT, np.random.default_rng(0))
    _drive(rover, 0.0, 0.0, 1.0, lambda r: sensors.after_step())
    t, imu = sensors.streams()["imu"]
    assert len(t) == pytest.approx(200, abs=1)
    assert abs(np.linalg.norm(imu[:, :3].mean(axis=0)) - G) / G < 0.005


@pytest.mark.parametrize("speed", [0.3, 0.6])
def test_rover_advances_at_commanded_speed_on_road(flat_world, robot, speed):
    rover = _rover(flat_world, robot)
    rover.place(-9.5, 0.0, 0.0)
    _drive(rover, 0.0, 0.0, 0.5)
    _drive(rover, speed, 0.0, 1.0)  # accelerate
    x0 = rover.pose()[0][0]
    _drive(rover, speed, 0.0, 4.0)
    measured = (rover.pose()[0][0] - x0) / 4.0
    assert flat_world.class_names()[int(flat_world.class_at(*rover.pose()[0][:2]))] == "road"
    assert abs(measured - speed) / speed < 0.10


def _wall(x, height):
    return Obstacle(
        kind="box",
        pos=(x, 0.0, height / 2),
        size=(0.1, 1.5, height / 2),
        yaw=0.0,
        rigid=True,
        rgba=(0.6, 0.6, 0.6, 1.0),
        label="wall",
    )


def test_rover_stops_at_a_wall_taller_than_its_wheels_and_the_bumper_fires(flat_world, robot):
    height = 3 * robot["wheel_radius_m"]
    rover = _rover(flat_world, robot, [_wall(-6.0, height)])
    rover.place(-8.5, 0.0, 0.0)
    _drive(rover, 0.0, 0.0, 0.5)
    forces = []
    _drive(rover, 0.4, 0.0, 8.0, lambda r: forces.append(r.bumper_force()))
    x = rover.pose()[0][0]
    # The bumper's front face stops at the wall's face (x = -6.1).
    front = robot["body_size_m"][0] / 2 + robot["bumper"]["size_m"][0]
    assert x + front < -6.1 + 0.02
    assert x > -6.1 - front - 0.15
    assert max(forces) > robot["bumper"]["force_threshold_n"]
    # Stuck: no progress over the last two seconds of pushing.
    x_before = rover.pose()[0][0]
    _drive(rover, 0.4, 0.0, 2.0)
    assert abs(rover.pose()[0][0] - x_before) < 0.02


def test_rover_drives_through_vegetation_and_the_bumper_stays_silent(flat_world, robot):
    tufts = [
        Obstacle(
            kind="capsule",
            pos=(-6.0, y, 0.3),
            size=(0.02, 0.25, 0.0),
            yaw=0.0,
            rigid=False,
            rgba=(0.2, 0.6, 0.1, 1.0),
            label="grass_tuft",
        )
        for y in np.linspace(-0.4, 0.4, 9)
    ]
    rover = _rover(flat_world, robot, tufts)
    rover.place(-8.5, 0.0, 0.0)
    _drive(rover, 0.0, 0.0, 0.5)
    forces = []
    _drive(rover, 0.4, 0.0, 10.0, lambda r: forces.append(r.bumper_force()))
    # Free driving would cover 4 m; the tufts at x = -6 do not slow it down.
    assert rover.pose()[0][0] > -8.5 + 0.9 * 4.0
    assert max(forces) == 0.0


def _vertical_accel_std(rover, speed, seconds):
    """Std of gravity-removed vertical acceleration (world z) at 200 Hz while driving."""
    adr = rover.built.sensor_adr["accel"][0]
    az = []

    def record(r):
        R = quat_to_matrix(r.pose()[1])
        az.append((R @ r.data.sensordata[adr : adr + 3])[2] - G)

    _drive(rover, speed, 0.0, 1.0)
    _drive(rover, speed, 0.0, seconds, record)
    return float(np.std(az))


def test_vertical_vibration_orders_the_terrain_classes(flat_world, robot):
    rover = _rover(flat_world, robot)
    names = flat_world.class_names()
    std = {}
    for x0 in (-10.0, -5.0, 0.0, 5.0):
        rover.place(x0 + 0.6, 0.0, 0.0)
        _drive(rover, 0.0, 0.0, 0.3)
        cls = names[int(flat_world.class_at(x0 + 2.5, 0.0))]
        std[cls] = _vertical_accel_std(rover, 0.4, 6.0)
        assert names[int(flat_world.class_at(*rover.pose()[0][:2]))] == cls
    assert std["gravel"] >= 3 * std["road"], std
    assert std["road"] < std["grass"] < std["gravel"], std


def test_stones_raise_the_vibration(robot):
    stds = []
    for density in (0.0, 3.0):
        cfg = load_world_config("flat_test")
        cfg["size_m"] = [20.0, 6.0]
        cfg["classes"] = {
            name: {"stone_density_per_m2": 0.0} for name in ("road", "grass", "concrete", "gravel")
        }
        cfg["classes"]["grass"]["stone_density_per_m2"] = density
        world = generate_world(cfg, seed=5)
        rover = _rover(world, robot)
        rover.place(-4.4, 0.0, 0.0)
        _drive(rover, 0.0, 0.0, 0.3)
        stds.append(_vertical_accel_std(rover, 0.4, 6.0))
    assert stds[1] > 1.3 * stds[0], stds


def test_turning_in_place_yaws_the_requested_way(flat_world, robot):
    rover = _rover(flat_world, robot)
    rover.place(-7.5, 0.0, 0.0)
    _drive(rover, 0.0, 0.0, 0.5)
    _drive(rover, 0.0, 0.8, 3.0)
    q = rover.pose()[1]
    yaw = np.arctan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] ** 2 + q[3] ** 2))
    assert yaw > 0.3  # counter-clockwise (left), slower than commanded: skid-steer slip
    assert np.linalg.norm(rover.pose()[0][:2] - [-7.5, 0.0]) < 0.15


# ----------------------------------------------------------------------------- the Manta thesis's Manta


@pytest.fixture(scope="module")
def manta():
    return load_robot_config("manta")


def _circle_radius(xy: np.ndarray) -> float:
    """Least-squares circle through (N, 2) points (x^2 + y^2 = 2 a x + 2 b y + c), metres."""
    a, b, c = np.linalg.lstsq(np.c_[2 * xy, np.ones(len(xy))], (xy**2).sum(1), rcond=None)[0]
    return float(np.sqrt(c + a * a + b * b))


def test_manta_drives_3_m_straight_at_its_commanded_speed(flat_world, manta):
    rover = _rover(flat_world, manta)
    rover.place(-9.0, 0.0, 0.0)
    _drive(rover, 0.0, 0.0, 0.5)
    _drive(rover, 0.5, 0.0, 1.0)  # accelerate
    start = rover.pose()[0]
    _drive(rover, 0.5, 0.0, 6.0)  # 3 m at 0.5 m/s
    end = rover.pose()[0]
    assert (end[0] - start[0]) == pytest.approx(3.0, rel=0.05)
    assert abs(end[1] - start[1]) < 0.05
    assert rover.tilt_deg() < 1.0


@pytest.mark.parametrize("omega", [5.0, -5.0])
def test_manta_turns_no_tighter_than_its_30_deg_steering(flat_world, manta, omega):
    # Asked for 5 rad/s at 0.5 m/s (a 0.1 m radius), it turns at the bicycle model's limit:
    # the rear axle's centre on R = wheelbase / tan(30 deg) = 1.21 m, the base origin (half a
    # wheelbase ahead of it) on hypot(R, wheelbase / 2) = 1.26 m.
    L = manta["wheelbase_m"]
    r_min = L / np.tan(np.radians(30.0))
    radius, turned = _turn(flat_world, manta, omega)
    assert radius >= r_min
    assert radius == pytest.approx(np.hypot(r_min, L / 2), rel=0.03)
    assert np.sign(turned) == np.sign(omega)  # omega > 0 turns left (counter-clockwise)


def test_manta_steering_limit_sets_the_radius(flat_world, manta):
    # The same car allowed 45 deg turns on R = wheelbase / tan(45 deg) = 0.70 m, under the
    # 30 deg car's 1.21 m: the radius follows max_steer_deg, it is not the tyres' doing.
    L = manta["wheelbase_m"]
    radius, _ = _turn(flat_world, {**manta, "max_steer_deg": 45.0}, 5.0)
    assert radius == pytest.approx(np.hypot(L, L / 2), rel=0.03)
    assert radius < L / np.tan(np.radians(30.0))


def _turn(world, robot, omega):
    """Circle radius (m) of the base origin and yaw change (rad) over 6 s at 0.5 m/s, ``omega``."""
    rover = _rover(world, robot)
    rover.place(-5.0, 0.0, 0.0)
    _drive(rover, 0.0, 0.0, 0.5)
    limit = np.tan(np.radians(robot["max_steer_deg"])) / robot["wheelbase_m"]
    _drive(rover, 0.5, omega, 2.0)  # into the turn
    assert rover.cmd[1] == pytest.approx(np.sign(omega) * 0.5 * limit)
    xy, yaw = [], []

    def record(r):
        p, q = r.pose()
        xy.append(p[:2].copy())
        yaw.append(2 * np.arctan2(q[3], q[0]))

    _drive(rover, 0.5, omega, 6.0, record)
    turned = np.unwrap(yaw)[-1] - yaw[0]
    return _circle_radius(np.array(xy[::10])), float(turned)
