"""Oriented patches, the heightmap data module: split by recording, cache, class balance."""

import json
import logging
import shutil

import numpy as np
import pytest
import torch

from helpers import straight_segments_driver, tiny_world
from trav_nets.data_modules import HeightmapTraversalDataModule
from trav_nets.data_modules.base import split_worlds
from trav_nets.data_modules.cache import fingerprint_key
from trav_nets.data_modules.heightmap import label_recording
from trav_nets.maps import extract_patches
from trav_nets.recordings import list_recordings


def wall_map(x_wall=6.0, res=0.1, n=100):
    h = np.zeros((n, n), np.float32)
    h[:, int(round(x_wall / res)) :] = 1.0  # everything east of x_wall is 1 m high
    return h


def test_patch_orientation_contract():
    """Heading along +columns, robot's left toward row 0, robot at the centre."""
    h = wall_map()
    x = np.array([5.8, 5.8, 5.8, 6.2])
    y = np.full(4, 5.0)
    yaw = np.array([0.0, np.pi / 2, -np.pi / 2, np.pi])
    p, inside = extract_patches(h, 0.1, (0.0, 0.0), x, y, yaw, 8)
    assert inside.all()
    p = p[:, 0].numpy()
    # facing east: the wall is ahead -> high columns
    assert p[0][:, -1].min() == 1 and p[0][:, 0].max() == 0
    # facing north: the wall (east) is on the robot's right -> high rows
    assert p[1][-1].min() == 1 and p[1][0].max() == 0
    # facing south: the wall is on the left -> row 0
    assert p[2][0].min() == 1 and p[2][-1].max() == 0
    # facing west from inside the wall's side: wall behind (low columns), ground ahead
    assert p[3][:, 0].min() == 1 and p[3][:, -1].max() == 0


def test_patch_bilinear_on_plane_and_outside_flag():
    res = 0.05
    jj, ii = np.meshgrid(np.arange(80), np.arange(60))
    h = (0.2 * jj * res + 0.1 * ii * res).astype(np.float32)  # z = 0.2 x + 0.1 y
    x, y, yaw = np.array([2.0, 0.1]), np.array([1.5, 1.5]), np.array([0.7, 0.0])
    p, inside = extract_patches(h, res, (0.0, 0.0), x, y, yaw, 10, 0.03)
    assert inside.tolist() == [True, False]
    from trav_nets.maps.grid import patch_offsets

    xb, yb = patch_offsets(10, 0.03)
    wx = x[0] + np.cos(0.7) * xb - np.sin(0.7) * yb
    wy = y[0] + np.sin(0.7) * xb + np.cos(0.7) * yb
    np.testing.assert_allclose(p[0, 0].numpy(), 0.2 * wx + 0.1 * wy, atol=1e-5)


@pytest.mark.parametrize("bad", [0, 0.0, 1.5, -1, float("nan"), True, "two"])
def test_split_worlds_refuses_counts_it_would_round(bad):
    """``val_worlds=0`` or ``1.5`` once gave one world silently."""
    worlds = [f"w{i}" for i in range(10)]
    with pytest.raises(ValueError, match=r"data.val_worlds=.*: expected a fraction of the worlds"):
        split_worlds(worlds, bad, 0.2, seed=0)
    with pytest.raises(ValueError, match=r"data.test_worlds=.*: expected a fraction of the worlds"):
        split_worlds(worlds, 0.2, bad, seed=0)
    assert len(split_worlds(worlds, 2, 0.2, seed=0)["val"]) == 2  # a whole count is a count
    assert len(split_worlds(worlds, 2.0, 0.2, seed=0)["val"]) == 2


def test_split_worlds_counts_worlds_and_keeps_them_whole():
    worlds = [f"w{i // 2}" for i in range(40)]  # 20 worlds, 2 recordings each
    s = split_worlds(worlds, 0.15, 0.2, seed=1)
    assert sorted(s["train"] + s["val"] + s["test"]) == list(range(40))
    assert len({worlds[i] for i in s["test"]}) == 4 and len({worlds[i] for i in s["val"]}) == 3
    with pytest.raises(ValueError, match="2 worlds cannot give 1 val and 1 test worlds"):
        split_worlds(["a", "a", "b"], 1, 1, seed=0)


