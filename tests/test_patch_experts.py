"""The product of patch-CNN experts (PatchCNNExperts): its maps, patch outputs, training
losses and predictor against the experts computed one by one."""

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from trav_nets.export.terrain_image import TerrainImagePredictor, example_frames
from trav_nets.nets import NETS, PatchCNN, PatchCNNExperts, normalise_rgb
from trav_nets.nets.patch_cnn import RECEPTIVE_FIELD_PX, gaussian_kernel
from trav_nets.tasks import TerrainImageTask

LAYOUT = {
    "classes": ["a", "b", "c"],
    "patch_px": 32,
    "patch_m": 0.3,
    "cost": "amplitude_distance",
    "cost_unit": "m/s^2",
    "speed_normalisation": None,
    "learn_classes": True,
    "cost_mean": 2.0,
    "cost_std": 3.0,
}
EXPERTS = [{}, {"local_norm_px": 4.0}]


def _experts(k: int = 3, seed: int = 0, **kwargs) -> PatchCNNExperts:
    """Eval-mode experts whose batch-norm statistics are not the identity."""
    torch.manual_seed(seed)
    net = PatchCNNExperts(k, experts=EXPERTS, width=8, dropout=0.0, **kwargs)
    net.train()
    with torch.no_grad():
        net(torch.randn(8, 3, 48, 48) * 2 + 0.5)
    return net.eval()


def _softmax(v: np.ndarray, axis: int = 1) -> np.ndarray:
    e = np.exp(v - v.max(axis=axis, keepdims=True))
    return e / e.sum(axis=axis, keepdims=True)


def _product(probs: list[np.ndarray], axis: int = 1) -> np.ndarray:
    p = np.prod(np.stack(probs), axis=0)
    return p / p.sum(axis=axis, keepdims=True)


def test_registered_as_a_terrain_image_net():
    assert NETS["patch_cnn_experts"] is PatchCNNExperts
    assert PatchCNNExperts.family == "terrain_image"


def test_dense_class_map_is_the_normalised_product_of_the_experts_probabilities():
    net = _experts()
    x = torch.randn(2, 3, 56, 72)
    with torch.no_grad():
        logits, cost = net(x)
        own = [m(x) for m in net.members]
    want = _product([_softmax(lg.double().numpy()) for lg, _ in own])
    np.testing.assert_allclose(_softmax(logits.double().numpy()), want, atol=1e-6)
    np.testing.assert_allclose(cost.numpy(), (own[0][1] + own[1][1]).numpy() / 2, atol=1e-6)
    assert logits.shape == (2, 3, 7, 9) and net.output_size(56, 72) == (7, 9)


@pytest.mark.parametrize(("pool", "margin"), [("mean", 0), ("centre", 8), ("prob_mean", 8)])
def test_patch_outputs_are_the_product_of_each_experts_own_pooled_reading(pool, margin):
    net = _experts(class_pool=pool)
    x = torch.randn(4, 3, 32 + 2 * margin, 32 + 2 * margin)
    with torch.no_grad():
        logits, cost = net.patch_outputs(x, margin)
        own = [m.patch_outputs(x, margin) for m in net.members]
    want = _product([_softmax(lg.double().numpy()) for lg, _ in own])
    np.testing.assert_allclose(_softmax(logits.double().numpy()), want, atol=1e-6)
    np.testing.assert_allclose(cost.numpy(), (own[0][1] + own[1][1]).numpy() / 2, atol=1e-6)


def test_experts_share_the_common_arguments_and_keep_their_own():
    net = PatchCNNExperts(4, experts=[{}, {"local_norm_px": 4.0, "chroma": True}], width=8,
                          class_pool="centre")  # fmt: skip
    a, b = net.members
    assert (a.width, b.width) == (8, 8) and (a.class_pool, b.class_pool) == ("centre",) * 2
    assert (a.local_norm_px, b.local_norm_px) == (0.0, 4.0) and (a.chroma, b.chroma) == (0, 1)
    # the union of the fields: the second's widened by its local mean's reach, both sides
    assert net.receptive_field_px == RECEPTIVE_FIELD_PX + gaussian_kernel(4.0).numel() - 1
    assert net.class_pool == "centre" and net.expert_kwargs[1]["local_norm_px"] == 4.0


def _single_tasks(task: TerrainImageTask) -> list[TerrainImageTask]:
    """One plain patch-CNN task per expert of ``task``, holding that expert's weights."""
    singles = []
    for member, own in zip(task.net.members, EXPERTS, strict=True):
        t = TerrainImageTask(net_kwargs={"width": 8, "dropout": 0.0, **own}, **LAYOUT)
        t.net.load_state_dict(member.state_dict())
        t.eval()
        singles.append(t)
    return singles


