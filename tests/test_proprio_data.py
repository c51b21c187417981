"""data=proprio: windows of a folder of recordings, the two split protocols, classes left
out with a reason, channels, cache; checked independently of the split code (recording
names collected per split and intersected, folds counted per class)."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest
import torch

from _proprio_factory import write_terrain_recording, write_terrain_recordings
from trav_nets.data_modules import ProprioDataModule
from trav_nets.data_modules.proprio import (
    admissible_windows,
    split_by_recording,
    stratified_folds,
    windows_split,
)

PER_CLASS = {"asphalt": 5, "gravel": 4, "grass": 3, "sand": 2}


@pytest.fixture(scope="module")
def recordings(tmp_path_factory) -> Path:
    """4 terrains (sand: 2 recordings, too few for split=recordings), 6 s each."""
    out = tmp_path_factory.mktemp("proprio_split")
    write_terrain_recordings(out, PER_CLASS, duration_s=6.0, seed=1)
    return out


def _dm(recordings: Path, **kwargs) -> ProprioDataModule:
    kwargs.setdefault("window_s", 1.0)
    dm = ProprioDataModule(str(recordings), generate=False, **kwargs)
    dm.setup()
    return dm


def _names_per_split(dm: ProprioDataModule) -> dict[str, set[str]]:
    """Recording names of the windows in each split, from the per-window recording index."""
    names = dm.data["recordings"]
    return {s: {names[i] for i in dm.split_field(s, "recording").tolist()} for s in dm.datasets}


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_split_by_recording_never_puts_one_recording_in_two_splits(recordings, seed):
    dm = _dm(recordings, split="recordings", split_seed=seed)
    per = _names_per_split(dm)
    assert per["train"] & per["val"] == set()
    assert per["train"] & per["test"] == set()
    assert per["val"] & per["test"] == set()
    # every recording of a kept class is in one split; the classes' names are the folders'
    kept = {f"{c}-{i:02d}" for c, n in PER_CLASS.items() if c != "sand" for i in range(n)}
    assert per["train"] | per["val"] | per["test"] == kept
    # stratified: every kept class has windows in every split
    for split, ds in dm.datasets.items():
        assert set(ds.labels.tolist()) == {0, 1, 2}, split
    assert dm.class_names == ["asphalt", "grass", "gravel"]


def test_class_with_too_few_recordings_is_left_out_and_reported(recordings, caplog):
    with caplog.at_level(logging.WARNING):
        dm = _dm(recordings, split="recordings")
    summary = dm.summary()
    assert list(summary["left_out_classes"]) == ["sand"]
    reason = summary["left_out_classes"]["sand"]
    assert "2 recording(s) (sand-00, sand-01)" in reason and "3 at least" in reason
    assert "class 'sand' left out" in caplog.text
    for split in ("train", "val", "test"):
        assert "sand" not in summary[split]["windows_per_class"]
    # 6 s recordings, 1 s windows without overlap: 6 windows each
    total = sum(summary[s]["windows"] for s in ("train", "val", "test"))
    assert total == 6 * (5 + 4 + 3)
    assert (
        summary["train"]["recordings"]
        + summary["val"]["recordings"]
        + summary["test"]["recordings"]
        == 12
    )


@pytest.mark.parametrize("seed", [0, 7])
def test_split_windows_folds_are_disjoint_stratified_and_cover_everything(recordings, seed):
    keys = {}
    for fold in range(5):
        dm = _dm(recordings, split="windows", fold=fold, split_seed=seed)
        ids = {}
        for split in ("train", "val", "test"):
            rec = dm.split_field(split, "recording").tolist()
            t0 = dm.split_field(split, "t_start_s").tolist()
            ids[split] = set(zip(rec, t0))
        assert not ids["train"] & ids["val"] and not ids["train"] & ids["test"]
        assert not ids["val"] & ids["test"]
        keys[fold] = (ids["test"], dm.datasets["test"].labels, dm)
        # val comes from the training folds, stratified: every class in it
        assert set(dm.datasets["val"].labels.tolist()) == set(range(len(dm.class_names)))
    tests = [keys[f][0] for f in range(5)]
    for a in range(5):
        for b in range(a + 1, 5):
            assert not tests[a] & tests[b], (a, b)
    n_all = sum(PER_CLASS.values()) * 6
    assert sum(len(t) for t in tests) == n_all  # no class left out: every class has >= 5
    counts = np.array([np.bincount(keys[f][1].numpy(), minlength=4) for f in range(5)])
    per_class = counts.sum(0)
    assert per_class.tolist() == [6 * PER_CLASS[c] for c in ("asphalt", "grass", "gravel", "sand")]
    # stratified: each class's windows are spread over the folds within one window
    assert (counts.max(0) - counts.min(0) <= 1).all(), counts


def test_stratified_folds_against_a_hand_count():
    labels = np.array([0] * 12 + [1] * 7 + [2] * 3)
    folds = stratified_folds(labels, 5, seed=3)
    for c, n in ((0, 12), (1, 7), (2, 3)):
        per_fold = np.bincount(folds[labels == c], minlength=5)
        assert per_fold.sum() == n and per_fold.max() - per_fold.min() <= 1
    # the folds' sizes stay level across classes too (22 windows: 5, 5, 4, 4, 4)
    assert sorted(np.bincount(folds, minlength=5).tolist()) == [4, 4, 4, 5, 5]
    split = windows_split(labels, 5, 2, 0.15, seed=3)
    assert set(np.flatnonzero(split == 2)) == set(np.flatnonzero(folds == 2))


@pytest.mark.parametrize("seed", range(20))
def test_split_by_recording_covers_every_class_with_three_recordings(seed):
    rng = np.random.default_rng(seed)
    r, k = int(rng.integers(6, 30)), int(rng.integers(2, 6))
    counts = rng.integers(0, 4, size=(r, k)) * (rng.random((r, k)) < 0.4)
    split = split_by_recording(counts, 0.15, 0.2, seed)
    assert split.shape == (r,) and set(split.tolist()) <= {0, 1, 2}
    for c in range(k):
        holders = np.flatnonzero(counts[:, c] > 0)
        if holders.size >= 3:
            assert set(split[holders].tolist()) == {0, 1, 2}, (c, holders, split)


def test_channels_auto_takes_motors_only_when_every_recording_has_them(tmp_path, caplog):
    write_terrain_recordings(tmp_path, {"asphalt": 3, "gravel": 3}, duration_s=4.0)
    dm = _dm(tmp_path, split="windows")
    assert dm.layout()["channels"][-4:] == ["motors.cur_l", "motors.cur_r", "motors.vel_l",
                                            "motors.vel_r"]  # fmt: skip
    assert dm.layout()["units"][:3] == ["m/s^2"] * 3 and dm.layout()["rate_hz"] == 100.0
    write_terrain_recording(tmp_path, "grass-00", "grass", 4.0, seed=9, motors=False)
    with caplog.at_level(logging.WARNING):
        dm = _dm(tmp_path, split="windows")
    assert len(dm.layout()["channels"]) == 6
    assert "1 of 7 recordings have no motors stream (grass-00)" in caplog.text
    with pytest.raises(Exception, match="grass-00.*motors"):
        _dm(tmp_path, split="windows", channels=["imu", "motors"])


def test_windows_match_the_recording_samples(recordings):
    """Window k of a recording is samples [k T, (k + 1) T) of its imu stream, as recorded."""
    from trav_nets.recordings import open_recording

    dm = _dm(recordings, split="recordings", test_all_recordings=True)
    test = dm.datasets["test"]
    rec = dm.split_field("test", "recording")
    t0 = dm.split_field("test", "t_start_s")
    i = int(torch.nonzero(rec == dm.data["recordings"].index("gravel-02")).flatten()[3])
    imu = open_recording(recordings / "gravel-02").stream("imu")
    start = int(np.searchsorted(imu.t, float(t0[i]) - 1e-9))
    assert start == 300
    np.testing.assert_allclose(test.windows[i, :6].numpy().T, imu.values[300:400], atol=1e-5)
    assert dm.class_names[int(test.labels[i])] == "gravel"


def test_cache_is_reused_and_rebuilt_when_a_recording_changes(tmp_path, caplog):
    write_terrain_recordings(tmp_path / "recs", {"asphalt": 2, "gravel": 2}, duration_s=3.0)
    kwargs = {"cache_dir": str(tmp_path / "cache"), "split": "windows", "n_folds": 2,
              "test_all_recordings": True}  # fmt: skip
    first = _dm(tmp_path / "recs", **kwargs)
    with caplog.at_level(logging.INFO):
        again = _dm(tmp_path / "recs", **kwargs)
    assert "loading cached proprio dataset" in caplog.text
    assert torch.equal(first.datasets["test"].windows, again.datasets["test"].windows)
    write_terrain_recording(tmp_path / "recs", "gravel-01", "gravel", 3.0, seed=99, overwrite=True)
    caplog.clear()
    with caplog.at_level(logging.INFO):
        changed = _dm(tmp_path / "recs", **kwargs)
    assert "recording 'gravel-01'" in caplog.text and "changed" in caplog.text
    assert not torch.equal(first.datasets["test"].windows, changed.datasets["test"].windows)


def test_bad_arguments_name_the_field(recordings):
    with pytest.raises(ValueError, match="data.split='folds'"):
        ProprioDataModule(str(recordings), split="folds")
    with pytest.raises(ValueError, match=r"data.fold=5: expected 0 .. 4"):
        ProprioDataModule(str(recordings), split="windows", fold=5)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        ProprioDataModule(str(recordings / "nope"), generate=False).setup()


def test_admissible_windows_against_a_hand_count():
    # held-out windows of 1 s at 2.0 and 5.0 in recording 0; candidates every 0.25 s
    starts = np.arange(0.0, 7.0, 0.25)
    ok = admissible_windows(
        np.zeros_like(starts, dtype=int), starts, np.array([0, 0]), np.array([2.0, 5.0]), 1.0
    )
    # [t, t+1) misses [2, 3) and [5, 6) iff t <= 1 or 3 <= t <= 4 or t >= 6
    expected = (starts <= 1.0) | ((starts >= 3.0) & (starts <= 4.0)) | (starts >= 6.0)
    assert ok.tolist() == expected.tolist()
    # another recording's held-out windows do not matter
    assert admissible_windows(
        np.ones(3, int), np.zeros(3), np.array([0]), np.array([0.0]), 1.0
    ).all()


@pytest.mark.parametrize("split", ["recordings", "windows"])
def test_train_hop_overlaps_training_windows_only_and_never_a_held_out_one(recordings, split):
    base = _dm(recordings, split=split, split_seed=2)
    dm = _dm(recordings, split=split, split_seed=2, train_hop_s=0.25)
    for s in ("val", "test"):  # held-out splits keep the hop_s windows
        assert torch.equal(dm.datasets[s].windows, base.datasets[s].windows)
    rec = dm.split_field("train", "recording").numpy()
    t0 = dm.split_field("train", "t_start_s").numpy()
    for s in ("val", "test"):
        for r, t in zip(dm.split_field(s, "recording").tolist(), dm.split_field(s, "t_start_s")):
            gap = np.abs(t0[rec == r] - float(t))
            assert (gap >= 1.0 - 1e-9).all(), (s, r, float(t))  # 1 s windows: no shared instant
    n_base, n_dense = len(base.datasets["train"]), len(dm.datasets["train"])
    if (
        split == "recordings"
    ):  # whole training recordings, cut every 0.25 s: (6 - 1) / 0.25 + 1 each
        assert n_dense == len(base.split_recordings("train")) * 21
        assert base.split_recordings("train") == dm.split_recordings("train")
    else:
        assert n_base < n_dense < 4 * n_base
    assert dm.summary()["train"]["windows"] == n_dense
    with pytest.raises(ValueError, match=r"data.train_hop_s=0: expected a time > 0 s"):
        ProprioDataModule(str(recordings), train_hop_s=0)
