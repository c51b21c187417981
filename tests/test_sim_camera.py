"""Camera geometry of the simulated recordings, checked against the pinhole model:
markers project where the recording's K and T_world_cam say, depth on flat ground equals
the ray-plane intersection, the texture is not mirrored, vegetation shows in depth."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest

from trav_nets.geometry import invert_transform
from trav_nets.recordings import open_recording
from trav_nets.sim import (
    Lighting,
    Obstacle,
    Rover,
    build_model,
    generate_world,
    load_robot_config,
    load_world_config,
    simulate_recording,
)
from trav_nets.sim.render import Camera

MARKERS = [
    (-6.0, 0.3, 0.04),
    (-5.5, -0.5, 0.04),
    (-4.8, 0.9, 0.06),
]  # x, y, radius: on the road strip


@pytest.fixture(scope="module")
def flat_world():
    cfg = load_world_config("flat_test")
    cfg["size_m"] = [20.0, 6.0]
    return generate_world(cfg, seed=3)


def _marker(x, y, r, z0):
    return Obstacle(
        kind="sphere",
        pos=(x, y, z0 + r),
        size=(r, 0.0, 0.0),
        yaw=0.0,
        rigid=False,
        rgba=(1.0, 0.0, 0.0, 1.0),
        label="marker",
    )


@pytest.fixture(scope="module")
def marker_recording(flat_world, tmp_path_factory):
    z0 = float(flat_world.height_at(-6.0, 0.0))
    world = dataclasses.replace(flat_world, obstacles=[_marker(x, y, r, z0) for x, y, r in MARKERS])
    out = tmp_path_factory.mktemp("cam")
    path = simulate_recording(
        out,
        0,
        seed=1,
        world=world,
        robot="pioneer3at",
        driver={
            "type": "goal_seeking",
            "start_pose": [-8.8, 0.0, 0.0],
            "goal_distance_m": 2.5,
            "speed_m_s": 0.3,
        },
        duration_s=3.0,
        camera=True,
        lighting="uniform",
    )
    return open_recording(path)


def _red_blobs(rgb):
    r, g, b = (rgb[..., i].astype(int) for i in range(3))
    return (r > 90) & (r > 2 * g + 20) & (r > 2 * b + 20)


def test_markers_project_within_two_pixels(marker_recording):
    rec = marker_recording
    cam = rec.camera
    errors = []
    for frame in rec.frames:
        rgb = frame.rgb()
        mask = _red_blobs(rgb)
        _, _, stats, centroids = cv2.connectedComponentsWithStats(
            mask.astype(np.uint8), connectivity=8
        )
        T_world_cam = rec.T_world_cam(frame.t)
        obstacles = _truth_obstacles(rec)
        for ob in obstacles:
            uv, front = cam.project_world(T_world_cam, np.array(ob["pos"])[None])
            u, v = uv[0]
            if not front[0] or not (20 < u < cam.width - 20 and 20 < v < cam.height - 20):
                continue
            # The blob of this marker: the red connected component nearest the prediction.
            dist = np.hypot(centroids[1:, 0] - u, centroids[1:, 1] - v)
            assert dist.size and dist.min() < 10, (
                f"frame {frame.index}: marker at {ob['pos']} not seen near ({u:.1f}, {v:.1f})"
            )
            k = int(np.argmin(dist)) + 1
            assert stats[k, cv2.CC_STAT_AREA] > 5
            errors.append(float(dist[k - 1]))
    assert len(errors) >= 10
    assert max(errors) < 2.0, errors


def _truth_obstacles(rec):
    import json

    return json.loads((rec.path / "truth" / "world.json").read_text())["obstacles"]


def test_depth_on_flat_ground_matches_ray_plane_intersection(marker_recording):
    rec = marker_recording
    cam = rec.camera
    rays = cam.rays().reshape(-1, 3)  # camera frame, z = 1
    markers = _truth_obstacles(rec)
    for frame in rec.frames[:: max(1, len(rec.frames) // 4)]:
        depth = frame.depth().reshape(-1)
        T = rec.T_world_cam(frame.t)
        dirs = rays @ T[:3, :3].T
        origin = T[:3, 3]
        ground_z = float(np.mean(rec.truth.heights_macro))
        t_hit = (ground_z - origin[2]) / np.where(dirs[:, 2] < -1e-6, dirs[:, 2], np.nan)
        hit = origin + t_hit[:, None] * dirs
        truth = rec.truth
        lo = np.asarray(truth.origin_xy) + 0.5
        hi = (
            np.asarray(truth.origin_xy)
            + (np.array(truth.heights.shape[::-1]) - 1) * truth.resolution_m
            - 0.5
        )
        inside = np.all((hit[:, :2] > lo) & (hit[:, :2] < hi), axis=1)
        ok = np.isfinite(t_hit) & (t_hit < 12.0) & (depth > 0) & inside
        # Flat ground: the smooth classes (grass and gravel carry centimetres of roughness).
        names = {int(k): v for k, v in truth.classes.items()}
        cls = np.full(ok.shape, -1)
        cls[ok] = truth.class_at(hit[ok, 0], hit[ok, 1])
        ok &= np.isin(cls, [k for k, v in names.items() if v in ("road", "concrete")])
        for ob in markers:  # leave out pixels that look at a marker
            ok &= (
                np.linalg.norm(hit[:, :2] - np.array(ob["pos"][:2]), axis=1)
                > 3 * ob["size"][0] + 0.1
            )
        assert ok.sum() > 0.2 * ok.size
        rel = np.abs(depth[ok] - t_hit[ok]) / t_hit[ok]
        assert np.percentile(rel, 99) < 0.01, np.percentile(rel, [50, 99, 100])


def test_vegetation_is_seen_by_depth(marker_recording):
    """The markers are non-colliding geoms: depth must see them in front of the ground."""
    rec = marker_recording
    cam = rec.camera
    frame = rec.frames[0]
    depth = frame.depth()
    T = rec.T_world_cam(frame.t)
    seen = 0
    for ob in _truth_obstacles(rec):
        p_cam = invert_transform(T) @ np.array([*ob["pos"], 1.0])
        uv, front = cam.project_world(T, np.array(ob["pos"])[None])
        u, v = np.rint(uv[0]).astype(int)
        if front[0] and 0 <= u < cam.width and 0 <= v < cam.height:
            # Depth at the sphere's centre pixel: its front surface, z minus about one radius.
            assert depth[v, u] == pytest.approx(p_cam[2] - ob["size"][0], abs=0.02)
            seen += 1
    assert seen >= 2


def test_texture_is_not_mirrored(flat_world):
    """North (+y) is the robot's left when it heads east: a texture that is blue in the
    north half and red in the south half must show blue on the left of the image."""
    robot = load_robot_config("pioneer3at")
    tex = np.zeros_like(flat_world.texture)
    half = tex.shape[0] // 2
    tex[:half] = (200, 30, 30)  # rows from the south edge: red
    tex[half:] = (30, 30, 200)  # north: blue
    world = dataclasses.replace(flat_world, texture=tex, obstacles=[])
    built = build_model(world, robot, Lighting("uniform"))
    rover = Rover(built, world)
    rover.place(-5.0, 0.0, 0.0)
    cam = Camera(built, rover.data, 64, 48, depth=False, rng=np.random.default_rng(0))
    rgb, _ = cam.render()
    cam.close()
    bottom = rgb[30:, :]
    left, right = bottom[:, :24].reshape(-1, 3).mean(0), bottom[:, 40:].reshape(-1, 3).mean(0)
    assert left[2] > left[0] + 50, left
    assert right[0] > right[2] + 50, right
