"""The dense terrain-image predictor (kind "terrain_image"): contract, checks, export."""

import json

import numpy as np
import pytest
import torch
from scipy.ndimage import map_coordinates

from trav_nets.export import (
    PREDICTORS,
    TerrainImagePredictor,
    example_frames,
    export_predictor,
    fold_batch_norm,
    load_predictor,
    predictor_meta,
    quiet_jit,
    script_quietly,
)
from trav_nets.nets import PatchCNN, normalise_rgb

CLASSES = ["asphalt", "grass", "gravel"]
SPEED = {"method": "divide", "reference_speed_m_s": 0.5, "exponent": 1.0}


def make_predictor(net: PatchCNN | None = None, cost_mean=2.0, cost_std=0.5, meta=True):
    if net is None:
        torch.manual_seed(0)
        net = PatchCNN(len(CLASSES), width=16)
        # non-trivial batch-norm statistics, so that eval mode (and the folding) matters
        net.train()
        with torch.no_grad():
            net(normalise_rgb(example_frames(8, 64, 64, seed=9)))
        net.eval()
    args = dict(
        net=net,
        classes=CLASSES,
        cost_mean=cost_mean,
        cost_std=cost_std,
        cost_unit="m/s^2",
        speed_normalisation=SPEED,
        patch_size_px=64,
        patch_size_m=0.3,
    )
    predictor = TerrainImagePredictor(**args)
    if meta:
        predictor = TerrainImagePredictor(**args, meta_json=json.dumps(predictor_meta(predictor)))
    return net, predictor


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    net, predictor = make_predictor()
    out = tmp_path_factory.mktemp("terrain_image")
    report = export_predictor(predictor, out)
    loaded = {fmt: load_predictor(report["paths"][fmt]) for fmt in ("ts", "pt2")}
    return net, predictor, report, loaded


def test_registered_kind():
    assert PREDICTORS["terrain_image"] is TerrainImagePredictor


@pytest.mark.parametrize("hw", [(64, 64), (240, 320), (97, 131)])
def test_outputs_are_at_input_resolution_and_probs_sum_to_one(hw):
    _, predictor = make_predictor()
    frames = example_frames(2, *hw, seed=1)
    probs, cost = predictor(frames)
    assert probs.shape == (2, 3, *hw) and cost.shape == (2, 1, *hw)
    assert probs.dtype == cost.dtype == torch.float32
    assert float(probs.min()) >= 0 and float(probs.max()) <= 1
    assert (probs.sum(1) - 1).abs().max() <= 1e-5
    assert not probs.requires_grad and not cost.requires_grad


def test_probs_are_the_softmax_of_logits_interpolated_at_pixel_over_stride():
    net, predictor = make_predictor()
    frames = example_frames(1, 75, 90, seed=2)
    with torch.no_grad():
        logits, cost_cells = net(normalise_rgb(frames))
    probs, cost = predictor(frames)
    # cell (u, v) is centred on pixel (8 u, 8 v); beyond the last cell, the edge value
    rows, cols = np.mgrid[0:75, 0:90] / 8.0
    ref = np.stack(
        [map_coordinates(m, [rows, cols], order=1, mode="nearest") for m in logits[0].numpy()]
    )
    ref = np.exp(ref - ref.max(0)) / np.exp(ref - ref.max(0)).sum(0)
    np.testing.assert_allclose(probs[0].numpy(), ref, atol=1e-5)
    ref_cost = 2.0 + 0.5 * map_coordinates(
        cost_cells[0, 0].numpy(), [rows, cols], order=1, mode="nearest"
    )
    np.testing.assert_allclose(cost[0, 0].numpy(), ref_cost, atol=1e-5)


def test_cost_is_denormalised_with_the_training_mean_and_std():
    net = PatchCNN(len(CLASSES), width=8).eval()
    with torch.no_grad():
        net.cost_head.weight.zero_()
        net.cost_head.bias.fill_(1.5)  # the head outputs c = 1.5 everywhere
    _, predictor = make_predictor(net, cost_mean=3.0, cost_std=0.4, meta=False)
    _, cost = predictor(example_frames(2, 97, 131))
    np.testing.assert_allclose(cost.numpy(), 3.0 + 0.4 * 1.5, atol=1e-6)


def test_constant_logits_give_the_softmax_everywhere():
    net = PatchCNN(len(CLASSES), width=8).eval()
    with torch.no_grad():
        net.class_head.weight.zero_()
        net.class_head.bias.copy_(torch.tensor([0.0, 1.0, 2.0]))
    _, predictor = make_predictor(net, meta=False)
    probs, _ = predictor(example_frames(1, 64, 80))
    ref = np.exp([0.0, 1.0, 2.0]) / np.exp([0.0, 1.0, 2.0]).sum()
    np.testing.assert_allclose(probs[0].numpy().reshape(3, -1).T, np.tile(ref, (64 * 80, 1)), 1e-6)


def test_folded_batch_norm_matches_the_eager_net():
    net, _ = make_predictor()
    folded = fold_batch_norm(net)
    assert not any(isinstance(m, torch.nn.BatchNorm2d) for m in folded.modules())
    x = normalise_rgb(example_frames(2, 64, 96, seed=4))
    with torch.no_grad():
        for a, b in zip(folded(x), net(x)):
            assert (a - b).abs().max() <= 1e-5


