"""Where the wheels will cross: future wheel contacts, their pixels, and top-down patches.

The self-supervised association of seeds 000 and 001: the image region seen at a frame's
time ``t_frame`` is paired with what the robot felt when its wheels later crossed that
ground. Pure functions on arrays (docs/architecture.md: labels do no I/O); the pose stream
is the robot's own (``pose`` or ``odometry``), never the simulator's truth.

- **Future wheel contacts** (:func:`future_wheel_contacts`). A wheel's contact is the point
  ``(+-wheelbase_m / 2, +-track_m / 2, 0)`` of the base frame (origin on the ground between
  the wheels, docs/frames.md) at the pose interpolated from the stream. Along each wheel's
  own path (its contact at the stream's poses, from ``t_frame`` on, piecewise linear) the
  contacts are sampled every ``step_m`` of that wheel's travelled distance up to
  ``lookahead_m``, each with the time it is crossed. Ground models (:data:`GROUND_MODELS`):
  ``pose`` puts a contact on the z = 0 plane of the base at the crossing time (heights follow
  the recorded pose); ``flat`` (seed 000's flat ground) projects it orthogonally onto the
  z = 0 plane of the base at ``t_frame``.
- **Projection** (:func:`project_points`) through ``K``, plumb_bob ``D`` and
  ``T_world_cam = T_world_base(t_frame) @ T_base_cam`` (:func:`camera_pose`). Points behind
  the camera, outside the image or occluded in the depth image are dropped and counted
  (:data:`PROJECTION_REASONS`).
- **Patches.** Rectangles on the ground model along a wheel's future path:
  :func:`ground_cell_patches` (seed 000's square grid cells, consecutive along the path of
  the wheels it is centred on, the left front wheel in the paper) and
  :func:`wheel_track_patches` (seed 001's wheel-track ROIs, eq. 6: the wheel's width between
  the bounds ``track_m / 2 -+ wheel_width_m / 2`` over a length ahead). A patch lies in the
  ground plane at its centre's crossing time (``pose``: the base's z = 0 plane then;
  ``flat``: the plane at ``t_frame``), its x axis along the robot's heading then. Its
  crossing interval ``[t_enter, t_exit]`` is exact for the piecewise-linear wheel paths:
  from the first moment any wheel's tyre (``wheel_width_m`` wide) overlaps it to the last
  (for a patch on the left track: the front-left wheel entering to the rear-left leaving).
- **Rectification** (:func:`rectify_patches`): a top-down image of fixed size per patch
  (row 0 farthest ahead, column 0 on the left), sampled with ``cv2.remap`` (bilinear) at a
  grid of ground points projected through the distortion, with a validity mask.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, replace

import cv2
import numpy as np

from trav_nets.geometry import PinholeCamera, interpolate_poses, quat_to_matrix

GROUND_MODELS = ("pose", "flat")
#: wheels of a four-wheeled robot: front-left, front-right, rear-left, rear-right
WHEEL_NAMES = ("fl", "fr", "rl", "rr")
#: the front wheels: the tracks the patches follow by default
FRONT_WHEELS = ("fl", "fr")
#: status of a projected point; ``PointProjection.status`` indexes this (-1: no point)
PROJECTION_REASONS = ("kept", "behind", "outside", "occluded")
KEPT, BEHIND, OUTSIDE, OCCLUDED = 0, 1, 2, 3
NO_POINT = -1
PATCH_KINDS = ("cell", "wheel_track")
#: distorted cameras: a point whose undistorted normalised radius exceeds the image's
#: largest by this factor is outside (a polynomial lens model folds far points back in)
VIEW_RADIUS_MARGIN = 1.2
#: cv2.remap handles maps with fewer rows than this
_REMAP_MAX_ROWS = 32000


# ------------------------------------------------------------------------ inputs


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


# ------------------------------------------------------------------ wheel contacts


@dataclass(frozen=True)
class WheelContacts:
    """Future wheel contacts of one frame: W wheels x K samples along each wheel's path.

    Attributes:
        t_frame: the frame's time, s.
        ground: the ground model (:data:`GROUND_MODELS`).
        wheel_names: W wheel names (:data:`WHEEL_NAMES`).
        distance_m: (K,) float64 distance along each wheel's path from its contact at
            ``t_frame``: 0, step_m, 2 step_m, ... <= lookahead_m.
        points_world: (W, K, 3) float64 contact points on the ground model, m (NaN where
            not ``valid``).
        times: (W, K) float64 time each point is crossed, s (NaN where not ``valid``).
        heading_rad: (W, K) float64 heading (world yaw of the ground frame's x axis) then.
        R_world_ground: (W, K, 3, 3) float64 ground frame at each point: columns forward,
            left, normal, in the world (``pose``: the base's rotation at the crossing time).
        valid: (W, K) bool, False where the pose stream ends before the wheel gets there.
    """

    t_frame: float
    ground: str
    wheel_names: tuple[str, ...]
    distance_m: np.ndarray
    points_world: np.ndarray
    times: np.ndarray
    heading_rad: np.ndarray
    R_world_ground: np.ndarray
    valid: np.ndarray


@dataclass(frozen=True)
class _Paths:
    """Wheel contacts at the stream's poses from ``t_frame`` on (N samples, W wheels)."""

    times: np.ndarray  # (N,)
    positions: np.ndarray  # (N, 3) base origin
    R: np.ndarray  # (N, 3, 3) base rotation
    points: np.ndarray  # (N, W, 3) wheel contacts (base z = 0)
    distance_m: np.ndarray  # (N, W) cumulative distance along each wheel's path
    reaches_end: bool  # the samples end with the stream


def _wheel_paths(poses: PoseTrack, t_frame: float, offsets: np.ndarray, need_m: float) -> _Paths:
    """Pose samples from ``t_frame`` until every wheel has travelled ``need_m`` (or the end)."""
    i0 = int(np.searchsorted(poses.t, t_frame, side="right"))
    p0, R0 = poses.at(t_frame)
    n = 64
    while True:
        i1 = min(i0 + n, len(poses))
        times = np.concatenate([[t_frame], poses.t[i0:i1]])
        pos = np.concatenate([p0, poses.positions[i0:i1]])
        R = np.concatenate([R0, quat_to_matrix(poses.quats[i0:i1])])
        points = pos[:, None, :] + np.einsum("nij,wj->nwi", R, offsets)
        steps = np.linalg.norm(np.diff(points, axis=0), axis=-1)
        dist = np.concatenate([np.zeros((1, offsets.shape[0])), np.cumsum(steps, axis=0)])
        if i1 == len(poses) or dist[-1].min() >= need_m:
            return _Paths(times, pos, R, points, dist, i1 == len(poses))
        n *= 4


def _time_at_distance(times: np.ndarray, dist: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Times (S,) at which a path with cumulative distance ``dist`` (N,) reaches ``s`` (S,).

    The first time the distance is reached (a stop keeps the distance); NaN beyond the path.
    """
    s = np.asarray(s, dtype=np.float64)
    j = np.searchsorted(dist, s, side="left")
    out = np.full(s.shape, np.nan)
    out[j == 0] = times[0]
    inner = (j > 0) & (j < dist.size)
    jj = j[inner]
    d0, d1 = dist[jj - 1], dist[jj]
    u = (s[inner] - d0) / (d1 - d0)
    out[inner] = times[jj - 1] + u * (times[jj] - times[jj - 1])
    return out


def _ground_points(
    ground: str,
    frame_pos: np.ndarray,
    frame_R: np.ndarray,
    pos: np.ndarray,
    R: np.ndarray,
    offsets: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Contacts (..., 3) and ground frames (..., 3, 3) of poses ``pos`` (..., 3), ``R`` (..., 3, 3).

    ``offsets`` (..., 3) are base-frame contact points; ``frame_pos`` (3,), ``frame_R``
    (3, 3): the base at ``t_frame`` (the plane of the ``flat`` model).
    """
    pts = pos + np.einsum("...ij,...j->...i", R, offsets)
    if ground == "pose":
        return pts, R
    n = frame_R[:, 2]
    local = (pts - frame_pos) @ frame_R
    local[..., 2] = 0.0
    pts = frame_pos + local @ frame_R.T
    fwd = R[..., :, 0] - (R[..., :, 0] @ n)[..., None] * n
    fwd /= np.maximum(np.linalg.norm(fwd, axis=-1, keepdims=True), 1e-12)
    left = np.cross(np.broadcast_to(n, fwd.shape), fwd)
    return pts, np.stack([fwd, left, np.broadcast_to(n, fwd.shape)], axis=-1)


def future_wheel_contacts(
    poses: PoseTrack,
    t_frame: float,
    robot: RobotGeometry,
    *,
    lookahead_m: float = 5.0,
    step_m: float = 0.05,
    ground: str = "pose",
    wheels: Sequence[str] = WHEEL_NAMES,
) -> WheelContacts:
    """Where each wheel will touch the ground over the next ``lookahead_m`` of its travel.

    Args:
        poses: the recorded pose stream (``pose`` or ``odometry``).
        t_frame: the frame's time, s, inside the stream.
        robot: track, wheelbase and wheel width.
        lookahead_m: distance along each wheel's path to sample, m.
        step_m: spacing of the samples along each wheel's path, m.
        ground: ``"pose"`` or ``"flat"`` (:data:`GROUND_MODELS`).
        wheels: wheel names from :data:`WHEEL_NAMES`.

    Returns:
        :class:`WheelContacts` with K = floor(lookahead_m / step_m) + 1 samples per wheel.
    """
    t_frame = poses.check_time(t_frame)
    ground = _check_ground(ground)
    lookahead_m = _positive(lookahead_m, "lookahead_m")
    step_m = _positive(step_m, "step_m")
    wheels = _check_wheels(wheels, "wheels")
    offsets = robot.wheel_offsets_m(wheels)
    s = np.arange(int(np.floor(lookahead_m / step_m + 1e-9)) + 1) * step_m
    paths = _wheel_paths(poses, t_frame, offsets, lookahead_m)
    times = np.stack(
        [_time_at_distance(paths.times, paths.distance_m[:, w], s) for w in range(len(wheels))]
    )
    valid = np.isfinite(times)
    pos, R = poses.at(np.where(valid, times, t_frame).ravel())
    k = s.size
    pts, Rg = _ground_points(
        ground,
        paths.positions[0],
        paths.R[0],
        pos.reshape(len(wheels), k, 3),
        R.reshape(len(wheels), k, 3, 3),
        np.repeat(offsets[:, None, :], k, axis=1),
    )
    pts = np.where(valid[..., None], pts, np.nan)
    Rg = np.where(valid[..., None, None], Rg, np.nan)
    heading = np.arctan2(Rg[..., 1, 0], Rg[..., 0, 0])
    return WheelContacts(
        t_frame=t_frame,
        ground=ground,
        wheel_names=wheels,
        distance_m=s,
        points_world=pts,
        times=np.where(valid, times, np.nan),
        heading_rad=heading,
        R_world_ground=Rg,
        valid=valid,
    )


# ----------------------------------------------------------------------- projection


@dataclass(frozen=True)
class PointProjection:
    """World points projected into one frame.

    Attributes:
        uv: (..., 2) float64 pixels (u = column, v = row), NaN where behind or no point.
        z_cam_m: (...,) float64 depth along the optical axis, m (NaN where no point).
        status: (...,) int8 index into :data:`PROJECTION_REASONS`; -1 where the input
            point is NaN (e.g. a contact past the end of the pose stream; not counted).
        counts: {reason: points} for every reason of :data:`PROJECTION_REASONS`.
    """

    uv: np.ndarray
    z_cam_m: np.ndarray
    status: np.ndarray
    counts: dict[str, int]

    @property
    def kept(self) -> np.ndarray:
        """(...,) bool, True for the points kept."""
        return self.status == KEPT


def _view_radius2(camera: PinholeCamera) -> float:
    """Largest squared normalised radius a point may have to be in view (distorted cameras)."""
    w, h = camera.width, camera.height
    u = np.concatenate(
        [
            np.linspace(-0.5, w - 0.5, 9),
            np.linspace(-0.5, w - 0.5, 9),
            np.full(9, -0.5),
            np.full(9, w - 0.5),
        ]
    )
    v = np.concatenate(
        [
            np.full(9, -0.5),
            np.full(9, h - 0.5),
            np.linspace(-0.5, h - 0.5, 9),
            np.linspace(-0.5, h - 0.5, 9),
        ]
    )
    xy = camera.normalized(np.stack([u, v], axis=-1))
    return float(np.max(np.sum(xy**2, axis=-1))) * VIEW_RADIUS_MARGIN**2


def _project(
    camera: PinholeCamera, T_world_cam: np.ndarray, points: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """uv (N, 2), z (N,), in_front (N,), in_image (N,) of world points (N, 3)."""
    T_cam_world = np.linalg.inv(T_world_cam)
    pc = points @ T_cam_world[:3, :3].T + T_cam_world[:3, 3]
    uv, in_front = camera.project(pc)
    inside = in_front & camera.in_image(uv)
    if camera.distorted:
        z = np.where(in_front, pc[:, 2], 1.0)
        r2 = np.sum((pc[:, :2] / z[:, None]) ** 2, axis=-1)
        inside &= r2 <= _view_radius2(camera)
    return uv, pc[:, 2], in_front, inside


def project_points(
    points_world: np.ndarray,
    camera: PinholeCamera,
    T_world_cam: np.ndarray,
    depth: np.ndarray | None = None,
    *,
    occlusion_tol_m: float = 0.1,
    occlusion_tol_frac: float = 0.05,
) -> PointProjection:
    """Project world points into a frame, dropping those the camera cannot see.

    A point is, in this order: ``behind`` (camera z <= 0), ``outside`` (pixel off the
    image), ``occluded`` (``depth`` given, finite and > 0 at the point's nearest pixel, and
    the point's camera z more than ``max(occlusion_tol_m, occlusion_tol_frac * depth)``
    beyond it; NaN depth = no return = not checked), else ``kept``.

    Args:
        points_world: (..., 3) world points, m; NaN rows are "no point" (status -1).
        camera: intrinsics and distortion (:meth:`PinholeCamera.from_calibration`).
        T_world_cam: (4, 4) camera pose (:func:`camera_pose`).
        depth: (H, W) float depth along the optical axis, m, NaN = no return; or None.
        occlusion_tol_m: absolute occlusion tolerance, m.
        occlusion_tol_frac: occlusion tolerance as a fraction of the depth-image value.

    Returns:
        :class:`PointProjection` of the shape of ``points_world`` without its last axis.
    """
    pts = np.asarray(points_world, dtype=np.float64)
    if pts.ndim < 1 or pts.shape[-1] != 3:
        raise ValueError(f"points_world must be (..., 3), got shape {pts.shape}")
    T_world_cam = check_transform(T_world_cam, "T_world_cam")
    _non_negative(occlusion_tol_m, "occlusion_tol_m")
    _non_negative(occlusion_tol_frac, "occlusion_tol_frac")
    shape = pts.shape[:-1]
    flat = pts.reshape(-1, 3)
    present = np.all(np.isfinite(flat), axis=1)
    uv, z, in_front, inside = _project(camera, T_world_cam, np.where(present[:, None], flat, 0))
    status = np.full(flat.shape[0], NO_POINT, dtype=np.int8)
    status[present & ~in_front] = BEHIND
    status[present & in_front & ~inside] = OUTSIDE
    status[present & inside] = KEPT
    if depth is not None:
        d = np.asarray(depth, dtype=np.float64)
        if d.shape != (camera.height, camera.width):
            raise ValueError(
                f"depth must be (H, W) = ({camera.height}, {camera.width}) like the camera, "
                f"got {d.shape}"
            )
        idx = np.flatnonzero(status == KEPT)
        col = np.clip(np.rint(uv[idx, 0]).astype(np.int64), 0, camera.width - 1)
        row = np.clip(np.rint(uv[idx, 1]).astype(np.int64), 0, camera.height - 1)
        di = d[row, col]
        with np.errstate(invalid="ignore"):
            tol = np.maximum(occlusion_tol_m, occlusion_tol_frac * di)
            hidden = np.isfinite(di) & (di > 0) & (z[idx] > di + tol)
        status[idx[hidden]] = OCCLUDED
    uv = np.where((present & in_front)[:, None], uv, np.nan)
    counts = {r: int(np.sum(status == i)) for i, r in enumerate(PROJECTION_REASONS)}
    return PointProjection(
        uv=uv.reshape(shape + (2,)),
        z_cam_m=np.where(present, z, np.nan).reshape(shape),
        status=status.reshape(shape),
        counts=counts,
    )


# -------------------------------------------------------------------------- patches


@dataclass(frozen=True)
class GroundPatches:
    """Ground rectangles and their association: struct of arrays, P patches.

    Attributes:
        kind: ``"cell"`` (seed 000's grid cells) or ``"wheel_track"`` (seed 001's ROIs).
        ground: the ground model (:data:`GROUND_MODELS`).
        wheel_names: names that ``wheel`` indexes (:data:`WHEEL_NAMES`).
        frame_index: (P,) int64 frame of each patch (-1 when not given).
        t_frame: (P,) float64 the frame's time, s.
        wheel: (P,) int64 the wheel whose path the patch is centred on, into ``wheel_names``.
        center_world: (P, 3) float64 ground centre, world, m.
        R_world_patch: (P, 3, 3) float64 patch axes in the world: columns forward (the
            heading), left, ground normal.
        size_m: (P, 2) float64 (length along forward, width along left), m.
        heading_rad: (P,) float64 world yaw of the forward axis at the crossing time.
        distance_along_m: (P,) float64 distance of the centre along its wheel's path from
            that wheel's contact at ``t_frame``, m.
        t_center: (P,) float64 time the centre is crossed by its wheel, s.
        t_enter: (P,) float64 first time any wheel's tyre overlaps the patch, s.
        t_exit: (P,) float64 last time any wheel's tyre overlaps the patch, s (NaN when the
            pose stream ends with a wheel still on it).
        camera_distance_m: (P,) float64 distance from the camera centre at ``t_frame`` to
            the patch centre, m.
    """

    kind: str
    ground: str
    wheel_names: tuple[str, ...]
    frame_index: np.ndarray
    t_frame: np.ndarray
    wheel: np.ndarray
    center_world: np.ndarray
    R_world_patch: np.ndarray
    size_m: np.ndarray
    heading_rad: np.ndarray
    distance_along_m: np.ndarray
    t_center: np.ndarray
    t_enter: np.ndarray
    t_exit: np.ndarray
    camera_distance_m: np.ndarray

    def __len__(self) -> int:
        return int(self.frame_index.shape[0])

    def corners_world(self) -> np.ndarray:
        """(P, 4, 3) corners: front-left, front-right, rear-right, rear-left, m."""
        signs = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]], dtype=np.float64)
        local = signs[None] * (0.5 * self.size_m)[:, None, :]
        return self.center_world[:, None, :] + np.einsum(
            "pij,pkj->pki", self.R_world_patch[:, :, :2], local
        )

    def with_margin(self, size_px: tuple[int, int], margin_px: int) -> GroundPatches:
        """The patches grown by ``margin_px`` pixels of their own scale (``size_px`` (h, w)
        pixels over ``size_m``) on every side: the (h + 2 m) x (w + 2 m) grid of the grown
        patches (:meth:`grid_world`) holds the h x w grid of these at its inner pixels."""
        h, w = _check_size_px(size_px)
        m = int(margin_px)
        if m < 0:
            raise ValueError(f"with_margin: margin_px must be >= 0, got {margin_px}")
        grow = np.array([(h + 2 * m) / h, (w + 2 * m) / w])
        return replace(self, size_m=self.size_m * grow[None, :])

    def grid_world(self, size_px: tuple[int, int] = (64, 64)) -> np.ndarray:
        """(P, h, w, 3) ground points at the centres of a top-down h x w pixel grid, m.

        Row 0 is the far (forward) edge, column 0 the left edge.
        """
        h, w = _check_size_px(size_px)
        a = ((h - 1) / 2 - np.arange(h)) / h  # forward, fraction of the length
        b = ((w - 1) / 2 - np.arange(w)) / w  # left, fraction of the width
        fx = a[None, :, None] * self.size_m[:, 0, None, None]  # (P, h, 1)
        fy = b[None, None, :] * self.size_m[:, 1, None, None]  # (P, 1, w)
        R = self.R_world_patch
        return (
            self.center_world[:, None, None, :]
            + fx[..., None] * R[:, None, None, :, 0]
            + fy[..., None] * R[:, None, None, :, 1]
        )


def concatenate_patches(parts: Sequence[GroundPatches]) -> GroundPatches:
    """One :class:`GroundPatches` from several of the same kind, ground and wheel names."""
    if not parts:
        raise ValueError("concatenate_patches: parts is empty")
    first = parts[0]
    for p in parts[1:]:
        if (p.kind, p.ground, p.wheel_names) != (first.kind, first.ground, first.wheel_names):
            raise ValueError(
                "concatenate_patches: parts differ in kind, ground or wheel_names: "
                f"{(first.kind, first.ground, first.wheel_names)} vs "
                f"{(p.kind, p.ground, p.wheel_names)}"
            )
    arrays = {
        f.name: np.concatenate([getattr(p, f.name) for p in parts])
        for f in fields(GroundPatches)
        if f.name not in ("kind", "ground", "wheel_names")
    }
    return GroundPatches(
        kind=first.kind, ground=first.ground, wheel_names=first.wheel_names, **arrays
    )


def _crossing_intervals(
    paths: _Paths,
    center: np.ndarray,
    R: np.ndarray,
    half_m: np.ndarray,
    window: tuple[np.ndarray, np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """First and last time (P,) any wheel path of ``paths`` is inside each patch box.

    Exact for the piecewise-linear paths (Liang-Barsky clipping of every segment against
    the box ``|x| <= half_m[:, 0], |y| <= half_m[:, 1]`` in each patch's plane). Only path
    segments overlapping each patch's time ``window`` (two (P,) arrays, s; NaN end = open)
    count: a later visit of the same ground is another crossing, not this one.
    """
    # A stop is one zero-length segment, not thousands (the box test is the same).
    moved = np.any(np.linalg.norm(np.diff(paths.points, axis=0), axis=-1) > 1e-6, axis=1)
    keep = np.ones(paths.times.size, dtype=bool)
    keep[1:-1] = moved[:-1] | moved[1:]
    points, times = paths.points[keep], paths.times[keep]
    n = times.size
    t_lo = np.where(np.isfinite(window[0]), window[0], -np.inf)
    t_hi = np.where(np.isfinite(window[1]), window[1], np.inf)
    # Each patch looks only at the samples of its window: a (P, n_max) gather.
    i_lo = np.clip(np.searchsorted(times, t_lo, side="right") - 1, 0, n - 1)
    i_hi = np.clip(np.searchsorted(times, t_hi, side="left"), 0, n - 1)
    n_max = max(int(np.max(i_hi - i_lo)) + 1, 2)
    idx = np.minimum(i_lo[:, None] + np.arange(n_max), n - 1)  # (P, n_max)
    p_count, w_count = center.shape[0], points.shape[1]
    rel = points[idx] - center[:, None, None, :]  # (P, n_max, W, 3)
    q = np.matmul(rel.reshape(p_count, -1, 3), R[:, :, :2]).reshape(p_count, n_max, w_count, 2)
    a, b = q[:, :-1], q[:, 1:]
    d = b - a
    lo = np.zeros(d.shape[:-1])
    hi = np.ones(d.shape[:-1])
    ok = np.ones(d.shape[:-1], dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        for axis in (0, 1):
            h = half_m[:, axis, None, None]
            for p, r in ((-d[..., axis], a[..., axis] + h), (d[..., axis], h - a[..., axis])):
                zero = p == 0
                ok &= ~(zero & (r < 0))
                ratio = r / p
                lo = np.where(~zero & (p < 0), np.maximum(lo, ratio), lo)
                hi = np.where(~zero & (p > 0), np.minimum(hi, ratio), hi)
    ok &= lo <= hi
    t0, t1 = times[idx[:, :-1], None], times[idx[:, 1:], None]  # (P, n_max - 1, 1)
    ok &= (t1 >= t_lo[:, None, None]) & (t0 <= t_hi[:, None, None])
    enter = np.where(ok, t0 + lo * (t1 - t0), np.inf).min(axis=(1, 2))
    exit_ = np.where(ok, t0 + hi * (t1 - t0), -np.inf).max(axis=(1, 2))
    t_enter = np.where(np.isfinite(enter), enter, np.nan)
    t_exit = np.where(np.isfinite(exit_), exit_, np.nan)
    if paths.reaches_end:
        last = np.matmul(points[-1][None] - center[:, None, :], R[:, :, :2])  # (P, W, 2)
        still_on = np.all(np.abs(last) <= half_m[:, None, :], axis=-1).any(axis=1)
        t_exit = np.where(still_on & ~np.isfinite(window[1]), np.nan, t_exit)
    return t_enter, t_exit


def patches_along_path(
    poses: PoseTrack,
    t_frame: float,
    robot: RobotGeometry,
    T_base_cam: np.ndarray,
    *,
    starts_m: np.ndarray,
    length_m: float,
    width_m: float,
    kind: str,
    wheels: Sequence[str] = FRONT_WHEELS,
    ground: str = "pose",
    frame_index: int = -1,
) -> GroundPatches:
    """Rectangles centred on wheels' future paths: the machinery of the two patch kinds.

    Args:
        poses: the recorded pose stream.
        t_frame: the frame's time, s.
        robot: wheel geometry (all four wheels give the crossing intervals).
        T_base_cam: (4, 4) camera optical frame -> base (for ``camera_distance_m``).
        starts_m: (S,) distances along each wheel's path from its contact at ``t_frame`` to
            the near edges of the patches, m (>= 0).
        length_m: patch length along the heading, m.
        width_m: patch width across it, m.
        kind: :data:`PATCH_KINDS` entry recorded in the result.
        wheels: the wheels whose paths carry patches (S patches each).
        ground: ``"pose"`` or ``"flat"``.
        frame_index: the frame's index, recorded in the result.

    Returns:
        :class:`GroundPatches`, wheel-major; patches whose centre lies past the end of the
        pose stream are left out.
    """
    t_frame = poses.check_time(t_frame)
    ground = _check_ground(ground)
    T_base_cam = check_transform(T_base_cam, "T_base_cam")
    length_m = _positive(length_m, "length_m")
    width_m = _positive(width_m, "width_m")
    if kind not in PATCH_KINDS:
        raise ValueError(f"kind must be one of {list(PATCH_KINDS)}, got {kind!r}")
    wheels = _check_wheels(wheels, "wheels")
    starts = np.atleast_1d(np.asarray(starts_m, dtype=np.float64))
    if starts.ndim != 1 or not np.all(np.isfinite(starts)) or np.any(starts < 0):
        raise ValueError(f"starts_m must be (S,) finite distances >= 0 m, got {starts_m!r}")
    all_offsets = robot.wheel_offsets_m(WHEEL_NAMES)
    sel = np.array([WHEEL_NAMES.index(w) for w in wheels])
    far = (float(starts.max()) if starts.size else 0.0) + length_m
    need = far + robot.wheelbase_m + robot.track_m + width_m
    paths = _wheel_paths(poses, t_frame, all_offsets, need)

    centers_s = starts + 0.5 * length_m
    t_c = np.stack(
        [_time_at_distance(paths.times, paths.distance_m[:, w], centers_s) for w in sel]
    )  # (Wsel, S)
    wheel_idx = np.repeat(sel, starts.size)
    s_along = np.tile(centers_s, len(sel))
    t_c = t_c.ravel()
    keep = np.isfinite(t_c)
    wheel_idx, s_along, t_c = wheel_idx[keep], s_along[keep], t_c[keep]
    p = t_c.size
    pos, R = poses.at(t_c) if p else (np.zeros((0, 3)), np.zeros((0, 3, 3)))
    center, Rp = _ground_points(
        ground, paths.positions[0], paths.R[0], pos, R, all_offsets[wheel_idx]
    )
    half = np.tile([0.5 * length_m, 0.5 * width_m + 0.5 * robot.wheel_width_m], (p, 1))
    # The crossing: while the patch's own wheel is within a wheelbase (and a margin) of the
    # patch, long enough for the rear wheel on its track to leave it.
    reach = 0.5 * length_m + robot.wheelbase_m + max(width_m, robot.wheel_width_m)
    window = (np.zeros(p), np.zeros(p))
    for w in sel:
        mine = wheel_idx == w
        for k, sign in ((0, -1.0), (1, 1.0)):
            window[k][mine] = _time_at_distance(
                paths.times, paths.distance_m[:, w], np.maximum(s_along[mine] + sign * reach, 0)
            )
    if p:
        t_enter, t_exit = _crossing_intervals(paths, center, Rp, half, window)
    else:
        t_enter = t_exit = np.zeros(0)
    T_world_cam = np.eye(4)
    T_world_cam[:3, :3], T_world_cam[:3, 3] = paths.R[0], paths.positions[0]
    cam_pos = (T_world_cam @ T_base_cam)[:3, 3]
    return GroundPatches(
        kind=kind,
        ground=ground,
        wheel_names=WHEEL_NAMES,
        frame_index=np.full(p, int(frame_index), dtype=np.int64),
        t_frame=np.full(p, t_frame),
        wheel=wheel_idx.astype(np.int64),
        center_world=center,
        R_world_patch=Rp,
        size_m=np.tile([length_m, width_m], (p, 1)),
        heading_rad=np.arctan2(Rp[:, 1, 0], Rp[:, 0, 0]),
        distance_along_m=s_along,
        t_center=t_c,
        t_enter=t_enter,
        t_exit=t_exit,
        camera_distance_m=np.linalg.norm(center - cam_pos, axis=-1),
    )


def ground_cell_patches(
    poses: PoseTrack,
    t_frame: float,
    robot: RobotGeometry,
    T_base_cam: np.ndarray,
    *,
    cell_m: float = 0.3,
    lookahead_m: float = 5.0,
    wheels: Sequence[str] = FRONT_WHEELS,
    ground: str = "pose",
    frame_index: int = -1,
) -> GroundPatches:
    """Seed 000's grid cells: squares of ``cell_m`` end to end along each wheel's path.

    The first cell's near edge is at the wheel's contact at ``t_frame``; cells follow until
    the far edge would pass ``lookahead_m``. See :func:`patches_along_path`.
    """
    cell_m = _positive(cell_m, "cell_m")
    lookahead_m = _positive(lookahead_m, "lookahead_m")
    n = int(np.floor(lookahead_m / cell_m + 1e-9))
    return patches_along_path(
        poses,
        t_frame,
        robot,
        T_base_cam,
        starts_m=np.arange(n) * cell_m,
        length_m=cell_m,
        width_m=cell_m,
        kind="cell",
        wheels=wheels,
        ground=ground,
        frame_index=frame_index,
    )


def wheel_track_patches(
    poses: PoseTrack,
    t_frame: float,
    robot: RobotGeometry,
    T_base_cam: np.ndarray,
    *,
    start_m: float = 0.5,
    length_m: float = 0.3,
    count: int = 1,
    wheels: Sequence[str] = FRONT_WHEELS,
    ground: str = "pose",
    frame_index: int = -1,
) -> GroundPatches:
    """Seed 001's wheel-track ROIs (eq. 5-6): the wheel's width over ``length_m`` ahead.

    Per wheel in ``wheels`` (default: the front wheels, i.e. the left and right tracks),
    ``count`` rectangles ``robot.wheel_width_m`` wide and ``length_m`` long, end to end from
    ``start_m`` along the wheel's path (the paper's blind spot ``Z_BZ``). See
    :func:`patches_along_path`.
    """
    start_m = _non_negative(start_m, "start_m")
    length_m = _positive(length_m, "length_m")
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        raise ValueError(f"count must be a positive integer, got {count!r}")
    return patches_along_path(
        poses,
        t_frame,
        robot,
        T_base_cam,
        starts_m=start_m + np.arange(count) * length_m,
        length_m=length_m,
        width_m=robot.wheel_width_m,
        kind="wheel_track",
        wheels=wheels,
        ground=ground,
        frame_index=frame_index,
    )


# --------------------------------------------------------------------- rectification


@dataclass(frozen=True)
class RectifiedPatches:
    """Top-down patches sampled from one frame.

    Attributes:
        images: (P, h, w, C) or (P, h, w) of the frame's dtype; row 0 is the patch's far
            edge, column 0 its left edge; ``border_value`` where the ground is out of view.
        valid: (P,) bool, True where all four corners are in front of the camera and in
            the image.
        in_image_fraction: (P,) float64 fraction of the h x w ground points in view.
    """

    images: np.ndarray
    valid: np.ndarray
    in_image_fraction: np.ndarray


def rectify_patches(
    image: np.ndarray,
    patches: GroundPatches,
    camera: PinholeCamera,
    T_world_cam: np.ndarray,
    *,
    size_px: tuple[int, int] = (64, 64),
    border_value: float | tuple[float, ...] = 0,
) -> RectifiedPatches:
    """Warp each patch of a frame to a rectified top-down image (``cv2.remap``, bilinear).

    An h x w grid of ground points on the patch (:meth:`GroundPatches.grid_world`) is
    projected through the camera (with its distortion) and the frame sampled there.

    Args:
        image: (H, W, C) or (H, W) frame (uint8 RGB, float32 depth, ...), the camera's size.
        patches: P patches of this frame.
        camera: intrinsics and distortion.
        T_world_cam: (4, 4) the frame's camera pose (:func:`camera_pose`).
        size_px: (h, w) output size, pixels: h along the patch length, w across.
        border_value: value where a ground point is out of view (one per channel, or one
            for all).

    Returns:
        :class:`RectifiedPatches`.
    """
    img = np.asarray(image)
    if img.ndim not in (2, 3) or img.shape[:2] != (camera.height, camera.width):
        raise ValueError(
            f"image must be (H, W) or (H, W, C) with (H, W) = ({camera.height}, "
            f"{camera.width}) like the camera, got {img.shape}"
        )
    T_world_cam = check_transform(T_world_cam, "T_world_cam")
    h, w = _check_size_px(size_px)
    p = len(patches)
    out_shape = (p, h, w) + img.shape[2:]
    if p == 0:
        return RectifiedPatches(np.zeros(out_shape, img.dtype), np.zeros(0, bool), np.zeros(0))
    grid = patches.grid_world((h, w)).reshape(-1, 3)
    uv, _, _, inside = _project(camera, T_world_cam, grid)
    maps = np.where(inside[:, None], uv, -1e6).astype(np.float32).reshape(p * h, w, 2)
    rows = []
    step = max(1, _REMAP_MAX_ROWS // h) * h
    for r0 in range(0, p * h, step):
        m = maps[r0 : r0 + step]
        rows.append(
            cv2.remap(
                img,
                m[..., 0],
                m[..., 1],
                interpolation=cv2.INTER_LINEAR,
                borderMode=cv2.BORDER_CONSTANT,
                borderValue=border_value,
            )
        )
    images = np.concatenate(rows).reshape(out_shape)
    _, _, _, corner_inside = _project(camera, T_world_cam, patches.corners_world().reshape(-1, 3))
    return RectifiedPatches(
        images=images,
        valid=corner_inside.reshape(p, 4).all(axis=1),
        in_image_fraction=inside.reshape(p, h * w).mean(axis=1),
    )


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
