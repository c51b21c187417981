"""The drivetrain vibration model (``trav_nets.sim.drivetrain``) and its use by the IMU: lines
where hand-computed motor orders put them, amplitudes as configured, nothing at standstill or
above the anti-alias cutoff, a continuous phase, and IMU samples unchanged without the config
section."""

from __future__ import annotations

import copy
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.signal

from trav_nets.configs import load_robot_config
from trav_nets.sim.drivetrain import (
    DrivetrainConfig,
    DrivetrainConfigError,
    drivetrain_acceleration,
    drivetrain_config,
)
from trav_nets.sim.sensors import Sensors

RATE_HZ = 100.0


def _lines(orders, amplitudes, gear_ratio=10.0, exponent=1.0, ref=5.0, **kw) -> DrivetrainConfig:
    return DrivetrainConfig(
        gear_ratio=gear_ratio,
        orders=tuple(orders),
        amplitudes_m_s2=tuple(amplitudes),
        reference_wheel_speed_rad_s=ref,
        speed_exponent=exponent,
        **kw,
    )


def _one_side(speed_rad_s: float | np.ndarray, n: int) -> np.ndarray:
    """(n, 2) wheel speeds: the left side at ``speed_rad_s``, the right one standing."""
    w = np.zeros((n, 2))
    w[:, 0] = speed_rad_s
    return w


def test_line_psd_peaks_at_the_hand_computed_motor_orders():
    # gear 10, wheel 5 rad/s: f_motor = 50 / (2 pi) = 7.9577 Hz; orders 1 and 3 -> 7.96, 23.87 Hz
    cfg = _lines([1.0, 3.0], [0.2, 0.1], axis_weights=(0.0, 0.0, 1.0))
    acc = drivetrain_acceleration(_one_side(5.0, 8192), RATE_HZ, cfg, np.random.default_rng(0))
    f, p = scipy.signal.welch(acc[:, 2], fs=RATE_HZ, nperseg=2048)
    df = f[1] - f[0]
    for f_line, amp in ((7.9577, 0.2), (23.873, 0.1)):
        near = np.abs(f - f_line) <= 3 * df
        assert abs(f[near][np.argmax(p[near])] - f_line) <= df
        # a sine's power A^2 / 2 is the PSD's integral over its peak
        assert np.sum(p[near]) * df == pytest.approx(amp**2 / 2, rel=0.05)
    assert f[np.argmax(p)] == pytest.approx(7.9577, abs=df)
    # x and y weights 0: nothing there
    assert np.all(acc[:, :2] == 0.0)


def test_line_amplitude_grows_with_wheel_speed_by_the_configured_exponent():
    cfg = _lines([1.0], [0.3], exponent=1.5, ref=4.0)
    rms = {}
    for speed in (1.0, 2.0, 4.0):
        acc = drivetrain_acceleration(
            _one_side(speed, 4000), RATE_HZ, cfg, np.random.default_rng(1)
        )
        rms[speed] = float(np.sqrt(np.mean(acc[:, 2] ** 2)))
    for speed, value in rms.items():
        # a sine of amplitude A has RMS A / sqrt(2); A = 0.3 (speed / 4) ** 1.5
        assert value == pytest.approx(0.3 * (speed / 4.0) ** 1.5 / np.sqrt(2), rel=0.01)


def test_broadband_rms_in_its_band_scales_with_wheel_speed():
    cfg = _lines(
        [],
        [],
        ref=3.0,
        broadband_m_s2=0.1,
        broadband_band_hz=(20.0, 40.0),
        broadband_speed_exponent=0.5,
    )
    for speed in (3.0, 0.75):
        acc = drivetrain_acceleration(
            _one_side(speed, 12000), RATE_HZ, cfg, np.random.default_rng(2)
        )
        expected = 0.1 * (speed / 3.0) ** 0.5
        assert np.std(acc[:, 2]) == pytest.approx(expected, rel=0.05)
        f, p = scipy.signal.welch(acc[:, 2], fs=RATE_HZ, nperseg=256)
        in_band = np.mean(p[(f > 25) & (f < 35)])
        assert np.mean(p[(f > 2) & (f < 10)]) < 0.01 * in_band
    # two sides at the same speed: independent, RMS sqrt(2) x one side's
    both = drivetrain_acceleration(np.full((12000, 2), 3.0), RATE_HZ, cfg, np.random.default_rng(3))
    assert np.std(both[:, 2]) == pytest.approx(0.1 * np.sqrt(2), rel=0.05)


