"""Future wheel contacts: each wheel's path from a frame's time on, sampled along its
travelled distance, on the ``pose`` or ``flat`` ground model.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from trav_nets.geometry import quat_to_matrix
from trav_nets.labels.footprint.inputs import (
    WHEEL_NAMES,
    PoseTrack,
    RobotGeometry,
    _check_ground,
    _check_wheels,
    _positive,
)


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
