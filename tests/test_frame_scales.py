"""Distance-matched frames (trav_nets.export.frame_scales and TerrainImagePredictor with
``frame_scales``): the flat-ground plan of a pitched camera against its closed form, the
banded reading against the net run on each band's enlarged crop, export and input checks."""

import json
import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from trav_nets.export import (
    FrameBand,
    FrameScales,
    TerrainImagePredictor,
    example_frames,
    export_predictor,
    frame_plan,
    load_predictor,
    predictor_meta,
    read_camera,
)
from trav_nets.geometry.camera import PinholeCamera
from trav_nets.nets import PatchCNN

PITCH = math.radians(15.0)
HEIGHT_M = 0.55
F_PX = 200.0
W, H = 160, 120
PX_PER_M = 64 / 0.3


def camera_and_pose(pitch: float = PITCH, height: float = HEIGHT_M):
    """A 160 x 120 camera looking along the base's +x, pitched down by ``pitch``, ``height``
    above the ground (optical frame: x right, y down, z forward)."""
    K = np.array([[F_PX, 0, (W - 1) / 2], [0, F_PX, (H - 1) / 2], [0, 0, 1.0]])
    s, c = math.sin(pitch), math.cos(pitch)
    T = np.eye(4)
    T[:3, 0] = [0, -1, 0]  # image right = the base's -y
    T[:3, 1] = [-s, 0, -c]  # image down
    T[:3, 2] = [c, 0, -s]  # optical axis, pitched down
    T[:3, 3] = [0.2, 0, height]
    return PinholeCamera(K=K, width=W, height=H), T


def closed_form_depth(v: np.ndarray, pitch: float = PITCH, height: float = HEIGHT_M):
    """Optical depth at which row v's rays meet the ground: h / (sin p + (v - cy) / f cos p)."""
    den = math.sin(pitch) + (v - (H - 1) / 2) / F_PX * math.cos(pitch)
    return np.where(den > 0, height / np.where(den > 0, den, 1), np.inf)


def test_ground_depth_per_row_is_the_closed_form_of_a_pitched_camera():
    from trav_nets.export.frame_scales import ground_depth_per_row

    camera, T = camera_and_pose()
    depth = ground_depth_per_row(camera, T)
    want = closed_form_depth(np.arange(H))
    horizon = (H - 1) / 2 - F_PX * math.tan(PITCH)  # row of the horizon: 5.9
    assert np.all(np.isinf(depth[: math.floor(horizon) + 1]))
    ground = np.isfinite(want)
    np.testing.assert_allclose(depth[ground], want[ground], rtol=1e-9)
    assert depth[-1] == pytest.approx(
        HEIGHT_M / math.sin(PITCH + math.atan(59.5 / F_PX)) * math.cos(math.atan(59.5 / F_PX))
    )


def test_each_row_gets_the_factor_nearest_in_log_scale_to_the_training_scale_match():
    camera, T = camera_and_pose()
    plan = frame_plan(camera, T, PX_PER_M, (1, 2, 3), context_px=36, min_side_px=64)
    depth = closed_form_depth(np.arange(H))
    # by hand: the scale across the image is f / Z px per metre; the factor that makes it
    # the training scale is PX_PER_M * Z / f; boundaries sqrt(2) and sqrt(6) in log scale
    want = PX_PER_M * depth / F_PX
    expected = np.where(want < math.sqrt(2), 1.0, np.where(want < math.sqrt(6), 2.0, 3.0))
    expected[~np.isfinite(depth)] = 1.0  # above the horizon: the smallest
    got = np.empty(H)
    rows = 0
    for b in plan.bands:
        assert b.row_start == rows  # the bands cover the rows in order
        got[b.row_start : b.row_end] = b.factor
        rows = b.row_end
        # the band's crop: its rows with ceil(36 / factor) rows of context, inside the frame,
        # at least 64 rows once enlarged, starting on a multiple of the stride (8)
        margin = math.ceil(36 / b.factor)
        assert b.crop_start % 8 == 0
        assert b.crop_start <= max(0, b.row_start - margin)
        assert b.crop_end >= min(H, b.row_end + margin)
        assert (b.crop_end - b.crop_start) * b.factor >= 64 or (b.crop_start, b.crop_end) == (0, H)
    assert rows == H
    np.testing.assert_array_equal(got, expected)
    assert [b.factor for b in plan.bands] == [1.0, 3.0, 2.0, 1.0]  # sky, far, middle, near
    read = sum((b.crop_end - b.crop_start) * b.factor**2 for b in plan.bands)
    assert plan.relative_cost() == pytest.approx(read / H)


