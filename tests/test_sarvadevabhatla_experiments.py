"""Sarvadevabhatla's experiments: fusion (eq. 9-14) and re-training weights (eq. 15) against hand
computations, the k-means desirable regions on a hand-made image, and the whole run on a
tiny fake patch data module whose colours and vibrations give the classes away."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest
import skimage.color
import torch

from trav_nets.eval.sarvadevabhatla import (
    PAPER_TABLES,
    desirable_regions,
    fit_classifier,
    pixel_features,
    prior_fusion,
    prior_matrix,
    product_fusion,
    retrain_visual,
    retrain_weights,
    sarvadevabhatla_experiments,
    traversed_split,
    world_split,
)

CLASSES = ["grass", "road"]
COLOURS = {0: (40, 150, 40), 1: (120, 120, 120)}  # grass green, road grey
AMPLITUDE = {0: 3.0, 1: 0.5}  # m/s^2 of the vertical vibration
COST = {0: 4.0, 1: 1.0}
PIXEL_RC = {0: (40.0, 50.0), 1: (40.0, 12.0)}  # where a class's patch sits in a frame


class FakePatchData:
    """A duck-typed set-up patch data module: 4 worlds x 2 lightings, one recording each;
    4 frames per recording with one grass and one road patch; a patch's colour and its
    accelerometer amplitude are its class's (dimmer under non-uniform light)."""

    def __init__(self, size: int = 24, samples: int = 64, seed: int = 0) -> None:
        g = np.random.default_rng(seed)
        worlds = [f"park/{w}" for w in range(4) for _ in range(2)]
        self.data = {
            "lighting_names": ["uniform", "nonuniform"],
            "recordings": [f"rec{r}" for r in range(8)],
            "worlds": worlds,
            "rate_hz": 200.0,
        }
        self.splits = {"train": [0, 1, 2, 3], "val": [4, 5], "test": [6, 7]}
        self.class_names = list(CLASSES)
        self.recordings_dir = "fake"
        self.fields: dict[str, dict[str, torch.Tensor]] = {}
        self.datasets = {}
        t = np.arange(samples) / 200.0
        for split, recs in self.splits.items():
            cols = {k: [] for k in ("terrain_class", "lighting", "recording", "frame")}
            patches, accel, px = [], [], []
            for r in recs:
                for f in range(4):
                    for c in (0, 1):
                        gain = 1.0 if r % 2 == 0 else 0.6
                        rgb = np.array(COLOURS[c]) * gain
                        img = rgb[:, None, None] + g.normal(0, 4, (3, size, size))
                        patches.append(np.clip(img, 0, 255).astype(np.uint8))
                        z = AMPLITUDE[c] * np.sin(2 * np.pi * 20 * t) + g.normal(0, 0.05, samples)
                        accel.append(np.stack([g.normal(0, 0.05, samples)] * 2 + [9.81 + z]))
                        px.append(PIXEL_RC[c])
                        for k, v in zip(cols, (c, r % 2, r, f)):
                            cols[k].append(v)
            fields = {k: torch.tensor(v, dtype=torch.int64) for k, v in cols.items()}
            fields["accel"] = torch.tensor(np.array(accel), dtype=torch.float32)
            fields["distance_m"] = torch.tensor([1.0 + 0.1 * f for f in cols["frame"]])
            self.fields[split] = fields
            self._px = getattr(self, "_px", {})
            self._px[split] = np.array(px)
            y = fields["terrain_class"]
            cost = torch.tensor([COST[int(c)] for c in y], dtype=torch.float32)
            cost += torch.linspace(0, 0.2, len(y))
            self.datasets[split] = SimpleNamespace(
                patches=torch.from_numpy(np.stack(patches)), cost=cost, classes=y.clone()
            )

    def split_field(self, split: str, key: str) -> torch.Tensor:
        return self.fields[split][key]

    def patch_pixels(self, split: str) -> np.ndarray:
        return self._px[split]

    def example_frames(self, split: str, n: int = 4) -> list[dict]:
        out = []
        for r in self.splits[split][:n]:
            rgb = np.zeros((48, 64, 3), np.uint8)
            truth = np.zeros((48, 64), np.int64)
            rgb[:] = COLOURS[0]
            rgb[:, :28] = COLOURS[1]
            truth[:, :28] = 1
            rgb[:12], truth[:12] = (150, 190, 230), -1  # sky
            out.append({"rgb": rgb, "truth_class": truth, "recording": f"rec{r}", "frame": 1})
        return out


