"""``python -m trav_nets experts``: a product-of-experts run from patch CNN runs trained apart
(trav_nets.run.experts), against each run's own predictor."""

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf, open_dict

from helpers import compose_config
from trav_nets.__main__ import main as cli
from trav_nets.export import example_frames, load_predictor
from trav_nets.nets import PatchCNNExperts
from trav_nets.run import experts as experts_module
from trav_nets.run.experts import combine_runs, split_kwargs
from trav_nets.run.loading import load_run
from trav_nets.tasks import TerrainImageTask

LAYOUT = {
    "classes": ["grass", "gravel", "road"],
    "patch_px": 64,
    "patch_m": 0.3,
    "margin_px": 16,
    "cost": "amplitude_distance",
    "cost_unit": "m/s^2",
    "speed_normalisation": None,
    "learn_classes": True,
    "cost_mean": 5.0,
    "cost_std": 2.0,
}


def _run(root: Path, name: str, net_kwargs: dict, seed: int = 0, **layout) -> Path:
    """A run directory as train.py leaves it (config.yaml, checkpoints/best.ckpt) of a patch
    CNN with batch-norm statistics that are not the identity."""
    run = root / name
    cfg = compose_config(
        "train", ["model=terrain_image_cnn", "data=terrain_image", "data.target=class"], run
    )
    with open_dict(cfg):
        cfg.model.net_kwargs = net_kwargs
    torch.manual_seed(seed)
    task = TerrainImageTask(net_kwargs=net_kwargs, **{**LAYOUT, **layout})
    task.train()
    with torch.no_grad():
        task(example_frames(8, 96, 96, seed=seed))
    task.eval()
    (run / "checkpoints").mkdir(parents=True)
    (run / "config.yaml").write_text(OmegaConf.to_yaml(cfg))
    ckpt = {"state_dict": task.state_dict(), "hyper_parameters": dict(task.hparams)}
    torch.save(ckpt, run / "checkpoints" / "best.ckpt")
    return run


@pytest.fixture
def two_runs(tmp_path):
    plain = {"width": 8, "class_pool": "centre"}
    a = _run(tmp_path, "a", plain, seed=0)
    b = _run(tmp_path, "b", {**plain, "local_norm_px": 4.0}, seed=1)
    return a, b


def test_the_combined_run_predicts_the_product_of_the_runs_own_predictors(two_runs, tmp_path):
    a, b = two_runs
    out = tmp_path / "both"
    report = combine_runs([a, b], out)
    assert report["run_dir"] == str(out) and set(report["paths"]) == {"ts", "pt2"}
    frames = example_frames(2, 96, 128, seed=5)
    own = [load_run(r).task.build_predictor() for r in (a, b)]
    with torch.no_grad():
        singles = [p(frames) for p in own]
    # at pixel (8 u, 8 v) the upsampled maps are the cells themselves
    at = (slice(None), slice(None), slice(0, None, 8), slice(0, None, 8))
    p = np.prod([s[0][at].double().numpy() for s in singles], axis=0)
    want = p / p.sum(axis=1, keepdims=True)
    for fmt in ("ts", "pt2"):
        module, meta = load_predictor(out / f"predictor.{fmt}")
        with torch.no_grad():
            probs, cost = module(frames)
        np.testing.assert_allclose(probs[at].numpy(), want, atol=1e-5)
        np.testing.assert_allclose(
            cost.numpy(), (singles[0][1] + singles[1][1]).numpy() / 2, rtol=1e-5, atol=1e-4
        )
    assert meta["experts"] == [{}, {"local_norm_px": 4.0}] and meta["class_pool"] == "centre"
    assert meta["classes"] == LAYOUT["classes"] and meta["margin_px"] == 16
    run = load_run(out)
    assert isinstance(run.task.net, PatchCNNExperts)
    assert run.task.hparams.net_kwargs == {"class_pool": "centre", "width": 8,
                                          "experts": [{}, {"local_norm_px": 4.0}],
                                          "train_each": True}  # fmt: skip
    assert run.config.model.net == "patch_cnn_experts"
    experts_of = json.loads((out / "metrics.json").read_text())["experts_of"]
    assert experts_of == [
        str(a / "checkpoints" / "best.ckpt"),
        str(b / "checkpoints" / "best.ckpt"),
    ]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".tmp-")]


