"""The Manta thesis's runs as heightmap-family data: one path square and label per judged run."""

import json

import numpy as np
import pytest
import torch

from trav_nets.configs import load_group
from trav_nets.data_modules import MantaThesisDataModule
from trav_nets.features import centre_heights
from trav_nets.maps import extract_patches
from trav_nets.recordings import list_recordings, open_recording


def _dm(recs, tmp_path, **kw):
    args = dict(
        recordings_dir=str(recs),
        simulate={"driver": load_group("driver", "manta_thesis_trials")},
        cache_dir=str(tmp_path / "cache"),
        patch_size=24,
        patch_resolution_m=0.125,
        patch_offset_m=1.5,
        val_worlds=1,
        test_worlds=1,
    )
    args.update(kw)
    return MantaThesisDataModule(**args)


def test_one_sample_per_judged_trial_labelled_reached_within_the_limit(
    tiny_manta_thesis_recordings, tmp_path
):
    dm = _dm(tiny_manta_thesis_recordings, tmp_path)
    dm.setup()
    expected = []
    for path in list_recordings(tiny_manta_thesis_recordings):
        truth = open_recording(path).truth
        lo = np.asarray(truth.origin_xy)
        hi = lo + (np.asarray(truth.heights.shape[::-1]) - 1) * truth.resolution_m
        for seg in json.loads((path / "recording.json").read_text())["segments"]:
            if seg["driver"] != "manta_thesis_trials" or seg["outcome"] == "unknown":
                continue
            # the path square: corners 1.5 m to either side of the start and of the goal
            start, goal = np.asarray(seg["start_xy"]), np.asarray(seg["goal_xy"])
            d = (goal - start) / np.linalg.norm(goal - start)
            left = np.array([-d[1], d[0]]) * 1.5
            corners = np.array([start + left, start - left, goal + left, goal - left])
            # cell centres lie half a cell (0.0625 m) inside the corners
            margin = 0.0625 * np.sqrt(2)
            if not ((corners >= lo - margin).all() and (corners <= hi + margin).all()):
                continue
            expected.append(seg["outcome"] == "reached" and seg["t_end"] - seg["t_start"] <= 10.0)
    got = dm.data["label"].numpy().astype(bool)
    assert len(got) == len(expected)
    np.testing.assert_array_equal(got, expected)
    assert 0 < got.mean() < 1


def test_path_square_is_the_predictors_patch_at_the_start_pose(
    tiny_manta_thesis_recordings, tmp_path
):
    dm = _dm(tiny_manta_thesis_recordings, tmp_path, cache_dir=None)
    dm.setup()
    i = 0
    path = list_recordings(tiny_manta_thesis_recordings)[int(dm.data["recording_index"][i])]
    truth = open_recording(path).truth
    x, y, yaw = dm.data["pose"][i].double().numpy()
    # what the exported predictor's contract cuts: centred 1.5 m ahead, 24 cells of 0.125 m
    patch, inside = extract_patches(
        truth.heights, truth.resolution_m, truth.origin_xy, [x], [y], [yaw], 24, 0.125, offset_m=1.5
    )
    assert bool(inside[0])
    expected = (patch - centre_heights(patch)).to(torch.float16).float()
    torch.testing.assert_close(dm.data["patches"][i : i + 1].float(), expected, atol=2e-3, rtol=0)
    # the level taken off gives back the absolute heights; the map's range and cell size
    # (the thesis's grey-level statistics) are the truth map's
    absolute = dm.data["patches"][i].float() + dm.data["level_m"][i]
    torch.testing.assert_close(absolute[None], patch, atol=2e-3, rtol=0)
    lo, hi = dm.data["map_range_m"][i].tolist()
    assert lo == pytest.approx(float(truth.heights.min())) and hi == pytest.approx(
        float(truth.heights.max())
    )
    assert dm.data["map_resolution_m"][i].item() == pytest.approx(truth.resolution_m)
    test_pose = dm.split_field("test", "pose")
    assert len(test_pose) == len(dm.datasets["test"])
    with pytest.raises(KeyError, match="no per-sample field 'depth'"):
        dm.split_field("test", "depth")


