"""Build the MuJoCo model of a rover on a generated world.

The terrain is two height fields: a fine, invisible one the wheels collide with (the
world's ``heights`` at full resolution) and a coarser, textured one the camera sees
(rendering cost grows with the number of triangles, physics cost does not). Rigid
obstacles collide; vegetation only renders (``contype = conaffinity = 0``), so the camera
and depth see it while the rover drives through it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import cv2
import mujoco
import numpy as np
from scipy.ndimage import map_coordinates

from trav_nets.geometry import make_transform, matrix_to_quat, rotation_z, rpy_to_matrix
from trav_nets.sim._config import SimulateArgumentError

# Geom groups: which ones the camera renders is chosen in the renderer.
GROUP_VISUAL = 0  # textured terrain, robot body
GROUP_COLLISION_TERRAIN = 3  # fine collision height field (never rendered)
GROUP_OBSTACLE = 1
GROUP_VEGETATION = 2

WHEELS = ("fl", "fr", "rl", "rr")

LIGHTING_MODES = ("uniform", "nonuniform")
STEERING_MODES = ("skid", "ackermann")


@dataclass
class Lighting:
    """Lighting of one recording.

    Attributes:
        mode: ``uniform`` (overcast, diffuse, no cast shadows) or ``nonuniform`` (low sun
            with cast shadows, intensity and colour varying, exposure changes between frames).
        sun_azimuth_deg: compass direction the sun shines from (0 = from +x, counter-clockwise).
        sun_elevation_deg: sun height above the horizon.
        sun_rgb: (3,) diffuse colour of the sun.
        ambient: ambient light level.
    """

    mode: str = "uniform"
    sun_azimuth_deg: float = 45.0
    sun_elevation_deg: float = 25.0
    sun_rgb: tuple[float, float, float] = (1.0, 0.95, 0.85)
    ambient: float = 0.35

    def __post_init__(self) -> None:
        if self.mode not in LIGHTING_MODES:
            raise ValueError(
                f"lighting mode '{self.mode}' unknown; expected one of {LIGHTING_MODES}"
            )

    @property
    def sun_dir(self) -> np.ndarray:
        """(3,) unit direction the sunlight travels (from the sun towards the ground)."""
        az, el = np.deg2rad(self.sun_azimuth_deg), np.deg2rad(self.sun_elevation_deg)
        d = -np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        return d / np.linalg.norm(d)

    @classmethod
    def sample(cls, mode: str, rng: np.random.Generator) -> Lighting:
        """Random lighting of the given mode."""
        if mode == "uniform":
            return cls(
                mode=mode,
                sun_azimuth_deg=0.0,
                sun_elevation_deg=90.0,
                sun_rgb=(0.5, 0.5, 0.5),
                ambient=0.45,
            )
        warm = rng.uniform(0.0, 0.25)
        return cls(
            mode=mode,
            sun_azimuth_deg=float(rng.uniform(0, 360)),
            sun_elevation_deg=float(rng.uniform(12, 35)),
            sun_rgb=(1.0, float(0.95 - 0.4 * warm), float(0.85 - 0.8 * warm)),
            ambient=float(rng.uniform(0.12, 0.22)),
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "mode": self.mode,
            "sun_azimuth_deg": self.sun_azimuth_deg,
            "sun_elevation_deg": self.sun_elevation_deg,
            "sun_rgb": list(self.sun_rgb),
            "ambient": self.ambient,
        }


@dataclass
class ModelOptions:
    """Physics and rendering options of the built model.

    ``noslip_iterations``: MuJoCo's post-solve passes that re-solve the friction forces
    without the soft contacts' regularisation, so that a wheel held by static friction does
    not creep (the tyres' soft onset, ``tyre.solimp``, doubled that creep: 5.8 -> 11.9 mm/s
    for the Pioneer parked on a 10 deg road slope; with 3 passes 3.0, what its wheel servos
    yield).
    """

    timestep_s: float = 0.005
    visual_resolution_m: float = 0.10
    shadow_size: int = 2048
    texture_max_px: int = 2048
    noslip_iterations: int = 3
    camera: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any] | None) -> ModelOptions:
        cfg = dict(cfg or {})
        known = {
            "timestep_s",
            "visual_resolution_m",
            "shadow_size",
            "texture_max_px",
            "noslip_iterations",
        }
        unknown = set(cfg) - known
        if unknown:
            raise SimulateArgumentError(
                f"physics: unknown keys {sorted(unknown)}; expected some of {sorted(known)}"
            )
        opts = cls(**cfg)
        if not 0 < opts.timestep_s <= 0.02:
            raise SimulateArgumentError(
                f"physics.timestep_s must be in (0, 0.02] s, got {opts.timestep_s}"
            )
        n = opts.noslip_iterations
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise SimulateArgumentError(
                f"physics.noslip_iterations must be an integer >= 0, got {n!r}"
            )
        return opts


def camera_transform(cam_cfg: Mapping[str, Any]) -> np.ndarray:
    """``T_base_cam`` (OpenCV optical frame) from ``translation`` and ``pitch_down_deg`` (+ optional ``yaw_deg``)."""
    pitch = np.deg2rad(float(cam_cfg.get("pitch_down_deg", 0.0)))
    yaw = np.deg2rad(float(cam_cfg.get("yaw_deg", 0.0)))
    # Columns: camera x (right), y (down), z (optical axis) expressed in the base frame.
    z_cam = np.array([np.cos(pitch), 0.0, -np.sin(pitch)])
    x_cam = np.array([0.0, -1.0, 0.0])
    y_cam = np.cross(z_cam, x_cam)
    R = np.stack([x_cam, y_cam, z_cam], axis=1)
    return make_transform(rotation_z(yaw) @ R, cam_cfg["translation"])


def imu_transform(imu_cfg: Mapping[str, Any]) -> np.ndarray:
    """``T_base_imu`` from ``translation`` and ``rpy_deg`` (roll, pitch, yaw about x, y, z)."""
    r, p, y = np.deg2rad(np.asarray(imu_cfg.get("rpy_deg", [0, 0, 0]), dtype=float))
    return make_transform(rpy_to_matrix(r, p, y), imu_cfg["translation"])


def _fmt(values: Any) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.atleast_1d(values))


def _hfield_geometry(
    heights: np.ndarray, resolution_m: float, origin_xy: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """MuJoCo hfield ``size`` (4,), geom position (3,) and normalised data (H, W) for a height grid."""
    h, w = heights.shape
    h_min = float(heights.min())
    h_range = max(float(heights.max()) - h_min, 1e-3)
    sx = (w - 1) * resolution_m / 2
    sy = (h - 1) * resolution_m / 2
    size = np.array([sx, sy, h_range, 0.5])
    pos = np.array([origin_xy[0] + sx, origin_xy[1] + sy, h_min])
    data = ((heights.astype(np.float64) - h_min) / h_range).astype(np.float32)
    return size, pos, data


def visual_heights(
    heights: np.ndarray, resolution_m: float, visual_resolution_m: float
) -> tuple[np.ndarray, float]:
    """Resample a height grid to a coarser one with the same corners; returns (heights, resolution)."""
    h, w = heights.shape
    factor = max(1.0, visual_resolution_m / resolution_m)
    wv = max(2, int(round((w - 1) / factor)) + 1)
    hv = max(2, int(round((h - 1) / factor)) + 1)
    rows = np.linspace(0, h - 1, hv)
    cols = np.linspace(0, w - 1, wv)
    rr, cc = np.meshgrid(rows, cols, indexing="ij")
    out = map_coordinates(heights.astype(np.float64), [rr, cc], order=1, mode="nearest")
    return out.astype(np.float32), (w - 1) * resolution_m / (wv - 1)


def _png_bytes(rgb: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise RuntimeError("could not encode the terrain texture as PNG")
    return buf.tobytes()


@dataclass
class BuiltModel:
    """A compiled MuJoCo model with the indices the simulation needs."""

    model: mujoco.MjModel
    robot: dict[str, Any]
    lighting: Lighting
    T_base_cam: np.ndarray
    T_base_imu: np.ndarray
    terrain_geom: int
    wheel_geoms: np.ndarray
    wheel_joints: np.ndarray
    wheel_dofs: np.ndarray
    actuators: np.ndarray
    chassis_body: int
    free_qpos: int
    free_dof: int
    sensor_adr: dict[str, tuple[int, int]]
    sun_light: int
    steer_actuators: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    xml: str = ""
    texture_png: bytes = b""
    visual_data: np.ndarray | None = None

    def render_model(self) -> mujoco.MjModel:
        """The same model with a 2x2 collision height field, for the renderer.

        The renderer uploads every height field to OpenGL although the collision one is
        never drawn; this copy has the same bodies, geoms and lights (so the physics'
        ``MjData`` drives it) without the cost of uploading the fine surface.
        """
        flat = np.zeros((2, 2), np.float32)
        return _compile(self.xml, self.texture_png, flat, self.visual_data, "render model")


def _compile(
    xml: str, texture_png: bytes, data: np.ndarray, vdata: np.ndarray, label: str
) -> mujoco.MjModel:
    text = xml.replace("{collision_rows}", str(data.shape[0])).replace(
        "{collision_cols}", str(data.shape[1])
    )
    try:
        model = mujoco.MjModel.from_xml_string(text, assets={"terrain.png": texture_png})
    except ValueError as err:
        raise ValueError(f"MuJoCo could not compile the model of {label}: {err}") from err
    hid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_HFIELD, "terrain_collision")
    model.hfield_data[model.hfield_adr[hid] : model.hfield_adr[hid] + data.size] = data.ravel()
    vid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_HFIELD, "terrain_visual")
    model.hfield_data[model.hfield_adr[vid] : model.hfield_adr[vid] + vdata.size] = vdata.ravel()
    return model


def _wheel_size(robot: Mapping[str, Any]) -> tuple[str, str]:
    """The wheels' geom type and its MJCF ``size`` (``wheel_shape``: sphere, cylinder or
    ellipsoid)."""
    r = float(robot["wheel_radius_m"])
    ww = float(robot["wheel_width_m"])
    wheel_shape = str(robot.get("wheel_shape", "sphere"))
    if wheel_shape not in ("sphere", "cylinder", "ellipsoid"):
        raise ValueError(
            f"robot '{robot.get('name')}': wheel_shape must be sphere, cylinder or ellipsoid, got '{wheel_shape}'"
        )
    wheel_size = {
        "sphere": f"{r:.6g}",
        "cylinder": f"{r:.6g} {ww / 2:.6g}",
        "ellipsoid": f"{r:.6g} {r:.6g} {ww / 2:.6g}",
    }[wheel_shape]
    return wheel_shape, wheel_size


def _steer_range_deg(robot: Mapping[str, Any]) -> float | None:
    """The front knuckles' joint range, deg, of an ``ackermann`` robot; None for ``skid``."""
    steering = str(robot.get("steering", "skid"))
    if steering not in STEERING_MODES:
        raise ValueError(
            f"robot '{robot.get('name')}': steering must be one of {STEERING_MODES}, got '{steering}'"
        )
    if steering != "ackermann":
        return None
    track = float(robot["track_m"])
    base = float(robot["wheelbase_m"])
    max_steer = float(robot.get("max_steer_deg", 0.0))
    if not 0.0 < max_steer < 90.0:
        raise ValueError(
            f"robot '{robot.get('name')}': steering 'ackermann' needs max_steer_deg in (0, 90)"
        )
    # the inner wheel turns further than the bicycle-model angle (Ackermann geometry)
    inner = np.degrees(np.arctan(base / (base / np.tan(np.radians(max_steer)) - track / 2)))
    return inner + 5.0


