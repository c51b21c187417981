"""Rectification: a top-down image of fixed size per ground patch, sampled from the frame
with ``cv2.remap`` at the patch's ground points projected through the distortion.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from trav_nets.geometry import PinholeCamera
from trav_nets.labels.footprint.inputs import _check_size_px, check_transform
from trav_nets.labels.footprint.patches import GroundPatches
from trav_nets.labels.footprint.projection import _project

#: cv2.remap handles maps with fewer rows than this
_REMAP_MAX_ROWS = 32000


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
