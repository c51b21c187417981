"""train.py end to end on tiny data: fast_dev_run, overfit, resume, evaluate, artifacts."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from hydra.utils import get_class

from helpers import EXPERIMENTS, FAMILY_TEST_METRIC, ROOT, ParameterRecorder, compose_config
from trav_nets.run import evaluate, load_run, train


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_fast_dev_run_every_experiment(compose_cfg, tiny_overrides_for, experiment):
    target = compose_cfg("train", [f"experiment={experiment}"]).data._target_
    cfg = compose_cfg(
        "train", [f"experiment={experiment}", "debug=fdr", *tiny_overrides_for(target)]
    )
    results = train(cfg)
    run = Path(cfg.paths.output_dir)
    assert (run / "metrics.json").is_file() and (run / "predictor.ts").is_file()
    family = get_class(cfg.model._target_).family
    written = json.loads((run / "metrics.json").read_text())
    assert any(m in written for m in FAMILY_TEST_METRIC[family]), sorted(written)
    assert results["export"]["max_abs_diff"]["ts"] <= 1e-4


def _fit(tmp_path, overrides, name):
    cfg = compose_config("train", overrides, tmp_path / name)
    return cfg, train(cfg)


def test_overfit_one_batch_cnn(tiny_data_overrides, tmp_path):
    cfg, _ = _fit(
        tmp_path,
        [
            "model=heightmap_cnn",
            "debug=overfit",
            "trainer.max_epochs=40",
            "model.flip_augment=false",
            "logger=[]",
            "callbacks.lr_monitor=null",
            "test=false",
            "export.enabled=false",
            "model.net_kwargs.dropout=0.0",
            "model.lr=1e-2",
            *tiny_data_overrides,
        ],
        "overfit",
    )
    ckpt = torch.load(Path(cfg.paths.output_dir) / "checkpoints" / "last.ckpt", weights_only=False)
    from trav_nets.tasks import HeightmapTraversabilityTask

    task = HeightmapTraversabilityTask(**ckpt["hyper_parameters"])
    task.load_state_dict(ckpt["state_dict"])
    task.eval()
    from hydra.utils import instantiate

    dm = instantiate(cfg.data)
    dm.setup()
    x, y = next(
        iter(
            dm.train_dataloader().__class__(
                dm.datasets["train"], batch_size=64, shuffle=False, collate_fn=lambda b: b
            )
        )
    )
    with torch.no_grad():
        p = task.predict_proba(x)
    # near-duplicate patches of a robot about to stall can carry both labels: allow a few
    assert ((p > 0.5).float() == y).float().mean() >= 0.95
    bce = torch.nn.functional.binary_cross_entropy(p.clamp(1e-6, 1 - 1e-6), y)
    assert bce < 0.15


def test_baseline_fitted_on_the_whole_train_split_matches_sklearn(tiny_data_overrides, tmp_path):
    sklearn = pytest.importorskip("sklearn.linear_model")
    cfg, results = _fit(
        tmp_path,
        [
            "model=heightmap_logreg",
            "logger=[]",
            "callbacks.lr_monitor=null",
            "callbacks.figures=null",
            "test=false",
            "export.enabled=false",
            "model.baseline_kwargs.l2=0.01",
            *tiny_data_overrides,
        ],
        "baseline",
    )
    task = load_run(results["best_checkpoint"]).task
    from hydra.utils import instantiate

    dm = instantiate(cfg.data)
    dm.setup()
    x, y = dm.datasets["train"].patches.float(), dm.datasets["train"].labels
    assert results["train/samples"] == len(y)
    f = task.features(x).double().numpy()
    mu, sd = f.mean(0), f.std(0)
    sd[sd == 0] = 1
    # same objective: C = 1 / (l2 * N) on standardised features
    ref = sklearn.LogisticRegression(C=1.0 / (0.01 * len(y)), tol=1e-10, max_iter=10000).fit(
        (f - mu) / sd, y.numpy()
    )
    np.testing.assert_allclose(
        task.predict_proba(x).double().numpy(), ref.predict_proba((f - mu) / sd)[:, 1], atol=1e-4
    )


def test_resume_from_last_ckpt_ends_with_same_steps(tiny_data_overrides, tmp_path):
    common = [
        "model=heightmap_cnn",
        "logger=[]",
        "callbacks.lr_monitor=null",
        "test=false",
        "export.enabled=false",
        "trainer.limit_train_batches=3",
        "trainer.limit_val_batches=1",
        *tiny_data_overrides,
    ]
    _, full = _fit(tmp_path, [*common, "trainer.max_epochs=3"], "full")
    # an interrupted run: same config, stopped after the first epoch
    cfg1, part = _fit(tmp_path, [*common, "trainer.max_epochs=3", "trainer.max_steps=3"], "part")
    last = Path(cfg1.paths.output_dir) / "checkpoints" / "last.ckpt"
    _, resumed = _fit(tmp_path, [*common, "trainer.max_epochs=3", f"ckpt_path={last}"], "resumed")
    assert part["trainer/global_step"] == 3
    assert resumed["trainer/global_step"] == full["trainer/global_step"] == 9


def _named(key: str):
    """An ``assert_close`` message that names the tensor before torch's own message."""
    return lambda message: f"{key}: {message}"


