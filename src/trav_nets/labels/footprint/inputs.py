"""What the footprint takes: the robot's wheel geometry, the validated pose stream, the
camera pose at a frame, and the checks of the labellers' arguments.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields

import numpy as np

from trav_nets.geometry import interpolate_poses, quat_to_matrix

GROUND_MODELS = ("pose", "flat")
#: wheels of a four-wheeled robot: front-left, front-right, rear-left, rear-right
WHEEL_NAMES = ("fl", "fr", "rl", "rr")
#: the front wheels: the tracks the patches follow by default
FRONT_WHEELS = ("fl", "fr")


@dataclass(frozen=True)
class RobotGeometry:
    """What the footprint needs of a robot (conf/robot/*.yaml, recording.json ``robot``).

    Attributes:
        track_m: lateral distance between left and right wheel centres, m.
        wheelbase_m: longitudinal distance between front and rear axles, m.
        wheel_width_m: tyre width, m.
    """

    track_m: float
    wheelbase_m: float
    wheel_width_m: float

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not _is_number(value) or not np.isfinite(value) or value <= 0:
                raise ValueError(
                    f"RobotGeometry: {f.name} must be a positive number of metres, got {value!r}"
                )

    @classmethod
    def from_robot(cls, robot: Mapping) -> RobotGeometry:
        """From a robot description (dict with ``track_m``, ``wheelbase_m``, ``wheel_width_m``).

        Raises:
            ValueError naming the missing or bad field.
        """
        if not isinstance(robot, Mapping):
            raise ValueError(f"robot: expected a mapping, got {type(robot).__name__}")
        values = {}
        for f in fields(cls):
            if f.name not in robot:
                raise ValueError(
                    f"robot {robot.get('name', '?')!r}: field {f.name!r} missing "
                    f"(needed for the wheel footprint); fields: {sorted(robot)}"
                )
            values[f.name] = robot[f.name]
        return cls(**values)

    def wheel_offsets_m(self, wheels: Sequence[str] = WHEEL_NAMES) -> np.ndarray:
        """(W, 3) base-frame contact points of ``wheels`` (names from :data:`WHEEL_NAMES`)."""
        table = {
            "fl": (0.5, 0.5),
            "fr": (0.5, -0.5),
            "rl": (-0.5, 0.5),
            "rr": (-0.5, -0.5),
        }
        wheels = _check_wheels(wheels, "wheels")
        xy = np.array([table[w] for w in wheels]) * [self.wheelbase_m, self.track_m]
        return np.concatenate([xy, np.zeros((len(wheels), 1))], axis=1)


@dataclass(frozen=True)
class PoseTrack:
    """A validated pose stream ``T_world_base(t)`` (``pose`` or ``odometry``, not truth).

    Attributes:
        t: (M,) float64 strictly increasing timestamps, s (M >= 2).
        positions: (M, 3) float64 base origin in the world, m.
        quats: (M, 4) float64 unit quaternions (w, x, y, z) (normalised here).

    Raises:
        ValueError naming the argument (``t``, ``positions``, ``quats``) and what was expected.
    """

    t: np.ndarray
    positions: np.ndarray
    quats: np.ndarray

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=np.float64)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f"PoseTrack: t must be (M,) with M >= 2, got shape {t.shape}")
        m = t.size
        p = np.asarray(self.positions, dtype=np.float64)
        q = np.asarray(self.quats, dtype=np.float64)
        if p.shape != (m, 3):
            raise ValueError(f"PoseTrack: positions must be (M, 3) = ({m}, 3), got {p.shape}")
        if q.shape != (m, 4):
            raise ValueError(f"PoseTrack: quats must be (M, 4) = ({m}, 4), got {q.shape}")
        for name, a in (("t", t), ("positions", p), ("quats", q)):
            bad = ~np.isfinite(a) if a.ndim == 1 else ~np.all(np.isfinite(a), axis=1)
            if bad.any():
                raise ValueError(
                    f"PoseTrack: {name} has {int(bad.sum())} non-finite sample(s), "
                    f"first at index {int(np.argmax(bad))}"
                )
        steps = np.diff(t) <= 0
        if steps.any():
            raise ValueError(
                f"PoseTrack: t not strictly increasing at {int(steps.sum())} sample(s), "
                f"first at index {int(np.argmax(steps)) + 1}"
            )
        norm = np.linalg.norm(q, axis=1)
        if np.any(norm < 1e-9):
            raise ValueError(
                f"PoseTrack: quats has a zero quaternion at index {int(np.argmax(norm < 1e-9))}"
            )
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "positions", p)
        object.__setattr__(self, "quats", q / norm[:, None])

    def __len__(self) -> int:
        return int(self.t.size)

    def at(self, t_query: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Interpolated poses: positions (N, 3), m, and rotations (N, 3, 3) at (N,) times, s."""
        p, q = interpolate_poses(self.t, self.positions, self.quats, np.atleast_1d(t_query))
        return p, quat_to_matrix(q)

    def check_time(self, t_frame: float, name: str = "t_frame") -> float:
        """``t_frame`` as a float, or a ValueError when it is outside the stream."""
        if not _is_number(t_frame) or not np.isfinite(t_frame):
            raise ValueError(f"{name} must be a finite number of seconds, got {t_frame!r}")
        if not self.t[0] <= t_frame <= self.t[-1]:
            raise ValueError(
                f"{name} {float(t_frame):.6f} s outside the pose stream "
                f"[{self.t[0]:.6f}, {self.t[-1]:.6f}] s"
            )
        return float(t_frame)


def camera_pose(poses: PoseTrack, t_frame: float, T_base_cam: np.ndarray) -> np.ndarray:
    """(4, 4) ``T_world_cam = T_world_base(t_frame) @ T_base_cam`` from the pose stream."""
    t_frame = poses.check_time(t_frame)
    T_base_cam = check_transform(T_base_cam, "T_base_cam")
    p, R = poses.at(t_frame)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R[0], p[0]
    return T @ T_base_cam


def check_transform(T: np.ndarray, name: str) -> np.ndarray:
    """``T`` as a (4, 4) float64 rigid transform, or a ValueError naming ``name``."""
    a = np.asarray(T, dtype=np.float64)
    if a.shape != (4, 4) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a finite (4, 4) transform, got shape {a.shape}")
    R = a[:3, :3]
    if not np.allclose(a[3], [0, 0, 0, 1]) or not np.allclose(R @ R.T, np.eye(3), atol=1e-6):
        raise ValueError(
            f"{name} must be a rigid transform (orthonormal rotation, last row 0 0 0 1)"
        )
    return a


# --------------------------------------------------------------------------- checks


def _is_number(x: object) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)


def _positive(x: float, name: str) -> float:
    if not _is_number(x) or not np.isfinite(x) or x <= 0:
        raise ValueError(f"{name} must be a positive number, got {x!r}")
    return float(x)


def _non_negative(x: float, name: str) -> float:
    if not _is_number(x) or not np.isfinite(x) or x < 0:
        raise ValueError(f"{name} must be a number >= 0, got {x!r}")
    return float(x)


def _check_ground(ground: str) -> str:
    if ground not in GROUND_MODELS:
        raise ValueError(f"ground must be one of {list(GROUND_MODELS)}, got {ground!r}")
    return ground


def _check_wheels(wheels: Sequence[str], name: str) -> tuple[str, ...]:
    if isinstance(wheels, str):
        wheels = (wheels,)
    wheels = tuple(wheels)
    bad = [w for w in wheels if w not in WHEEL_NAMES]
    if not wheels or bad or len(set(wheels)) != len(wheels):
        raise ValueError(
            f"{name} must be distinct names from {list(WHEEL_NAMES)}, got {list(wheels)}"
        )
    return wheels


def _check_size_px(size_px: tuple[int, int]) -> tuple[int, int]:
    try:
        h, w = size_px
    except (TypeError, ValueError):
        raise ValueError(f"size_px must be (h, w) positive integers, got {size_px!r}") from None
    for v in (h, w):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"size_px must be (h, w) positive integers, got {size_px!r}")
    return int(h), int(w)