def test_recordings_of_one_world_never_straddle_splits(tiny_recordings, tmp_path):
    """Two recordings per world (as with recordings_per_world=2); the check reads the
    worlds from the recordings itself, not from the code under test."""
    recs = tmp_path / "recs"
    shutil.copytree(tiny_recordings, recs)
    for src in list_recordings(tiny_recordings):
        twin = recs / f"{src.name}_twin"
        shutil.copytree(src, twin)
        meta = json.loads((twin / "recording.json").read_text())
        meta["name"] = twin.name
        (twin / "recording.json").write_text(json.dumps(meta))
    world = {
        p.name: json.dumps(json.loads((p / "recording.json").read_text())["meta"]["world"])
        for p in list_recordings(recs)
    }
    assert len(set(world.values())) == len(world) // 2  # every world has two recordings
    dm = make_dm(recs, tmp_path, cache_dir=None)
    dm.setup()
    per_split = {s: {world[n] for n in dm.split_recordings(s)} for s in ("train", "val", "test")}
    assert per_split["train"].isdisjoint(per_split["val"] | per_split["test"])
    assert per_split["val"].isdisjoint(per_split["test"])
    assert sum(len(dm.split_recordings(s)) for s in per_split) == len(world)
    assert dm.summary()["test"]["worlds"] == 1 and dm.summary()["test"]["recordings"] == 2


def make_dm(tiny_recordings, tmp_path, **kw):
    args = dict(
        recordings_dir=str(tiny_recordings),
        source="kinematic",
        cache_dir=str(tmp_path / "cache"),
        patch_size=24,
        patch_resolution_m=0.04,
        val_worlds=1,
        test_worlds=1,
        batch_size=32,
    )
    args.update(kw)
    return HeightmapTraversalDataModule(**args)


def test_datamodule_splits_by_world_cache_and_balance(tiny_recordings, tmp_path):
    dm = make_dm(tiny_recordings, tmp_path)
    dm.prepare_data()
    dm.setup("fit")
    data = dm.data
    members = {
        k: set(
            data["recording_index"][torch.isin(data["recording_index"], torch.tensor(v))].tolist()
        )
        for k, v in dm.splits.items()
    }
    assert members["train"].isdisjoint(members["test"])
    assert members["val"].isdisjoint(members["test"])
    summary = dm.summary()
    assert sum(v["samples"] for v in summary.values()) == len(data["label"])
    y = dm.datasets["train"].labels
    assert 0.0 < summary["train"]["positive_fraction"] < 1.0
    assert dm.pos_weight == pytest.approx(float((y == 0).sum() / (y == 1).sum()))
    # patches are centred on the robot's height
    centre = dm.datasets["train"].patches[:, 0, 11:13, 11:13].float().mean(dim=(1, 2))
    assert centre.abs().max() < 1e-3
    x, yb = next(iter(dm.train_dataloader()))
    assert x.shape == (32, 1, 24, 24) and x.dtype == torch.float32 and yb.shape == (32,)
    cached = list((tmp_path / "cache").glob("heightmap_*.pt"))
    assert len(cached) == 1
    # same config: loaded from the cache (identical tensors); other labels: another key
    dm2 = make_dm(tiny_recordings, tmp_path)
    dm2.setup("fit")
    assert torch.equal(dm2.data["patches"], data["patches"])
    dm3 = make_dm(tiny_recordings, tmp_path, labels={"window_s": 0.5})
    assert fingerprint_key(dm3.fingerprint(dm.recording_paths)) != dm.data["cache_key"]


def _swap_xy_in_place(pose_csv):
    """Swap the x and y columns of every row: same file size, other positions."""
    lines = pose_csv.read_text().splitlines(keepends=True)
    header = lines[0].strip().split(",")
    ix, iy = header.index("x"), header.index("y")
    out = [lines[0]]
    for line in lines[1:]:
        f = line.rstrip("\n").split(",")
        f[ix], f[iy] = f[iy], f[ix]
        out.append(",".join(f) + "\n")
    before = pose_csv.stat().st_size
    pose_csv.write_text("".join(out))
    assert pose_csv.stat().st_size == before