def test_factor_levels_and_plan_bands_on_a_hand_made_depth_column():
    from trav_nets.export.frame_scales import factor_levels, plan_bands

    # px_per_m * Z / fx with fx = px_per_m: the wanted factor is Z itself; log boundaries
    # sqrt(2) = 1.414 and sqrt(6) = 2.449; no depth (inf) and Z < 1 (clamped to 1) -> x1
    depth = np.array([np.inf, 0.5, 1.0, 1.41, 1.42, 2.44, 2.46, 9.0, np.nan])
    np.testing.assert_array_equal(
        factor_levels(depth, 100.0, 100.0, (1.0, 2.0, 3.0)), [0, 0, 0, 0, 1, 1, 2, 2, 0]
    )
    # rows 0-9 x1, 10-29 x3, 30-49 x2, 50-95 x1; 36 rows of net input as context
    level = np.array([0] * 10 + [2] * 20 + [1] * 20 + [0] * 46)
    bands = [b.as_tuple() for b in plan_bands(level, (1.0, 2.0, 3.0), 36, 64, 8)]
    assert bands == [
        (0, 10, 0, 64, 1.0),  # rows 0-46 with context, widened to 64 rows
        (10, 30, 0, 42, 3.0),  # 12 rows of context each side: rows -2..42 -> 0..42
        (30, 50, 8, 68, 2.0),  # 18 rows: 12..68, started on a multiple of 8
        (50, 96, 8, 96, 1.0),  # 36 rows: 14..96 -> 8..96
    ]


def test_median_depth_per_row_skips_pixels_without_depth_and_outside_the_mask():
    from trav_nets.export.frame_scales import median_depth_per_row

    depth = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 3.0], [2.0, 4.0, 9.0]])
    np.testing.assert_array_equal(median_depth_per_row(depth), [np.inf, 2.0, 4.0])
    mask = np.array([[True] * 3, [True, True, False], [True, True, False]])
    np.testing.assert_array_equal(median_depth_per_row(depth, mask), [np.inf, 1.0, 3.0])


def test_a_camera_looking_straight_down_at_the_training_scale_is_read_once_at_x1():
    camera, T = camera_and_pose(pitch=math.pi / 2, height=F_PX / PX_PER_M)  # f / Z = px/m
    plan = frame_plan(camera, T, PX_PER_M)
    assert [b.as_tuple() for b in plan.bands] == [(0, H, 0, H, 1.0)]


@pytest.mark.parametrize(
    "bands,match",
    [
        ([(0, 50, 0, 60, 1.0), (60, 120, 40, 120, 1.0)], "cover rows"),
        ([(0, 120, 0, 130, 1.0)], "reads outside"),
        ([(0, 120, 0, 120, 0.5)], "factor must be >= 1"),
        ([(0, 100, 0, 100, 1.0)], "end at row 100"),
    ],
)
def test_a_plan_whose_bands_do_not_tile_the_frame_is_refused(bands, match):
    with pytest.raises(ValueError, match=match):
        FrameScales(H, W, tuple(FrameBand(*b) for b in bands), (1.0,), PX_PER_M, (1.0,) * H)


@pytest.mark.parametrize(
    "factors,match",
    [
        ((0.5, 1), r"frame_factors=\[0.5, 1\]: expected finite factors >= 1"),
        (2, r"frame_factors=2: expected a list of factors >= 1, e.g. \[1,2,3\]"),
        (["x2"], r"frame_factors=\['x2'\]: expected numbers >= 1"),
        ((), r"frame_factors=\[\]: expected finite factors"),
    ],
)
def test_bad_factors_are_refused_naming_the_argument(factors, match):
    camera, T = camera_and_pose()
    with pytest.raises(ValueError, match=match):
        frame_plan(camera, T, PX_PER_M, factors)


def _predictor(plan=None, window=0):
    torch.manual_seed(0)
    net = PatchCNN(3, width=8, class_window=window).eval()
    args = dict(net=net, classes=["a", "b", "c"], cost_mean=1.0, cost_std=2.0,
                cost_unit="m/s^2", speed_normalisation=None, patch_size_px=64,
                patch_size_m=0.3)  # fmt: skip
    plain = TerrainImagePredictor(**args)
    return plain, TerrainImagePredictor(**args, frame_scales=plan)


def _hand_plan(height=96, width=128):
    """Rows 0-15 read x1 from rows 0-63, rows 16-47 x3 from rows 8-63, rows 48-95 x1 from
    rows 24-95."""
    bands = (
        FrameBand(0, 16, 0, 64, 1.0),
        FrameBand(16, 48, 8, 64, 3.0),
        FrameBand(48, height, 24, height, 1.0),
    )
    return FrameScales(height, width, bands, (1.0, 3.0), PX_PER_M, (1.0,) * height)