def test_vibration_is_zero_when_the_wheels_stand_still():
    cfg = _lines([1.0, 2.0], [0.5, 0.5], broadband_m_s2=0.2, axis_weights=(1.0, 1.0, 1.0))
    acc = drivetrain_acceleration(np.zeros((500, 2)), RATE_HZ, cfg, np.random.default_rng(4))
    assert np.all(acc == 0.0)


def test_phase_stays_continuous_across_a_wheel_speed_step():
    # gear 2, 2 -> 4 rad/s at t = 5.1 s: a 0.64 Hz line becomes a 1.27 Hz one (amplitude
    # nearly constant: exponent 0.01)
    cfg = _lines([1.0], [0.4], gear_ratio=2.0, exponent=0.01, ref=4.0)
    step = 510
    speeds = _one_side(np.where(np.arange(2000) < step, 2.0, 4.0), 2000)
    z = drivetrain_acceleration(speeds, RATE_HZ, cfg, np.random.default_rng(5))[:, 2]
    # a sine's step between samples is at most A 2 pi f dt, plus the amplitude's own step
    bound = 0.4 * 2 * np.pi * (4.0 * 2 / (2 * np.pi)) / RATE_HZ + 0.4 * (1 - 0.5**0.01)
    assert bound < 0.035
    assert np.max(np.abs(np.diff(z))) <= bound
    # a sine that restarts its phase (A sin(2 pi f(t) t)) jumps by ten times more at the step
    t = np.arange(2000) / RATE_HZ
    naive = 0.4 * np.sin(speeds[:, 0] * 2 * t)
    assert abs(naive[step] - naive[step - 1]) > 10 * bound
    # the frequency after the step is the new one (1.27 Hz)
    f, p = scipy.signal.welch(z[step:], fs=RATE_HZ, nperseg=1490)
    assert f[np.argmax(p)] == pytest.approx(8 / (2 * np.pi), abs=f[1])


def test_lines_above_the_anti_alias_cutoff_do_not_fold_back():
    # gear 10, 30 rad/s: f_motor 47.7 Hz; orders 1, 1.3, 2 -> 47.7, 62.1, 95.5 Hz at a 100 Hz
    # IMU: above its 45 Hz cutoff (a plain sampled sine would show at 47.7, 37.9 and 4.5 Hz)
    cfg = _lines([1.0, 1.3, 2.0], [0.5, 0.5, 0.5], ref=30.0)
    acc = drivetrain_acceleration(_one_side(30.0, 2000), RATE_HZ, cfg, np.random.default_rng(6))
    assert np.all(acc == 0.0)
    # a line in the taper (40.5-45 Hz) is attenuated, one below it is not
    for order, gain in ((42.75 / 47.746, 0.5), (40.0 / 47.746, 1.0)):
        cfg = _lines([order], [0.5], ref=30.0)
        acc = drivetrain_acceleration(_one_side(30.0, 4000), RATE_HZ, cfg, np.random.default_rng(6))
        assert np.sqrt(2 * np.mean(acc[:, 2] ** 2)) == pytest.approx(0.5 * gain, rel=0.02)
    # broadband asked up to 60 Hz ends at the cutoff: little power between 47 Hz and Nyquist
    cfg = _lines([], [], ref=30.0, broadband_m_s2=0.1, broadband_band_hz=(20.0, 60.0))
    acc = drivetrain_acceleration(_one_side(30.0, 12000), RATE_HZ, cfg, np.random.default_rng(7))
    f, p = scipy.signal.welch(acc[:, 2], fs=RATE_HZ, nperseg=256)
    assert np.mean(p[f >= 47.5]) < 0.1 * np.mean(p[(f > 25) & (f < 40)])


def test_vibration_is_deterministic_from_the_generator():
    cfg = _lines([1.0], [0.2], broadband_m_s2=0.1)
    w = _one_side(np.linspace(0.0, 5.0, 300), 300)
    a = drivetrain_acceleration(w, RATE_HZ, cfg, np.random.default_rng(8))
    b = drivetrain_acceleration(w, RATE_HZ, cfg, np.random.default_rng(8))
    c = drivetrain_acceleration(w, RATE_HZ, cfg, np.random.default_rng(9))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