def test_cache_is_rebuilt_when_a_stream_is_edited_in_place(tiny_recordings, tmp_path, caplog):
    recs = tmp_path / "recs"
    shutil.copytree(tiny_recordings, recs)
    dm = make_dm(recs, tmp_path)
    dm.setup()
    labels_before = dm.data["label"].clone()
    # the recording with the most traversable steps: moving them elsewhere changes labels
    idx, y = dm.data["recording_index"], dm.data["label"]
    best = max(range(len(dm.data["recordings"])), key=lambda i: float(y[idx == i].sum()))
    name = dm.data["recordings"][best]
    _swap_xy_in_place(recs / name / "streams" / "pose.csv")
    caplog.set_level(logging.INFO, logger="trav_nets.data_modules.cache")
    dm2 = make_dm(recs, tmp_path)
    dm2.setup()
    assert f"recording '{name}': streams/pose.csv changed" in caplog.text
    assert len(list((tmp_path / "cache").glob("heightmap_*.pt"))) == 2
    # the labels were computed again from the edited stream: the new ones are the reference
    fresh = make_dm(recs, tmp_path, cache_dir=None)
    fresh.setup()
    assert torch.equal(dm2.data["label"], fresh.data["label"])
    assert not torch.equal(dm2.data["label"], labels_before)


LABELS = {"window_s": 0.75, "progress_ratio": 0.8, "drivers": ["straight_segments"]}


def _segment_speeds(path):
    """Commanded speed of each straight segment, read from recording.json by hand."""
    meta = json.loads((path / "recording.json").read_text())
    return [s.get("speed_m_s") for s in meta["segments"] if s["driver"] == "straight_segments"]


def test_threshold_is_ratio_times_segment_speed_times_window(tiny_recordings):
    labels = []
    for path in list_recordings(tiny_recordings):
        (speed,) = set(_segment_speeds(path))
        lab = label_recording(path, LABELS, speed_m_s=None)
        threshold = 0.8 * speed * 0.75  # progress_ratio * commanded speed * window
        np.testing.assert_array_equal(lab["label"], lab["advancement_m"] >= threshold)
        labels.append(lab["label"])
    assert 0 < np.concatenate(labels).mean() < 1


def test_threshold_follows_configured_speed_when_segments_have_none(tiny_recordings, tmp_path):
    # the recording with the most traversable steps (so that a higher threshold can drop some)
    src = max(
        list_recordings(tiny_recordings),
        key=lambda p: label_recording(p, LABELS, speed_m_s=None)["label"].mean(),
    )
    rec = tmp_path / src.name
    shutil.copytree(src, rec)
    meta = json.loads((rec / "recording.json").read_text())
    for seg in meta["segments"]:
        seg.pop("speed_m_s", None)
    (rec / "recording.json").write_text(json.dumps(meta))
    (speed,) = set(_segment_speeds(src))
    for configured in (speed, 2 * speed):
        lab = label_recording(rec, LABELS, speed_m_s=configured)
        expected = lab["advancement_m"] >= 0.8 * configured * 0.75
        np.testing.assert_array_equal(lab["label"], expected)
    # twice the speed, twice the threshold: strictly fewer positives on the same steps
    slow = label_recording(rec, LABELS, speed_m_s=speed)["label"].mean()
    fast = label_recording(rec, LABELS, speed_m_s=2 * speed)["label"].mean()
    assert fast < slow
    with pytest.raises(ValueError, match="no speed_m_s"):
        label_recording(rec, LABELS, speed_m_s=None)


def _kinematic_dm(folder, **kw):
    simulate = {
        "recordings": 1,
        "seed": 0,
        "world": tiny_world(),
        "robot": "pioneer3at",
        "driver": straight_segments_driver(segments_per_recording=2),
        "progress": False,
    }
    return HeightmapTraversalDataModule(
        recordings_dir=str(folder), source="kinematic", simulate=simulate, **kw
    )


@pytest.mark.parametrize("state", ["missing", "empty"])
def test_a_folder_that_is_not_the_default_is_never_filled_with_simulated_data(tmp_path, state):
    folder = tmp_path / "my_robot_data"
    if state == "empty":
        folder.mkdir()
    dm = _kinematic_dm(folder, default_recordings_dir=str(tmp_path / "default"))
    expected = "is an empty folder" if state == "empty" else "does not exist"
    with pytest.raises(FileNotFoundError, match=rf"recordings_dir={folder} {expected}"):
        dm.prepare_data()
    assert not folder.exists() or not any(folder.iterdir())


