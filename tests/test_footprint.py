"""Future wheel contacts, their projection, and rectified ground patches (labels.footprint).

References are independent: closed-form camera geometry written out here, OpenCV's
``projectPoints`` / ``undistortPoints``, and synthetic frames ray-cast pixel by pixel.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from trav_nets.geometry import PinholeCamera
from trav_nets.labels.footprint import (
    PoseTrack,
    RobotGeometry,
    camera_pose,
    future_wheel_contacts,
    ground_cell_patches,
    project_points,
    rectify_patches,
    wheel_track_patches,
)

ROBOT = RobotGeometry(track_m=0.40, wheelbase_m=0.268, wheel_width_m=0.09)
D_STRONG = np.array([-0.25, 0.08, 0.0012, -0.0008, -0.012])


def _T_base_cam(height_m: float, pitch_down_deg: float, x_m: float = 0.0) -> np.ndarray:
    """Camera optical frame -> base, written out: x right (-y base), z forward pitched down."""
    a = np.deg2rad(pitch_down_deg)
    x_c = [0.0, -1.0, 0.0]
    y_c = [-np.sin(a), 0.0, -np.cos(a)]
    z_c = [np.cos(a), 0.0, -np.sin(a)]
    T = np.eye(4)
    T[:3, :3] = np.array([x_c, y_c, z_c]).T
    T[:3, 3] = [x_m, 0.0, height_m]
    return T


def _straight_poses(
    speed_m_s: float = 0.5,
    yaw: float = 0.0,
    start=(0.0, 0.0, 0.0),
    duration_s: float = 20.0,
    rate_hz: float = 50.0,
) -> PoseTrack:
    t = np.arange(int(duration_s * rate_hz) + 1) / rate_hz
    d = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    pos = np.asarray(start) + speed_m_s * t[:, None] * d
    q = np.tile([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)], (t.size, 1))
    return PoseTrack(t, pos, q)


def _pose_matrix(pos, yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = pos
    return T


# ------------------------------------------------------------------------- projection


def test_ground_points_project_to_hand_computed_pixels():
    f, cx, cy = 200.0, 159.5, 119.5
    cam = PinholeCamera(K=np.array([[f, 0, cx], [0, f, cy], [0, 0, 1]]), width=320, height=240)
    T_world_cam = _T_base_cam(1.0, 30.0)  # base = world at the origin
    a = np.deg2rad(30.0)
    pts = np.array(
        [
            [2.0, 0.0, 0.0],  # straight ahead: 26.6 deg below the horizon, 3.4 deg above the axis
            [2.0, 0.5, 0.0],  # 0.5 m to the left
            [-1.0, 0.0, 0.0],  # behind the camera
            [1.0, 5.0, 0.0],  # far to the left: outside the image
        ]
    )
    pr = project_points(pts, cam, T_world_cam)
    v_ahead = cy + f * np.tan(np.arctan2(1.0, 2.0) - a)
    z_left = 2.0 * np.cos(a) + 1.0 * np.sin(a)
    y_left = -2.0 * np.sin(a) + 1.0 * np.cos(a)
    np.testing.assert_allclose(pr.uv[0], [cx, v_ahead], atol=1e-9)
    np.testing.assert_allclose(pr.uv[1], [cx - f * 0.5 / z_left, cy + f * y_left / z_left])
    np.testing.assert_allclose(pr.z_cam_m[1], z_left)
    assert pr.status.tolist() == [0, 0, 1, 2]
    assert pr.counts == {"kept": 2, "behind": 1, "outside": 1, "occluded": 0}
    assert np.all(np.isnan(pr.uv[2]))


def test_wheel_contact_ahead_projects_to_hand_computed_pixel():
    f, cx, cy = 200.0, 159.5, 119.5
    cam = PinholeCamera(K=np.array([[f, 0, cx], [0, f, cy], [0, 0, 1]]), width=320, height=240)
    poses = _straight_poses(yaw=0.0)
    T_base_cam = _T_base_cam(1.0, 30.0)
    c = future_wheel_contacts(poses, 0.0, ROBOT, lookahead_m=2.0, step_m=0.05, wheels=["fl"])
    k = 30  # 1.5 m along the front-left wheel's path
    assert c.distance_m[k] == pytest.approx(1.5)
    x = ROBOT.wheelbase_m / 2 + 1.5
    np.testing.assert_allclose(c.points_world[0, k], [x, ROBOT.track_m / 2, 0.0], atol=1e-12)
    assert c.times[0, k] == pytest.approx(1.5 / 0.5)
    pr = project_points(c.points_world, cam, camera_pose(poses, 0.0, T_base_cam))
    a = np.deg2rad(30.0)
    z = x * np.cos(a) + np.sin(a)
    y = -x * np.sin(a) + np.cos(a)
    np.testing.assert_allclose(
        pr.uv[0, k], [cx - f * ROBOT.track_m / 2 / z, cy + f * y / z], atol=1e-9
    )


def test_distortion_matches_cv2_project_and_undistort_points():
    rng = np.random.default_rng(0)
    K = np.array([[410.0, 0.0, 322.0], [0.0, 405.0, 241.0], [0.0, 0.0, 1.0]])
    cam = PinholeCamera.from_calibration(
        {"width": 640, "height": 480, "K": K.tolist(), "D": D_STRONG.tolist()}
    )
    assert cam.distorted
    pts = np.column_stack(
        [rng.uniform(-1.5, 1.5, 500), rng.uniform(-1.0, 1.0, 500), rng.uniform(1.0, 6.0, 500)]
    )
    uv, in_front = cam.project(pts)
    ref, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), K, D_STRONG)
    assert in_front.all()
    np.testing.assert_allclose(uv, ref.reshape(-1, 2), atol=1e-6)

    # through a camera pose: project_points with T_world_cam = inverse of (rvec, tvec)
    R_cam_world = cv2.Rodrigues(np.array([0.3, -0.2, 0.1]))[0]
    t_cam_world = np.array([0.1, -0.2, 0.5])
    T_cam_world = np.eye(4)
    T_cam_world[:3, :3], T_cam_world[:3, 3] = R_cam_world, t_cam_world
    world = (pts - t_cam_world) @ R_cam_world  # world points that land on ``pts``
    pr = project_points(world, cam, np.linalg.inv(T_cam_world))
    ref, _ = cv2.projectPoints(world, cv2.Rodrigues(R_cam_world)[0], t_cam_world, K, D_STRONG)
    kept = pr.kept
    assert kept.sum() > 300
    np.testing.assert_allclose(pr.uv[kept], ref.reshape(-1, 2)[kept], atol=1e-6)

    pix = np.column_stack([rng.uniform(0, 639, 200), rng.uniform(0, 479, 200)])
    ref_xy = cv2.undistortPoints(pix.reshape(-1, 1, 2), K, D_STRONG, criteria=(3, 50, 1e-12))
    np.testing.assert_allclose(cam.normalized(pix), ref_xy.reshape(-1, 2), atol=1e-6)


def test_undistorted_camera_keeps_its_behaviour():
    cam = PinholeCamera.from_calibration(
        {"width": 101, "height": 81, "K": [[50, 0, 50], [0, 50, 40], [0, 0, 1]], "D": [0] * 5}
    )
    assert cam.D is None and not cam.distorted
    uv, _ = cam.project(np.array([[0.2, -0.1, 2.0]]))
    np.testing.assert_allclose(uv, [[55.0, 37.5]])
    plain = PinholeCamera(K=cam.K, width=101, height=81)
    np.testing.assert_array_equal(cam.rays(), plain.rays())


def test_occluding_wall_in_depth_drops_points_behind_it():
    cam = PinholeCamera.from_fovy(60.0, 320, 240)
    poses = _straight_poses()
    T_base_cam = _T_base_cam(0.55, 25.0, 0.18)
    T_world_cam = camera_pose(poses, 0.0, T_base_cam)
    c = future_wheel_contacts(poses, 0.0, ROBOT, lookahead_m=5.0, step_m=0.05)
    depth = np.full((240, 320), np.nan, dtype=np.float32)
    depth[:, :160] = 3.0  # a wall 3 m ahead over the left half; no return on the right
    pr = project_points(c.points_world, cam, T_world_cam, depth)

    pts = c.points_world.reshape(-1, 3)
    T_cam_world = np.linalg.inv(T_world_cam)
    pc = pts @ T_cam_world[:3, :3].T + T_cam_world[:3, 3]
    u = cam.K[0, 0] * pc[:, 0] / pc[:, 2] + cam.K[0, 2]
    v = cam.K[1, 1] * pc[:, 1] / pc[:, 2] + cam.K[1, 2]
    inside = (pc[:, 2] > 0) & (u >= -0.5) & (u < 319.5) & (v >= -0.5) & (v < 239.5)
    tol = max(0.1, 0.05 * 3.0)
    left = np.rint(u) < 160
    occluded = inside & left & (pc[:, 2] > 3.0 + tol)
    in_band = inside & left & (pc[:, 2] > 3.0) & (pc[:, 2] <= 3.0 + tol)
    assert occluded.sum() > 10 and in_band.sum() > 0
    assert pr.counts["occluded"] == occluded.sum()
    np.testing.assert_array_equal(pr.status.reshape(-1) == 3, occluded)
    assert np.all(pr.status.reshape(-1)[in_band] == 0)  # within the tolerance: kept
    assert pr.counts["kept"] == (inside & ~occluded).sum()
    assert sum(pr.counts.values()) == pts.shape[0]
    # the right wheels are under "no return" (NaN depth): never occlusion-checked
    assert not np.any(pr.status[1] == 3) and not np.any(pr.status[3] == 3)


# ---------------------------------------------------------------------- ground models


def _ramp_poses(theta: float, kink_x: float = 1.0, speed: float = 0.5) -> PoseTrack:
    """Level until x = kink_x, then straight up a planar ramp of slope ``theta``."""
    t = np.arange(0, 12.0 + 1e-9, 0.02)
    s = speed * t
    u = np.maximum(s - kink_x, 0.0)
    pos = np.column_stack([np.minimum(s, kink_x) + u * np.cos(theta), 0 * s, u * np.sin(theta)])
    pitch = np.where(u > 0, -theta, 0.0)  # about +y: negative = nose up
    q = np.column_stack([np.cos(pitch / 2), 0 * s, np.sin(pitch / 2), 0 * s])
    return PoseTrack(t, pos, q)


def test_flat_and_pose_ground_differ_on_a_ramp_as_hand_computed():
    theta = np.deg2rad(10.0)
    poses = _ramp_poses(theta)
    kw = dict(lookahead_m=4.0, step_m=0.05, wheels=["fl"])
    pose = future_wheel_contacts(poses, 0.0, ROBOT, ground="pose", **kw)
    flat = future_wheel_contacts(poses, 0.0, ROBOT, ground="flat", **kw)
    np.testing.assert_array_equal(pose.times, flat.times)  # same crossings, other heights
    t = pose.times[0]
    u = 0.5 * t - 1.0  # base distance up the ramp
    on_ramp = u > 0.02 + 1e-9  # past the sample at the kink (the slerp in between)
    assert on_ramp.sum() > 40
    half = ROBOT.wheelbase_m / 2
    x = 1.0 + (u + half) * np.cos(theta)
    z = (u + half) * np.sin(theta)
    expected = np.column_stack([x, np.full_like(x, ROBOT.track_m / 2), z])
    np.testing.assert_allclose(pose.points_world[0, on_ramp], expected[on_ramp], atol=1e-9)
    expected[:, 2] = 0.0  # flat: the level plane of the base at t_frame
    np.testing.assert_allclose(flat.points_world[0, on_ramp], expected[on_ramp], atol=1e-9)
    np.testing.assert_allclose(
        pose.points_world[0, on_ramp, 2] - flat.points_world[0, on_ramp, 2],
        (u[on_ramp] + half) * np.sin(theta),
        atol=1e-9,
    )
    # ground frames: pitched up the ramp (pose) and level (flat), both heading along +x
    np.testing.assert_allclose(
        pose.R_world_ground[0, on_ramp][:, :, 0],
        np.tile([np.cos(theta), 0.0, np.sin(theta)], (on_ramp.sum(), 1)),
        atol=1e-12,
    )
    np.testing.assert_allclose(flat.R_world_ground[0, on_ramp] - np.eye(3), 0.0, atol=1e-12)
    np.testing.assert_allclose(flat.heading_rad[0, pose.valid[0]], 0.0, atol=1e-12)

    # from a frame already on the (planar) ramp both models give the same ground
    on = dict(lookahead_m=2.0, step_m=0.05)
    a = future_wheel_contacts(poses, 4.0, ROBOT, ground="pose", **on)
    b = future_wheel_contacts(poses, 4.0, ROBOT, ground="flat", **on)
    np.testing.assert_allclose(a.points_world, b.points_world, atol=1e-9)

    # the cells' centres differ the same way
    cells_p = ground_cell_patches(poses, 0.0, ROBOT, np.eye(4), ground="pose", wheels=["fl"])
    cells_f = ground_cell_patches(poses, 0.0, ROBOT, np.eye(4), ground="flat", wheels=["fl"])
    np.testing.assert_allclose(cells_f.center_world[:, 2], 0.0, atol=1e-12)
    np.testing.assert_allclose(cells_p.center_world[:, :2], cells_f.center_world[:, :2])
    assert cells_p.center_world[-1, 2] > 0.5


# --------------------------------------------------------------------------- patches


def test_cells_on_a_straight_drive_have_hand_computed_centres_and_crossings():
    yaw, v = 0.7, 0.5
    poses = _straight_poses(speed_m_s=v, yaw=yaw, start=(1.0, 2.0, 0.0))
    T_base_cam = _T_base_cam(0.55, 25.0, 0.18)
    t_f = 2.0
    cells = ground_cell_patches(
        poses, t_f, ROBOT, T_base_cam, cell_m=0.3, lookahead_m=3.0, wheels=["fl"], frame_index=7
    )
    assert len(cells) == 10
    s0 = 0.3 * np.arange(10)
    T_f = _pose_matrix(
        np.array([1.0, 2.0, 0.0]) + v * t_f * np.array([np.cos(yaw), np.sin(yaw), 0]), yaw
    )
    local = np.column_stack([ROBOT.wheelbase_m / 2 + s0 + 0.15, np.full(10, 0.2), np.zeros(10)])
    centres = local @ T_f[:3, :3].T + T_f[:3, 3]
    np.testing.assert_allclose(cells.center_world, centres, atol=1e-9)
    np.testing.assert_allclose(cells.t_center, t_f + (s0 + 0.15) / v, atol=1e-9)
    # front-left wheel enters at the near edge; rear-left wheel leaves at the far edge
    np.testing.assert_allclose(cells.t_enter, t_f + s0 / v, atol=1e-9)
    np.testing.assert_allclose(cells.t_exit, t_f + (s0 + 0.3 + ROBOT.wheelbase_m) / v, atol=1e-9)
    np.testing.assert_allclose(cells.heading_rad, yaw)
    cam_pos = (T_f @ T_base_cam)[:3, 3]
    np.testing.assert_allclose(cells.camera_distance_m, np.linalg.norm(centres - cam_pos, axis=1))
    assert cells.frame_index.tolist() == [7] * 10 and cells.wheel.tolist() == [0] * 10
    np.testing.assert_allclose(cells.size_m, [[0.3, 0.3]] * 10)


def test_crossing_interval_spans_a_stop_on_the_cell():
    t = np.arange(0, 10.0 + 1e-9, 0.02)
    x = np.where(t < 2.0, 0.5 * t, np.where(t < 4.0, 1.0, 1.0 + 0.5 * (t - 4.0)))
    poses = PoseTrack(t, np.column_stack([x, 0 * t, 0 * t]), np.tile([1.0, 0, 0, 0], (t.size, 1)))
    cells = ground_cell_patches(
        poses, 0.0, ROBOT, np.eye(4), cell_m=0.3, lookahead_m=1.8, wheels=["fl"]
    )
    # the fl wheel stops at x = 1 + wheelbase / 2, in the cell [0.9, 1.2] along its path
    k = 3
    assert cells.t_enter[k] == pytest.approx(0.9 / 0.5)
    assert cells.t_exit[k] == pytest.approx(4.0 + (1.2 + ROBOT.wheelbase_m - 1.0) / 0.5)


def _render_ground(cam: PinholeCamera, T_world_cam: np.ndarray, T_world_base: np.ndarray):
    """Ray-cast every pixel onto the world z = 0 plane and colour it in base coordinates.

    Red: the left wheel track (|y - track/2| < wheel_width/2); green 40 per m of x; blue
    128 + 150 per m of y. Rays from ``cv2.undistortPoints`` (an independent inverse lens).
    """
    u, v = np.meshgrid(np.arange(cam.width), np.arange(cam.height))
    pix = np.stack([u.ravel(), v.ravel()], axis=-1).astype(np.float64)
    D = np.zeros(5) if cam.D is None else cam.D
    xy = cv2.undistortPoints(pix.reshape(-1, 1, 2), cam.K, D, criteria=(3, 50, 1e-12))
    rays = np.column_stack([xy.reshape(-1, 2), np.ones(pix.shape[0])]) @ T_world_cam[:3, :3].T
    o = T_world_cam[:3, 3]
    lam = -o[2] / rays[:, 2]
    hit = o + lam[:, None] * rays
    b = (hit - T_world_base[:3, 3]) @ T_world_base[:3, :3]
    sky = lam <= 0
    rgb = np.zeros((pix.shape[0], 3))
    rgb[:, 0] = np.where(np.abs(b[:, 1] - ROBOT.track_m / 2) < ROBOT.wheel_width_m / 2, 255, 0)
    rgb[:, 1] = np.clip(40.0 * b[:, 0], 0, 255)
    rgb[:, 2] = np.clip(128.0 + 150.0 * b[:, 1], 0, 255)
    rgb[sky] = 0
    return np.rint(rgb).astype(np.uint8).reshape(cam.height, cam.width, 3)


def _painted_drive(distortion=None):
    """(cam, poses, T_base_cam, T_world_cam, T_world_base, frame): a 320 x 240 camera on a
    robot driving at yaw 0.7 from (1, 2), its first frame ray-cast by :func:`_render_ground`."""
    base = PinholeCamera.from_fovy(60.0, 320, 240)
    cam = PinholeCamera(K=base.K, width=320, height=240, D=distortion)
    yaw, start = 0.7, (1.0, 2.0, 0.0)
    poses = _straight_poses(yaw=yaw, start=start)
    T_base_cam = _T_base_cam(0.55, 25.0, 0.18)
    T_world_cam = camera_pose(poses, 0.0, T_base_cam)
    T_world_base = _pose_matrix(np.array(start), yaw)
    frame = _render_ground(cam, T_world_cam, T_world_base)
    return cam, poses, T_base_cam, T_world_cam, T_world_base, frame


@pytest.mark.parametrize("distortion", [None, D_STRONG * 0.5], ids=["pinhole", "plumb_bob"])
def test_rectified_patches_of_a_painted_wheel_track_land_where_expected(distortion):
    cam, poses, T_base_cam, T_world_cam, T_world_base, frame = _painted_drive(distortion)

    rois = wheel_track_patches(poses, 0.0, ROBOT, T_base_cam, start_m=0.6, length_m=0.3, count=3)
    assert rois.wheel.tolist() == [0, 0, 0, 1, 1, 1]  # fl, fr
    r = rectify_patches(frame, rois, cam, T_world_cam, size_px=(64, 64))
    assert r.images.shape == (6, 64, 64, 3) and r.images.dtype == np.uint8
    assert r.valid.all() and np.all(r.in_image_fraction == 1.0)
    red = r.images[..., 0].reshape(6, -1) / 255.0
    assert np.all(red[:3].mean(axis=1) > 0.9)  # the left ROIs lie on the painted track
    assert np.all(red[3:].mean(axis=1) < 0.01)  # the right ones beside it do not

    cells = ground_cell_patches(poses, 0.0, ROBOT, T_base_cam, cell_m=0.3, lookahead_m=4.0)
    rc = rectify_patches(frame, cells, cam, T_world_cam, size_px=(60, 60))
    # valid <=> all four corners project inside the image (plain pinhole check here)
    corners = cells.corners_world().reshape(-1, 3)
    T_cam_world = np.linalg.inv(T_world_cam)
    pc = corners @ T_cam_world[:3, :3].T + T_cam_world[:3, 3]
    uv, front = cam.project(pc)
    ok = (front & cam.in_image(uv)).reshape(-1, 4).all(axis=1)
    np.testing.assert_array_equal(rc.valid, ok)
    assert 0 < rc.valid.sum() < len(cells)
    assert rc.in_image_fraction[0] < 1.0 and rc.in_image_fraction[~rc.valid].max() < 1.0
    # a 0.3 m cell on the left track: the 0.09 m stripe fills its middle 30 % of columns
    left = rc.valid & (cells.wheel == 0)
    red_cols = (rc.images[left, :, :, 0] > 127).mean(axis=1)  # (n, 60) per column
    np.testing.assert_allclose(red_cols.mean(axis=1), 0.3, atol=0.04)
    assert np.all(red_cols[:, 28:32] == 1.0) and np.all(red_cols[:, :15] == 0.0)
    # green and blue encode base x and y: rows run far -> near, columns left -> right
    grid = cells.grid_world((60, 60))[rc.valid]
    gb = (grid - T_world_base[:3, 3]) @ T_world_base[:3, :3]
    img = rc.images[rc.valid].astype(np.float64)
    err_g = np.abs(img[..., 1] - 40.0 * gb[..., 0])
    err_b = np.abs(img[..., 2] - (128.0 + 150.0 * gb[..., 1]))
    assert np.median(err_g) < 0.5 and np.median(err_b) < 0.6
    assert np.percentile(err_g, 99) < 1.5 and np.percentile(err_b, 99) < 2.0
    assert np.all(img[:, 0, :, 1].mean(axis=1) > img[:, -1, :, 1].mean(axis=1))
    assert np.all(img[:, :, 0, 2].mean(axis=1) > img[:, :, -1, 2].mean(axis=1))


# ------------------------------------------------------------------------- bad input


def test_bad_inputs_raise_value_errors_naming_the_argument():
    t = np.arange(10) * 0.1
    p = np.zeros((10, 3))
    q = np.tile([1.0, 0, 0, 0], (10, 1))
    with pytest.raises(ValueError, match="positions"):
        PoseTrack(t, np.zeros((10, 2)), q)
    with pytest.raises(ValueError, match="quats"):
        PoseTrack(t, p, q[:9])
    with pytest.raises(ValueError, match=r"t not strictly increasing .* index 5"):
        PoseTrack(np.r_[t[:5], t[4], t[6:]], p, q)
    with pytest.raises(ValueError, match="t must be"):
        PoseTrack(t.reshape(2, 5), p, q)
    with pytest.raises(ValueError, match="positions has 1 non-finite"):
        PoseTrack(t, np.where(np.arange(10)[:, None] == 3, np.nan, p), q)
    poses = PoseTrack(t, p, q)
    with pytest.raises(ValueError, match="t_frame"):
        future_wheel_contacts(poses, 5.0, ROBOT)
    with pytest.raises(ValueError, match="ground"):
        future_wheel_contacts(poses, 0.0, ROBOT, ground="bumpy")
    with pytest.raises(ValueError, match="step_m"):
        future_wheel_contacts(poses, 0.0, ROBOT, step_m=0.0)
    with pytest.raises(ValueError, match="wheels"):
        future_wheel_contacts(poses, 0.0, ROBOT, wheels=["front"])
    with pytest.raises(ValueError, match="T_base_cam"):
        ground_cell_patches(poses, 0.0, ROBOT, np.eye(3))
    with pytest.raises(ValueError, match="'track_m' missing"):
        RobotGeometry.from_robot({"name": "r", "wheelbase_m": 0.3, "wheel_width_m": 0.1})
    with pytest.raises(ValueError, match="wheel_width_m"):
        RobotGeometry(track_m=0.4, wheelbase_m=0.3, wheel_width_m=-1.0)
    good = {"width": 32, "height": 24, "K": np.eye(3).tolist(), "D": [0.0] * 5}
    for field, bad in [("K", None), ("width", None), ("D", [0.1, 0.2]), ("height", 2.5)]:
        cal = dict(good)
        if bad is None:
            del cal[field]
        else:
            cal[field] = bad
        with pytest.raises(ValueError, match=f"'{field}'"):
            PinholeCamera.from_calibration(cal)
    with pytest.raises(ValueError, match="distortion_model"):
        PinholeCamera.from_calibration({**good, "distortion_model": "fisheye"})
    cam = PinholeCamera.from_calibration(good)
    with pytest.raises(ValueError, match="depth"):
        project_points(np.zeros((2, 3)), cam, np.eye(4), depth=np.zeros((24, 31)))
    with pytest.raises(ValueError, match="points_world"):
        project_points(np.zeros((2, 2)), cam, np.eye(4))
    with pytest.raises(ValueError, match="image"):
        rectify_patches(
            np.zeros((10, 10, 3), np.uint8),
            ground_cell_patches(poses, 0.0, ROBOT, np.eye(4)),
            cam,
            np.eye(4),
        )


def test_a_patch_grown_by_a_margin_samples_the_ground_around_it_and_fills_what_is_out_of_view():
    cam, poses, T_base_cam, T_world_cam, T_world_base, frame = _painted_drive()
    cells = ground_cell_patches(poses, 0.0, ROBOT, T_base_cam, cell_m=0.3, lookahead_m=4.0)
    core, m, fill = 40, 12, (7, 11, 13)
    grown = cells.with_margin((core, core), m)
    r = rectify_patches(frame, grown, cam, T_world_cam, size_px=(core + 2 * m,) * 2,
                        border_value=fill)  # fmt: skip
    side = core + 2 * m
    # every pixel's ground by hand: (side - 1) / 2 - i pixels of 0.3 m / 40 px from the
    # centre, forward (rows, far edge first) and left (columns)
    off = ((side - 1) / 2 - np.arange(side)) * 0.3 / core
    fwd = cells.R_world_patch[:, None, None, :, 0] * off[None, :, None, None]
    left = cells.R_world_patch[:, None, None, :, 1] * off[None, None, :, None]
    world = cells.center_world[:, None, None, :] + fwd + left  # (P, side, side, 3)
    T_cam_world = np.linalg.inv(T_world_cam)
    pc = world.reshape(-1, 3) @ T_cam_world[:3, :3].T + T_cam_world[:3, 3]
    uv, front = cam.project(pc)
    seen = (front & cam.in_image(uv)).reshape(world.shape[:3])
    inner = (front & (uv[:, 0] > 1) & (uv[:, 0] < cam.width - 2) & (uv[:, 1] > 1)
             & (uv[:, 1] < cam.height - 2)).reshape(world.shape[:3])  # fmt: skip
    assert inner.sum() > 1000 and (~seen).sum() > 1000  # the near cells' margins leave the view
    b = (world - T_world_base[:3, 3]) @ T_world_base[:3, :3]
    img = r.images.astype(np.float64)
    err_g = np.abs(img[..., 1] - np.clip(40.0 * b[..., 0], 0, 255))[inner]
    err_b = np.abs(img[..., 2] - np.clip(128.0 + 150.0 * b[..., 1], 0, 255))[inner]
    assert np.percentile(err_g, 99) < 1.5 and np.percentile(err_b, 99) < 2.0
    assert (r.images[~seen] == np.array(fill, np.uint8)).all()
    # the inside of the grown patch is the patch cut at its own size
    alone = rectify_patches(frame, cells, cam, T_world_cam, size_px=(core, core))
    both = inner[:, m:-m, m:-m]  # (at the image edge the two blend in their own fill)
    diff = np.abs(r.images[:, m:-m, m:-m].astype(int) - alone.images.astype(int))[both]
    assert diff.max() <= 1
    with pytest.raises(ValueError, match="margin_px must be >= 0"):
        cells.with_margin((core, core), -1)