def _wheel_bodies_xml(
    robot: Mapping[str, Any], tyre: Mapping[str, Any], steer_range: float | None
) -> str:
    """MJCF bodies of the four wheels (the front ones on steering knuckles when steered)."""
    r = float(robot["wheel_radius_m"])
    track = float(robot["track_m"])
    base = float(robot["wheelbase_m"])
    m_wheel = float(robot["wheel_mass_kg"])
    wheel_shape, wheel_size = _wheel_size(robot)
    wheel_xml = []
    for name, sx_, sy_ in (("fl", 1, 1), ("fr", 1, -1), ("rl", -1, 1), ("rr", -1, -1)):
        wheel = f"""
      <body name="wheel_{name}" pos="{{pos}}">
        <joint name="wheel_{name}" type="hinge" axis="0 1 0" damping="0.02" armature="0.005"/>
        <geom name="wheel_{name}" type="{wheel_shape}" size="{wheel_size}" euler="90 0 0" mass="{m_wheel:.6g}"
              priority="1" friction="1.0 {tyre.get("friction_torsional", 0.01)} {tyre.get("friction_rolling", 0.001)}"
              solref="{_fmt(tyre.get("solref", [0.01, 0.8]))}" solimp="{_fmt(tyre.get("solimp", [0.9, 0.95, 0.002]))}"
              rgba="0.1 0.1 0.1 1" group="0"/>
      </body>"""
        at = f"{sx_ * base / 2:.6g} {sy_ * track / 2:.6g} {r:.6g}"
        if steer_range is not None and sx_ > 0:
            # a steering knuckle (vertical hinge, position servo) carries each front wheel
            wheel_xml.append(
                f"""
      <body name="knuckle_{name}" pos="{at}">
        <joint name="steer_{name}" type="hinge" axis="0 0 1" range="-{steer_range:.6g} {steer_range:.6g}"
               damping="2.0" armature="0.01"/>
        <inertial pos="0 0 0" mass="0.05" diaginertia="1e-4 1e-4 1e-4"/>"""
                + wheel.replace("{pos}", "0 0 0").replace("\n", "\n  ")
                + "\n      </body>"
            )
        else:
            wheel_xml.append(wheel.replace("{pos}", at))
    return "".join(wheel_xml)