# -- the IMU of ``Sensors`` --------------------------------------------------------------------


class _FakeRover:
    """What ``Sensors`` reads of a rover, driven by a script: random specific force and gyro,
    wheel speeds ramping (left) and steady (right), 5 ms physics steps."""

    def __init__(self, steps: int) -> None:
        rng = np.random.default_rng(42)
        self.sensordata_seq = rng.normal(0, 1, (steps, 6)) + [0, 0, 9.81, 0, 0, 0]
        t = np.arange(steps) * 0.005
        self.qvel_seq = np.stack([np.minimum(t, 2.0), 2.5 + 0 * t, t, 2.5 + 0 * t], axis=1)
        robot = {"wheel_radius_m": 0.165, "track_m": 0.55, "bumper": {"force_threshold_n": 2.0}}
        self.built = SimpleNamespace(
            robot=robot,
            sensor_adr={"accel": (0, 3), "gyro": (3, 3)},
            wheel_dofs=np.arange(4),
        )
        self.model = SimpleNamespace(opt=SimpleNamespace(timestep=0.005))
        self.data = SimpleNamespace(sensordata=np.zeros(6), qvel=np.zeros(4), time=0.0)
        self.cmd = np.zeros(2)
        self.k = 0

    def step(self) -> None:
        self.data.sensordata = self.sensordata_seq[self.k]
        self.data.qvel = self.qvel_seq[self.k]
        self.k += 1
        self.data.time = self.k * 0.005

    def pose(self):
        return np.zeros(3), np.array([1.0, 0, 0, 0])

    def wheel_state(self):
        return np.zeros(4), self.data.qvel.copy()

    def bumper_force(self) -> float:
        return 0.0


def _fake_drive(sensors_cfg, steps: int = 800):
    rover = _FakeRover(steps)
    sensors = Sensors(rover, sensors_cfg, 0.005, np.random.default_rng(11))
    for _ in range(steps):
        rover.step()
        sensors.after_step()
    return rover, sensors.streams()


def test_imu_without_drivetrain_section_is_unchanged_and_with_it_adds_the_model():
    husky = load_robot_config("husky")["sensors"]
    assert "drivetrain" in husky["imu"]
    plain = copy.deepcopy(husky)
    del plain["imu"]["drivetrain"]
    rover, without = _fake_drive(plain)
    _, with_dt = _fake_drive(husky)
    # without the section: the IMU as Sensors always formed it (period mean + bias + noise)
    rng = np.random.default_rng(11)
    accel_bias = rng.normal(0, plain["imu"]["accel_bias_std_m_s2"], 3)
    t, imu = without["imu"]
    mean_accel = rover.sensordata_seq[:, :3].reshape(-1, 2, 3).mean(axis=1)
    np.testing.assert_allclose(imu[:, :3] - mean_accel - accel_bias, 0.0, atol=0.15)
    assert np.std(imu[:, :3] - mean_accel - accel_bias) == pytest.approx(0.03, rel=0.15)
    # every other stream and the gyro are bit-identical with the section (its generator is a
    # child of the sensors' one, so their draws do not move)
    for name in without:
        if name != "imu":
            np.testing.assert_array_equal(without[name][1], with_dt[name][1])
    np.testing.assert_array_equal(without["imu"][1][:, 3:], with_dt["imu"][1][:, 3:])
    # the accelerometer gains the model's output for each side's mean wheel speed
    vel = rover.qvel_seq.reshape(-1, 2, 4).mean(axis=1)
    sides = np.stack([(vel[:, 0] + vel[:, 2]) / 2, (vel[:, 1] + vel[:, 3]) / 2], axis=1)
    child = np.random.default_rng(11).spawn(1)[0]
    expected = drivetrain_acceleration(
        sides, husky["imu"]["rate_hz"], drivetrain_config(husky["imu"]["drivetrain"]), child
    )
    np.testing.assert_allclose(with_dt["imu"][1][:, :3] - imu[:, :3], expected, atol=1e-12)
    assert np.std(expected[:, 2]) > 0.05


def test_pioneer_config_has_no_drivetrain_vibration():
    assert "drivetrain" not in load_robot_config("pioneer3at")["sensors"]["imu"]