class FakeWriter:
    def __init__(self) -> None:
        self.tags: list[str] = []

    def add_figure(self, tag: str, fig) -> None:
        self.tags.append(tag)


# ---------------------------------------------------------------------- eq. 9-15


def test_product_fusion_is_eq9_normalised():
    p_vis = torch.tensor([[0.6, 0.4], [0.2, 0.8]])
    p_acc = torch.tensor([[0.5, 0.5], [0.9, 0.1]])
    # products 0.30, 0.20 and 0.18, 0.08
    want = torch.tensor([[0.6, 0.4], [0.18 / 0.26, 0.08 / 0.26]], dtype=torch.float64)
    torch.testing.assert_close(product_fusion(p_vis, p_acc), want)


def test_prior_fusion_matches_eq12_by_hand():
    cm_vis = torch.tensor([[8, 2], [1, 9]])
    cm_acc = torch.tensor([[5, 5], [0, 10]])
    p_vis, p_acc = [0.7, 0.3], [0.4, 0.6]
    a_vis = [[8 / 9, 2 / 11], [1 / 9, 9 / 11]]  # m_ij / sum_k m_kj
    a_acc = [[5 / 5, 5 / 15], [0 / 5, 10 / 15]]
    want = [
        sum(0.5 * a_vis[i][j] * p_vis[j] + 0.5 * a_acc[i][j] * p_acc[j] for j in range(2))
        for i in range(2)
    ]
    want = torch.tensor([w / sum(want) for w in want], dtype=torch.float64)
    got = prior_fusion(torch.tensor([p_vis]), torch.tensor([p_acc]), cm_vis, cm_acc)
    torch.testing.assert_close(got[0], want)


def test_prior_matrix_takes_a_never_predicted_class_at_its_word():
    a = prior_matrix(torch.tensor([[4, 0], [2, 0]]))
    torch.testing.assert_close(a, torch.tensor([[4 / 6, 0.0], [2 / 6, 1.0]], dtype=torch.float64))


def test_retrain_weights_are_alpha_and_alpha_over_100():
    w = retrain_weights(3, 2, alpha=2.0)
    torch.testing.assert_close(w, torch.tensor([0.02, 0.02, 0.02, 2.0, 2.0], dtype=torch.float64))
    with pytest.raises(ValueError, match="alpha"):
        retrain_weights(1, 1, alpha=0.0)


OPTS = {"n_rounds": 1, "softmax_k": 5.0, "retrain_old_factor": 0.01}


def _old_and_new():
    x_old = torch.linspace(0, 1, 50, dtype=torch.float64)[:, None]
    y_old = (x_old[:, 0] >= 0.5).long()
    x_new = torch.tensor([[0.1], [0.15], [0.2], [0.25], [0.3]], dtype=torch.float64)
    return x_old, y_old, x_new, torch.ones(5, dtype=torch.int64)


def test_retrain_old_samples_weighted_zero_do_not_change_the_fit():
    x_old, y_old, x_new, y_new = _old_and_new()
    y_new = torch.tensor([0, 0, 1, 1, 1])
    got = retrain_visual(x_old, y_old, x_new, y_new, 2, {**OPTS, "n_rounds": 5}, old_factor=0.0)
    alone = fit_classifier(x_new, y_new, 2, 5)
    # (the zero-weight samples only add candidate thresholds: compare on the samples fitted)
    torch.testing.assert_close(got.proba(x_new), alone.proba(x_new))


def test_retrain_eq15_follows_the_relabelled_patches_and_reversed_weights_do_not():
    x_old, y_old, x_new, y_new = _old_and_new()
    probe = torch.tensor([[0.2]], dtype=torch.float64)
    eq15 = retrain_visual(x_old, y_old, x_new, y_new, 2, OPTS)  # new alpha, old alpha/100
    reversed_ = retrain_visual(x_old, y_old, x_new, y_new, 2, OPTS, old_factor=100.0)
    assert int(eq15.proba(probe).argmax(1)) == 1
    assert int(reversed_.proba(probe).argmax(1)) == 0


# ---------------------------------------------------------------------- splits


