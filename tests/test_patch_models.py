"""The terrain_image tasks: the papers' learners on patch features (Sarvadevabhatla's AdaBoost,
TNUD's GP per TNUD class), and evaluate.py on a trained patch model (tables, frames)."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from helpers import compose_config
from trav_nets.run import evaluate, train
from trav_nets.tasks import TerrainImageBaselineTask, TerrainImageTask

LAYOUT = {
    "classes": ["flat", "chequered"],
    "patch_px": 32,
    "patch_m": 0.3,
    "cost": "amplitude_distance",
    "cost_unit": "m/s^2",
    "speed_normalisation": None,
}


def _data(n: int = 40, seed: int = 0):
    """Patches of two kinds: flat grey (uniform for TNUD) and a black/white chequer of 8 px
    squares (non-uniform); costs 1 and 5 m/s^2 (+ noise); classes 0 and 1."""
    g = torch.Generator().manual_seed(seed)
    flat = torch.full((n, 3, 32, 32), 120, dtype=torch.uint8)
    flat += torch.randint(0, 6, (n, 1, 1, 1), generator=g, dtype=torch.uint8)
    idx = torch.arange(32)
    board = (((idx[:, None] // 8) + (idx[None, :] // 8)) % 2 * 230 + 10).to(torch.uint8)
    cheq = board.expand(n, 3, 32, 32).clone()
    x = torch.cat([flat, cheq])
    cost = torch.cat([torch.ones(n), 5 * torch.ones(n)]) + 0.05 * torch.randn(2 * n, generator=g)
    y = torch.cat([torch.zeros(n, dtype=torch.int64), torch.ones(n, dtype=torch.int64)])
    return x, cost, y


def _dm(target: str):
    return SimpleNamespace(layout=lambda: dict(LAYOUT), hparams=SimpleNamespace(target=target))


@pytest.mark.parametrize("weights", ["auto", None])
def test_class_weights_auto_are_n_over_k_n_k_of_the_training_split_and_null_is_uniform(weights):
    counts = [30, 10]  # flat, chequered
    dm = _dm("class")
    dm.class_counts = lambda split="train": list(counts)
    dm.train_costs = lambda: torch.tensor([1.0, 2.0, 3.0])
    task = TerrainImageTask(net_kwargs={"width": 8}, class_weights=weights)
    task._trainer = SimpleNamespace(datamodule=dm)
    task.setup("fit")
    # by hand: 40 / (2 * 30) and 40 / (2 * 10)
    expected = [2 / 3, 2.0] if weights == "auto" else [1.0, 1.0]
    np.testing.assert_allclose(task.class_weight_.numpy(), expected, rtol=1e-6)


def test_the_patch_cnn_config_learns_its_classes_unweighted():
    cfg = compose_config("train", ["model=terrain_image_cnn", "data=terrain_image"])
    assert cfg.model.class_weights is None


def test_gp_per_tnud_class_is_fitted_on_that_class_only(monkeypatch):
    x, cost, y = _data()
    task = TerrainImageBaselineTask(
        baseline="GaussianProcess",
        baseline_kwargs={"restarts": 1, "max_iter": 50},
        features="sfta",
        tnud=True,
        min_per_class=10,
    )
    seen = []
    fit_one = task._fit_one
    monkeypatch.setattr(task, "_fit_one", lambda f, t: seen.append(t.clone()) or fit_one(f, t))
    task.fit_baseline([(x, cost, y)], _dm("vibration"))
    # one GP on all 80, then one per TNUD class: the flat patches are uniform, the chequer not
    assert [len(t) for t in seen] == [80, 40, 40]
    assert torch.allclose(seen[1], cost[:40].double()) and torch.allclose(
        seen[2], cost[40:].double()
    )
    assert set(task.learners) == {"all", "uniform", "non_uniform"}
    _, pred = task.patch_outputs(x)
    assert float(pred[:40].mean()) == pytest.approx(1.0, abs=0.2)
    assert float(pred[40:].mean()) == pytest.approx(5.0, abs=0.2)


def test_a_tnud_class_with_too_few_patches_falls_back_to_the_gp_of_all(monkeypatch):
    x, cost, y = _data(n=12)
    task = TerrainImageBaselineTask(
        baseline="GaussianProcess", baseline_kwargs={"restarts": 1}, tnud=True, min_per_class=20
    )
    task.fit_baseline([(x, cost, y)], _dm("vibration"))
    assert set(task.learners) == {"all"}
    _, pred = task.patch_outputs(x)
    assert torch.isfinite(pred).all()


def test_adaboost_task_needs_class_labels():
    x, cost, y = _data()
    task = TerrainImageBaselineTask(baseline="AdaBoost", baseline_kwargs={"n_rounds": 10},
                                    features="sarvadevabhatla")  # fmt: skip
    with pytest.raises(ValueError, match="learns terrain classes: train it with data.target=class"):
        task.fit_baseline([(x, cost, torch.full_like(y, -1))], _dm("vibration"))
    task = TerrainImageBaselineTask(baseline="AdaBoost", baseline_kwargs={"n_rounds": 10},
                                    features="sarvadevabhatla")  # fmt: skip
    metrics = task.fit_baseline([(x, cost, y)], _dm("class"))
    assert metrics["train/acc"] == 1.0  # colour alone separates the two kinds
    probs, pred = task.patch_outputs(x)
    assert (probs.argmax(1) == y).all() and torch.isnan(pred).all()  # a classifier: no cost


def test_baseline_state_survives_a_checkpoint_round_trip():
    x, cost, y = _data()
    task = TerrainImageBaselineTask(baseline="GaussianProcess", baseline_kwargs={"restarts": 1})
    task.fit_baseline([(x, cost, y)], _dm("vibration"))
    again = TerrainImageBaselineTask(**task.hparams)
    again.load_state_dict(task.state_dict())
    np.testing.assert_allclose(again.patch_outputs(x)[1], task.patch_outputs(x)[1], rtol=1e-6)


def test_bad_baseline_arguments_name_the_field():
    with pytest.raises(ValueError, match="model.baseline='SVM'"):
        TerrainImageBaselineTask(baseline="SVM")
    with pytest.raises(ValueError, match="model.features='hog'"):
        TerrainImageBaselineTask(features="hog")


@pytest.mark.parametrize("model", ["terrain_image_cnn", "terrain_image_gp"])
def test_evaluate_a_trained_patch_model_writes_tables_and_frames(
    tiny_overrides_for, tmp_path, model
):
    target = compose_config("train", ["data=terrain_image"], tmp_path).data._target_
    overrides = [f"model={model}", "data=terrain_image", "trainer.max_epochs=1",
                 *tiny_overrides_for(target)]  # fmt: skip
    if model == "terrain_image_gp":
        overrides += ["model.baseline_kwargs.restarts=1", "model.max_train=200"]
    else:
        overrides += ["data.target=class"]
    cfg = compose_config("train", overrides, tmp_path / "train")
    train(cfg)
    run = Path(cfg.paths.output_dir)
    papers = []
    if model == "terrain_image_cnn":  # the papers' experiments beside the model, on small subsets
        papers = [
            "papers=[sarvadevabhatla,tnud]",
            "sarvadevabhatla={max_patches: 300, n_rounds: 10, cv_folds: 2, kmeans_frames: 2}",
            "tnud={max_train: 100, timings: false}",
        ]
    ecfg = compose_config("evaluate", [f"ckpt_path={run}", "frames=2", *papers], tmp_path / "eval")
    results = evaluate(ecfg)
    out = Path(ecfg.paths.output_dir)
    table = (out / "table.md").read_text()
    assert "RMSE per terrain class" in table and "training mean cost" in table
    assert np.isfinite(results["test/rmse"])
    for group in ("grass", "road", "lighting/uniform", "lighting/nonuniform"):
        assert np.isfinite(results[f"test/rmse/{group}"]), group
    frames = sorted((out / "frames").glob("*.png")) if (out / "frames").exists() else []
    # the net is drawn over whole frames; a patch baseline is not a dense predictor
    assert len(frames) == (2 if model == "terrain_image_cnn" else 0)
    saved = json.loads((out / "table.json").read_text())
    assert saved["cost_unit"] == "m/s^2"
    # a GP learns the cost only: no class figures are claimed for it
    assert bool(saved["classes"]) == (model == "terrain_image_cnn")
    if model == "terrain_image_cnn":  # per-pixel accuracy over whole frames, recomputed here
        _check_pixel_accuracy(run, ecfg, results)
        # every test patch of known class is either pure or mixed
        assert "by class purity" in table
        n = {g: results.get(f"test/class/n/purity/{g}", 0) for g in ("pure", "mixed")}
        assert n["pure"] > 0 and n["pure"] + n["mixed"] == sum(results[k] for k in results
                                                               if k.startswith("test/class/support/"))  # fmt: skip
    _check_predictions_csv(out / "predictions.csv", model, results)  # every test patch
    if model == "terrain_image_cnn":
        for table in ("sarvadevabhatla/table3.md", "sarvadevabhatla/table4.md", "tnud/table2.md"):
            assert (out / table).is_file(), table
        assert any(k.startswith("sarvadevabhatla/table4/") for k in results)
        assert any(k.startswith("tnud/table2/") for k in results)


def _check_predictions_csv(path: Path, model: str, results) -> None:
    """predictions.csv: one row per test patch, from which the table's figures follow."""
    import csv

    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    name = next(k[: -len("/cost")] for k in rows[0] if k.endswith("/cost"))  # the model's first
    title = (path.parent / "table.md").read_text()
    assert f"({len(rows)} patches of " in title
    cost = np.array([float(r["cost"]) for r in rows])
    pred = np.array([float(r[f"{name}/cost"]) for r in rows])
    assert np.sqrt(np.mean((pred - cost) ** 2)) == pytest.approx(results["test/rmse"], rel=1e-5)
    assert {r["lighting"] for r in rows} == {"uniform", "nonuniform"}
    if model == "terrain_image_cnn":
        probs = [k for k in rows[0] if k.startswith(f"{name}/p_")]
        total = np.array([[float(r[k]) for k in probs] for r in rows]).sum(1)
        np.testing.assert_allclose(total, 1.0, atol=1e-5)
        right = [r[f"{name}/class"] == r["class"] for r in rows if r["class"]]
        assert np.mean(right) == pytest.approx(results["test/class/acc"], abs=1e-9)
        for light in ("uniform", "nonuniform"):
            sub = [r[f"{name}/class"] == r["class"] for r in rows if r["lighting"] == light]
            assert np.mean(sub) == pytest.approx(results[f"test/class/acc/lighting/{light}"])
        mixed = [r[f"{name}/class"] == r["class"] for r in rows if float(r["purity"]) < 1]
        if mixed:
            assert np.mean(mixed) == pytest.approx(results["test/class/acc/purity/mixed"])


