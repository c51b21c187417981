"""Every config that is meant to work composes and instantiates."""

from pathlib import Path

import pytest
from hydra.utils import instantiate

from conftest import CONF_DIR

DATA = sorted(p.stem for p in (CONF_DIR / "data").glob("*.yaml"))
MODELS = sorted(p.stem for p in (CONF_DIR / "model").glob("*.yaml"))
EXPERIMENTS = sorted(p.stem for p in (CONF_DIR / "experiment").glob("*.yaml"))
# every data module x model pair meant to work (all heightmap data work with all heightmap models)
PAIRS = [(d, m) for d in DATA for m in MODELS if d.startswith("heightmap")]


def test_groups_exist():
    assert {"heightmap_sim", "heightmap_kinematic"} <= set(DATA)
    assert {"heightmap_cnn", "logreg_stats"} <= set(MODELS)


@pytest.mark.parametrize("data,model", PAIRS)
def test_data_model_pair_composes_and_instantiates(compose_cfg, data, model):
    cfg = compose_cfg("train", [f"data={data}", f"model={model}"])
    assert cfg.model.patch_size == cfg.data.patch_size
    task = instantiate(cfg.model)
    dm = instantiate(cfg.data)
    assert dm.hparams.patch_size == task.hparams.patch_size
    assert Path(cfg.paths.output_dir).name == "run"


@pytest.mark.parametrize("trainer", ["cpu", "gpu", "ddp"])
def test_trainer_configs(compose_cfg, trainer):
    cfg = compose_cfg("train", [f"trainer={trainer}"])
    assert cfg.trainer._target_.endswith("Trainer")
    if trainer == "ddp":
        assert cfg.trainer.strategy == "ddp" and "num_nodes" in cfg.trainer
    if trainer == "cpu":
        instantiate(cfg.trainer, logger=False, enable_checkpointing=False)


@pytest.mark.parametrize("debug", ["fdr", "overfit", "limit"])
def test_debug_configs(compose_cfg, debug):
    cfg = compose_cfg("train", [f"debug={debug}"])
    key = {"fdr": "fast_dev_run", "overfit": "overfit_batches", "limit": "limit_train_batches"}[
        debug
    ]
    assert cfg.trainer[key]


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_experiments_compose(compose_cfg, experiment):
    cfg = compose_cfg("train", [f"experiment={experiment}"])
    assert cfg.task_name == experiment


def test_default_job_is_the_heightmap_cnn_on_simulated_data(compose_cfg):
    cfg = compose_cfg("train")
    assert cfg.model._target_.endswith("HeightmapTraversabilityTask")
    assert cfg.data.source in ("simulator", "kinematic")
    assert cfg.data.patch_size == 60 and cfg.data.patch_resolution_m == 0.02
    assert cfg.data.simulate.driver.speed_m_s == 0.15 and cfg.data.labels.window_s == 0.75


@pytest.mark.parametrize("name", ["evaluate", "export"])
def test_other_entry_configs_compose(compose_cfg, name):
    cfg = compose_cfg(name, ["ckpt_path=x.ckpt"])
    assert cfg.task_name == name
