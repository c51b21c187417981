"""Ground patches along the wheels' future paths: Sarvadevabhatla's grid cells and TNUD's
wheel-track ROIs, with their exact crossing intervals.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields, replace

import numpy as np

from trav_nets.labels.footprint.contacts import (
    _ground_points,
    _Paths,
    _time_at_distance,
    _wheel_paths,
)
from trav_nets.labels.footprint.inputs import (
    FRONT_WHEELS,
    WHEEL_NAMES,
    PoseTrack,
    RobotGeometry,
    _check_ground,
    _check_size_px,
    _check_wheels,
    _non_negative,
    _positive,
    check_transform,
)

PATCH_KINDS = ("cell", "wheel_track")


@dataclass(frozen=True)
class GroundPatches:
    """Ground rectangles and their association: struct of arrays, P patches.

    Attributes:
        kind: ``"cell"`` (Sarvadevabhatla's grid cells) or ``"wheel_track"`` (TNUD's ROIs).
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
    starts = _check_starts(starts_m)
    all_offsets = robot.wheel_offsets_m(WHEEL_NAMES)
    sel = np.array([WHEEL_NAMES.index(w) for w in wheels])
    far = (float(starts.max()) if starts.size else 0.0) + length_m
    need = far + robot.wheelbase_m + robot.track_m + width_m
    paths = _wheel_paths(poses, t_frame, all_offsets, need)

    wheel_idx, s_along, t_c, center, Rp = _patch_centres(
        poses, paths, sel, starts + 0.5 * length_m, ground, all_offsets
    )
    p = t_c.size
    half = np.tile([0.5 * length_m, 0.5 * width_m + 0.5 * robot.wheel_width_m], (p, 1))
    # The crossing: while the patch's own wheel is within a wheelbase (and a margin) of the
    # patch, long enough for the rear wheel on its track to leave it.
    reach = 0.5 * length_m + robot.wheelbase_m + max(width_m, robot.wheel_width_m)
    window = _crossing_windows(paths, sel, wheel_idx, s_along, reach)
    if p:
        t_enter, t_exit = _crossing_intervals(paths, center, Rp, half, window)
    else:
        t_enter = t_exit = np.zeros(0)
    cam_pos = _camera_position(paths, T_base_cam)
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


def _check_starts(starts_m: np.ndarray) -> np.ndarray:
    """``starts_m`` as (S,) float64 finite distances >= 0, or a ValueError."""
    starts = np.atleast_1d(np.asarray(starts_m, dtype=np.float64))
    if starts.ndim != 1 or not np.all(np.isfinite(starts)) or np.any(starts < 0):
        raise ValueError(f"starts_m must be (S,) finite distances >= 0 m, got {starts_m!r}")
    return starts


def _patch_centres(
    poses: PoseTrack,
    paths: _Paths,
    sel: np.ndarray,
    centers_s: np.ndarray,
    ground: str,
    offsets: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The patch centres ``centers_s`` (S,) along the paths of wheels ``sel`` (Wsel,),
    wheel-major, those past the end of the pose stream left out: wheel index (P,),
    distance along its path (P,), crossing time (P,), ground point (P, 3) and ground frame
    (P, 3, 3) (``offsets`` (4, 3): every wheel's base-frame contact)."""
    t_c = np.stack(
        [_time_at_distance(paths.times, paths.distance_m[:, w], centers_s) for w in sel]
    )  # (Wsel, S)
    wheel_idx = np.repeat(sel, centers_s.size)
    s_along = np.tile(centers_s, len(sel))
    t_c = t_c.ravel()
    keep = np.isfinite(t_c)
    wheel_idx, s_along, t_c = wheel_idx[keep], s_along[keep], t_c[keep]
    pos, R = poses.at(t_c) if t_c.size else (np.zeros((0, 3)), np.zeros((0, 3, 3)))
    center, Rp = _ground_points(ground, paths.positions[0], paths.R[0], pos, R, offsets[wheel_idx])
    return wheel_idx, s_along, t_c, center, Rp


def _crossing_windows(
    paths: _Paths, sel: np.ndarray, wheel_idx: np.ndarray, s_along: np.ndarray, reach: float
) -> tuple[np.ndarray, np.ndarray]:
    """(P,) times each patch's own wheel is ``reach`` before and after its centre, s (NaN
    where its path ends before): the time window :func:`_crossing_intervals` looks in."""
    p = s_along.size
    window = (np.zeros(p), np.zeros(p))
    for w in sel:
        mine = wheel_idx == w
        for k, sign in ((0, -1.0), (1, 1.0)):
            window[k][mine] = _time_at_distance(
                paths.times, paths.distance_m[:, w], np.maximum(s_along[mine] + sign * reach, 0)
            )
    return window


def _camera_position(paths: _Paths, T_base_cam: np.ndarray) -> np.ndarray:
    """(3,) the camera centre in the world at ``t_frame`` (the paths' first sample), m."""
    T_world_cam = np.eye(4)
    T_world_cam[:3, :3], T_world_cam[:3, 3] = paths.R[0], paths.positions[0]
    return (T_world_cam @ T_base_cam)[:3, 3]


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
    """Sarvadevabhatla's grid cells: squares of ``cell_m`` end to end along each wheel's path.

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
    """TNUD's wheel-track ROIs (eq. 5-6): the wheel's width over ``length_m`` ahead.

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
