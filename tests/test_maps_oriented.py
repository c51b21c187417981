"""Oriented traversability maps: dense = patchwise, geometry, errors, real heightmaps."""

import json

import cv2
import numpy as np
import pytest
import torch

from trav_nets.export import HeightmapPatchPredictor, predictor_meta
from trav_nets.maps import oriented_traversability_maps
from trav_nets.maps.heightmap_io import load_heightmap_image
from trav_nets.maps.render import hillshade, save_map_outputs
from trav_nets.tasks import HeightmapTraversabilityTask

S, RES = 24, 0.04


class PatchOnly(torch.nn.Module):
    """The same predictor without its dense method: forces the patch-by-patch path."""

    def __init__(self, p):
        super().__init__()
        self.p = p

    def forward(self, x):
        return self.p(x)


class FrontRise(torch.nn.Module):
    """Probe scorer: P = sigmoid(k * (mean height of the front columns - 0.05 m)), rotated to logit sign."""

    def forward(self, h):
        return torch.sigmoid(40 * (0.05 - h[:, 0, :, -4:].mean(dim=(1, 2))))

    @torch.jit.export
    def dense(self, h):
        raise RuntimeError("not used")


def cnn_predictor():
    torch.manual_seed(1)
    task = HeightmapTraversabilityTask(patch_size=S, resolution_m=RES).eval()
    return task.build_predictor(json.dumps(predictor_meta(task.build_predictor())))


def terrain(n=90, seed=0):
    rng = np.random.default_rng(seed)
    h = np.cumsum(np.cumsum(rng.normal(size=(n, n)), 0), 1)
    return (h / np.abs(h).max() * 0.3).astype(np.float32)


def test_dense_map_equals_patch_by_patch():
    p = cnn_predictor()
    h = terrain()
    a = oriented_traversability_maps(p, h, RES, (1.0, -2.0), headings=3)
    b = oriented_traversability_maps(
        PatchOnly(p),
        h,
        RES,
        (1.0, -2.0),
        headings=3,
        meta={"patch_size": S, "resolution_m": RES, "dense_stride": 4},
    )
    assert a.probability.shape == b.probability.shape == (3, 23, 23)
    assert np.array_equal(np.isnan(a.probability), np.isnan(b.probability))
    np.testing.assert_allclose(a.probability, b.probability, atol=1e-5, equal_nan=True)
    assert np.isfinite(a.probability).mean() > 0.3
    np.testing.assert_allclose(a.minimum, np.nanmin(a.probability, axis=0), equal_nan=True)


def test_map_geometry_wall_blocks_only_headings_that_face_it():
    """A wall along x = 2 m: a robot west of it facing east (0 rad) is blocked, facing west is not."""
    n = 100
    h = np.zeros((n, n), np.float32)
    h[:, 50:] = 0.3  # x >= 2.0 m
    pred = HeightmapPatchPredictor(FrontRise(), S, RES, 4, "{}")
    maps = oriented_traversability_maps(
        PatchOnly(pred),
        h,
        RES,
        (0.0, 0.0),
        headings=[0.0, np.pi],
        meta={"patch_size": S, "resolution_m": RES, "dense_stride": 4},
    )
    res = maps.resolution_m
    j = int(
        round(1.7 / res)
    )  # 0.3 m west of the wall: the front columns (0.3..0.46 m ahead) are on it
    i = int(round(2.0 / res))
    assert maps.probability[0, i, j] < 0.1  # east: wall ahead
    assert maps.probability[1, i, j] > 0.85  # west: open ground ahead (sigmoid(2) = 0.88)
    jw = int(round(2.3 / res))  # on the wall, facing west: it drops ahead (front lower than centre)
    assert maps.probability[1, i, jw] > 0.9


def test_map_errors_name_the_problem():
    p = cnn_predictor()
    with pytest.raises(ValueError, match="smaller than one patch"):
        oriented_traversability_maps(p, np.zeros((20, 20), np.float32), RES)
    h = terrain()
    h[5, 5] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        oriented_traversability_maps(p, h, RES)
    with pytest.raises(ValueError, match="2-D"):
        oriented_traversability_maps(p, np.zeros((2, 60, 60), np.float32), RES)


def test_heightmap_png_round_trip_and_outputs(tmp_path):
    h = terrain(120)
    img = np.round((h - h.min()) / (h.max() - h.min()) * 65535).astype(np.uint16)
    path = tmp_path / "map.png"
    cv2.imwrite(str(path), img[::-1])  # image row 0 = north (+y) edge
    heights, res = load_heightmap_image(path, size_m=4.8, height_range_m=2.0)
    assert res == pytest.approx(0.04)
    np.testing.assert_allclose(heights, img.astype(np.float32) / 65535 * 2.0, atol=1e-6)
    with pytest.raises(ValueError, match="size_m"):
        load_heightmap_image(path)
    maps = oriented_traversability_maps(cnn_predictor(), heights, res, headings=2)
    files = save_map_outputs(heights, res, (0.0, 0.0), maps, tmp_path / "out", "map")
    assert all(f.is_file() and f.stat().st_size > 0 for f in files)
    z = np.load(files[0])
    assert z["probability"].shape[0] == 2 and z["minimum"].shape == z["probability"].shape[1:]
    shade = hillshade(heights, res)
    assert shade.shape == heights.shape and shade.min() >= 0 and shade.max() <= 1


def test_real_heightmaps_load(shared_heightmaps):
    heights, res = load_heightmap_image(shared_heightmaps / "gravelpit1.png")
    assert heights.shape == (513, 513) and res == pytest.approx(10.0 / 513)
    assert heights.min() >= 0 and heights.max() <= 3.0


def test_patch_offset_shifts_the_map_along_the_heading():
    """A predictor whose patch lies d ahead answers at x what a centred one answers at x + d."""
    centred = cnn_predictor()
    ahead = HeightmapPatchPredictor(
        centred.scorer, S, RES, centred.stride, centred.meta_json, patch_offset_m=0.0
    )
    out_res = RES * centred.stride
    ahead.patch_offset_m = 3 * out_res  # three output cells ahead
    h = terrain(n=120, seed=4)
    for yaw, shift in ((0.0, (0, 3)), (np.pi / 2, (3, 0))):  # east: +columns, north: +rows
        a = oriented_traversability_maps(centred, h, RES, headings=[yaw]).probability[0]
        b = oriented_traversability_maps(ahead, h, RES, headings=[yaw]).probability[0]
        di, dj = shift
        ref = a[di:, dj:]
        got = b[: b.shape[0] - di, : b.shape[1] - dj]
        known = np.isfinite(ref) & np.isfinite(got)
        assert known.sum() > 100
        np.testing.assert_allclose(got[known], ref[known], atol=1e-4)
    # the offset is read from meta.json when the module has no attribute (a .pt2)
    assert predictor_meta(ahead)["patch_offset_m"] == pytest.approx(3 * out_res)
