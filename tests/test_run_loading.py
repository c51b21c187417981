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
    """``trials_per_recording`` is a legacy name of straight_runs only: manta_thesis_trials keeps it."""
    from omegaconf import OmegaConf

    cfg = OmegaConf.create(
        {
            "data": {
                "simulate": {"driver": {"type": "manta_thesis_trials", "trials_per_recording": 20}}
            }
        }
    )
    up = upgrade_run_config(cfg)
    assert up.data.simulate.driver == {"type": "manta_thesis_trials", "trials_per_recording": 20}


# ``tests/data/runs_v0.2.0/seed004_cnn``: a tiny ``experiment=seed004`` run written by trav_nets
# 0.2.0 before the papers had names (``Seed004RunsDataModule``, driver ``seed004_runs`` with
# ``runs_per_recording``, labels ``seed004_reached``); today ``experiment=manta_thesis``.
V020_THESIS = DATA / "runs_v0.2.0" / "seed004_cnn"


def test_v020_thesis_run_loads_in_todays_names_and_reproduces_its_predictor(tmp_path):
    run = load_run(V020_THESIS)
    assert isinstance(run.task, HeightmapTraversabilityTask)
    data = run.config.data
    assert data._target_ == "trav_nets.data_modules.MantaThesisDataModule"
    assert data.simulate.driver.type == "manta_thesis_trials"
    assert data.simulate.driver.trials_per_recording == 20
    assert "runs_per_recording" not in data.simulate.driver
    old, meta = load_predictor(V020_THESIS / "predictor.ts")
    assert meta["labels"]["definition"] == "seed004_reached"
    x = example_patches(meta["patch_size"], 8, seed=2)
    with torch.no_grad():
        assert torch.allclose(run.task.predict_proba(x), old(x), atol=1e-6)
    # exported again by today's code, with the same outputs
    report = export_checkpoint(
        compose_config(
            "export", [f"ckpt_path={run.checkpoint}", f"out_dir={tmp_path}", "formats=[ts]"]
        )
    )
    new, _ = load_predictor(report["paths"]["ts"])
    with torch.no_grad():
        assert torch.allclose(new(x), old(x), atol=1e-6)


def test_v020_predictor_of_the_thesis_still_gets_its_direction_worlds():
    from trav_nets.eval.directions import MANTA_THESIS_WORLDS, directions_worlds

    _, meta = load_predictor(V020_THESIS / "predictor.ts")
    assert directions_worlds({"worlds": "auto"}, meta) == list(MANTA_THESIS_WORLDS)


def test_v020_names_in_configs_and_task_arguments_are_upgraded():
    from omegaconf import OmegaConf

    from trav_nets.run.loading import upgrade_hyper_parameters

    old = OmegaConf.create(
        {
            "model": {"_target_": "trav_nets.tasks.TerrainImageBaselineTask", "features": "seed000"},
            "data": {"_target_": "trav_nets.data_modules.ProprioDataModule", "split": "runs",
                     "labels": {"drivers": ["seed004_runs", "straight_segments"]}},
        }
    )  # fmt: skip
    cfg = upgrade_run_config(old)
    assert cfg.model.features == "sarvadevabhatla"
    assert cfg.data.split == "recordings"
    assert list(cfg.data.labels.drivers) == ["manta_thesis_trials", "straight_segments"]
    assert upgrade_hyper_parameters({"features": "seed000", "k": 3}) == {
        "features": "sarvadevabhatla",
        "k": 3,
    }


def test_v020_recording_segments_of_the_thesis_driver_read_in_todays_name():
    from trav_nets.recordings.format import normalise_segments

    (seg,) = normalise_segments([{"driver": "seed004_runs", "t_start": 0.0}])
    assert seg["driver"] == "manta_thesis_trials"