def _actuators_xml(robot: Mapping[str, Any], steer_range: float | None) -> str:
    """MJCF of the wheel motors (velocity servos) and, when steered, the steering servos."""
    ackermann = steer_range is not None
    torque = float(robot["max_wheel_torque_nm"])

    def motor_gain(n: str) -> Any:
        # rear-wheel drive through the differential: the front wheels of a car roll freely
        return 0 if ackermann and n in ("fl", "fr") else robot["wheel_velocity_gain"]

    actuator_xml = "\n".join(
        f'    <velocity name="motor_{n}" joint="wheel_{n}" kv="{motor_gain(n)}" '
        f'forcelimited="true" forcerange="-{torque} {torque}"/>'
        for n in WHEELS
    )
    if ackermann:
        gain = float(robot.get("steer_gain_nm_per_rad", 200.0))
        # ctrlrange is in radians (compiler angle="degree" converts joint ranges only)
        actuator_xml += "\n" + "\n".join(
            f'    <position name="steer_{n}" joint="steer_{n}" kp="{gain:.6g}" '
            f'ctrlrange="-{np.radians(steer_range):.6g} {np.radians(steer_range):.6g}"/>'
            for n in ("fl", "fr")
        )
    return actuator_xml


def _wheels_xml(robot: Mapping[str, Any], tyre: Mapping[str, Any]) -> tuple[str, str, str, bool]:
    """MJCF of the four wheels, their motors (and steering servos), and contact exclusions.

    Returns:
        wheel bodies, actuators, the ``<contact>`` block ("" if none), whether it steers.
    """
    steer_range = _steer_range_deg(robot)
    ackermann = steer_range is not None
    wheel_xml = _wheel_bodies_xml(robot, tyre, steer_range)
    # MuJoCo skips parent-child contacts only: a steered wheel's parent is its knuckle
    exclude_xml = (
        "  <contact>\n"
        + "".join(f'    <exclude body1="chassis" body2="wheel_{n}"/>\n' for n in ("fl", "fr"))
        + "  </contact>\n"
        if ackermann
        else ""
    )
    return wheel_xml, _actuators_xml(robot, steer_range), exclude_xml, ackermann


