"""data.split=partitions (BorealTC's protocol): recordings cut into partitions, partitions dealt to
stratified folds, windows cut inside them; checked from the windows' own sample ranges, against
hand counts and scikit-learn's StratifiedKFold, not against the split code."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from _proprio_factory import RATE_HZ, write_terrain_recordings
from trav_nets.data_modules import ProprioDataModule
from trav_nets.data_modules.partitions import partition_cut
from trav_nets.data_modules.proprio import SPLITS, stratified_folds

#: 11 s recordings, 2 s partitions: 5 partitions each (the last second is dropped), so
#: asphalt and gravel 10 partitions, grass 5
PER_CLASS = {"asphalt": 2, "gravel": 2, "grass": 1}
WINDOW, PARTITION, HOP = 100, 200, 25  # samples at 100 Hz: 1 s, 2 s, 0.25 s


@pytest.fixture(scope="module")
def recordings(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("proprio_partitions")
    write_terrain_recordings(out, PER_CLASS, duration_s=11.0, seed=4)
    return out


def _dm(recordings: Path, **kwargs) -> ProprioDataModule:
    kwargs = {"window_s": 1.0, "split": "partitions", "partition_s": 2.0,
              "partition_hop_s": 0.25, **kwargs}  # fmt: skip
    dm = ProprioDataModule(str(recordings), generate=False, **kwargs)
    dm.setup()
    return dm


def _samples(dm: ProprioDataModule, split: str) -> dict[int, set[int]]:
    """Recording index -> the sample indices of its windows in ``split`` (the hand-built
    recordings start at t = 0 at 100 Hz, so a window's first sample is round(t 100))."""
    out: dict[int, set[int]] = {}
    rec = dm.split_field(split, "recording").tolist()
    t0 = dm.split_field(split, "t_start_s").tolist()
    for r, t in zip(rec, t0):
        first = int(round(t * RATE_HZ))
        out.setdefault(r, set()).update(range(first, first + WINDOW))
    return out


def test_partition_cut_against_a_hand_count():
    # BorealTC's numbers: 5 s partitions, 1.7 s windows, 0.1 s at 100 Hz; 20, 50 and 33
    # partitions: m = 330 // 10 = 33 windows for the rarest class, floor(33 * 20 / n) others
    n, stride = partition_cut(np.array([20, 50, 33]), 500, 170, 10)
    assert n.tolist() == [33, 13, 20]
    assert stride.tolist() == [10, 330 // 13, 330 // 20]
    with pytest.raises(ValueError, match="do not fit"):
        partition_cut(np.array([3]), 100, 170, 10)


def test_partition_folds_have_the_counts_of_sklearn_stratified_kfold():
    sklearn = pytest.importorskip("sklearn.model_selection")
    labels = np.array([0] * 13 + [1] * 7 + [2] * 21 + [3] * 6)
    folds = stratified_folds(labels, 5, seed=1)
    ours = np.array([np.bincount(labels[folds == f], minlength=4) for f in range(5)])
    theirs = np.array(
        [
            np.bincount(labels[test], minlength=4)
            for _, test in sklearn.StratifiedKFold(5, shuffle=True, random_state=0).split(
                labels, labels
            )
        ]
    )
    # fold order aside, the per-class counts are scikit-learn's
    assert sorted(map(tuple, ours)) == sorted(map(tuple, theirs))


def test_partitions_are_partition_s_long_and_each_in_one_fold(recordings):
    tests = []
    for fold in range(5):
        dm = _dm(recordings, fold=fold, split_seed=3)
        parts = dm.partitions
        assert tuple(parts["windows"].shape[1:]) == (10, PARTITION)
        # every recording: partitions at 0, 2, 4, 6, 8 s, the incomplete tail dropped
        for r in range(len(parts["recordings"])):
            starts = parts["t_start_s"][parts["recording"] == r].tolist()
            assert starts == pytest.approx([0.0, 2.0, 4.0, 6.0, 8.0])
        ids = list(zip(parts["recording"].tolist(), parts["t_start_s"].round(decimals=6).tolist()))
        tests.append({ids[i] for i in np.flatnonzero(dm.partition_split == 2)})
        assert dm.summary()["partitions"]["test"] == len(tests[-1])
    assert sum(len(t) for t in tests) == 25  # every partition in one test fold
    assert len(set().union(*tests)) == 25
    # stratified as StratifiedKFold deals them: 10 asphalt, 5 grass, 10 gravel partitions
    labels = dm.partitions["labels"].numpy()
    folds = stratified_folds(labels, 5, seed=3)
    per_fold = np.array([np.bincount(labels[folds == f], minlength=3) for f in range(5)])
    assert per_fold.tolist() == [[2, 1, 2]] * 5


def test_windows_are_cut_inside_their_partitions_every_hop(recordings):
    dm = _dm(recordings, fold=1, split_seed=0)
    parts, data = dm.partitions, dm.data
    # the balanced cut: grass (5 partitions) every 25 samples, m = (200 - 100) // 25 = 4
    # windows; asphalt and gravel (10) floor(4 * 5 / 10) = 2 windows, 50 samples apart
    assert data["windows_per_partition"] == {"asphalt": 2, "grass": 4, "gravel": 2}
    for p in range(parts["labels"].shape[0]):
        mine = data["partition"] == p
        offsets = data["offset_samples"][mine].tolist()
        name = parts["class_names"][int(parts["labels"][p])]
        assert offsets == ([0, 25, 50, 75] if name == "grass" else [0, 50]), (p, name)
        split = {int(s) for s in dm.window_split[mine].tolist()}
        assert split == {int(dm.partition_split[p])}  # a partition's windows share its split
        # inside the partition: starts in [start, start + P - W]
        t0 = data["t_start_s"][mine].numpy() - float(parts["t_start_s"][p])
        assert (t0 >= -1e-9).all() and (t0 * RATE_HZ <= PARTITION - WINDOW + 1e-6).all()
    # the windows hold the partition's samples at their offsets
    i = int(np.flatnonzero(data["offset_samples"].numpy() == 75)[0])
    p, off = int(data["partition"][i]), 75
    np.testing.assert_array_equal(
        data["windows"][i].numpy(), parts["windows"][p, :, off : off + WINDOW].numpy()
    )


@pytest.mark.parametrize("seed", [0, 5])
def test_no_sample_is_in_windows_of_two_splits(recordings, seed):
    dm = _dm(recordings, fold=2, split_seed=seed)
    samples = {s: _samples(dm, s) for s in SPLITS}
    for a in range(3):
        for b in range(a + 1, 3):
            for r in samples[SPLITS[a]]:
                shared = samples[SPLITS[a]][r] & samples[SPLITS[b]].get(r, set())
                assert not shared, (SPLITS[a], SPLITS[b], r, sorted(shared)[:5])
    # the test windows lie in test partitions only: their samples are those partitions'
    parts = dm.partitions
    test_parts: dict[int, set[int]] = {}
    for p in np.flatnonzero(dm.partition_split == 2):
        first = int(round(float(parts["t_start_s"][p]) * RATE_HZ))
        test_parts.setdefault(int(parts["recording"][p]), set()).update(
            range(first, first + PARTITION)
        )
    for r, used in samples["test"].items():
        assert used <= test_parts[r]
    # val comes from the training folds, stratified: every class in it
    assert set(dm.datasets["val"].labels.tolist()) == {0, 1, 2}


def test_overlapping_windows_across_splits_are_refused_naming_the_keys(recordings):
    with pytest.raises(ValueError, match=r"data.hop_s=0.5 < data.window_s=1.0 with data.split=windows"):  # fmt: skip
        ProprioDataModule(str(recordings), split="windows", window_s=1.0, hop_s=0.5)
    ProprioDataModule(str(recordings), split="recordings", window_s=1.0, hop_s=0.5)  # allowed
    with pytest.raises(ValueError, match=r"data.hop_s=0.5 with data.split=partitions"):
        ProprioDataModule(str(recordings), split="partitions", hop_s=0.5)
    with pytest.raises(ValueError, match=r"data.train_hop_s=0.1 with data.split=partitions"):
        ProprioDataModule(str(recordings), split="partitions", train_hop_s=0.1)
    with pytest.raises(ValueError, match=r"data.partition_s=1.0 < data.window_s=1.7"):
        ProprioDataModule(str(recordings), split="partitions", partition_s=1.0)