def test_classes_must_match_the_net():
    with pytest.raises(ValueError, match="classes"):
        TerrainImagePredictor(PatchCNN(4, width=8), CLASSES, 0.0, 1.0, "m/s^2", None, 64, 0.3)
    with pytest.raises(ValueError, match="cost_std"):
        TerrainImagePredictor(PatchCNN(3, width=8), CLASSES, 0.0, 0.0, "m/s^2", None, 64, 0.3)


BAD_INPUTS = {
    "rank 3": (lambda f: f[0], "expected a rank-4 tensor.*got rank 3"),
    "4 channels": (lambda f: torch.cat([f, f[:, :1]], 1), "expected 3 channels.*got 4"),
    "float32": (lambda f: f.float() / 255, "expected uint8 RGB"),
    "32x32": (lambda f: f[:, :, :32, :32], "expected height and width >= 64.*got 32x32"),
}


@pytest.mark.parametrize("scripted", [False, True], ids=["eager", "scripted"])
@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_bad_frames_raise_naming_the_problem(case, scripted):
    _, predictor = make_predictor(meta=False)
    module = script_quietly(predictor) if scripted else predictor
    make, message = BAD_INPUTS[case]
    bad = make(example_frames(2, 64, 64))
    with pytest.raises((ValueError, torch.jit.Error), match="frames: " + message):
        module(bad)


def test_export_round_trip_keeps_meta_fields(exported):
    _, _, report, loaded = exported
    assert set(report["paths"]) == {"ts", "pt2"} and not report["skipped"]
    for fmt in ("ts", "pt2"):
        assert report["max_abs_diff"][fmt] <= 1e-4
        _, meta = loaded[fmt]
        assert meta["kind"] == "terrain_image" and meta["version"] == 1
        assert meta["classes"] == CLASSES
        assert meta["cost_unit"] == "m/s^2"
        assert meta["speed_normalisation"] == SPEED
        assert meta["patch_size_px"] == 64 and meta["patch_size_m"] == 0.3
        assert meta["dense_stride"] == 8 and meta["receptive_field_px"] == 71
        assert meta["input"]["dtype"] == "uint8"
        assert meta["input"]["shape"] == ["N", 3, "H", "W"]
        assert meta["output"]["names"] == ["probs", "cost"]
    assert json.loads(loaded["ts"][0].meta()) == loaded["ts"][1]


@pytest.mark.parametrize("shape", [(1, 64, 64), (3, 97, 131), (1, 240, 320)])
def test_ts_and_pt2_match_eager_at_other_batch_and_frame_sizes(exported, shape):
    _, predictor, _, loaded = exported
    frames = example_frames(shape[0], shape[1], shape[2], seed=11)
    ref = predictor(frames)
    for fmt in ("ts", "pt2"):
        with torch.no_grad(), quiet_jit():
            got = loaded[fmt][0](frames)
        for a, b in zip(got, ref):
            assert a.shape == b.shape, fmt
            assert (a - b).abs().max() <= 1e-4, fmt


def test_pt2_rejects_bad_frames(exported):
    module = torch.export.load(exported[2]["paths"]["pt2"]).module()  # the program's own guards
    frames = example_frames(2, 64, 64)
    with pytest.raises(RuntimeError, match="dtype mismatch"):
        module(frames.float())
    with pytest.raises(AssertionError, match=r"size\(\)\[1\] == 3"):
        module(torch.cat([frames, frames[:, :1]], 1))
    with pytest.raises(AssertionError, match=r"size\(\)\[2\] >= 64"):
        module(frames[:, :, :32, :32])


def test_example_frames_are_uint8_rgb():
    frames = example_frames(3, 70, 90, seed=5)
    assert frames.shape == (3, 3, 70, 90) and frames.dtype == torch.uint8
    assert frames.float().std() > 10
    assert torch.equal(frames, example_frames(3, 70, 90, seed=5))


@pytest.mark.parametrize(
    "kwargs",
    [{"chroma": True}, {"log_input": True}, {"local_norm_px": 8.0}],
    ids=["chroma", "log_input", "local_norm"],
)
def test_a_chroma_or_log_input_net_exports_and_its_probs_at_cell_centres_are_the_eager_softmax(
    tmp_path, kwargs
):
    torch.manual_seed(0)
    net = PatchCNN(len(CLASSES), width=8, **kwargs)
    net.train()
    with torch.no_grad():
        net(normalise_rgb(example_frames(8, 64, 64, seed=9)))
    net.eval()
    _, predictor = make_predictor(net)
    frames = example_frames(2, 80, 96, seed=3)
    with torch.no_grad():
        logits, _ = net(normalise_rgb(frames))
    probs, _ = predictor(frames)
    # cell (u, v) is centred on pixel (8 u, 8 v)
    np.testing.assert_allclose(
        probs[:, :, ::8, ::8].numpy(), torch.softmax(logits, 1).numpy(), atol=1e-5
    )
    report = export_predictor(predictor, tmp_path)
    for fmt in ("ts", "pt2"):
        module = load_predictor(report["paths"][fmt])[0]
        with torch.no_grad(), quiet_jit():
            got = module(frames)
        assert (got[0] - probs).abs().max() <= 1e-4, fmt
