"""data=terrain_image: ground patches paired with the vibration felt there, checked against the
hand-built two-class recordings of ``_patch_factory`` (straight drive at a known speed over
a known class boundary, frames ray-cast exactly): the patch's class and colour are those of
its ground, its crossing time follows from the speed, its cost is the amplitude distance of
the IMU samples around that time, and whole worlds go to one split."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest
import torch

from _patch_factory import CLASSES, ROBOT, SPEED_M_S, write_patch_recording, write_patch_recordings
from trav_nets.data_modules import PatchDataModule
from trav_nets.data_modules.patches import (
    PatchSettings,
    ground_class_purity,
    spread_over_distance,
)
from trav_nets.recordings import RecordingError, RecordingWriter, open_recording


@pytest.fixture(scope="module")
def recordings(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("patch_recs")
    write_patch_recordings(out, worlds=4)
    return out


def _dm(recordings: Path, **kwargs) -> PatchDataModule:
    kwargs.setdefault("speed_normalisation", "none")
    kwargs.setdefault("val_worlds", 1)
    kwargs.setdefault("test_worlds", 1)
    dm = PatchDataModule(str(recordings), generate=False, **kwargs)
    dm.setup()
    return dm


def _boundary(name: str) -> float:
    return 2.5 + 0.4 * int(name.split("-")[2])


def test_patches_show_and_are_labelled_with_the_class_of_their_ground(recordings):
    dm = _dm(recordings, target="class")
    d = dm.data
    names = [d["recordings"][i] for i in d["recording"].tolist()]
    x = d["center_world"][:, 0].numpy()
    boundary = np.array([_boundary(n) for n in names])
    expected = (x >= boundary).astype(int)  # grass before the boundary, road after
    clear = np.abs(x - boundary) > 0.3  # the whole 0.3 m cell on one side
    assert clear.sum() > 100
    got = d["terrain_class"].numpy()
    assert d["class_names"] == ["grass", "road"]
    assert (got[clear] == expected[clear]).all()
    colours = np.array([c for c, _ in CLASSES.values()], dtype=np.float64)
    mean_rgb = d["patches"].double().mean(dim=(2, 3)).numpy()
    # the texture averages out over a patch: its mean colour is its class's
    err = np.abs(mean_rgb[clear] - colours[expected[clear]]).max(axis=1)
    assert np.percentile(err, 95) < 8.0, np.percentile(err, 95)


def test_crossing_time_and_cost_match_the_drive_and_the_imu_samples(recordings):
    dm = _dm(recordings)
    d = dm.data
    W = d["window_s"]
    for r, name in enumerate(d["recordings"]):
        sel = (d["recording"] == r).numpy()
        # the cell's front-wheel track: its centre is crossed when the front axle reaches it
        x_c = d["center_world"][sel, 0].numpy()
        t_expected = (x_c - ROBOT["wheelbase_m"] / 2) / SPEED_M_S
        np.testing.assert_allclose(d["t_center"][sel].numpy(), t_expected, atol=1e-6)
        imu = open_recording(recordings / name).stream("imu")
        for t_c, cost in zip(t_expected[:20], d["cost_raw"][sel][:20].tolist()):
            i0 = int(np.ceil((t_c - W / 2) * 100.0 - 1e-6))  # the first sample in the window
            az = imu["az"][i0 : i0 + int(round(W * 100.0))]
            assert cost == pytest.approx(az.max() - az.min(), rel=1e-5)
    # without speed normalisation the target is the raw cost
    assert torch.equal(d["cost"], d["cost_raw"])
    # road shakes 4x grass in these recordings: so do the patches' costs
    cls = d["terrain_class"]
    assert float(d["cost"][cls == 1].mean()) > 3.0 * float(d["cost"][cls == 0].mean())


def test_patches_lie_within_the_distance_limits_spread_over_distance(recordings):
    dm = _dm(recordings, min_distance_m=1.2, max_distance_m=3.0, patches_per_frame=3)
    d = dm.data["distance_m"]
    assert float(d.min()) >= 1.2 and float(d.max()) <= 3.0
    per_frame = torch.unique(dm.data["recording"] * 10_000 + dm.data["frame"], return_counts=True)[
        1
    ]
    assert int(per_frame.max()) <= 3
    assert dm.data["dropped"]["too_far"] > 0 and dm.data["dropped"]["over_per_frame"] > 0


def test_spread_over_distance_picks_nearest_farthest_and_between():
    d = np.array([5.0, 1.0, 3.0, 2.0, 4.0])
    assert spread_over_distance(d, 3).tolist() == [1, 2, 0]  # 1 m, 3 m, 5 m
    assert spread_over_distance(d, 10).tolist() == [1, 3, 2, 4, 0]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_whole_worlds_go_to_one_split_with_both_lightings(recordings, seed):
    dm = _dm(recordings, split_seed=seed)
    names = dm.data["recordings"]
    per = {s: {names[i] for i in dm.split_field(s, "recording").tolist()} for s in dm.datasets}
    assert not per["train"] & per["val"] and not per["train"] & per["test"]
    assert not per["val"] & per["test"]
    worlds = {s: {n.split("-")[2] for n in v} for s, v in per.items()}
    assert not worlds["train"] & worlds["test"] and not worlds["val"] & worlds["test"]
    for s in ("val", "test"):  # a world's two lightings travel together
        lights = dm.split_field(s, "lighting")
        assert set(lights.tolist()) == {0, 1}, s


def test_training_labels_are_the_cost_only_unless_the_target_is_class(recordings):
    vib = _dm(recordings)
    assert (vib.datasets["train"].classes == -1).all()
    assert (vib.datasets["test"].classes >= 0).all()  # evaluation keeps the truth
    cls = _dm(recordings, target="class")
    assert (cls.datasets["train"].classes >= 0).all()
    assert vib.class_counts("train") == cls.class_counts("train")


def test_augmentation_applies_to_training_patches_only(recordings):
    calls = []

    def darken(p):
        calls.append(p.shape)
        return p // 2

    dm = _dm(recordings, augment=darken)
    x, _, _ = dm.datasets["train"].__getitems__([0, 1, 2])
    assert torch.equal(x, dm.datasets["train"].patches[:3] // 2)
    assert calls == [(3, 64, 64)] * 3  # one call per patch
    x, _, _ = dm.datasets["test"].__getitems__([0])
    assert torch.equal(x, dm.datasets["test"].patches[:1])


def test_cache_is_reused_and_rebuilt_when_a_setting_changes(recordings, tmp_path, caplog):
    cache = tmp_path / "cache"
    with caplog.at_level(logging.INFO):
        a = _dm(recordings, cache_dir=str(cache))
        caplog.clear()
        b = _dm(recordings, cache_dir=str(cache))
    assert "building patches" not in caplog.text
    assert torch.equal(a.data["patches"], b.data["patches"])
    with caplog.at_level(logging.INFO):
        _dm(recordings, cache_dir=str(cache), patches_per_frame=2)
    assert "building patches" in caplog.text


def test_a_recording_without_frames_is_refused_naming_it(tmp_path):
    write_patch_recording(tmp_path, "with-camera", boundary_m=3.0, duration_s=8.0)
    with RecordingWriter(tmp_path, "no-camera", robot=ROBOT, source="sim") as w:
        w.set_calibration(imu={"rate_hz": 100.0})
        t = np.arange(200) / 100.0
        w.add_stream("imu", t, np.tile([0, 0, 9.81, 0, 0, 0], (200, 1)))
        w.add_stream("pose", t, np.tile([0, 0, 0, 1.0, 0, 0, 0], (200, 1)))
    with pytest.raises(RecordingError, match="recording 'no-camera': no camera frames"):
        _dm(tmp_path)


def test_bad_arguments_name_the_field(recordings):
    with pytest.raises(ValueError, match="data.target='depth'"):
        PatchDataModule(str(recordings), target="depth")
    with pytest.raises(ValueError, match="data.patch_kind='hexagon'"):
        PatchDataModule(str(recordings), patch_kind="hexagon")
    with pytest.raises(ValueError, match="data.min_distance_m=7"):
        PatchDataModule(str(recordings), min_distance_m=7, max_distance_m=6)
    with pytest.raises(ValueError, match="data.patch_px=4"):
        PatchDataModule(str(recordings), patch_px=4)
    with pytest.raises(FileNotFoundError, match="speed normalisation file .*testbot"):
        _dm(recordings, speed_normalisation="auto")
    with pytest.raises(ValueError, match="data.border_paste_max"):
        PatchDataModule(str(recordings), border_paste_p=0.5, border_paste_max=0.6)
    for margin in (-1, 2.5, True):
        with pytest.raises(ValueError, match=f"data.margin_px={margin!r}: expected a whole"):
            PatchDataModule(str(recordings), margin_px=margin)


def test_border_paste_changes_training_batches_only(recordings):
    dm = _dm(recordings, target="class", border_paste_p=1.0)
    for split in ("train", "val", "test"):
        ds = dm.datasets[split]
        idx = list(range(min(len(ds), 16)))
        torch.manual_seed(0)
        x, cost, y = ds.__getitems__(idx)
        assert torch.equal(cost, ds.cost[idx]) and torch.equal(y, ds.classes[idx])
        same = torch.equal(x, ds.patches[idx])
        assert same == (split != "train"), split


def test_wheel_track_patches_lie_on_the_tracks_at_the_wheel_width(recordings):
    dm = _dm(recordings, patch_kind="wheel_track", patch_m=0.3, patch_px=64)
    p = dm.data["patches"]
    # TNUD's ROI: the tyre's width (0.08 m) over 0.3 m, at the patch scale of 64 px / 0.3 m
    assert p.shape[1:] == (3, 64, round(64 * ROBOT["wheel_width_m"] / 0.3))
    # with a margin: 4 px more on every side, of both the length and the width
    wide = _dm(recordings, patch_kind="wheel_track", patch_m=0.3, patch_px=64, margin_px=4)
    assert wide.data["patches"].shape[1:] == (3, 72, p.shape[-1] + 8)
    inner = wide.data["patches"][:, :, 4:-4, 4:-4].int()
    assert inner.shape == p.shape and (inner - p.int()).abs().max() <= 1
    y = dm.data["center_world"][:, 1].numpy()
    np.testing.assert_allclose(np.abs(y), ROBOT["track_m"] / 2, atol=1e-9)


def test_class_purity_is_the_fraction_of_the_cell_on_its_centre_side_of_the_boundary(recordings):
    dm = _dm(recordings, target="class")
    purity = dm.class_purity("test").numpy()
    rec = dm.split_field("test", "recording").numpy()
    centre = dm.split_field("test", "center_world").numpy()
    assert np.allclose(dm.split_field("test", "heading_rad").numpy(), 0.0, atol=1e-6)
    # the 16 x 16 samples of the 0.3 m cell, by hand: the drive is along +x, so the cell's
    # rows run along x; the class map's own lookup of them
    u = ((np.arange(16) + 0.5) / 16 - 0.5) * 0.3
    expected = np.empty(len(rec))
    for r in np.unique(rec):
        truth = open_recording(dm.recording_paths[r]).truth
        rows = rec == r
        x = centre[rows, 0][:, None, None] + u[None, :, None] + 0 * u[None, None, :]
        y = centre[rows, 1][:, None, None] + 0 * u[None, :, None] + u[None, None, :]
        same = (
            truth.class_at(x, y) == truth.class_at(centre[rows, 0], centre[rows, 1])[:, None, None]
        )
        expected[rows] = same.mean(axis=(1, 2))
    np.testing.assert_allclose(purity, expected)
    # against the true boundary: pure when the whole cell (0.15 m + the map's 5 cm cells)
    # is on one side of it, mixed when it straddles it by more than that
    names = [dm.data["recordings"][i] for i in rec]
    gap = np.abs(centre[:, 0] - np.array([_boundary(n) for n in names]))
    assert (purity[gap > 0.2] == 1).all() and (gap > 0.2).sum() > 20
    assert (purity[gap < 0.1] < 1).all() and (gap < 0.1).sum() > 3
    # one sample per patch: the centre itself
    assert (dm.class_purity("test", grid=1).numpy() == 1).all()


def test_ground_class_purity_turns_the_rectangle_with_the_heading():
    def class_at(x, y):  # a half plane: class 1 beyond x = 0.05
        return (np.asarray(x) > 0.05).astype(np.int64)

    centre = np.zeros((2, 3))
    heading = np.array([0.0, np.pi / 2])
    # 0.3 m along the heading, 0.1 m across, 6 x 6 samples: along x at heading 0 the
    # columns are at +-0.025, +-0.075, +-0.125 m, two beyond 0.05; across x at heading 90
    # deg they are at +-0.0083, +-0.025, +-0.0417 m, none beyond
    got = ground_class_purity(class_at, centre, heading, (0.3, 0.1), grid=6)
    np.testing.assert_allclose(got, [4 / 6, 1.0])
    with pytest.raises(ValueError, match="grid must be >= 1"):
        ground_class_purity(class_at, centre, heading, (0.3, 0.1), grid=0)


def test_patches_with_a_margin_are_the_patches_cut_without_one_with_ground_around_them(
    recordings,
):
    plain = _dm(recordings, target="class")
    m = 16
    dm = _dm(recordings, target="class", margin_px=m)
    # the same patches are kept, with the same targets
    for key in ("center_world", "cost", "terrain_class", "frame"):
        assert torch.equal(dm.data[key], plain.data[key]), key
    images = dm.data["patches"]
    assert images.shape[1:] == (3, 64 + 2 * m, 64 + 2 * m)
    # inside the margin: the patch itself (bilinear samples at the same ground points)
    inner = images[:, :, m:-m, m:-m].int()
    assert (inner - plain.data["patches"].int()).abs().max() <= 1
    ds = dm.datasets["test"]
    assert torch.equal(ds.patches, ds.images[:, :, m:-m, m:-m])
    x, _, _ = ds.__getitems__([0, 1])  # batches carry the margin
    assert torch.equal(x, ds.images[:2])
    assert dm.layout()["margin_px"] == m and plain.layout()["margin_px"] == 0
    # the margin shows the ground around the patch: a band of 16 rows (0.075 m) beyond the
    # far edge (rows 0-15) and before the near edge; the drive is along +x. Where a band lies
    # wholly on one side of the class boundary, its mean colour is that class's
    colours = np.array([c for c, _ in CLASSES.values()], dtype=np.float64)
    names = [dm.data["recordings"][i] for i in dm.data["recording"].tolist()]
    boundary = np.array([_boundary(n) for n in names])
    cx = dm.data["center_world"][:, 0].numpy()
    dist = dm.data["distance_m"].numpy()
    step = 0.3 / 64
    checked, other = 0, 0
    for rows, lo, hi in ((slice(0, m), 0.15, 0.15 + m * step),
                         (slice(-m, None), -0.15 - m * step, -0.15)):  # fmt: skip
        one_side = ((cx + lo > boundary + step) | (cx + hi < boundary - step)) & (dist < 5)
        want = (cx + lo > boundary).astype(int)[one_side]
        band = images[one_side][:, :, rows].double().mean(dim=(2, 3)).numpy()
        got = np.argmin(np.abs(band[:, None, :] - colours[None]).sum(-1), axis=1)
        np.testing.assert_array_equal(got, want)
        checked += int(one_side.sum())
        other += int((want != dm.data["terrain_class"].numpy()[one_side]).sum())
    assert checked > 200 and other > 5  # some bands show the class beyond the patch's


def test_a_margin_is_part_of_the_cache_fingerprint(recordings, tmp_path, caplog):
    cache = tmp_path / "cache"
    _dm(recordings, cache_dir=str(cache))
    with caplog.at_level(logging.INFO):
        caplog.clear()
        _dm(recordings, cache_dir=str(cache), margin_px=0)
        assert "building patches" not in caplog.text
        _dm(recordings, cache_dir=str(cache), margin_px=8)
        assert "building patches" in caplog.text


@pytest.mark.parametrize("margin", [0, 8])
def test_cell_labels_are_the_class_under_each_cell_of_the_patch(recordings, margin):
    dm = _dm(recordings, target="class", class_labels="cells", margin_px=margin)
    train = dm.datasets["train"]
    idx = list(range(len(train)))
    x, _, cells = train.__getitems__(idx)
    side = 64 + 2 * margin
    assert cells.shape == (len(idx), -(-side // 8), -(-side // 8)) and cells.dtype == torch.int64
    # by hand: the drive runs along +x (heading 0), so the image's row r shows the ground at
    # x = centre + ((side - 1) / 2 - r) * 0.3 / 64 (row 0 the far edge); cell u sits on row 8 u
    rec = dm.split_field("train", "recording").numpy()
    centre = dm.split_field("train", "center_world").numpy()[:, 0]
    boundary = np.array([_boundary(dm.data["recordings"][r]) for r in rec])
    x_row = centre[:, None] + ((side - 1) / 2 - 8 * np.arange(cells.shape[1])) * 0.3 / 64
    expected = (x_row >= boundary[:, None]).astype(np.int64)  # grass, then road
    clear = np.abs(x_row - boundary[:, None]) > 0.06  # beyond the class map's 5 cm cells
    got = cells.numpy()
    assert clear.sum() > 1000 and (expected != expected[:, :1]).any()  # mixed patches too
    assert (got == expected[:, :, None])[clear].all()
    assert (got == got[:, :, :1]).all()  # across the drive, one class per row
    # the colour of a row's pixels is its cells' class's (grass green, road grey), 10 cm
    # from the boundary (where the camera's pixels, up to 6 m away, do not blend the two)
    green = x[:, 1].double().mean(dim=2) - x[:, 0].double().mean(dim=2)  # (N, side)
    row_green = green[:, ::8].numpy()
    far = np.abs(x_row - boundary[:, None]) > 0.1
    assert (row_green[far & (expected == 0)] > 65).all()  # grass: G - R = 80
    assert (np.abs(row_green[far & (expected == 1)]) < 15).all()  # road: 0
    # validation and test patches keep the class under their centre
    for split in ("val", "test"):
        _, _, y = dm.datasets[split].__getitems__([0, 1])
        assert y.shape == (2,)


def test_cell_labels_move_with_the_zoom_and_mirror_of_their_patch(recordings):
    from torchvision import tv_tensors

    from trav_nets.data_modules.augment import photometric_augmentation

    zoom_mirror = photometric_augmentation(brightness=0, contrast=0, saturation=0, hue=0,
                                           shadow_p=0, illuminant=0, scale=(0.5, 0.7),
                                           mirror_p=1.0)  # fmt: skip
    dm = _dm(recordings, target="class", class_labels="cells", augment=zoom_mirror)
    train = dm.datasets["train"]
    idx = list(range(len(train)))
    torch.manual_seed(0)
    x, _, cells = train.__getitems__(idx)
    # the same draws by hand: each patch's image and pixel class map through the transform
    # together (tests/test_photometric_augment.py checks that a map follows its image)
    torch.manual_seed(0)
    pairs = [zoom_mirror(p, tv_tensors.Mask(m)) for p, m in zip(train.images, train.pixel_classes)]
    assert torch.equal(x, torch.stack([p for p, _ in pairs]))
    expected = torch.stack([m.as_subclass(torch.Tensor)[::8, ::8] for _, m in pairs]).long()
    assert torch.equal(cells, expected)
    plain = train.pixel_classes[:, ::8, ::8].long()
    assert not torch.equal(cells, plain)  # zoomed out by 0.5-0.7 and mirrored: rows moved
    # the zoom out keeps the class of the patch's centre at its centre: rows 3 and 4 of
    # the cells hold the ground of rows 3 and 4 of the plain map, or that between them
    same_centre = (cells[:, 4] == plain[:, 4]) | (cells[:, 4] == plain[:, 3])
    assert bool(same_centre.all())


def test_cell_labels_are_built_only_when_asked_and_refused_where_they_cannot_hold(recordings):
    assert "pixel_class" not in _dm(recordings, target="class").data
    assert "pixel_classes" not in PatchSettings().to_json()  # old caches keep their key
    with pytest.raises(ValueError, match="data.class_labels='pixels': expected one of"):
        PatchDataModule(str(recordings), class_labels="pixels")
    with pytest.raises(ValueError, match="data.class_labels=cells .* data.target='vibration'"):
        PatchDataModule(str(recordings), class_labels="cells")
    with pytest.raises(ValueError, match="data.class_labels=cells: data.border_paste_p=0.5"):
        PatchDataModule(str(recordings), class_labels="cells", target="class",
                        border_paste_p=0.5)  # fmt: skip
    # evaluating every recording of a folder trains nothing: no pixel classes built
    dm = _dm(recordings, target="class", class_labels="cells", test_all_recordings=True)
    assert "pixel_class" not in dm.data
