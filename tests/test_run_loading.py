"""Run directories and predictors written by older trav_nets versions still load (or say why).

``tests/data/runs_v0.1.0`` holds two tiny run directories written by trav_nets 0.1.0 (a
heightmap CNN and the logistic-regression baseline, then ``ClassicalTask``): config.yaml,
the tested checkpoint, metrics.json and the predictors exported then.
"""

import json
import shutil

import pytest
import torch

from helpers import DATA, compose_config
from trav_nets.export import (
    PredictorFormatError,
    example_patches,
    export_predictor,
    load_predictor,
    predictor_meta,
)
from trav_nets.run import RunLoadError, export_checkpoint, load_run, upgrade_run_config
from trav_nets.tasks import BaselineTask, HeightmapTraversabilityTask

V010 = DATA / "runs_v0.1.0"


@pytest.mark.parametrize(
    "name,cls", [("heightmap_cnn", HeightmapTraversabilityTask), ("logreg_stats", BaselineTask)]
)
def test_v010_run_loads_and_reproduces_its_exported_predictor(name, cls, tmp_path):
    run = load_run(V010 / name)  # the run directory: its tested checkpoint is found
    assert isinstance(run.task, cls)
    assert run.checkpoint.name == "best_epoch000.ckpt"
    old, meta = load_predictor(V010 / name / "predictor.ts")
    x = example_patches(meta["patch_size"], 16, seed=4)
    with torch.no_grad():
        assert torch.allclose(run.task.predict_proba(x), old(x), atol=1e-6)
    # and exports again through today's exporter, with the same outputs
    predictor = run.task.build_predictor(json.dumps(predictor_meta(run.task.build_predictor())))
    report = export_predictor(predictor, tmp_path, examples=x)
    new, _ = load_predictor(report["paths"]["ts"])
    with torch.no_grad():
        assert torch.allclose(new(x), old(x), atol=1e-6)


def test_v010_predictors_load_with_their_meta():
    for path in (V010 / "heightmap_cnn" / "predictor.ts", V010 / "heightmap_cnn" / "predictor.pt2"):
        module, meta = load_predictor(path)
        assert meta["trav_nets_version"] == "0.1.0"
        assert meta["kind"] == "heightmap_patch_traversability"
        assert module(example_patches(meta["patch_size"], 2)).shape == (2,)


def test_v010_config_is_upgraded_to_todays_names():
    cfg = upgrade_run_config(
        load_run(V010 / "logreg_stats").config  # already upgraded: upgrading is idempotent
    )
    assert cfg.model._target_ == "trav_nets.tasks.BaselineTask"
    assert cfg.model.baseline == "LogisticRegression" and "learner" not in cfg.model
    assert "val_worlds" in cfg.data and "val_maps" not in cfg.data
    assert cfg.data.labels.drivers == ["straight_segments"]
    assert cfg.data.simulate.driver.type == "straight_segments"
    assert "segments_per_recording" in cfg.data.simulate.driver


def test_export_py_on_a_v010_checkpoint(tmp_path):
    run = tmp_path / "run"
    shutil.copytree(V010 / "logreg_stats", run)
    cfg = compose_config("export", [f"ckpt_path={run / 'checkpoints' / 'best_epoch000.ckpt'}"])
    report = export_checkpoint(cfg)
    _, meta = load_predictor(report["paths"]["ts"])
    assert meta["model"] == "LogisticRegression"
    assert meta["test_metrics"]["test/auc"] > 0.5


def test_checkpoint_of_a_newer_format_names_the_version_that_wrote_it(tmp_path):
    run = tmp_path / "run"
    shutil.copytree(V010 / "heightmap_cnn", run)
    ckpt_path = run / "checkpoints" / "best_epoch000.ckpt"
    ckpt = torch.load(ckpt_path, weights_only=False)
    ckpt["trav_nets"] = {"version": "9.0.0", "checkpoint_format": 99}
    torch.save(ckpt, ckpt_path)
    with pytest.raises(RunLoadError, match=r"format 99 was written by trav_nets 9\.0\.0"):
        load_run(ckpt_path)


def test_truncated_checkpoint_is_named(tmp_path):
    run = tmp_path / "run"
    shutil.copytree(V010 / "heightmap_cnn", run)
    ckpt_path = run / "checkpoints" / "best_epoch000.ckpt"
    ckpt_path.write_bytes(ckpt_path.read_bytes()[:1000])
    with pytest.raises(RunLoadError, match=rf"ckpt_path={ckpt_path}: not a readable checkpoint"):
        load_run(ckpt_path)


def test_predictor_of_an_unknown_kind_names_the_version_that_wrote_it(tmp_path):
    module, meta = load_predictor(V010 / "heightmap_cnn" / "predictor.ts")
    meta.update(kind="voxel_density_traversability", trav_nets_version="0.9.0")
    path = tmp_path / "future.ts"
    torch.jit.save(module, str(path), _extra_files={"meta.json": json.dumps(meta)})
    with pytest.raises(PredictorFormatError, match=r"'voxel_density_traversability'.*0\.9\.0"):
        load_predictor(path)


def test_file_that_is_not_a_predictor_is_named(tmp_path):
    path = tmp_path / "notes.ts"
    path.write_text("my thesis notes")
    with pytest.raises(PredictorFormatError, match=rf"{path}: not a trav_nets predictor"):
        load_predictor(path)


def test_upgrade_leaves_todays_drivers_alone():
    """``runs_per_recording`` is a legacy name of straight_runs only: seed004_runs keeps it."""
    from omegaconf import OmegaConf

    cfg = OmegaConf.create(
        {"data": {"simulate": {"driver": {"type": "seed004_runs", "runs_per_recording": 20}}}}
    )
    up = upgrade_run_config(cfg)
    assert up.data.simulate.driver == {"type": "seed004_runs", "runs_per_recording": 20}