def _batch(side: int = 32, cells: bool = False):
    g = torch.Generator().manual_seed(1)
    x = torch.randint(0, 256, (5, 3, side, side), dtype=torch.uint8, generator=g)
    cost = torch.tensor([1.0, float("nan"), 7.0, 3.0, 0.5])
    y = torch.randint(0, 3, (5, side // 8, side // 8) if cells else (5,), generator=g)
    return x, cost, y


@pytest.mark.parametrize("cells", [False, True])
def test_each_expert_trains_on_its_own_loss_as_if_alone(cells):
    task = TerrainImageTask(net="patch_cnn_experts",
                            net_kwargs={"experts": EXPERTS, "width": 8, "dropout": 0.0},
                            **LAYOUT)  # fmt: skip
    task.eval()
    batch = _batch(cells=cells)
    loss, logits, y, parts = task._losses(batch)
    singles = _single_tasks(task)
    alone = [t._losses(batch) for t in singles]
    assert loss.item() == pytest.approx(sum(a[0].item() for a in alone), rel=1e-5)
    for key in ("class", "cost"):
        assert parts[key].item() == pytest.approx(sum(a[3][key].item() for a in alone), rel=1e-5)
    # the training accuracy reads the product of the two
    want = _product([_softmax(a[1].detach().double().numpy()) for a in alone])
    np.testing.assert_allclose(_softmax(logits.detach().double().numpy()), want, atol=1e-6)
    assert torch.equal(y, alone[0][2])
    # an expert's gradient is that of its own loss alone: no expert learns from the other
    loss.backward()
    alone[1][0].backward()
    for mine, ref in zip(task.net.members[1].parameters(), singles[1].net.parameters(),
                         strict=True):  # fmt: skip
        torch.testing.assert_close(mine.grad, ref.grad, rtol=1e-4, atol=1e-6)


def test_without_train_each_the_loss_is_the_products_cross_entropy():
    task = TerrainImageTask(net="patch_cnn_experts",
                            net_kwargs={"experts": EXPERTS, "width": 8, "dropout": 0.0,
                                        "train_each": False},
                            **{**LAYOUT, "cost_mean": 0.0, "cost_std": 1.0})  # fmt: skip
    task.eval()
    x, cost, y = _batch()
    cost = torch.full_like(cost, float("nan"))  # the class loss alone
    loss, _, _, _ = task._losses((x, cost, y))
    with torch.no_grad():
        own = [m.patch_outputs(normalise_rgb(x)) for m in task.net.members]
    p = _product([_softmax(lg.double().numpy()) for lg, _ in own])
    want = -np.log(p[np.arange(len(y)), y.numpy()]).mean()
    assert loss.item() == pytest.approx(want, rel=1e-5)


def test_predictor_at_cell_centres_is_the_product_of_the_experts_own_predictors():
    net = _experts(4)
    args = (["a", "b", "c", "d"], 2.0, 3.0, "m/s^2", None, 64, 0.3)
    both = TerrainImagePredictor(net, *args).eval()
    own = [TerrainImagePredictor(m, *args).eval() for m in net.members]
    frames = example_frames(2, 96, 128, seed=3)
    with torch.no_grad():
        probs, cost = both(frames)
        singles = [p(frames) for p in own]
    # at pixel (8 u, 8 v) the upsampled maps are the cells themselves (no interpolation)
    at = (slice(None), slice(None), slice(0, None, 8), slice(0, None, 8))
    want = _product([s[0][at].double().numpy() for s in singles])
    np.testing.assert_allclose(probs[at].numpy(), want, atol=1e-5)
    np.testing.assert_allclose(probs.sum(1).numpy(), 1.0, atol=1e-5)
    np.testing.assert_allclose(cost.numpy(), (singles[0][1] + singles[1][1]).numpy() / 2,
                               rtol=1e-5, atol=1e-5)  # fmt: skip


def test_meta_names_each_experts_arguments_and_the_shared_class_reading():
    task = TerrainImageTask(net="patch_cnn_experts",
                            net_kwargs={"experts": [{}, {"local_norm_px": 16.0}], "width": 8,
                                        "class_pool": "centre"},
                            **LAYOUT)  # fmt: skip
    meta = task.predictor_meta()
    assert meta["experts"] == [{}, {"local_norm_px": 16.0}]
    assert meta["class_pool"] == "centre" and meta["class_window"] == 0
    # 71 px and the local mean's 2 ceil(3 sigma) = 96 px
    assert task.build_predictor().contract()["receptive_field_px"] == 71 + 96


@pytest.mark.parametrize(
    ("experts", "match"),
    [
        ([{}], r"experts must be a list of at least two mappings"),
        ({"local_norm_px": 16}, r"experts must be a list of at least two mappings"),
        ([{}, 16], r"experts\[1\] must be a mapping of PatchCNN arguments, got 16"),
        ([{}, {"class_pool": "mean"}], r"experts\[1\] sets \['class_pool'\]: every expert"),
        ([{"sigma": 3}, {}], r"experts\[0\] = \{'sigma': 3\} .*unexpected keyword"),
        ([{}, {"local_norm_px": -1}], r"local_norm_px must be a sigma >= 0"),
    ],
)
def test_bad_experts_are_named(experts, match):
    with pytest.raises(ValueError, match=match):
        PatchCNNExperts(3, experts=experts, width=8)


def test_a_single_patch_cnn_is_unchanged_by_the_experts_training_path():
    """The task's loss on a plain PatchCNN is still its one cross-entropy and Huber loss."""
    task = TerrainImageTask(net_kwargs={"width": 8, "dropout": 0.0}, **LAYOUT)
    task.eval()
    x, cost, y = _batch()
    loss, logits, _, parts = task._losses((x, cost, y))
    assert isinstance(task.net, PatchCNN) and task._trained_nets() == [task.net]
    with torch.no_grad():
        lg, z = task.net.patch_outputs(normalise_rgb(x))
    ok = torch.isfinite(cost)
    want = F.cross_entropy(lg, y) + F.huber_loss(z[ok], (cost[ok] - 2.0) / 3.0)
    assert loss.item() == pytest.approx(float(want), rel=1e-5)
    torch.testing.assert_close(logits.detach(), lg)