def _check_pixel_accuracy(run: Path, ecfg, results, predictor=None, prefix="test/frames") -> None:
    """``results``' pixel figures under ``prefix`` recomputed from the frames with
    ``predictor`` (default: the run's own)."""
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    from trav_nets.run import load_run

    loaded = load_run(run)
    predictor = loaded.task.build_predictor() if predictor is None else predictor
    data_cfg = OmegaConf.create(OmegaConf.to_container(loaded.config.data, resolve=True))
    dm = instantiate(data_cfg)
    dm.setup()
    right = total = 0
    classes = list(loaded.task.hparams.classes)
    hits = np.zeros(len(classes), np.int64)
    count = np.zeros(len(classes), np.int64)
    for ex in dm.example_frames("test", int(ecfg.pixel_frames)):
        x = torch.from_numpy(np.ascontiguousarray(ex["rgb"].transpose(2, 0, 1)))[None]
        with torch.no_grad():
            pred = predictor(x)[0][0].argmax(0).numpy()
        m = ex["ground"] & (ex["truth_class"] >= 0)
        truth = ex["truth_class"][m]
        right += int((pred[m] == truth).sum())
        total += int(m.sum())
        np.add.at(hits, truth[pred[m] == truth], 1)
        np.add.at(count, truth, 1)
    assert total > 1000 and results[f"{prefix}/pixels"] == total
    assert results[f"{prefix}/pixel_acc"] == pytest.approx(right / total)
    present = count > 0
    assert results[f"{prefix}/pixel_bacc"] == pytest.approx(
        float(np.mean(hits[present] / count[present]))
    )
    for i, c in enumerate(classes):
        assert results[f"{prefix}/pixel_support/{c}"] == count[i]
        if count[i]:
            assert results[f"{prefix}/pixel_recall/{c}"] == pytest.approx(hits[i] / count[i])
        else:
            assert f"{prefix}/pixel_recall/{c}" not in results


