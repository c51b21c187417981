"""Frames, rigid transforms and the pinhole camera model.

Conventions (see docs/frames.md): quaternions are (w, x, y, z), as in MuJoCo;
transforms are 4x4 matrices named ``T_<to>_<from>``; grids (``Grid2D``, ``Grid3D``) hold
``values[i, j]`` at the cell centred at x = origin_x + j * res, y = origin_y + i * res.
"""

from trav_nets.geometry.camera import PinholeCamera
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
    "Grid2D",
    "Grid3D",
    "PinholeCamera",
    "bilinear_at_index",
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
    "yaw_to_quat",
]