def test_world_split_holds_out_whole_worlds():
    world = torch.tensor([0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7, 8, 8, 9, 9])
    test = world_split(world, 0.3, seed=3)
    held = torch.unique(world[test])
    assert held.numel() == 3
    assert torch.equal(test, torch.isin(world, held))
    with pytest.raises(ValueError, match="two or more"):
        world_split(torch.zeros(4, dtype=torch.int64), 0.3, 0)


def test_traversed_split_takes_the_first_frames_of_each_recording():
    rec = torch.tensor([0, 0, 0, 0, 1, 1, 1, 1])
    frame = torch.tensor([3, 0, 1, 2, 10, 10, 11, 12])
    got = traversed_split(rec, frame, 0.5)
    assert got.tolist() == [False, True, True, False, True, True, False, False]


# ---------------------------------------------------------------------- k-means (4.2.1)


def test_pixel_features_are_rgb_hue_ratio_row_column():
    rgb = np.zeros((3, 4, 3), np.uint8)
    rgb[1, 2] = (10, 200, 50)
    f = pixel_features(rgb)[1, 2]
    hue = skimage.color.rgb2hsv(rgb[1:2, 2:3])[0, 0, 0]
    np.testing.assert_allclose(f, [10 / 255, 200 / 255, 50 / 255, hue, 201 / 51, 1, 2], rtol=1e-6)


def test_desirable_regions_grow_from_the_seed_to_its_colour():
    rgb = np.zeros((40, 60, 3), np.uint8)
    rgb[:, :30] = (128, 128, 128)
    rgb[:, 30:] = (30, 160, 40)
    thresholds = np.arange(0, 10, 0.05).tolist() + [1e9]
    res = desirable_regions(rgb, np.array([[30, 10]]), thresholds, k=10, crop_top_fraction=0.25)
    left = np.zeros((40, 60), bool)
    left[10:, :30] = True
    assert res.row0 == 10
    assert not res.regions[:, :10].any()  # the crop
    assert res.regions[0, 30, 10] and not (res.regions[0] & ~left).any()
    assert any(np.array_equal(r, left) for r in res.regions)  # some threshold: exactly grey
    assert res.regions[-1, 10:].all()
    assert desirable_regions(rgb, np.array([[2, 10]]), [0.0], crop_top_fraction=0.25) is None


# ---------------------------------------------------------------------- end to end


def test_sarvadevabhatla_experiments_end_to_end_on_fake_data(tmp_path):
    dm = FakePatchData()
    probs = {s: torch.nn.functional.one_hot(d.classes, 2).float() for s, d in dm.datasets.items()}
    writer = FakeWriter()
    opts = {"sarvadevabhatla": {"split": "datamodule", "max_patches": None, "n_rounds": 10,
                        "kmeans_frames": 2, "kmeans_max_pixels": 1500}}  # fmt: skip
    res = sarvadevabhatla_experiments(dm, opts, tmp_path, writer=writer, model_probs=probs)
    out = tmp_path / "sarvadevabhatla"
    for name in ("table3", "table4", "table5", "retrain", "kmeans"):
        assert (out / f"{name}.md").is_file()
    for png in ("table3", "table4_all", "table4_nonuniform", "table5_all", "retrain_all", "kmeans"):
        assert (out / f"{png}.png").is_file()
        assert f"sarvadevabhatla/{png}" in writer.tags
    # colours and amplitudes give the classes away: every classifier is right
    for key in ("table3/visual", "table3/accelerometric", "table3/cnn", "table4/all/combined",
                "table4/nonuniform/visual", "table5/all/prior_test", "table5/all/prior_cv"):  # fmt: skip
        assert res[f"sarvadevabhatla/{key}/acc"] == 1.0, key
    assert res["sarvadevabhatla/test_patches"] == 16  # the test split: 2 recordings x 8 patches
    assert res["sarvadevabhatla/kmeans/iou_grown"] == pytest.approx(1.0)
    table3 = (out / "table3.md").read_text()
    assert "| RD | GR | CO | GV |" in table3 and "paper %" in table3
    assert f"{PAPER_TABLES['table3']['visual'][1][1]:.2f}" in table3  # the paper's grass
    js = json.loads((out / "table.json").read_text())
    assert set(js) == {"table3", "table4", "table5", "retrain", "kmeans"}
    assert js["table4"]["all lightings"]["confusion_counts"]["visual"] == [[8, 0], [0, 8]]