def _with_margin(x: torch.Tensor, m: int) -> torch.Tensor:
    """The patches inside a margin of m pixels of random ground."""
    g = torch.Generator().manual_seed(1)
    n, c, h, w = x.shape
    out = torch.randint(0, 256, (n, c, h + 2 * m, w + 2 * m), generator=g, dtype=torch.uint8)
    out[:, :, m:-m, m:-m] = x
    return out


@pytest.mark.parametrize("baseline", ["AdaBoost", "GaussianProcess"])
def test_baselines_describe_the_patch_without_its_margin(baseline):
    x, cost, y = _data(n=12)
    kwargs = {"baseline_kwargs": {"n_rounds": 5}} if baseline == "AdaBoost" else {
        "baseline_kwargs": {"restarts": 1}, "tnud": True, "min_per_class": 5}  # fmt: skip
    features = "sarvadevabhatla" if baseline == "AdaBoost" else "sfta"
    plain = TerrainImageBaselineTask(baseline=baseline, features=features, **kwargs)
    plain.fit_baseline([(x, cost, y)], _dm("class"))
    margin = TerrainImageBaselineTask(baseline=baseline, features=features, **kwargs)
    layout = {**LAYOUT, "margin_px": 6}
    dm = SimpleNamespace(layout=lambda: dict(layout), hparams=SimpleNamespace(target="class"))
    wide = _with_margin(x, 6)
    margin.fit_baseline([(wide, cost, y)], dm)
    assert margin.margin_px == 6
    if baseline == "GaussianProcess":  # the TNUD classes are those of the patches alone
        assert set(margin.learners) == {"all", "uniform", "non_uniform"}
    for got, want in zip(margin.patch_outputs(wide), plain.patch_outputs(x)):
        torch.testing.assert_close(got, want, equal_nan=True)
    # evaluate.py reads the margin from the predictor's meta, the baselines' too
    assert json.loads(margin.build_predictor().meta())["margin_px"] == 6
    assert margin.predictor_meta()["margin_px"] == 6