def test_each_band_equals_the_plain_predictor_on_its_crop_enlarged_by_its_factor():
    plain, matched = _predictor(_hand_plan())
    # values in steps of 9: the 2-D weights of a bilinear x3 enlargement are ninths, so the
    # enlarged crop stays integer and the uint8 one the plain predictor gets is exact
    g = torch.Generator().manual_seed(3)
    frames = (9 * torch.randint(0, 29, (2, 3, 96, 128), generator=g)).to(torch.uint8)
    probs, cost = matched(frames)
    big = F.interpolate(frames[:, :, 8:64].float(), scale_factor=3, mode="bilinear",
                        align_corners=False)  # fmt: skip
    torch.testing.assert_close(big, big.round(), atol=0.01, rtol=0)  # integer, up to float rounding
    ref_probs, ref_cost = plain(big.round().to(torch.uint8))
    # output pixel (y, x) of the x3 band is pixel (3 (y - 8) + 1, 3 x + 1) of its enlarged crop
    rows, cols = 3 * (torch.arange(16, 48) - 8) + 1, 3 * torch.arange(128) + 1
    torch.testing.assert_close(
        probs[:, :, 16:48], ref_probs[:, :, rows][..., cols], atol=2e-5, rtol=0
    )
    # (float rounding: the predictor enlarges the normalised frame, the reference the uint8)
    torch.testing.assert_close(
        cost[:, :, 16:48], ref_cost[:, :, rows][..., cols], atol=1e-4, rtol=0
    )
    # the x1 bands: the plain predictor on rows 0-63 read at rows 0-15, on rows 24-95 at 48-95
    for r0, r1, c0, c1 in ((0, 16, 0, 64), (48, 96, 24, 96)):
        ref_probs, ref_cost = plain(frames[:, :, c0:c1])
        torch.testing.assert_close(
            probs[:, :, r0:r1], ref_probs[:, :, r0 - c0 : r1 - c0], atol=1e-6, rtol=0
        )
        torch.testing.assert_close(
            cost[:, :, r0:r1], ref_cost[:, :, r0 - c0 : r1 - c0], atol=1e-5, rtol=0
        )
    torch.testing.assert_close(probs.sum(1), torch.ones(2, 96, 128))
    # unscaled is the plain predictor, at any size
    for got, want in zip(matched.unscaled(frames[:, :, :70]), plain(frames[:, :, :70])):
        torch.testing.assert_close(got, want, atol=0, rtol=0)


def test_a_band_whose_enlarged_crop_is_smaller_than_one_patch_is_refused():
    bands = (FrameBand(0, 20, 0, 20, 3.0), FrameBand(20, 96, 0, 96, 1.0))
    plan = FrameScales(96, 128, bands, (1.0, 3.0), PX_PER_M, (1.0,) * 96)
    with pytest.raises(
        ValueError, match="band rows 0-20 reads rows 0-20 x3: 60 rows, expected >= 64"
    ):
        _predictor(plan)


@pytest.mark.parametrize("window", [0, 8])
def test_the_near_x1_band_reads_its_rows_as_the_whole_frame_read_at_x1(window):
    """Below its crop's context rows the x1 band of a camera's plan is the plain reading of
    the whole frame: its cells lie on the same rows (the crop starts on a multiple of 8),
    down to the frame's last rows (0.45 m up, its context would start on row 41). The
    context is half the net's receptive field, as the exporter sets it (63 px for the
    window class head's 127)."""
    camera, T = camera_and_pose(height=0.45)
    plain, _ = _predictor(window=window)
    context = (plain.net.receptive_field_px + 1) // 2
    assert context == (36 if window == 0 else 64)
    plan = frame_plan(camera, T, PX_PER_M, (1, 2, 3), context_px=context)
    near = plan.bands[-1]
    assert near.factor == 1 and near.row_end == H
    plain, matched = _predictor(plan, window=window)
    frames = example_frames(2, H, W, seed=6)
    probs, cost = matched(frames)
    ref_probs, ref_cost = plain(frames)
    first = max(near.row_start, near.crop_start + context + 8)  # beyond the crop's top padding
    torch.testing.assert_close(probs[:, :, first:], ref_probs[:, :, first:], atol=1e-5, rtol=0)
    torch.testing.assert_close(cost[:, :, first:], ref_cost[:, :, first:], atol=1e-4, rtol=0)


def _calibration_file(tmp_path, camera, T):
    path = tmp_path / "calibration.json"
    path.write_text(json.dumps({"camera": {"width": camera.width, "height": camera.height,
                                           "K": camera.K.tolist(), "T_base_cam": T.tolist()}}))  # fmt: skip
    return path


