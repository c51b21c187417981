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


# ------------------------------------------------------------------------------ Grid2D


def test_grid_bilinear_hand_computed_cases():
    from trav_nets.geometry import Grid2D

    values = np.array([[0.0, 1.0, 2.0], [10.0, 11.0, 12.0]])  # rows grow with +y
    grid = Grid2D(0.5, (1.0, -2.0), values.shape)
    # cell centres give the cell values; x picks the column, y the row
    assert grid.bilinear(values, 1.5, -1.5) == pytest.approx(11.0)
    # halfway between four centres: their mean
    assert grid.bilinear(values, 1.25, -1.75) == pytest.approx((0 + 1 + 10 + 11) / 4)
    # a quarter cell along x, three quarters along y: 0.75 * 10.25 + 0.25 * 0.25
    assert grid.bilinear(values, 1.125, -1.625) == pytest.approx(0.25 * 0.25 + 0.75 * 10.25)
    # outside the centres: clamped to the edge, or NaN
    assert grid.bilinear(values, 0.0, -3.0) == pytest.approx(0.0)
    assert grid.bilinear(values, 9.0, -1.75) == pytest.approx(7.0)
    assert np.isnan(grid.bilinear(values, 0.9, -2.0, outside="nan"))
    assert grid.bilinear(values, 2.0, -1.5, outside="nan") == pytest.approx(12.0)


def test_grid_bilinear_matches_scipy_on_a_random_field():
    from scipy import ndimage

    from trav_nets.geometry import Grid2D

    rng = np.random.default_rng(4)
    values = rng.normal(size=(37, 53)).astype(np.float32)
    grid = Grid2D(0.07, (-1.3, 0.4), values.shape)
    x = rng.uniform(-2.0, 3.0, 500)
    y = rng.uniform(-0.5, 3.6, 500)
    i = (y - 0.4) / 0.07
    j = (x + 1.3) / 0.07
    ref = ndimage.map_coordinates(values.astype(np.float64), [i, j], order=1, mode="nearest")
    np.testing.assert_allclose(grid.bilinear(values, x, y), ref, atol=1e-12)
    inside = (i >= 0) & (i <= 36) & (j >= 0) & (j <= 52)
    assert 0 < inside.sum() < 500
    got = grid.bilinear(values, x, y, outside="nan")
    np.testing.assert_allclose(got[inside], ref[inside], atol=1e-12)
    assert np.isnan(got[~inside]).all()
    np.testing.assert_array_equal(grid.contains(x, y), inside)


def test_grid_torch_sampler_matches_numpy():
    import torch

    from trav_nets.geometry import Grid2D
    from trav_nets.geometry.grid_torch import bilinear_at_index_torch, world_to_index_torch

    rng = np.random.default_rng(5)
    values = rng.normal(size=(20, 30)).astype(np.float32)
    grid = Grid2D(0.1, (0.5, -1.0), values.shape)
    x = rng.uniform(0.0, 4.0, (6, 7))
    y = rng.uniform(-1.5, 1.5, (6, 7))
    got, inside = bilinear_at_index_torch(
        torch.as_tensor(values), *world_to_index_torch(grid, torch.as_tensor(x), torch.as_tensor(y))
    )
    np.testing.assert_allclose(got.numpy(), grid.bilinear(values, x, y), atol=1e-5)
    np.testing.assert_array_equal(inside.numpy(), grid.contains(x, y))


def test_grid_world_index_round_trip_cells_and_extent():
    from trav_nets.geometry import Grid2D, Grid3D

    grid = Grid2D.centred((3.0, 2.0), 0.25)  # 8 rows along y, 12 columns along x
    assert grid.shape == (8, 12)
    assert grid.origin_xy == pytest.approx((-1.375, -0.875))
    assert grid.size_m == pytest.approx((3.0, 2.0))
    assert grid.extent_m == pytest.approx((-1.5, 1.5, -1.0, 1.0))
    assert grid.centre_extent_m == pytest.approx((-1.375, 1.375, -0.875, 0.875))
    rng = np.random.default_rng(6)
    i, j = rng.uniform(-3, 10, 50), rng.uniform(-3, 14, 50)
    np.testing.assert_allclose(grid.to_index(*grid.to_world(i, j)), (i, j), atol=1e-12)
    ci, cj, inside = grid.cell_of(*grid.to_world(i, j))
    np.testing.assert_array_equal(ci, np.clip(np.rint(i), 0, 7))
    np.testing.assert_array_equal(cj, np.clip(np.rint(j), 0, 11))
    np.testing.assert_array_equal(inside, (np.rint(i) >= 0) & (np.rint(i) <= 7)
                                  & (np.rint(j) >= 0) & (np.rint(j) <= 11))  # fmt: skip
    x, y = grid.cell_centres()
    assert x.shape == (1, 12) and y.shape == (8, 1)
    assert (x[0, 0], y[0, 0]) == pytest.approx(grid.origin_xy)
    # the window of cells within 0.3 m of a centre: 2 cells each side (0.5 m > 0.3 m > 0.25 m)
    assert grid.window(float(x[0, 5]), float(y[3, 0]), 0.3) == (1, 6, 3, 8)
    assert grid.window(-1.375, -0.875, 0.1) == (0, 2, 0, 2)  # clipped at the corner
    vox = Grid3D(0.5, (0.0, 0.0, -1.0), (2, 3, 4))
    assert vox.extent_m == pytest.approx((-0.25, 1.25, -0.25, 0.75, -1.25, 0.75))
    np.testing.assert_allclose(vox.to_index(*vox.to_world(1.0, 2.0, 3.0)), (1.0, 2.0, 3.0))
    assert vox.contains(1.0, 0.5, 0.5) and not vox.contains(1.0, 0.5, 0.6)
    with pytest.raises(ValueError, match="resolution_m"):
        Grid2D(0.0, (0.0, 0.0), (2, 2))
    with pytest.raises(ValueError, match="values of shape"):
        grid.bilinear(np.zeros((3, 3)), 0.0, 0.0)