@dataclass
class _Terrain:
    """The two height fields (``size`` (4,), geom ``pos`` (3,), normalised ``data``
    (H, W)) of the collision and the visual terrain, the model's extent, m, and the
    texture as PNG."""

    size: np.ndarray
    pos: np.ndarray
    data: np.ndarray
    vsize: np.ndarray
    vpos: np.ndarray
    vdata: np.ndarray
    extent: float
    texture_png: bytes


def _terrain(world: Any, options: ModelOptions) -> _Terrain:
    """The collision and visual height fields of ``world`` and its texture, resized."""
    size, pos, data = _hfield_geometry(
        world.heights, world.resolution_m, np.asarray(world.origin_xy)
    )
    vis_h, vis_res = visual_heights(world.heights, world.resolution_m, options.visual_resolution_m)
    vsize, vpos, vdata = _hfield_geometry(vis_h, vis_res, np.asarray(world.origin_xy))
    extent = float(np.hypot(size[0], size[1]))

    texture = np.asarray(world.texture)
    if max(texture.shape[:2]) > options.texture_max_px:
        scale = options.texture_max_px / max(texture.shape[:2])
        texture = cv2.resize(texture, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    # MuJoCo maps image row 0 to the +y edge of a height field; our texture row 0 is at min y.
    texture_png = _png_bytes(np.ascontiguousarray(texture[::-1]))
    return _Terrain(size, pos, data, vsize, vpos, vdata, extent, texture_png)


def _obstacles_xml(world: Any) -> str:
    """MJCF geoms of the world's obstacles: rigid ones collide, vegetation only renders."""
    obstacle_xml = []
    for i, ob in enumerate(world.obstacles):
        quat = ob.quat
        if ob.rigid:
            collide = f'group="{GROUP_OBSTACLE}" friction="0.8 0.01 0.001"'
        else:
            collide = f'group="{GROUP_VEGETATION}" contype="0" conaffinity="0"'
        obstacle_xml.append(
            f'    <geom name="obstacle_{i}" type="{ob.kind}" pos="{_fmt(ob.pos)}" size="{_fmt(ob.size)}" '
            f'quat="{_fmt(quat)}" rgba="{_fmt(ob.rgba)}" {collide}/>'
        )
    return chr(10).join(obstacle_xml)


def _visual_xml(
    options: ModelOptions, extent: float, cam_cfg: Mapping[str, Any], lighting: Lighting
) -> str:
    """The ``<visual>`` block: offscreen size, shadows, clip planes, headlight and fog."""
    width, height = int(cam_cfg["width"]), int(cam_cfg["height"])
    near = float(cam_cfg.get("near_m", 0.05))
    far = float(cam_cfg.get("far_m", 40.0))
    uniform = lighting.mode == "uniform"
    head_amb = lighting.ambient if uniform else lighting.ambient
    head_dif = 0.25 if uniform else 0.05
    return f"""  <visual>
    <global offwidth="{max(width, 640)}" offheight="{max(height, 480)}"/>
    <quality shadowsize="{options.shadow_size}" offsamples="0"/>
    <map znear="{near / extent:.6g}" zfar="{far / extent:.6g}" shadowclip="0.6" haze="0.3" fogstart="0.8" fogend="2.0"/>
    <headlight ambient="{head_amb} {head_amb} {head_amb}" diffuse="{head_dif} {head_dif} {head_dif}" specular="0 0 0"/>
    <rgba fog="0.75 0.8 0.85 1" haze="0.8 0.85 0.9 1"/>
  </visual>"""


def _chassis_xml(
    robot: Mapping[str, Any],
    m_body: float,
    T_base_cam: np.ndarray,
    T_base_imu: np.ndarray,
    lighting: Lighting,
    wheel_xml: str,
) -> str:
    """The chassis body: its box, the bumper (geom and touch site), the IMU site, the
    camera, the sun (tracking the chassis) and the wheels."""
    blen, bwid, bhei = (float(v) for v in robot["body_size_m"])
    clearance = float(robot["ground_clearance_m"])
    bumper = robot["bumper"]
    cam_cfg = robot["sensors"]["camera"]
    # Camera in MuJoCo's convention: looks along -z, y up. x_gl = x_cv, y_gl = -y_cv.
    R_cv = T_base_cam[:3, :3]
    cam_xyaxes = np.concatenate([R_cv[:, 0], -R_cv[:, 1]])
    imu_quat = matrix_to_quat(T_base_imu[:3, :3])
    sun = lighting.sun_dir
    uniform = lighting.mode == "uniform"
    sun_dif = _fmt(np.asarray(lighting.sun_rgb) * (0.35 if uniform else 0.9))
    sun_pos = _fmt(-sun * 15.0)
    bx, by, bz = (float(v) for v in bumper["size_m"])
    bumper_x = blen / 2 + bx / 2
    return f"""    <body name="chassis" pos="0 0 0">
      <freejoint name="base"/>
      <geom name="chassis" type="box" size="{blen / 2:.6g} {bwid / 2:.6g} {bhei / 2:.6g}" pos="0 0 {clearance + bhei / 2:.6g}"
            mass="{m_body:.6g}" rgba="0.75 0.1 0.1 1" friction="0.5 0.01 0.001"/>
      <geom name="bumper" type="box" size="{bx / 2:.6g} {by / 2:.6g} {bz / 2:.6g}" pos="{bumper_x:.6g} 0 {bumper["height_m"]}"
            mass="0.05" rgba="0.15 0.15 0.15 1" friction="0.5 0.01 0.001"/>
      <site name="bumper" type="box" size="{bx / 2 + 0.01:.6g} {by / 2 + 0.01:.6g} {bz / 2 + 0.01:.6g}"
            pos="{bumper_x:.6g} 0 {bumper["height_m"]}" rgba="0 0 0 0"/>
      <site name="imu" pos="{_fmt(T_base_imu[:3, 3])}" quat="{_fmt(imu_quat)}" size="0.01"/>
      <camera name="front" pos="{_fmt(T_base_cam[:3, 3])}" xyaxes="{_fmt(cam_xyaxes)}" fovy="{cam_cfg["fovy_deg"]}"/>
      <light name="sun" mode="track" directional="true" castshadow="{"false" if uniform else "true"}"
             pos="{sun_pos}" dir="{_fmt(sun)}" diffuse="{sun_dif}" specular="0 0 0" ambient="0 0 0"/>
{wheel_xml}
    </body>"""


def _indices(model: mujoco.MjModel, ackermann: bool) -> dict[str, Any]:
    """The :class:`BuiltModel` fields of geom, joint, actuator, body, sensor and light ids."""

    def gid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)

    def jid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)

    def sensor(name: str) -> tuple[int, int]:
        s = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)
        return int(model.sensor_adr[s]), int(model.sensor_dim[s])

    wheel_joints = np.array([jid(f"wheel_{n}") for n in WHEELS])
    base_joint = jid("base")
    return dict(
        terrain_geom=gid("terrain_collision"),
        wheel_geoms=np.array([gid(f"wheel_{n}") for n in WHEELS]),
        wheel_joints=wheel_joints,
        wheel_dofs=model.jnt_dofadr[wheel_joints].copy(),
        actuators=np.array(
            [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"motor_{n}") for n in WHEELS]
        ),
        chassis_body=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "chassis"),
        free_qpos=int(model.jnt_qposadr[base_joint]),
        free_dof=int(model.jnt_dofadr[base_joint]),
        sensor_adr={n: sensor(n) for n in ("accel", "gyro", "bumper")},
        sun_light=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_LIGHT, "sun"),
        steer_actuators=np.array(
            [
                mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"steer_{n}")
                for n in ("fl", "fr")
            ]
            if ackermann
            else [],
            int,
        ),
    )