def _ema_overrides(decay: float) -> list[str]:
    """Overrides adding Lightning's EMAWeightAveraging (``decay``) and the step recorder."""
    return [
        "+callbacks.ema._target_=lightning.pytorch.callbacks.EMAWeightAveraging",
        f"+callbacks.ema.decay={decay}",
        "+callbacks.rec._target_=helpers.ParameterRecorder",
    ]


#: EMA decay of the weight-averaging test: small, so that a few steps give an average
#: that differs from the last step's weights
EMA_DECAY = 0.5


@pytest.mark.parametrize(
    ("model", "data"),
    [("heightmap_cnn", None), ("terrain_image_cnn", "terrain_image"), ("proprio_cnn", "proprio")],
)
def test_ema_weight_averaging_checkpoints_hold_the_moving_average_of_the_steps(
    tiny_overrides_for, tmp_path, model, data
):
    """Lightning's EMAWeightAveraging as a config callback, for every net family (the
    terrain_image and proprio ones build their net from the data's layout): the checkpoint
    holds the exponential moving average of the weights after each step, computed here from
    the recorded steps, and a run loaded from its best checkpoint has that one's weights."""
    chosen = [f"model={model}", *([f"data={data}"] if data else [])]
    target = compose_config("train", chosen, tmp_path).data._target_
    overrides = [*chosen, "trainer.max_epochs=3", "logger=[]", "callbacks.lr_monitor=null",
                 "test=false", "export.enabled=false",
                 *_ema_overrides(EMA_DECAY), *tiny_overrides_for(target)]  # fmt: skip
    cfg = compose_config("train", overrides, tmp_path / "ema")
    train(cfg)
    steps = ParameterRecorder.steps
    assert len(steps) >= 3, "too few training steps to tell an average from the last weights"
    expected = dict(steps[0])  # the average starts at the weights after the first step
    for after in steps[1:]:
        expected = {k: EMA_DECAY * v + (1.0 - EMA_DECAY) * after[k] for k, v in expected.items()}
    run_dir = Path(cfg.paths.output_dir)
    state = torch.load(run_dir / "checkpoints" / "last.ckpt", weights_only=False)["state_dict"]
    missing = sorted(set(expected) - set(state))
    assert not missing, f"the checkpoint lacks the net's weights: {missing[:3]}"
    for k, v in expected.items():
        torch.testing.assert_close(state[k], v, rtol=1e-5, atol=1e-6, msg=_named(k))
    assert any(not torch.allclose(state[k], steps[-1][k]) for k in expected)
    # the run's best checkpoint (an earlier epoch's average) is whole, and loads as saved
    run = load_run(run_dir)
    best = torch.load(run.checkpoint, weights_only=False)["state_dict"]
    assert set(expected) <= set(best), f"{run.checkpoint.name} lacks the net's weights"
    for k, p in run.task.named_parameters():
        torch.testing.assert_close(p.detach(), best[k], rtol=0, atol=0, msg=_named(k))


