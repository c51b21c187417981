"""Projection of world points into a frame through the camera's intrinsics and distortion,
dropping (and counting) points behind the camera, outside the image or occluded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trav_nets.geometry import PinholeCamera
from trav_nets.labels.footprint.inputs import _non_negative, check_transform

#: status of a projected point; ``PointProjection.status`` indexes this (-1: no point)
PROJECTION_REASONS = ("kept", "behind", "outside", "occluded")
KEPT, BEHIND, OUTSIDE, OCCLUDED = 0, 1, 2, 3
NO_POINT = -1
#: distorted cameras: a point whose undistorted normalised radius exceeds the image's
#: largest by this factor is outside (a polynomial lens model folds far points back in)
VIEW_RADIUS_MARGIN = 1.2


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