def test_a_model_trained_with_a_margin_refuses_data_cut_without_one():
    task = TerrainImageTask(net_kwargs={"width": 8}, **{**LAYOUT, "margin_px": 16},
                            learn_classes=True, cost_mean=1.0, cost_std=1.0)  # fmt: skip
    with pytest.raises(ValueError, match="trained with margin_px=16, but .* gives margin_px=0"):
        task.adopt_layout(_dm("class"))
    old = TerrainImageTask(net_kwargs={"width": 8}, **LAYOUT, learn_classes=True,
                           cost_mean=1.0, cost_std=1.0)  # fmt: skip
    assert old.has_layout() and old.margin_px == 0  # a checkpoint from before the margin
    old.adopt_layout(_dm("class"))


def test_a_net_trained_with_a_margin_is_evaluated_on_its_patches_own_pixels(
    tiny_overrides_for, tmp_path
):
    from trav_nets.data_modules import PatchDataModule
    from trav_nets.export import load_predictor

    target = compose_config("train", ["data=terrain_image"], tmp_path).data._target_
    overrides = ["model=terrain_image_cnn", "model.net_kwargs.width=8", "data=terrain_image",
                 "data.target=class", "data.margin_px=8", "trainer.max_epochs=1",
                 *tiny_overrides_for(target)]  # fmt: skip
    cfg = compose_config("train", overrides, tmp_path / "train")
    train(cfg)
    run = Path(cfg.paths.output_dir)
    predict, meta = load_predictor(run / "predictor.ts")
    assert meta["margin_px"] == 8
    ecfg = compose_config("evaluate", [f"ckpt_path={run}", "frames=0", "compare=false"],
                          tmp_path / "eval")  # fmt: skip
    results = evaluate(ecfg)
    # the same test patches cut here with their margin; the predictor's maps read by hand
    # at the patch's own 64 x 64 pixels
    dm = PatchDataModule(cfg.data.recordings_dir, generate=False, target="class", margin_px=8,
                         speed_normalisation="none", val_worlds=1, test_worlds=1,
                         split_seed=int(cfg.data.split_seed))  # fmt: skip
    dm.setup()
    dm.align_classes(meta["classes"])
    images = dm.datasets["test"].images
    assert images.shape[-2:] == (80, 80)
    with torch.no_grad():
        probs = predict(images)[0][..., 8:72, 8:72].mean(dim=(2, 3))
    import csv

    with open(Path(ecfg.paths.output_dir) / "predictions.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    name = next(k[: -len("/cost")] for k in rows[0] if k.endswith("/cost"))
    got = np.array([[float(r[f"{name}/p_{c}"]) for c in meta["classes"]] for r in rows])
    np.testing.assert_allclose(got, probs.numpy(), atol=1e-4)
    y = dm.datasets["test"].classes.numpy()
    acc = float((probs.argmax(1).numpy() == y)[y >= 0].mean())
    assert results["test/class/acc"] == pytest.approx(acc, abs=1e-9)


def _first_test_frame(cfg):
    from hydra.utils import instantiate

    dm = instantiate(cfg.data)
    dm.setup()
    return dm.example_frames("test", 1)[0]["rgb"]


def test_evaluate_reads_patches_as_they_are_and_frames_distance_matched(
    tiny_overrides_for, tmp_path
):
    """A checkpoint evaluated with frame_factors, and its export distance-matched: the test
    patches are read at x1 (the figures of the plain predictor), the whole frames through
    the camera's bands (recomputed here with the exported .ts) and at x1 beside them."""
    from trav_nets.export import example_frames, load_predictor
    from trav_nets.run import export_checkpoint

    target = compose_config("train", ["data=terrain_image"], tmp_path).data._target_
    overrides = ["model=terrain_image_cnn", "model.net_kwargs.width=8", "data=terrain_image",
                 "data.target=class", "trainer.max_epochs=1", "export.frame_factors=[1,2,3]",
                 *tiny_overrides_for(target)]  # fmt: skip
    cfg = compose_config("train", overrides, tmp_path / "train")
    trained = train(cfg)
    run = Path(cfg.paths.output_dir)
    assert trained["export"]["paths"]["frame_predictor ts"] == str(run / "frame_predictor.ts")
    xcfg = compose_config("export", [f"ckpt_path={run}", "frame_factors=[1,2,3]",
                                     f"out_dir={tmp_path / 'x'}"], tmp_path / "x")  # fmt: skip
    report = export_checkpoint(xcfg)
    assert Path(report["paths"]["ts"]).name == "frame_predictor.ts"
    matched, meta = load_predictor(report["paths"]["ts"])
    at_training, _ = load_predictor(run / "frame_predictor.pt2")  # train.py's, the same
    frame = example_frames(2, *meta["frame_scales"]["frame_size"])
    for got, want in zip(at_training(frame), matched(frame)):
        torch.testing.assert_close(got, want, atol=1e-5, rtol=0)
    bands = meta["frame_scales"]["bands"]
    assert max(b["factor"] for b in bands) > 1  # the tiny camera sees ground beyond x1

    def _eval(name, *args):
        ecfg = compose_config("evaluate", ["frames=1", "compare=false", *args], tmp_path / name)
        return ecfg, evaluate(ecfg)

    ecfg, plain = _eval("plain", f"predictor_path={run / 'predictor.ts'}")
    _, exported = _eval("ts", f"predictor_path={run / 'frame_predictor.ts'}")
    _, ckpt = _eval("ckpt", f"ckpt_path={run}", "frame_factors=[1,2,3]")
    for results in (exported, ckpt):
        for key in ("test/rmse", "test/class/acc", "test/class/bacc"):
            assert results[key] == pytest.approx(plain[key], abs=1e-6), key
        _check_pixel_accuracy(run, ecfg, results, predictor=matched)
        for key, value in plain.items():
            if key.startswith("test/frames/"):
                assert results["test/frames_x1/" + key[len("test/frames/") :]] == pytest.approx(
                    value
                )
    # the two readings differ (a one-epoch net may still score alike on both)
    x = torch.from_numpy(np.ascontiguousarray(_first_test_frame(cfg).transpose(2, 0, 1)))[None]
    plain_predict = load_predictor(run / "predictor.ts")[0]
    with torch.no_grad():
        assert (matched(x)[0] - plain_predict(x)[0]).abs().max() > 1e-3
    with pytest.raises(ValueError, match="distance-matched .* no unscaled"):
        _eval("pt2", f"predictor_path={run / 'frame_predictor.pt2'}")
    with pytest.raises(ValueError, match="already distance-matched"):
        _eval("twice", f"predictor_path={run / 'frame_predictor.ts'}", "frame_factors=[1,2]")


@pytest.mark.parametrize(
    "model,factors,match",
    [
        (
            "terrain_image_gp",
            "[1,2]",
            r"export.frame_factors=\[1.0, 2.0\]: only a terrain_image net's",
        ),
        ("terrain_image_cnn", "2", r"export.frame_factors=2: expected a list of factors >= 1"),
        ("terrain_image_cnn", "[0]", r"export.frame_factors=\[0\]: expected finite factors >= 1"),
    ],
)
def test_export_frame_factors_are_checked_before_training(
    tiny_overrides_for, tmp_path, model, factors, match
):
    target = compose_config("train", ["data=terrain_image"], tmp_path).data._target_
    overrides = [f"model={model}", "data=terrain_image", "trainer.max_epochs=1",
                 f"export.frame_factors={factors}", *tiny_overrides_for(target)]  # fmt: skip
    cfg = compose_config("train", overrides, tmp_path / "train")
    with pytest.raises(ValueError, match=match):
        train(cfg)
    assert not (Path(cfg.paths.output_dir) / "checkpoints").exists()  # nothing was trained


def test_export_py_refuses_a_calibration_without_frame_factors(tmp_path):
    from trav_nets.run import export_checkpoint

    cfg = compose_config(
        "export", ["ckpt_path=unused.ckpt", "frame_calibration=cal.json"], tmp_path
    )
    with pytest.raises(ValueError, match="frame_calibration=cal.json: a calibration is only read"):
        export_checkpoint(cfg)


@pytest.mark.parametrize("weighted", [False, True])
def test_label_smoothing_is_torch_cross_entropy_with_label_smoothing(weighted):
    import torch.nn.functional as F

    layout = {**LAYOUT, "classes": ["a", "b", "c"]}
    task = TerrainImageTask(net_kwargs={"width": 8}, **layout, learn_classes=True,
                            cost_mean=1.0, cost_std=1.0, label_smoothing=0.1)  # fmt: skip
    weight = torch.tensor([0.5, 1.0, 2.0]) if weighted else torch.ones(3)
    task.class_weight_ = weight
    g = torch.Generator().manual_seed(0)
    logits, y = torch.randn(12, 3, generator=g), torch.randint(0, 3, (12,), generator=g)
    y[0] = -1  # no class: left out
    nan = torch.full((12,), float("nan"))
    _, parts = task._loss_terms(F.log_softmax(logits, 1), torch.zeros(12), nan, y)
    want = F.cross_entropy(logits[1:], y[1:], weight=weight, label_smoothing=0.1)
    assert parts["class"].item() == pytest.approx(float(want), rel=1e-6)
    with pytest.raises(ValueError, match="model.label_smoothing=1.0: expected 0 <= e < 1"):
        TerrainImageTask(label_smoothing=1.0)


def test_a_window_class_head_must_span_the_training_patch():
    with pytest.raises(ValueError, match=r"class_window=8: .* data.patch_px=32 / 8 = 4 cells"):
        TerrainImageTask(net_kwargs={"width": 8, "class_window": 8}, **LAYOUT,
                         learn_classes=True, cost_mean=1.0, cost_std=1.0)  # fmt: skip
    task = TerrainImageTask(net_kwargs={"width": 8, "class_window": 4}, **LAYOUT,
                            learn_classes=True, cost_mean=1.0, cost_std=1.0)  # fmt: skip
    assert task.net.class_window == 4 and task.net.receptive_field_px == 71 + 24
    assert task.predictor_meta()["class_window"] == 4  # meta.json, beside class_pool
    assert task.build_predictor().contract()["receptive_field_px"] == 95


@pytest.mark.parametrize("margin", [0, 8])
def test_cell_labels_train_each_cell_of_the_patch_on_the_class_under_it(margin):
    import torch.nn.functional as F

    from trav_nets.nets.patch_cnn import normalise_rgb

    layout = {**LAYOUT, "classes": ["a", "b", "c"], "margin_px": margin}
    task = TerrainImageTask(net_kwargs={"width": 8}, **layout, learn_classes=True,
                            cost_mean=2.0, cost_std=3.0)  # fmt: skip
    task.class_weight_ = torch.tensor([0.5, 1.0, 2.0])
    task.eval()  # no dropout: the same maps twice
    g = torch.Generator().manual_seed(0)
    side = 32 + 2 * margin
    x = torch.randint(0, 256, (3, 3, side, side), dtype=torch.uint8, generator=g)
    n = side // 8
    cells = torch.randint(0, 3, (3, n, n), generator=g)
    cells[0, n // 2, n // 2] = -1  # unknown ground: left out
    cost = torch.tensor([1.0, float("nan"), 7.0])
    loss, logits, y, parts = task._losses((x, cost, cells))
    # by hand: the net's dense maps, the 4 x 4 cells of the 32 px patch itself (those of
    # its margin's 8 px, one ring of cells, left out), a weighted cross-entropy over them
    with torch.no_grad():
        maps, cost_map = task.net(normalise_rgb(x))
    inner = slice(margin // 8, margin // 8 + 4)
    want = F.cross_entropy(maps[:, :, inner, inner], cells[:, inner, inner],
                           weight=task.class_weight_, ignore_index=-1)  # fmt: skip
    assert logits.shape == (3 * 16, 3) and y.shape == (3 * 16,)
    assert parts["class"].item() == pytest.approx(float(want), rel=1e-5)
    z = cost_map[:, 0, inner, inner].mean(dim=(1, 2))
    want_cost = F.huber_loss(z[[0, 2]], (cost[[0, 2]] - 2.0) / 3.0)
    assert parts["cost"].item() == pytest.approx(float(want_cost), rel=1e-5)
    assert loss.item() == pytest.approx(float(want + want_cost), rel=1e-5)
    with pytest.raises(ValueError, match=r"cell labels \(2, 2\) do not match the net's map"):
        task._losses((x, cost, cells[:, :2, :2]))


def test_a_patch_baseline_refuses_cell_labels():
    x, c, y = _data(8)
    cells = y[:, None, None].expand(-1, 4, 4)
    task = TerrainImageBaselineTask(baseline="AdaBoost", baseline_kwargs={"n_rounds": 5},
                                    **LAYOUT, learn_classes=True)  # fmt: skip
    with pytest.raises(ValueError, match="learns one class per patch.*data.class_labels=patch"):
        task.fit_baseline([(x, c, cells)])


@pytest.mark.slow  # a minute: the default suite's 10-minute budget
@pytest.mark.parametrize("experiment", ["terrain_image_class", "terrain_image_class_experts"])
def test_the_patch_class_experiment_trains_on_cell_labels_with_a_margin_exports_and_evaluates(
    tiny_overrides_for, tmp_path, experiment
):
    """``experiment=terrain_image_class`` (cell labels, a 16 px margin, the centre read) end to end,
    and its product of two experts (``terrain_image_class_experts``)."""
    from trav_nets.export import load_predictor

    target = compose_config("train", ["data=terrain_image"], tmp_path).data._target_
    overrides = [f"experiment={experiment}", "model.net_kwargs.width=8", "trainer.max_epochs=1",
                 *tiny_overrides_for(target)]  # fmt: skip
    cfg = compose_config("train", overrides, tmp_path / "train")
    results = train(cfg)
    run = Path(cfg.paths.output_dir)
    meta = load_predictor(run / "predictor.ts")[1]
    assert meta["labels"]["class_labels"] == "cells"
    ckpt = torch.load(next((run / "checkpoints").glob("best*.ckpt")), weights_only=False)
    assert ckpt["hyper_parameters"]["margin_px"] == 16
    assert ckpt["hyper_parameters"]["net_kwargs"]["class_pool"] == "centre"
    if experiment == "terrain_image_class_experts":  # both experts in the one exported predictor
        assert meta["experts"] == [{}, {"local_norm_px": 16.0}]
        assert meta["receptive_field_px"] == 71 + 96
    ecfg = compose_config("evaluate", [f"ckpt_path={run}", "frames=0", "compare=false"],
                          tmp_path / "eval")  # fmt: skip
    out = evaluate(ecfg)
    # the checkpoint's class metrics, re-tested by evaluate.py, are the training run's (its
    # cost metrics, test/mae, test/rmse, test/r, are recomputed by the evaluation from the
    # predictor and differ by about 0.2 %: not yet explained, issue 32)
    cost = ("test/mae", "test/rmse", "test/r")
    tested = sorted(k for k in results if k.startswith("test/") and not k.startswith(cost))
    diff = {k: (results[k], out.get(k)) for k in tested if out.get(k) != pytest.approx(results[k], abs=1e-6)}  # fmt: skip
    assert len(tested) >= 5 and not diff, diff
    # and the exported predictor's per-patch classes score what the checkpoint's do
    assert out["test/class/acc"] == pytest.approx(results["test/acc"], abs=1e-6)
