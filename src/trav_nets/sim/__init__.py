"""The simulated world: procedural terrain, a MuJoCo rover with its sensors, drivers, and
the runner that writes drives as recordings.

- ``terrain``: worlds from config + seed (heights, classes, obstacles, texture), assembled
  from ``world_config`` (schema, defaults, validation), ``_relief`` (macro relief),
  ``stamping`` (stones, roots), ``obstacles`` (geoms, footprints) and ``texture`` (colour);
- ``model``: the MuJoCo model of a robot on a world (collision and visual height fields);
- ``rover`` / ``sensors`` / ``render``: state and commands, IMU/wheels/odometry/bumper, camera;
- ``drivers``: goal seeking, random goals, straight segments, with segment outcomes;
- ``record``: ``simulate_recording`` / ``simulate_recordings`` (parallel, resumable, sharded);
- ``resume``: the generating config stored in each recording and the resume check against it;
- ``kinematic``: ``write_kinematic_recordings``, a rule-based stand-in for the physics, same
  worlds (relief only) and robot configs, same calling shape as ``simulate_recordings``.
"""

import os

# MuJoCo fixes its OpenGL platform at import; headless EGL (Mesa llvmpipe) is the default here.
os.environ.setdefault("MUJOCO_GL", "egl")

from trav_nets.configs import conf_dir, load_robot_config  # noqa: E402
from trav_nets.sim._config import SimulateArgumentError, WorldConfigError  # noqa: E402
from trav_nets.sim.drivers import DRIVERS, GoalSeeking, StraightSegments, make_driver  # noqa: E402
from trav_nets.sim.kinematic import write_kinematic_recordings  # noqa: E402
from trav_nets.sim.model import Lighting, ModelOptions, build_model  # noqa: E402
from trav_nets.sim.record import recording_name, simulate_recording, simulate_recordings  # noqa: E402
from trav_nets.sim.resume import OutputConflictError  # noqa: E402
from trav_nets.sim.rover import Rover  # noqa: E402
from trav_nets.sim.terrain import Obstacle, TerrainClass, World, generate_world, load_world_config  # noqa: E402

__all__ = [
    "DRIVERS",
    "GoalSeeking",
    "Lighting",
    "ModelOptions",
    "Obstacle",
    "OutputConflictError",
    "Rover",
    "SimulateArgumentError",
    "StraightSegments",
    "TerrainClass",
    "World",
    "WorldConfigError",
    "build_model",
    "conf_dir",
    "generate_world",
    "load_robot_config",
    "load_world_config",
    "make_driver",
    "recording_name",
    "simulate_recording",
    "simulate_recordings",
    "write_kinematic_recordings",
]