def build_model(
    world: Any, robot: Mapping[str, Any], lighting: Lighting, options: ModelOptions | None = None
) -> BuiltModel:
    """Compile the MuJoCo model of ``robot`` on ``world``.

    Args:
        world: a ``trav_nets.sim.terrain.World``.
        robot: robot description (``conf/robot/*.yaml``).
        lighting: the recording's lighting.
        options: physics and rendering options.
    """
    options = options or ModelOptions()
    m_wheel = float(robot["wheel_mass_kg"])
    m_body = float(robot["mass_kg"]) - 4 * m_wheel
    if m_body <= 0:
        raise ValueError(f"robot '{robot.get('name')}': mass_kg must exceed 4 * wheel_mass_kg")
    tyre = robot.get("tyre", {})
    sensors = robot["sensors"]
    T_base_cam = camera_transform(sensors["camera"]["T_base_cam"])
    T_base_imu = imu_transform(sensors["imu"]["T_base_imu"])
    ter = _terrain(world, options)
    wheel_xml, actuator_xml, exclude_xml, ackermann = _wheels_xml(robot, tyre)
    chassis_xml = _chassis_xml(robot, m_body, T_base_cam, T_base_imu, lighting, wheel_xml)
    cone = str(robot.get("friction_cone", "pyramidal"))
    impratio = float(robot.get("impratio", 1.0))
    xml = f"""
<mujoco model="{robot.get("name", "rover")}_on_{world.name}">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="{options.timestep_s}" integrator="implicitfast" gravity="0 0 -9.81" cone="{cone}" impratio="{impratio}"
          noslip_iterations="{options.noslip_iterations}"/>
  <statistic extent="{ter.extent:.6g}" center="0 0 0"/>
{_visual_xml(options, ter.extent, sensors["camera"], lighting)}
  <asset>
    <hfield name="terrain_collision" nrow="{{collision_rows}}" ncol="{{collision_cols}}" size="{_fmt(ter.size)}"/>
    <hfield name="terrain_visual" nrow="{ter.vdata.shape[0]}" ncol="{ter.vdata.shape[1]}" size="{_fmt(ter.vsize)}"/>
    <texture name="terrain" type="2d" file="terrain.png"/>
    <material name="terrain" texture="terrain" texrepeat="1 1" texuniform="false" specular="0" shininess="0" reflectance="0"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.68 0.85" rgb2="0.9 0.92 0.95" width="256" height="256"/>
  </asset>
  <worldbody>
    <geom name="terrain_collision" type="hfield" hfield="terrain_collision" pos="{_fmt(ter.pos)}" group="{GROUP_COLLISION_TERRAIN}"
          friction="0 0 0" rgba="0.5 0.5 0.5 1"/>
    <geom name="terrain_visual" type="hfield" hfield="terrain_visual" pos="{_fmt(ter.vpos)}" material="terrain"
          contype="0" conaffinity="0" group="{GROUP_VISUAL}"/>
{_obstacles_xml(world)}
{chassis_xml}
  </worldbody>
{exclude_xml}  <actuator>
{actuator_xml}
  </actuator>
  <sensor>
    <accelerometer name="accel" site="imu"/>
    <gyro name="gyro" site="imu"/>
    <touch name="bumper" site="bumper"/>
  </sensor>
</mujoco>
"""
    label = f"robot '{robot.get('name')}' on world '{world.name}'"
    model = _compile(xml, ter.texture_png, ter.data, ter.vdata, label)
    return BuiltModel(
        model=model,
        robot=dict(robot),
        lighting=lighting,
        T_base_cam=T_base_cam,
        T_base_imu=T_base_imu,
        **_indices(model, ackermann),
        xml=xml,
        texture_png=ter.texture_png,
        visual_data=ter.vdata,
    )
