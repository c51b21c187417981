"""Pinhole camera model in the OpenCV convention (x right, y down, z forward).

Pixel (u, v) = (column, row) with the centre of the top-left pixel at (0, 0). Optional
``plumb_bob`` lens distortion (OpenCV's five coefficients ``k1, k2, p1, p2, k3``, as in
``calibration.json`` and ROS CameraInfo): images are stored as recorded, so a point is
projected through the distortion, and pixels are un-distorted to rays.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from trav_nets.geometry.transforms import invert_transform

#: distortion models understood (``calibration.json`` ``camera.distortion_model``)
DISTORTION_MODELS = ("plumb_bob",)
#: fixed-point iterations of :func:`undistort_normalized` (OpenCV's default count is 5;
#: more keeps strong distortion accurate to well under 1e-6)
UNDISTORT_ITERATIONS = 20


def distort_normalized(xy: np.ndarray, D: np.ndarray) -> np.ndarray:
    """Apply plumb_bob distortion to normalised image coordinates.

    Args:
        xy: (..., 2) undistorted normalised coordinates (x / z, y / z).
        D: (5,) coefficients ``k1, k2, p1, p2, k3`` (OpenCV order).

    Returns:
        (..., 2) distorted normalised coordinates.
    """
    xy = np.asarray(xy, dtype=np.float64)
    k1, k2, p1, p2, k3 = np.asarray(D, dtype=np.float64)
    x, y = xy[..., 0], xy[..., 1]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    return np.stack([xd, yd], axis=-1)


def undistort_normalized(xy_distorted: np.ndarray, D: np.ndarray) -> np.ndarray:
    """Invert :func:`distort_normalized` by fixed-point iteration (as ``cv2.undistortPoints``).

    Args:
        xy_distorted: (..., 2) distorted normalised coordinates.
        D: (5,) coefficients ``k1, k2, p1, p2, k3``.

    Returns:
        (..., 2) undistorted normalised coordinates.
    """
    xyd = np.asarray(xy_distorted, dtype=np.float64)
    k1, k2, p1, p2, k3 = np.asarray(D, dtype=np.float64)
    x, y = xyd[..., 0].copy(), xyd[..., 1].copy()
    for _ in range(UNDISTORT_ITERATIONS):
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        x = (xyd[..., 0] - dx) / radial
        y = (xyd[..., 1] - dy) / radial
    return np.stack([x, y], axis=-1)


def _distortion_from_calibration(camera: Mapping[str, Any]) -> np.ndarray | None:
    """(5,) plumb_bob ``D`` of a calibration camera section, None when absent or all zero."""
    model = camera.get("distortion_model", "plumb_bob")
    if model not in DISTORTION_MODELS:
        raise ValueError(
            f"camera calibration: field 'distortion_model' {model!r} not supported; "
            f"supported: {list(DISTORTION_MODELS)}"
        )
    if camera.get("D") is None:
        return None
    D = np.asarray(camera["D"], dtype=np.float64)
    if D.shape != (5,) or not np.all(np.isfinite(D)):
        raise ValueError(
            "camera calibration: field 'D' must be 5 finite plumb_bob coefficients "
            f"(k1, k2, p1, p2, k3), got {camera['D']!r}"
        )
    return D if np.any(D) else None


@dataclass(frozen=True)
class PinholeCamera:
    """A pinhole camera, optionally with plumb_bob distortion.

    Attributes:
        K: (3, 3) intrinsic matrix.
        width: image width, pixels.
        height: image height, pixels.
        D: (5,) plumb_bob coefficients ``k1, k2, p1, p2, k3``, or None (no distortion:
            the behaviour of a camera built without ``D``).
    """

    K: np.ndarray
    width: int
    height: int
    D: np.ndarray | None = None

    @classmethod
    def from_calibration(cls, camera: Mapping[str, Any]) -> PinholeCamera:
        """The camera of a ``calibration.json`` ``camera`` section (docs/recordings.md).

        Reads ``width``, ``height``, ``K`` (3x3) and, when present, ``distortion_model``
        (``"plumb_bob"``) and ``D`` (5 floats; all zero gives ``D=None``).

        Raises:
            ValueError naming the field when one is missing or has the wrong shape or value.
        """
        if not isinstance(camera, Mapping):
            raise ValueError(
                f"camera calibration: expected a mapping (calibration.json 'camera'), "
                f"got {type(camera).__name__}"
            )
        for name in ("width", "height", "K"):
            if name not in camera:
                raise ValueError(
                    f"camera calibration: field {name!r} missing; fields: {sorted(camera)}"
                )
        width, height = camera["width"], camera["height"]
        for name, value in (("width", width), ("height", height)):
            whole = isinstance(value, (int, np.integer)) or (
                isinstance(value, float) and value.is_integer()
            )
            if isinstance(value, bool) or not whole or value <= 0:
                raise ValueError(
                    f"camera calibration: field {name!r} must be a positive integer, got {value!r}"
                )
        K = np.asarray(camera["K"], dtype=np.float64)
        if K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
            raise ValueError(
                "camera calibration: field 'K' must be a finite 3x3 matrix with positive "
                f"focal lengths, got {camera['K']!r}"
            )
        D = _distortion_from_calibration(camera)
        return cls(K=K, width=int(width), height=int(height), D=D)

    @property
    def distorted(self) -> bool:
        """True when the camera has non-zero distortion coefficients."""
        return self.D is not None and bool(np.any(self.D))

    @classmethod
    def from_fovy(cls, fovy_deg: float, width: int, height: int) -> PinholeCamera:
        """Square-pixel camera with vertical field of view ``fovy_deg`` (how MuJoCo and OpenGL define it)."""
        fy = 0.5 * height / np.tan(np.deg2rad(fovy_deg) / 2)
        K = np.array([[fy, 0.0, (width - 1) / 2], [0.0, fy, (height - 1) / 2], [0.0, 0.0, 1.0]])
        return cls(K=K, width=width, height=height)

    def project(self, points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project camera-frame points (N, 3) to pixels (through the distortion, if any).

        Returns:
            uv: (N, 2) pixel coordinates (u = column, v = row); meaningless where not
                ``in_front``.
            in_front: (N,) bool, True where z > 0.
        """
        p = np.asarray(points_cam, dtype=np.float64).reshape(-1, 3)
        z = p[:, 2]
        in_front = z > 1e-9
        zs = np.where(in_front, z, 1.0)
        xy = p[:, :2] / zs[:, None]
        if self.distorted:
            xy = distort_normalized(xy, self.D)
        uv = xy @ self.K[:2, :2].T + self.K[:2, 2]
        return uv, in_front

    def project_world(
        self, T_world_cam: np.ndarray, points_world: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Project world points (N, 3) through the camera pose ``T_world_cam``; see ``project``."""
        T_cam_world = invert_transform(T_world_cam)
        p = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
        return self.project(p @ T_cam_world[:3, :3].T + T_cam_world[:3, 3])

    def normalized(self, uv: np.ndarray) -> np.ndarray:
        """(N, 2) undistorted normalised coordinates (x / z, y / z) of pixels ``uv`` (N, 2)."""
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        y = (uv[:, 1] - self.K[1, 2]) / self.K[1, 1]
        x = (uv[:, 0] - self.K[0, 2] - self.K[0, 1] * y) / self.K[0, 0]
        xy = np.stack([x, y], axis=-1)
        return undistort_normalized(xy, self.D) if self.distorted else xy

    def rays(self) -> np.ndarray:
        """(H, W, 3) camera-frame ray directions with z = 1 for every pixel centre."""
        u, v = np.meshgrid(np.arange(self.width), np.arange(self.height))
        if self.distorted:
            xy = self.normalized(np.stack([u.ravel(), v.ravel()], axis=-1))
            x, y = xy[:, 0].reshape(u.shape), xy[:, 1].reshape(u.shape)
        else:
            x = (u - self.K[0, 2]) / self.K[0, 0]
            y = (v - self.K[1, 2]) / self.K[1, 1]
        return np.stack([x, y, np.ones_like(x)], axis=-1)

    def in_image(self, uv: np.ndarray) -> np.ndarray:
        """(N,) bool, True where pixel coordinates fall inside the image."""
        return (
            (uv[:, 0] >= -0.5)
            & (uv[:, 0] < self.width - 0.5)
            & (uv[:, 1] >= -0.5)
            & (uv[:, 1] < self.height - 0.5)
        )
