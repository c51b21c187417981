"""Seed 004's runs as heightmap-family data: one path square and label per judged run."""

import json

import numpy as np
import pytest
import torch

from trav_nets.configs import load_group
from trav_nets.data_modules import Seed004RunsDataModule
from trav_nets.features import centre_heights
from trav_nets.maps import extract_patches
from trav_nets.recordings import list_recordings, open_recording


def _dm(recs, tmp_path, **kw):
    args = dict(
        recordings_dir=str(recs),
        simulate={"driver": load_group("driver", "seed004_runs")},
        cache_dir=str(tmp_path / "cache"),
        patch_size=24,
        patch_resolution_m=0.125,
        patch_offset_m=1.5,
        val_worlds=1,
        test_worlds=1,
    )
    args.update(kw)
    return Seed004RunsDataModule(**args)


def test_one_sample_per_judged_run_labelled_reached_within_the_limit(
    tiny_seed004_recordings, tmp_path
):
    dm = _dm(tiny_seed004_recordings, tmp_path)
    dm.setup()
    expected = []
    for path in list_recordings(tiny_seed004_recordings):
        truth = open_recording(path).truth
        lo = np.asarray(truth.origin_xy)
        hi = lo + (np.asarray(truth.heights.shape[::-1]) - 1) * truth.resolution_m
        for seg in json.loads((path / "recording.json").read_text())["segments"]:
            if seg["driver"] != "seed004_runs" or seg["outcome"] == "unknown":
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


def test_path_square_is_the_predictors_patch_at_the_start_pose(tiny_seed004_recordings, tmp_path):
    dm = _dm(tiny_seed004_recordings, tmp_path, cache_dir=None)
    dm.setup()
    i = 0
    path = list_recordings(tiny_seed004_recordings)[int(dm.data["recording_index"][i])]
    truth = open_recording(path).truth
    x, y, yaw = dm.data["pose"][i].double().numpy()
    # what the exported predictor's contract cuts: centred 1.5 m ahead, 24 cells of 0.125 m
    patch, inside = extract_patches(
        truth.heights, truth.resolution_m, truth.origin_xy, [x], [y], [yaw], 24, 0.125, offset_m=1.5
    )
    assert bool(inside[0])
    expected = (patch - centre_heights(patch)).to(torch.float16).float()
    torch.testing.assert_close(dm.data["patches"][i : i + 1].float(), expected, atol=2e-3, rtol=0)


def test_patch_geometry_must_match_the_run_length(tiny_seed004_recordings, tmp_path):
    with pytest.raises(
        ValueError, match=r"data.patch_resolution_m=0.04: .* needs data.patch_resolution_m=0.125"
    ):
        _dm(tiny_seed004_recordings, tmp_path, patch_resolution_m=0.04)
    with pytest.raises(
        ValueError, match=r"data.patch_offset_m=0: .* needs data.patch_offset_m=1.5"
    ):
        _dm(tiny_seed004_recordings, tmp_path, patch_offset_m=0)
    with pytest.raises(ValueError, match="seed 004's runs are simulated by 'sim' only"):
        _dm(tiny_seed004_recordings, tmp_path, source="kinematic")