def test_recordings_are_simulated_into_the_default_folder_or_when_asked(tmp_path):
    default = tmp_path / "default"
    _kinematic_dm(default, default_recordings_dir=str(default)).prepare_data()
    assert len(list_recordings(default)) == 1
    asked = tmp_path / "asked"
    _kinematic_dm(asked, generate=True).prepare_data()
    assert len(list_recordings(asked)) == 1
    with pytest.raises(ValueError, match="data.generate='yes'"):
        _kinematic_dm(tmp_path / "x", generate="yes").prepare_data()


def test_a_default_folder_smaller_than_the_config_is_topped_up_keeping_its_recordings(tmp_path):
    default = tmp_path / "default"
    _kinematic_dm(default, default_recordings_dir=str(default)).prepare_data()
    (first,) = list_recordings(default)
    stamp = (first / "recording.json").stat().st_mtime_ns
    dm = _kinematic_dm(default, default_recordings_dir=str(default))
    dm.simulate["recordings"] = 3
    dm.prepare_data()
    found = list_recordings(default)
    assert len(found) == 3 and first in found
    assert (first / "recording.json").stat().st_mtime_ns == stamp, "kept, not re-written"


def test_a_folder_of_ones_own_recordings_is_never_topped_up(tmp_path):
    mine = tmp_path / "mine"
    _kinematic_dm(mine, generate=True).prepare_data()
    dm = _kinematic_dm(mine, default_recordings_dir=str(tmp_path / "default"))
    dm.simulate["recordings"] = 3
    dm.prepare_data()
    assert len(list_recordings(mine)) == 1


def test_empty_default_folder_without_simulate_config_fails_clearly(tmp_path):
    dm = HeightmapTraversalDataModule(
        recordings_dir=str(tmp_path / "none"), source="kinematic", simulate=None, generate=True
    )
    with pytest.raises(FileNotFoundError, match="holds no recordings"):
        dm.prepare_data()


def test_patch_offset_cuts_the_patch_ahead_of_the_robot():
    h = wall_map(x_wall=6.0)
    x, y, yaw = np.array([5.0, 5.0]), np.array([5.0, 5.0]), np.array([0.0, 0.0])
    centred, _ = extract_patches(h, 0.1, (0.0, 0.0), x, y, yaw, 8)
    # 0.8 m ahead along the heading = the centred patch of a robot standing 0.8 m further east
    ahead, _ = extract_patches(h, 0.1, (0.0, 0.0), x, y, yaw, 8, offset_m=0.8)
    moved, _ = extract_patches(h, 0.1, (0.0, 0.0), x + 0.8, y, yaw, 8)
    torch.testing.assert_close(ahead, moved)
    assert centred[0, 0].max() == 0 and ahead[0, 0].max() == 1  # now the wall is in view
    north, _ = extract_patches(h, 0.1, (0.0, 0.0), x, y, yaw + np.pi / 2, 8, offset_m=0.8)
    torch.testing.assert_close(
        north, extract_patches(h, 0.1, (0.0, 0.0), x, y + 0.8, yaw + np.pi / 2, 8)[0]
    )


def test_thesis_statistics_need_a_data_set_with_absolute_levels(tiny_recordings, tmp_path):
    """Table 5 in the thesis's grey levels on straight-segment data: an error naming why."""
    from trav_nets.eval.heightmap import split_statistics

    dm = HeightmapTraversalDataModule(
        recordings_dir=str(tiny_recordings),
        source="kinematic",
        cache_dir=None,
        patch_size=24,
        patch_resolution_m=0.04,
        val_worlds=1,
        test_worlds=1,
    )
    dm.setup()
    x = dm.datasets["train"].patches.float()
    assert split_statistics(dm, "train", x, "relative").shape == (len(x), 6)
    with pytest.raises(
        ValueError, match=r"compare_features=thesis: .*'level_m'.*data=heightmap_manta_thesis"
    ):
        split_statistics(dm, "train", x, "thesis")
    with pytest.raises(ValueError, match=r"compare_features='grey'"):
        split_statistics(dm, "train", x, "grey")