def test_a_resumed_fit_with_weight_averaging_ends_as_an_uninterrupted_one(
    tiny_overrides_for, tmp_path
):
    """EMAWeightAveraging on the patch CNN (a net built from the data's layout), stopped
    after its first epoch and resumed from last.ckpt: the final average and the final
    current weights equal those of an uninterrupted run."""
    target = compose_config("train", ["data=terrain_image"], tmp_path).data._target_
    common = ["model=terrain_image_cnn", "data=terrain_image", "trainer.max_epochs=3", "logger=[]",
              "callbacks.lr_monitor=null", "callbacks.figures=null", "test=false",
              "export.enabled=false",
              *_ema_overrides(0.9),  # the average before the stop still counts at the end
              *tiny_overrides_for(target)]  # fmt: skip
    full_cfg, full = _fit(tmp_path, common, "full")
    per_epoch = len(ParameterRecorder.steps) // 3
    assert per_epoch >= 1 and full["trainer/global_step"] == 3 * per_epoch
    stop = ["+callbacks.stop._target_=helpers.StopAfterEpochs", "+callbacks.stop.epochs=1"]
    part_cfg, part = _fit(tmp_path, [*common, *stop], "part")
    assert part["trainer/global_step"] == per_epoch
    last = Path(part_cfg.paths.output_dir) / "checkpoints" / "last.ckpt"
    resumed_cfg, resumed = _fit(tmp_path, [*common, f"ckpt_path={last}"], "resumed")
    assert resumed["trainer/global_step"] == full["trainer/global_step"]
    ends = [
        torch.load(Path(c.paths.output_dir) / "checkpoints" / "last.ckpt", weights_only=False)
        for c in (full_cfg, resumed_cfg)
    ]
    for key in ("current_model_state", "state_dict"):  # the current weights, the average
        a, b = (e[key] for e in ends)
        assert set(a) == set(b) and any(k.startswith("net.") for k in a), key
        for k in a:
            torch.testing.assert_close(b[k], a[k], rtol=0, atol=1e-6, msg=_named(f"{key}/{k}"))


def test_evaluate_checkpoint_reproduces_training_test_metrics(tiny_data_overrides, tmp_path):
    cfg, results = _fit(
        tmp_path,
        [
            "model=heightmap_cnn",
            "trainer.max_epochs=2",
            "trainer.limit_train_batches=4",
            "logger=[]",
            "callbacks.lr_monitor=null",
            "callbacks.figures=null",
            *tiny_data_overrides,
        ],
        "train",
    )
    ecfg = compose_config(
        "evaluate",
        [f"ckpt_path={results['best_checkpoint']}", "compare=false", "maps=1", "headings=2"],
        tmp_path / "eval",
    )
    ev = evaluate(ecfg)
    for key in ("test/auc", "test/acc", "test/bacc", "test/f1", "test/ap", "test/loss"):
        assert abs(ev[key] - results[key]) <= 1e-6, key
    out = Path(ecfg.paths.output_dir)
    for name in (
        "metrics.json",
        "table.md",
        "table.json",
        "roc.png",
        "confusion.png",
        "patches.png",
    ):
        assert (out / name).is_file(), name
    assert list((out / "maps").glob("*_overview.png"))
    # and the exported predictor gives the same table
    pcfg = compose_config(
        "evaluate",
        [
            f"predictor_path={Path(cfg.paths.output_dir) / 'predictor.pt2'}",
            "compare=false",
            "maps=0",
        ],
        tmp_path / "eval_pt2",
    )
    evp = evaluate(pcfg)
    assert abs(evp["test/auc"] - results["test/auc"]) <= 1e-5
    # a folder of recordings: every map is a test map
    fcfg = compose_config(
        "evaluate",
        [
            f"predictor_path={Path(cfg.paths.output_dir) / 'predictor.ts'}",
            f"recordings_dir={cfg.data.recordings_dir}",
            "compare=false",
            "maps=0",
        ],
        tmp_path / "eval_folder",
    )
    evf = evaluate(fcfg)
    assert evf["data"]["test"]["recordings"] == 4 and evf["data"]["train"]["samples"] == 0


