"""Pinhole camera model in the OpenCV convention (x right, y down, z forward).

Pixel (u, v) = (column, row) with the centre of the top-left pixel at (0, 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trav_nets.geometry.transforms import invert_transform


@dataclass(frozen=True)
class PinholeCamera:
    """An undistorted pinhole camera.

    Attributes:
        K: (3, 3) intrinsic matrix.
        width: image width, pixels.
        height: image height, pixels.
    """

    K: np.ndarray
    width: int
    height: int

    @classmethod
    def from_fovy(cls, fovy_deg: float, width: int, height: int) -> PinholeCamera:
        """Square-pixel camera with vertical field of view ``fovy_deg`` (how MuJoCo and OpenGL define it)."""
        fy = 0.5 * height / np.tan(np.deg2rad(fovy_deg) / 2)
        K = np.array([[fy, 0.0, (width - 1) / 2], [0.0, fy, (height - 1) / 2], [0.0, 0.0, 1.0]])
        return cls(K=K, width=width, height=height)

    def project(self, points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project camera-frame points (N, 3) to pixels.

        Returns:
            uv: (N, 2) pixel coordinates (u = column, v = row).
            in_front: (N,) bool, True where z > 0.
        """
        p = np.asarray(points_cam, dtype=np.float64).reshape(-1, 3)
        z = p[:, 2]
        in_front = z > 1e-9
        zs = np.where(in_front, z, 1.0)
        uv = (p[:, :2] / zs[:, None]) @ self.K[:2, :2].T + self.K[:2, 2]
        return uv, in_front

    def project_world(
        self, T_world_cam: np.ndarray, points_world: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Project world points (N, 3) through the camera pose ``T_world_cam``; see ``project``."""
        T_cam_world = invert_transform(T_world_cam)
        p = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
        return self.project(p @ T_cam_world[:3, :3].T + T_cam_world[:3, 3])

    def rays(self) -> np.ndarray:
        """(H, W, 3) camera-frame ray directions with z = 1 for every pixel centre."""
        u, v = np.meshgrid(np.arange(self.width), np.arange(self.height))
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
