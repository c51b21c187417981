"""The rover in MuJoCo: placing it, commanding it, reading its state.

The chassis body's frame is the robot's ``base`` frame (x forward, y left, z up, origin on
the ground between the wheels), so the free joint's pose is ``T_world_base``.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from trav_nets.geometry import quat_up_z, yaw_to_quat
from trav_nets.sim.model import BuiltModel


class Rover:
    """A skid-steer rover simulated on a world.

    Args:
        built: the compiled model (``build_model``).
        world: the world it was built on (for per-class wheel friction and placement).
    """

    def __init__(self, built: BuiltModel, world: Any) -> None:
        self.built = built
        self.world = world
        self.model = built.model
        self.data = mujoco.MjData(self.model)
        robot = built.robot
        self.wheel_radius_m = float(robot["wheel_radius_m"])
        self.track_m = float(robot["track_m"])
        self.max_wheel_speed = float(robot["max_speed_m_s"]) / self.wheel_radius_m * 1.5
        # A car-like robot (``max_steer_deg``) turns no tighter than a bicycle model with that
        # steering angle: curvature |omega / v| <= tan(max_steer) / wheelbase.
        steer = robot.get("max_steer_deg")
        if steer is not None and not 0.0 < float(steer) < 90.0:
            raise ValueError(
                f"robot '{robot.get('name')}': max_steer_deg must be in (0, 90), got {steer!r}"
            )
        self.ackermann = str(robot.get("steering", "skid")) == "ackermann"
        self.wheelbase_m = float(robot["wheelbase_m"])
        self.max_curvature_per_m = (
            None
            if steer is None
            else float(np.tan(np.radians(float(steer)))) / float(robot["wheelbase_m"])
        )
        self._friction_by_class = np.zeros(256)
        for c in world.classes:
            self._friction_by_class[c.id] = c.friction
        self.cmd = np.zeros(2)

    @property
    def t(self) -> float:
        return float(self.data.time)

    # -- state -------------------------------------------------------------------------
    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Base position (3,) and orientation quaternion (w, x, y, z) in the world frame."""
        q = self.data.qpos[self.built.free_qpos : self.built.free_qpos + 7]
        return q[:3].copy(), q[3:].copy()

    def tilt_deg(self) -> float:
        """Angle between the base z axis and world up, degrees (covers roll and pitch)."""
        _, q = self.pose()
        return float(np.degrees(np.arccos(np.clip(quat_up_z(q), -1.0, 1.0))))

    def wheel_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Wheel angles (4,) rad and speeds (4,) rad/s, order fl, fr, rl, rr, positive = forward."""
        qadr = self.model.jnt_qposadr[self.built.wheel_joints]
        return self.data.qpos[qadr].copy(), self.data.qvel[self.built.wheel_dofs].copy()

    # -- control -------------------------------------------------------------------------
    def command(self, v: float, omega: float) -> None:
        """Velocity command: forward speed (m/s) and yaw rate (rad/s).

        Skid-steer: left and right wheel speeds ``(v -/+ omega track / 2) / r``. With a steering
        limit (``max_curvature_per_m``) the yaw rate is first capped at
        ``|v| max_curvature_per_m``; ``cmd`` holds the command applied. Ackermann
        (``steering: ackermann``): ``v`` is the speed of the rear axle's centre, which turns
        about a centre on the rear axle line at ``R = v / omega``; the front wheels are steered
        to ``atan(wheelbase / (R -/+ track / 2))`` (left, right) and the rear (driven) wheels
        turn at the speeds of a differential, ``(v -/+ omega track / 2) / r``.
        """
        if self.max_curvature_per_m is not None:
            cap = abs(v) * self.max_curvature_per_m
            omega = min(max(omega, -cap), cap)
        self.cmd[:] = (v, omega)
        half = self.track_m / 2
        left = (v - omega * half) / self.wheel_radius_m
        right = (v + omega * half) / self.wheel_radius_m
        front = (left, right)
        if self.ackermann:
            kappa = omega / v if v != 0 else 0.0
            lb = self.wheelbase_m * kappa
            steer = np.arctan2([lb, lb], [1 - kappa * half, 1 + kappa * half])
            self.data.ctrl[self.built.steer_actuators] = steer
            # (unpowered) front wheels at their rolling speeds, should a config drive them
            front = tuple(
                v * np.hypot(lb, 1 - s * kappa * half) / self.wheel_radius_m for s in (1, -1)
            )
        speeds = np.clip(
            np.array([front[0], front[1], left, right]), -self.max_wheel_speed, self.max_wheel_speed
        )
        self.data.ctrl[self.built.actuators] = speeds

    def update_wheel_friction(self) -> None:
        """Give each wheel the friction of the terrain class under it."""
        xy = self.data.geom_xpos[self.built.wheel_geoms, :2]
        classes = self.world.class_at(xy[:, 0], xy[:, 1])
        self.model.geom_friction[self.built.wheel_geoms, 0] = self._friction_by_class[classes]

    # -- placement -----------------------------------------------------------------------
    def place(self, x: float, y: float, yaw: float, drop_m: float = 0.005) -> None:
        """Put the rover at rest at (x, y) with heading ``yaw``, just above the ground under it."""
        w = self.world
        robot = self.built.robot
        length, width = robot["footprint_m"]
        reach = 0.5 * float(np.hypot(length, width))
        n = max(3, int(np.ceil(2 * reach / w.resolution_m)))
        gx, gy = np.meshgrid(
            np.linspace(x - reach, x + reach, n), np.linspace(y - reach, y + reach, n)
        )
        z = float(np.max(w.height_at(gx.ravel(), gy.ravel()))) + drop_m
        # Start level, at the highest point of the footprint, so nothing starts inside the ground.
        qadr = self.built.free_qpos
        self.data.qpos[qadr : qadr + 3] = (x, y, z)
        self.data.qpos[qadr + 3 : qadr + 7] = yaw_to_quat(yaw)
        self.data.qvel[:] = 0.0
        self.data.qacc_warmstart[:] = 0.0
        self.command(0.0, 0.0)
        mujoco.mj_forward(self.model, self.data)
        self.update_wheel_friction()

    def step(self, n: int = 1) -> None:
        mujoco.mj_step(self.model, self.data, nstep=n)

    def bumper_force(self) -> float:
        adr, _ = self.built.sensor_adr["bumper"]
        return float(self.data.sensordata[adr])