def test_a_distance_matched_predictor_exports_and_refuses_other_frame_sizes(tmp_path):
    camera, T = camera_and_pose()
    plain, _ = _predictor()
    matched = plain.matched_to(_calibration_file(tmp_path, camera, T), (1, 2, 3))
    assert matched.frame_scales.calibration == str(tmp_path / "calibration.json")
    matched.meta_json = json.dumps(predictor_meta(matched))
    report = export_predictor(matched, tmp_path)
    assert report["max_abs_diff"]["ts"] <= 1e-4 and report["max_abs_diff"]["pt2"] <= 1e-4
    frames = example_frames(3, H, W, seed=4)
    want = matched(frames)
    other = example_frames(1, 96, 128, seed=5)
    for fmt in ("ts", "pt2"):
        module, meta = load_predictor(report["paths"][fmt])
        fs = meta["frame_scales"]
        assert fs["frame_size"] == [H, W] and meta["input"]["shape"] == ["N", 3, H, W]
        assert [b["factor"] for b in fs["bands"]] == [1.0, 3.0, 2.0, 1.0]
        with torch.no_grad():
            for got, ref in zip(module(frames), want):
                torch.testing.assert_close(got, ref, atol=1e-5, rtol=0)
        # the .ts says what it expected, and so does load_predictor's check of a .pt2
        match = "distance-matched .* 120x160" if fmt == "ts" else r"shape \(N, 3, 120, 160\)"
        with pytest.raises(Exception, match=match):
            module(other)
    program = torch.export.load(report["paths"]["pt2"]).module()
    with pytest.raises(AssertionError, match=r"size\(\)\[2\] == 120"):  # its static size
        program(other)
    ts, _ = load_predictor(report["paths"]["ts"])
    for got, ref in zip(ts.unscaled(other), plain(other)):  # any size through unscaled
        torch.testing.assert_close(got, ref, atol=1e-5, rtol=0)
    with pytest.raises(
        ValueError, match=r"frames: this predictor is distance-matched .* 120x160 .* got 96x128"
    ):
        matched(other)


def test_recordings_with_different_cameras_are_refused_naming_the_field(tmp_path):
    camera, T = camera_and_pose()
    for name, f in (("a", F_PX), ("b", F_PX + 1)):
        (tmp_path / name).mkdir()
        K = camera.K.copy()
        K[0, 0] = f
        _calibration_file(tmp_path / name, PinholeCamera(K=K, width=W, height=H), T)
        (tmp_path / name / "recording.json").write_text("{}")
    with pytest.raises(ValueError, match=r"b/calibration.json has another camera.K"):
        read_camera(tmp_path)
    assert read_camera(tmp_path / "a")[0].K[0, 0] == F_PX
    with pytest.raises(FileNotFoundError, match="frame_calibration=.*nowhere: no such"):
        read_camera(tmp_path / "nowhere")
    with pytest.raises(FileNotFoundError, match="data.recordings_dir=.*nowhere: no such"):
        read_camera(tmp_path / "nowhere", "data.recordings_dir")


def test_a_writer_s_temporary_folder_and_no_distortion_against_zeros_are_the_same_camera(
    tmp_path,
):
    camera, T = camera_and_pose()
    for name, extra in (("a", {}), ("b", {"D": [0.0] * 5, "distortion_model": "plumb_bob"})):
        (tmp_path / name).mkdir()
        path = _calibration_file(tmp_path / name, camera, T)
        data = json.loads(path.read_text())
        data["camera"].update(extra)
        path.write_text(json.dumps(data))
        (tmp_path / name / "recording.json").write_text("{}")
    # an unfinished recording of another camera, as a writer leaves it while writing
    (tmp_path / ".tmp-c").mkdir()
    other = PinholeCamera(K=camera.K * [[2], [2], [1]], width=W, height=H)
    _calibration_file(tmp_path / ".tmp-c", other, T)
    cam, _, source = read_camera(tmp_path)
    np.testing.assert_array_equal(cam.K, camera.K)
    assert source == str(tmp_path / "a" / "calibration.json")
    # a distorted camera is another camera
    data = json.loads((tmp_path / "b" / "calibration.json").read_text())
    data["camera"]["D"] = [0.1, 0, 0, 0, 0]
    (tmp_path / "b" / "calibration.json").write_text(json.dumps(data))
    with pytest.raises(ValueError, match="another camera.D"):
        read_camera(tmp_path)


def test_the_plan_in_meta_json_names_the_camera_it_was_made_for(tmp_path):
    camera, T = camera_and_pose()
    plain, _ = _predictor()
    matched = plain.matched_to(_calibration_file(tmp_path, camera, T))
    meta = predictor_meta(matched)
    cam = meta["frame_scales"]["camera"]
    assert (cam["width"], cam["height"], cam["D"]) == (W, H, None)
    np.testing.assert_allclose(cam["K"], camera.K)
    np.testing.assert_allclose(cam["T_base_cam"], T)
    assert f"H, W = {H}, {W} exactly" in meta["input"]["layout"]
    assert "unscaled" in meta["methods"] and "unscaled" not in predictor_meta(plain)["methods"]
    json.dumps(meta)  # all of it JSON