@pytest.mark.parametrize(
    ("change", "key"),
    [
        ({"gear_ratio": 0}, "gear_ratio"),
        ({"gear_ratio": "78"}, "gear_ratio"),
        ({"orders": [1.0, -2.0]}, "orders[1]"),
        ({"orders": 2.0}, "orders"),
        ({"amplitudes_m_s2": [0.1]}, "amplitudes_m_s2"),
        ({"speed_exponent": 0.0}, "speed_exponent"),
        ({"broadband_m_s2": -0.1}, "broadband_m_s2"),
        ({"broadband_band_hz": [40.0, 20.0]}, "broadband_band_hz"),
        ({"broadband_band_hz": [20.0]}, "broadband_band_hz"),
        ({"axis_weights": [0.0, 1.0]}, "axis_weights"),
        ({"anti_alias_fraction": 0.6}, "anti_alias_fraction"),
        ({"gear_ratoi": 78.71}, "drivetrain': unknown key(s) ['gear_ratoi']"),
        ({"reference_wheel_speed_rad_s": None}, "reference_wheel_speed_rad_s"),
    ],
)
def test_bad_drivetrain_config_raises_naming_the_key(change, key):
    cfg = dict(load_robot_config("husky")["sensors"]["imu"]["drivetrain"], **change)
    with pytest.raises(DrivetrainConfigError, match="sensors.imu.drivetrain") as err:
        drivetrain_config(cfg)
    assert key in str(err.value)


def test_missing_required_drivetrain_key_raises_naming_it():
    cfg = dict(load_robot_config("husky")["sensors"]["imu"]["drivetrain"])
    del cfg["gear_ratio"]
    with pytest.raises(DrivetrainConfigError, match=r"sensors\.imu\.drivetrain\.gear_ratio'"):
        drivetrain_config(cfg)


def test_husky_drive_gains_the_drivetrain_line_and_keeps_its_other_streams(tmp_path):
    """One short MuJoCo drive (road strip, 0.5 m/s) with and without the section."""
    from trav_nets.recordings import open_recording
    from trav_nets.sim import generate_world, load_world_config, simulate_recording

    world_cfg = load_world_config("flat_test")
    world_cfg["size_m"] = [20.0, 6.0]
    world = generate_world(world_cfg, seed=3)
    husky = load_robot_config("husky")
    plain = copy.deepcopy(husky)
    del plain["sensors"]["imu"]["drivetrain"]
    recs = {}
    for name, robot in (("with", husky), ("without", plain)):
        path = simulate_recording(
            tmp_path / name,
            0,
            seed=0,
            world=world,
            robot=robot,
            driver={
                "type": "goal_seeking",
                "start_pose": [-9.0, 0.0, 0.0],
                "goal_distance_m": 8.0,
                "speed_m_s": 0.5,
            },
            duration_s=4.0,
            camera=False,
        )
        recs[name] = open_recording(path)
    for stream in ("wheels", "pose", "odometry"):
        np.testing.assert_array_equal(
            recs["with"].stream(stream).values, recs["without"].stream(stream).values
        )
    imu_with = recs["with"].stream("imu")
    imu_without = recs["without"].stream("imu").values
    np.testing.assert_array_equal(imu_with.values[:, 3:], imu_without[:, 3:])
    # same physics: the accelerometer's difference is the drivetrain vibration alone
    diff = imu_with.values[:, :3] - imu_without[:, :3]
    t = imu_with.t
    np.testing.assert_allclose(diff[:, 0], 1.7 * diff[:, 2], atol=1e-9)  # axis_weights
    np.testing.assert_allclose(diff[:, 1], 1.5 * diff[:, 2], atol=1e-9)
    # steady 0.5 m/s = 3.03 rad/s: f_motor = 3.03 * 78.71 / (2 pi) = 37.9 Hz; the 0.948 line
    # at 35.97 Hz stands out of the broadband in 30-45 Hz
    f, p = scipy.signal.welch(diff[t >= 1.0, 2], fs=RATE_HZ, nperseg=256)
    band = (f >= 30) & (f <= 45)
    assert f[band][np.argmax(p[band])] == pytest.approx(35.97, abs=f[1])
    assert np.sqrt(np.sum(p[band]) * f[1]) > 0.1
