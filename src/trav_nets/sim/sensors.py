"""Sensor models: sampling strides, noise, encoder quantisation and wheel odometry.

Each sensor samples the physics at its own rate (a whole number of physics steps) and
buffers its samples; ``arrays()`` returns the stream as the recording stores it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from trav_nets.geometry import yaw_to_quat
from trav_nets.sim.drivetrain import DrivetrainVibration, drivetrain_config


def stride_for(rate_hz: float, timestep_s: float, name: str) -> int:
    """Physics steps between samples of a sensor; the rate must divide the physics rate."""
    if rate_hz <= 0:
        raise ValueError(f"sensor '{name}': rate_hz must be positive, got {rate_hz}")
    steps = 1.0 / (rate_hz * timestep_s)
    stride = int(round(steps))
    if stride < 1 or abs(steps - stride) > 1e-6 * steps:
        raise ValueError(
            f"sensor '{name}': rate_hz={rate_hz} is not a whole fraction of the physics rate "
            f"{1 / timestep_s:g} Hz (timestep_s={timestep_s}); choose a rate that divides it"
        )
    return stride


STREAM_COLUMNS: dict[str, tuple[list[str], list[str], str]] = {
    "pose": (["x", "y", "z", "qw", "qx", "qy", "qz"], ["m", "m", "m", "1", "1", "1", "1"], "world"),
    "odometry": (
        ["x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy", "wz"],
        ["m", "m", "m", "1", "1", "1", "1", "m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s"],
        "odom",
    ),
    "imu": (["ax", "ay", "az", "wx", "wy", "wz"], ["m/s^2"] * 3 + ["rad/s"] * 3, "imu"),
    "wheels": (
        ["pos_fl", "pos_fr", "pos_rl", "pos_rr", "vel_fl", "vel_fr", "vel_rl", "vel_rr"],
        ["rad"] * 4 + ["rad/s"] * 4,
        "base",
    ),
    "bumper": (["contact", "force_n"], ["1", "N"], "base"),
    "cmd": (["v", "omega"], ["m/s", "rad/s"], "base"),
}


class StreamBuffer:
    """Samples of one stream, appended row by row."""

    def __init__(self, name: str, rate_hz: float, stride: int) -> None:
        self.name = name
        self.rate_hz = rate_hz
        self.stride = stride
        self.t: list[float] = []
        self.rows: list[np.ndarray] = []

    def append(self, t: float, row: np.ndarray) -> None:
        self.t.append(t)
        self.rows.append(np.asarray(row, dtype=np.float64))

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        cols = len(STREAM_COLUMNS[self.name][0])
        values = np.array(self.rows, dtype=np.float64).reshape(-1, cols)
        return np.array(self.t, dtype=np.float64), values


class Sensors:
    """All proprioceptive sensors of a rover, sampled as the physics advances.

    Args:
        rover: the simulated rover.
        config: ``robot.sensors`` (rates and noise; ``imu.drivetrain`` adds the drivetrain
            vibration, ``trav_nets.sim.drivetrain``).
        timestep_s: physics step.
        rng: random generator for noise and per-recording biases (the drivetrain draws from
            a child of it, so the other streams' draws are the same with or without it).
    """

    def __init__(
        self, rover: Any, config: Mapping[str, Any], timestep_s: float, rng: np.random.Generator
    ) -> None:
        self.rover = rover
        self.rng = rng
        self.cfg = config
        self.buffers = {
            name: StreamBuffer(
                name,
                float(config[name]["rate_hz"]),
                stride_for(float(config[name]["rate_hz"]), timestep_s, name),
            )
            for name in ("pose", "odometry", "imu", "wheels", "bumper", "cmd")
        }
        imu = config["imu"]
        self.accel_noise = float(imu.get("accel_noise_std_m_s2", 0.0))
        self.gyro_noise = float(imu.get("gyro_noise_std_rad_s", 0.0))
        self.accel_bias = rng.normal(0, float(imu.get("accel_bias_std_m_s2", 0.0)), 3)
        self.gyro_bias = rng.normal(0, float(imu.get("gyro_bias_std_rad_s", 0.0)), 3)
        drivetrain = drivetrain_config(imu.get("drivetrain"))
        self.drivetrain = (
            None
            if drivetrain is None
            else DrivetrainVibration(drivetrain, float(imu["rate_hz"]), rng.spawn(1)[0])
        )
        self._wheel_dofs = rover.built.wheel_dofs
        self._wheel_vel_sum = np.zeros(4)
        wheels = config["wheels"]
        self.tick_rad = 2 * np.pi / float(wheels.get("ticks_per_rev", 0) or np.inf)
        self.wheel_vel_noise = float(wheels.get("velocity_noise_std_rad_s", 0.0))
        odo = config["odometry"]
        robot = rover.built.robot
        self.odo_radius = float(robot["wheel_radius_m"]) * (
            1 + rng.normal(0, float(odo.get("radius_scale_std", 0.0)))
        )
        self.odo_track = (
            float(robot["track_m"])
            * float(odo.get("track_scale", 1.0))
            * (1 + rng.normal(0, float(odo.get("track_scale_std", 0.0))))
        )
        self.bumper_threshold = float(robot["bumper"]["force_threshold_n"])
        self._accel_adr = rover.built.sensor_adr["accel"][0]
        self._gyro_adr = rover.built.sensor_adr["gyro"][0]
        self._accel_sum = np.zeros(3)
        self._gyro_sum = np.zeros(3)
        self._n_sum = 0
        self._odo_xy = np.zeros(2)
        self._odo_yaw = 0.0
        self._odo_last_pos: np.ndarray | None = None
        self._step = 0

    def after_step(self) -> None:
        """Call after every physics step; samples the sensors that are due."""
        rv = self.rover
        d = rv.data
        self._step += 1
        self._accel_sum += d.sensordata[self._accel_adr : self._accel_adr + 3]
        self._gyro_sum += d.sensordata[self._gyro_adr : self._gyro_adr + 3]
        self._n_sum += 1
        if self.drivetrain is not None:
            self._wheel_vel_sum += d.qvel[self._wheel_dofs]
        t = float(d.time)
        b = self.buffers
        if self._step % b["imu"].stride == 0:
            # The IMU averages over its sample period (its anti-aliasing filter).
            acc = (
                self._accel_sum / self._n_sum
                + self.accel_bias
                + self.rng.normal(0, self.accel_noise, 3)
            )
            if self.drivetrain is not None:
                # one motor per side: fl, rl on the left, fr, rr on the right
                vel = self._wheel_vel_sum / self._n_sum
                acc = acc + self.drivetrain.step(
                    np.array([0.5 * (vel[0] + vel[2]), 0.5 * (vel[1] + vel[3])])
                )
                self._wheel_vel_sum[:] = 0.0
            gyr = (
                self._gyro_sum / self._n_sum
                + self.gyro_bias
                + self.rng.normal(0, self.gyro_noise, 3)
            )
            b["imu"].append(t, np.concatenate([acc, gyr]))
            self._accel_sum[:] = 0.0
            self._gyro_sum[:] = 0.0
            self._n_sum = 0
        if self._step % b["pose"].stride == 0:
            p, q = rv.pose()
            b["pose"].append(t, np.concatenate([p, q]))
        if self._step % b["wheels"].stride == 0:
            pos, vel = rv.wheel_state()
            if np.isfinite(self.tick_rad):
                pos = np.round(pos / self.tick_rad) * self.tick_rad
            vel = vel + self.rng.normal(0, self.wheel_vel_noise, 4)
            b["wheels"].append(t, np.concatenate([pos, vel]))
        if self._step % b["odometry"].stride == 0:
            self._odometry(t)
        if self._step % b["bumper"].stride == 0:
            force = rv.bumper_force()
            b["bumper"].append(t, np.array([float(force > self.bumper_threshold), force]))
        if self._step % b["cmd"].stride == 0:
            b["cmd"].append(t, rv.cmd.copy())

    def _odometry(self, t: float) -> None:
        """Dead reckoning from quantised wheel angles with an effective (slip-inflated) track."""
        pos, _ = self.rover.wheel_state()
        if np.isfinite(self.tick_rad):
            pos = np.round(pos / self.tick_rad) * self.tick_rad
        if self._odo_last_pos is None:
            self._odo_last_pos = pos
        dpos = pos - self._odo_last_pos
        self._odo_last_pos = pos
        dl = 0.5 * (dpos[0] + dpos[2]) * self.odo_radius
        dr = 0.5 * (dpos[1] + dpos[3]) * self.odo_radius
        ds = 0.5 * (dl + dr)
        dyaw = (dr - dl) / self.odo_track
        mid = self._odo_yaw + 0.5 * dyaw
        self._odo_xy += ds * np.array([np.cos(mid), np.sin(mid)])
        self._odo_yaw += dyaw
        dt = self.buffers["odometry"].stride * self.rover.model.opt.timestep
        q = yaw_to_quat(self._odo_yaw)
        row = np.concatenate([[*self._odo_xy, 0.0], q, [ds / dt, 0.0, 0.0, 0.0, 0.0, dyaw / dt]])
        self.buffers["odometry"].append(t, row)

    def streams(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        return {name: buf.arrays() for name, buf in self.buffers.items()}