def test_table5_in_thesis_units_with_cross_validation(tiny_manta_thesis_recordings, tmp_path):
    """evaluate's Table 5 with the thesis's statistics, raw features and its random folds."""
    pytest.importorskip("sklearn")
    from trav_nets.eval.heightmap import evaluate_test_split, split_statistics
    from trav_nets.features.heightmap import heightmap_stats_grey

    dm = _dm(tiny_manta_thesis_recordings, tmp_path, cache_dir=None, val_worlds=1, test_worlds=1)
    dm.setup()
    train = dm.datasets["train"]
    got = split_statistics(dm, "train", train.patches.float(), "thesis")
    m = dm.masks["train"]
    absolute = dm.data["patches"][m].double() + dm.data["level_m"][m].double()[:, None, None, None]
    lo_hi = dm.data["map_range_m"][m].double()
    ref = heightmap_stats_grey(absolute, 0.125, lo_hi[:, 0], lo_hi[:, 1], truth_res(dm))
    np.testing.assert_allclose(got, ref.numpy(), rtol=1e-6)
    assert (got[:, 0] >= 0).all() and (got[:, 0] <= 255).all()  # grey levels of the map

    def predict(x):
        return torch.full((x.shape[0],), 0.5)

    options = {
        "compare_features": "thesis",
        "compare_scaling": "none",
        "compare_cv_folds": 2,
        "maps": 0,
        "directions": {"worlds": []},
    }
    res = evaluate_test_split(predict, dm, options, tmp_path, "constant", {})
    assert "KNeighborsClassifier(n_neighbors=3)" in res["table_cv"]
    table = json.loads((tmp_path / "table.json").read_text())
    assert set(table) == {"held_out", "cross_validation"}
    md = (tmp_path / "table.md").read_text()
    assert "2-fold cross-validation" in md and "statistics: thesis, scaling: none" in md

    # resubstitution: kNN tested on its own training data, against scikit-learn directly
    from sklearn.metrics import roc_auc_score
    from sklearn.neighbors import KNeighborsClassifier

    options.update(compare_resubstitution=True, compare_cv_folds=0)
    evaluate_test_split(predict, dm, options, tmp_path, "constant", {})
    resub = json.loads((tmp_path / "table.json").read_text())["resubstitution"]
    y = train.labels.numpy()
    knn = KNeighborsClassifier(3).fit(got, y)
    ref = roc_auc_score(y, knn.predict_proba(got)[:, 1])
    assert resub["KNeighborsClassifier(n_neighbors=3)"]["auc"] == pytest.approx(ref, abs=1e-6)


def truth_res(dm):
    return float(dm.data["map_resolution_m"][0])


def test_recordings_of_another_trial_length_are_refused(tiny_manta_thesis_recordings, tmp_path):
    """2 m geometry over recordings of 3 m runs: an error, not squares of the wrong scale."""
    driver = {**load_group("driver", "manta_thesis_trials"), "goal_distance_m": 2.0}
    dm = _dm(
        tiny_manta_thesis_recordings,
        tmp_path,
        simulate={"driver": driver},
        patch_resolution_m=2.0 / 24,
        patch_offset_m=1.0,
        cache_dir=None,
    )
    with pytest.raises(ValueError, match=r"a trial of 3 m .* = 2 m"):
        dm.setup()


def test_patch_geometry_must_match_the_trial_length(tiny_manta_thesis_recordings, tmp_path):
    with pytest.raises(
        ValueError, match=r"data.patch_resolution_m=0.04: .* needs data.patch_resolution_m=0.125"
    ):
        _dm(tiny_manta_thesis_recordings, tmp_path, patch_resolution_m=0.04)
    with pytest.raises(
        ValueError, match=r"data.patch_offset_m=0: .* needs data.patch_offset_m=1.5"
    ):
        _dm(tiny_manta_thesis_recordings, tmp_path, patch_offset_m=0)
    with pytest.raises(ValueError, match="the Manta thesis's trials are simulated by 'sim' only"):
        _dm(tiny_manta_thesis_recordings, tmp_path, source="kinematic")
