"""Frames, rigid transforms and the pinhole camera model.

Conventions (see docs/frames.md): quaternions are (w, x, y, z), as in MuJoCo;
transforms are 4x4 matrices named ``T_<to>_<from>``; ``PinholeCamera`` projects through
optional plumb_bob distortion (``D``, OpenCV's model); grids (``Grid2D``, ``Grid3D``) hold
``values[i, j]`` at the cell centred at x = origin_x + j * res, y = origin_y + i * res.
"""

from trav_nets.geometry.camera import (
    DISTORTION_MODELS,
    PinholeCamera,
    distort_normalized,
    undistort_normalized,
)
from trav_nets.geometry.grid import Grid2D, Grid3D, bilinear_at_index
from trav_nets.geometry.transforms import (
    interpolate_poses,
    invert_transform,
    make_transform,
    matrix_to_quat,
    quat_multiply,
    quat_slerp,
    quat_to_matrix,
    quat_to_yaw,
    quat_up_z,
    rotation_z,
    rpy_to_matrix,
    transform_points,
    yaw_to_quat,
)

__all__ = [
    "DISTORTION_MODELS",
    "Grid2D",
    "Grid3D",
    "PinholeCamera",
    "bilinear_at_index",
    "distort_normalized",
    "interpolate_poses",
    "invert_transform",
    "make_transform",
    "matrix_to_quat",
    "quat_multiply",
    "quat_slerp",
    "quat_to_matrix",
    "quat_to_yaw",
    "quat_up_z",
    "rotation_z",
    "rpy_to_matrix",
    "transform_points",
    "undistort_normalized",
    "yaw_to_quat",
]
