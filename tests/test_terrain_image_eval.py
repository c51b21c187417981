"""How evaluate.py reads a patch's class and cost from a dense terrain_image predictor."""

import numpy as np
import pytest
import torch

from trav_nets.eval.terrain_image import patch_predictions
from trav_nets.tasks import TerrainImageTask


def _maps_predictor(k: int = 3, seed: int = 0):
    """A stand-in predictor: fixed random probability and cost maps of each input's size."""
    gen = torch.Generator().manual_seed(seed)

    def predict(x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        n, _, h, w = x.shape
        probs = torch.softmax(torch.randn(n, k, h, w, generator=gen), dim=1)
        cost = torch.rand(n, 1, h, w, generator=gen)
        predict.last = (probs.clone(), cost.clone())
        return probs, cost

    return predict


@pytest.mark.parametrize("hw", [(64, 64), (65, 17)])
def test_centre_pool_reads_the_central_pixels_and_the_mean_pool_all_of_them(hw):
    h, w = hw
    patches = torch.zeros(2, 3, h, w, dtype=torch.uint8)
    for pool in ("mean", "centre"):
        predict = _maps_predictor()
        probs, cost = patch_predictions(predict, patches, class_pool=pool)
        maps, cost_maps = (m.numpy() for m in predict.last)
        if pool == "mean":
            ref = maps.mean(axis=(2, 3))
        else:  # by hand: rows 31, 32 of an even 64; row 32 of an odd 65; column 8 of 17
            rows = [31, 32] if h == 64 else [32]
            cols = [31, 32] if w == 64 else [8]
            ref = maps[:, :, rows][:, :, :, cols].mean(axis=(2, 3))
        np.testing.assert_allclose(probs.numpy(), ref, rtol=1e-6)
        # the cost is the mean over the patch either way
        np.testing.assert_allclose(cost.numpy(), cost_maps.mean(axis=(1, 2, 3)), rtol=1e-6)


def test_patch_predictions_names_a_bad_class_pool():
    with pytest.raises(ValueError, match="class_pool='middle'"):
        patch_predictions(_maps_predictor(), torch.zeros(1, 3, 8, 8, dtype=torch.uint8),
                          class_pool="middle")  # fmt: skip


def _small_task(**kwargs) -> TerrainImageTask:
    """A width-8 patch CNN task with its layout given (no data module)."""
    layout = {"classes": ["grass", "gravel"], "patch_px": 64, "patch_m": 0.3,
              "cost": "amplitude_distance", "cost_unit": "m/s^2", "learn_classes": True,
              "cost_mean": 1.0, "cost_std": 1.0}  # fmt: skip
    return TerrainImageTask(**{**layout, **kwargs})


@pytest.mark.parametrize("pool", ["mean", "centre"])
def test_the_predictor_meta_says_how_the_net_pooled_its_classes(pool):
    task = _small_task(net_kwargs={"width": 8, "class_pool": pool})
    assert task.net.class_pool == pool
    assert task.predictor_meta()["class_pool"] == pool


def test_purity_groups_are_empty_without_a_class_map_and_split_pure_mixed_per_lighting():
    from trav_nets.eval.terrain_image import purity_groups

    light = torch.tensor([0, 1, 0, 1])
    no_map = torch.full((4,), float("nan"))
    assert purity_groups(no_map, light, ["uniform", "nonuniform"]) == {}
    purity = torch.tensor([1.0, 0.5, float("nan"), 1.0])
    groups = purity_groups(purity, light, ["uniform", "nonuniform"])
    # the patch of unknown purity (NaN) is in neither group
    expected = {
        "pure": [1, 0, 0, 1], "pure/uniform": [1, 0, 0, 0], "pure/nonuniform": [0, 0, 0, 1],
        "mixed": [0, 1, 0, 0], "mixed/uniform": [0, 0, 0, 0], "mixed/nonuniform": [0, 1, 0, 0],
    }  # fmt: skip
    assert {g: m.int().tolist() for g, m in groups.items()} == expected


@pytest.mark.parametrize("pool", ["mean", "centre"])
def test_patches_with_a_margin_are_read_at_their_own_pixels_only(pool):
    m = 8
    patches = torch.zeros(2, 3, 64 + 2 * m, 64 + 2 * m, dtype=torch.uint8)
    predict = _maps_predictor()
    probs, cost = patch_predictions(predict, patches, class_pool=pool, margin_px=m)
    maps, cost_maps = (t.numpy()[:, :, 8:72, 8:72] for t in predict.last)  # by hand
    # the centre: rows and columns 31, 32 of the 64 px patch (39, 40 of the whole image)
    read = maps if pool == "mean" else maps[:, :, 31:33, 31:33]
    np.testing.assert_allclose(probs.numpy(), read.mean(axis=(2, 3)), rtol=1e-6)
    np.testing.assert_allclose(cost.numpy(), cost_maps.mean(axis=(1, 2, 3)), rtol=1e-6)


def test_the_predictor_meta_states_the_training_margin():
    task = _small_task(net_kwargs={"width": 8}, margin_px=16)
    assert task.predictor_meta()["margin_px"] == 16