def test_arguments_every_run_has_alike_are_shared_and_the_rest_each_ones_own():
    shared, own = split_kwargs(
        [{"width": 32, "class_pool": "centre"},
         {"width": 32, "class_pool": "centre", "local_norm_px": 16.0},
         {"width": 16, "class_pool": "centre", "chroma": True}], ["a", "b", "c"]
    )  # fmt: skip
    assert shared == {"class_pool": "centre"}
    assert own == [
        {"width": 32},
        {"width": 32, "local_norm_px": 16.0},
        {"width": 16, "chroma": True},
    ]
    with pytest.raises(ValueError, match=r"read a patch's class differently, class_pool: "
                                         r"\{'a': 'centre', 'b': 'default'\}"):  # fmt: skip
        split_kwargs([{"class_pool": "centre"}, {}], ["a", "b"])


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"patch_m": 0.4}, r"patch_m differs: 0.3 in .*/a, 0.4 in .*/c"),
        ({"cost_std": 2.5}, r"cost_std differs: 2.0 in .*/a, 2.5 in .*/c"),
        ({"margin_px": 0}, r"margin_px differs: 16 in .*/a, 0 in .*/c"),
        ({"classes": ["grass", "road", "gravel"]}, r"classes differs"),
    ],
)
def test_runs_whose_outputs_mean_different_things_are_named(two_runs, tmp_path, changes, match):
    a, _ = two_runs
    c = _run(tmp_path, "c", {"width": 8, "class_pool": "centre"}, **changes)
    with pytest.raises(ValueError, match=match):
        combine_runs([a, c], tmp_path / "both")
    assert not (tmp_path / "both").exists()


def test_bad_inputs_are_named_and_nothing_written_is_replaced(two_runs, tmp_path):
    a, b = two_runs
    with pytest.raises(ValueError, match="give two runs at least, got 1"):
        combine_runs([a], tmp_path / "one")
    taken = tmp_path / "taken"
    taken.mkdir()
    (taken / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match=r"--out .*taken exists and is not an empty folder"):
        combine_runs([a, b], taken)
    assert (taken / "notes.txt").read_text() == "mine"
    combine_runs([a, b], tmp_path / "both")
    with pytest.raises(ValueError, match=r"is a patch_cnn_experts run; the experts are patch CNN"):
        combine_runs([tmp_path / "both", a], tmp_path / "three")
    with pytest.raises(FileNotFoundError, match="no such checkpoint or run directory"):
        combine_runs([a, tmp_path / "missing"], tmp_path / "four")


def test_a_failed_export_leaves_no_output(two_runs, tmp_path, monkeypatch):
    a, b = two_runs

    def fail(cfg):
        raise OSError("disk full")

    monkeypatch.setattr(experts_module, "export_checkpoint", fail)
    with pytest.raises(OSError, match="disk full"):
        combine_runs([a, b], tmp_path / "both")
    assert not (tmp_path / "both").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "b"]


def test_the_command_prints_the_run_and_exits_2_naming_bad_input(two_runs, tmp_path, capsys):
    a, b = two_runs
    assert cli(["experts", str(a), str(b), "--out", str(tmp_path / "both"), "--formats", "ts"]) == 0
    printed = capsys.readouterr().out
    assert f"run directory: {tmp_path / 'both'}" in printed and "predictor.ts" in printed
    assert (tmp_path / "both" / "predictor.ts").is_file()
    assert not (tmp_path / "both" / "predictor.pt2").exists()
    assert cli(["experts", str(a), "--out", str(tmp_path / "one")]) == 2
    assert "trav_nets experts: give two runs at least, got 1" in capsys.readouterr().err


@pytest.mark.slow  # two training runs and an evaluation: a minute and more
def test_two_trained_runs_combine_into_a_run_that_evaluate_reads(tiny_overrides_for, tmp_path):
    from trav_nets.run import evaluate, train

    target = compose_config("train", ["data=terrain_image"], tmp_path).data._target_
    runs = []
    for name, extra in (("plain", []), ("nobr", ["+model.net_kwargs.local_norm_px=4"])):
        overrides = ["experiment=terrain_image_class", "model.net_kwargs.width=8", "trainer.max_epochs=1",
                     *extra, *tiny_overrides_for(target)]  # fmt: skip
        cfg = compose_config("train", overrides, tmp_path / name)
        train(cfg)
        runs.append(Path(cfg.paths.output_dir))
    out = tmp_path / "both"
    combine_runs(runs, out)
    ecfg = compose_config("evaluate", [f"ckpt_path={out}", "frames=0", "compare=false"],
                          tmp_path / "eval")  # fmt: skip
    results = evaluate(ecfg)
    assert 0.0 <= results["test/class/acc"] <= 1.0
    meta = load_predictor(out / "predictor.ts")[1]
    assert meta["experts"] == [{}, {"local_norm_px": 4.0}]
    assert meta["labels"]["class_labels"] == "cells" and meta["margin_px"] == 16