@pytest.mark.slow
def test_train_py_cli_prints_run_directory_last(tiny_data_overrides, tmp_path):
    out = subprocess.run(
        [
            sys.executable,
            str(ROOT / "train.py"),
            "debug=limit",  # fast_dev_run replaces loggers by a dummy
            f"paths.root_dir={tmp_path}",
            *tiny_data_overrides,
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
        check=False,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    last = out.stdout.strip().splitlines()[-1]
    assert last.startswith("run directory: ")
    run = Path(last.split(": ", 1)[1])
    for name in ("metrics.json", "predictor.ts", "predictor.pt2", "config.yaml"):
        assert (run / name).is_file(), name
    assert list((run / "tensorboard").rglob("events.out.tfevents.*"))


def test_two_trainings_started_at_once_get_two_run_directories(tiny_data_overrides, tmp_path):
    """Two train.py asking for the same run directory name (what two runs started in the same
    second do: the name has one-second resolution) each get their own, whole, directory.

    Both name the same base folder through conf/hydra/default.yaml's ``unique_dir`` resolver,
    so the collision happens whatever the timing; before, the second run overwrote the first's
    metrics, predictor and config with exit 0."""
    base = tmp_path / "runs" / "train" / "same_second"
    overrides = [f"hydra.run.dir=${{unique_dir:{base}}}", "debug=fdr", "logger=[]",
                 "callbacks.lr_monitor=null", "export.formats=[ts]", "data.cache_dir=null",
                 *(o for o in tiny_data_overrides if not o.startswith("data.cache_dir="))]  # fmt: skip
    cmd = [sys.executable, str(ROOT / "train.py"), *overrides]
    runs = [subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True) for _ in range(2)]  # fmt: skip
    outs = [r.communicate(timeout=600) for r in runs]
    for r, (_, err) in zip(runs, outs):
        assert r.returncode == 0, err[-3000:]
    dirs = [Path(out.strip().splitlines()[-1].removeprefix("run directory:").strip())
            for out, _ in outs]  # fmt: skip
    assert sorted(dirs) == [base, base.with_name(base.name + "_2")]
    for run in dirs:  # each holds its own run, whole
        assert (run / "metrics.json").is_file() and (run / "predictor.ts").is_file()
        assert str(run) in (run / "config.yaml").read_text()  # its own config, not the other's
    assert sorted(p.name for p in base.parent.iterdir()) == ["same_second", "same_second_2"]


def test_the_run_directory_is_created_unique_by_default(tmp_path):
    """conf/hydra/default.yaml names each run directory through ``unique_dir``, and racing
    processes asking for one name get as many folders."""
    import concurrent.futures

    import yaml

    from trav_nets.atomic import create_unique_dir

    hydra_cfg = yaml.safe_load((ROOT / "conf" / "hydra" / "default.yaml").read_text())
    assert hydra_cfg["run"]["dir"].startswith("${unique_dir:")
    base = tmp_path / "r"
    with concurrent.futures.ProcessPoolExecutor(4) as pool:
        made = list(pool.map(create_unique_dir, [base] * 12))
    assert len(set(made)) == 12 and all(p.is_dir() for p in made)
    assert sorted(p.name for p in made) == sorted(["r", *(f"r_{k}" for k in range(2, 13))])
