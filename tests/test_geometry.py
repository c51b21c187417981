"""Transforms and the pinhole camera, checked against scipy's Rotation and hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from trav_nets.geometry import (
    PinholeCamera,
    interpolate_poses,
    invert_transform,
    make_transform,
    matrix_to_quat,
    quat_multiply,
    quat_slerp,
    quat_to_matrix,
    quat_to_yaw,
    rpy_to_matrix,
    transform_points,
    yaw_to_quat,
)

RNG = np.random.default_rng(0)


def _wxyz(r: Rotation) -> np.ndarray:
    q = r.as_quat()  # scipy: x, y, z, w
    return np.concatenate([q[..., 3:], q[..., :3]], axis=-1)


def test_quaternion_matrix_round_trip_matches_scipy():
    r = Rotation.random(50, random_state=1)
    q = _wxyz(r)
    np.testing.assert_allclose(quat_to_matrix(q), r.as_matrix(), atol=1e-12)
    back = matrix_to_quat(r.as_matrix())
    # Same rotation up to sign.
    np.testing.assert_allclose(np.abs(np.sum(back * q, axis=1)), 1.0, atol=1e-12)
    assert np.all(back[:, 0] >= 0)


def test_multiply_yaw_and_slerp_match_scipy():
    a, b = Rotation.random(2, random_state=2)
    np.testing.assert_allclose(
        quat_to_matrix(quat_multiply(_wxyz(a), _wxyz(b))), (a * b).as_matrix(), atol=1e-12
    )
    yaw = 2.3
    np.testing.assert_allclose(
        quat_to_matrix(yaw_to_quat(yaw)), Rotation.from_euler("z", yaw).as_matrix(), atol=1e-12
    )
    assert quat_to_yaw(_wxyz(Rotation.from_euler("ZYX", [1.1, 0.2, -0.3]))) == pytest.approx(1.1)
    slerp = Slerp([0, 1], Rotation.concatenate([a, b]))
    for s in (0.0, 0.3, 0.9):
        got = quat_slerp(_wxyz(a), _wxyz(b), s)
        np.testing.assert_allclose(quat_to_matrix(got), slerp([s]).as_matrix()[0], atol=1e-9)


def test_transform_inverse_and_points():
    T = make_transform(Rotation.random(random_state=3).as_matrix(), [1.0, -2.0, 0.5])
    np.testing.assert_allclose(T @ invert_transform(T), np.eye(4), atol=1e-12)
    p = RNG.normal(size=(5, 3))
    np.testing.assert_allclose(
        transform_points(invert_transform(T), transform_points(T, p)), p, atol=1e-12
    )


def test_interpolate_poses_linear_and_out_of_range():
    t = np.array([0.0, 1.0, 2.0])
    pos = np.array([[0, 0, 0], [1, 0, 0], [1, 2, 0]], dtype=float)
    quats = yaw_to_quat(np.array([0.0, np.pi / 2, np.pi / 2]))
    p, q = interpolate_poses(t, pos, quats, np.array([0.5, 1.5]))
    np.testing.assert_allclose(p, [[0.5, 0, 0], [1, 1, 0]])
    assert quat_to_yaw(q[0]) == pytest.approx(np.pi / 4)
    with pytest.raises(ValueError, match="outside the pose stream"):
        interpolate_poses(t, pos, quats, np.array([2.5]))


def test_pinhole_projection_hand_computed():
    cam = PinholeCamera.from_fovy(90.0, 101, 81)
    # fovy 90 deg: fy = (H / 2) / tan(45 deg) = 40.5; principal point at the image centre.
    assert cam.K[1, 1] == pytest.approx(40.5)
    assert cam.K[0, 2] == pytest.approx(50.0) and cam.K[1, 2] == pytest.approx(40.0)
    uv, front = cam.project(np.array([[0.0, 0.0, 2.0], [1.0, -0.5, 1.0], [0.0, 0.0, -1.0]]))
    np.testing.assert_allclose(uv[:2], [[50.0, 40.0], [90.5, 19.75]])
    assert front.tolist() == [True, True, False]
    # rays() inverts project() for every pixel centre.
    rays = cam.rays().reshape(-1, 3)
    uv_back, _ = cam.project(rays * 3.0)
    u, v = np.meshgrid(np.arange(101), np.arange(81))
    np.testing.assert_allclose(uv_back, np.stack([u.ravel(), v.ravel()], axis=1), atol=1e-9)


def test_rpy_matches_scipy_fixed_axes():
    r, p, y = 0.3, -0.2, 1.4
    np.testing.assert_allclose(
        rpy_to_matrix(r, p, y),
        Rotation.from_euler("xyz", [r, p, y]).as_matrix(),
        atol=1e-12,
    )
