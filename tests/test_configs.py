"""Every config that is meant to work composes and instantiates; mismatched ones fail early."""

from pathlib import Path

import pytest
from hydra.utils import get_class, instantiate

from helpers import DATA_CONFIGS, EXPERIMENTS, MODEL_CONFIGS, compose_config
from trav_nets.run import IncompatibleConfigError, check_compatible, family_of
from trav_nets.tasks import AtomicCheckpointIO


def _family(group: str, name: str, tmp_path: Path) -> str:
    cfg = compose_config("train", [f"{group}={name}"], tmp_path)
    return get_class(cfg[group]._target_).family


def test_groups_exist():
    assert {"heightmap", "heightmap_kinematic"} <= set(DATA_CONFIGS)
    assert {"heightmap_cnn", "heightmap_logreg"} <= set(MODEL_CONFIGS)


@pytest.mark.parametrize("data", DATA_CONFIGS)
@pytest.mark.parametrize("model", MODEL_CONFIGS)
def test_every_model_data_pair_composes_or_fails_naming_both(compose_cfg, tmp_path, data, model):
    cfg = compose_cfg("train", [f"data={data}", f"model={model}"])
    model_family = _family("model", model, tmp_path)
    data_family = _family("data", data, tmp_path)
    if model_family != data_family:
        with pytest.raises(IncompatibleConfigError, match=f"{model_family}.*{data_family}"):
            check_compatible(cfg)
        return
    assert check_compatible(cfg) == model_family
    task = instantiate(cfg.model)
    dm = instantiate(cfg.data)
    assert task.family == dm.family == model_family
    assert Path(cfg.paths.output_dir).name == "run"


class ProprioceptionStandIn:
    """A data module class of another family (what the next issues add)."""

    family = "proprio"


def test_mismatched_families_fail_at_composition_naming_both(compose_cfg):
    cfg = compose_cfg("train", ["model=heightmap_cnn"])
    cfg.data._target_ = f"{__name__}.ProprioceptionStandIn"
    assert family_of(cfg.data, "data") == "proprio"
    with pytest.raises(IncompatibleConfigError) as err:
        check_compatible(cfg)
    msg = str(err.value)
    assert "'heightmap' model" in msg and "'proprio' data" in msg
    assert "HeightmapTraversabilityTask" in msg and "ProprioceptionStandIn" in msg


def test_heightmap_data_composes_world_robot_and_driver_groups(compose_cfg):
    cfg = compose_cfg("train", ["data=heightmap", "world@data.simulate.world=heightmap_steps"])
    sim = cfg.data.simulate
    assert sim.world.name == "heightmap_steps"
    assert sim.robot.name == "pioneer3at" and sim.robot.wheel_radius_m > 0
    assert sim.driver.type == "straight_segments"
    # the data config overrides only what differs from conf/driver/straight_segments.yaml
    defaults = compose_config("train").data.simulate.driver
    assert defaults.speed_m_s == sim.driver.speed_m_s


@pytest.mark.parametrize("trainer", ["cpu", "gpu", "ddp"])
def test_trainer_configs(compose_cfg, trainer):
    cfg = compose_cfg("train", [f"trainer={trainer}"])
    assert cfg.trainer._target_.endswith("Trainer")
    if trainer == "ddp":
        assert cfg.trainer.strategy == "ddp" and "num_nodes" in cfg.trainer
    if trainer == "cpu":
        t = instantiate(cfg.trainer, logger=False, enable_checkpointing=False)
        assert isinstance(t.strategy.checkpoint_io, AtomicCheckpointIO)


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
    check_compatible(cfg)


def test_default_job_is_the_heightmap_cnn_on_simulated_data(compose_cfg):
    cfg = compose_cfg("train")
    assert cfg.model._target_.endswith("HeightmapTraversabilityTask")
    assert cfg.data.source == "sim"
    assert cfg.data.patch_size == 60 and cfg.data.patch_resolution_m == 0.02
    assert cfg.data.simulate.driver.speed_m_s == 0.15 and cfg.data.labels.window_s == 0.75


@pytest.mark.parametrize("name", ["evaluate", "export"])
def test_other_entry_configs_compose(compose_cfg, name):
    cfg = compose_cfg(name, ["ckpt_path=x.ckpt"])
    assert cfg.task_name == name


def test_a_model_config_sets_its_schedule_and_the_command_line_still_wins(compose_cfg):
    # conf/model/proprio_cnn.yaml merges conf/schedule/proprio_cnn.yaml into `trainer`
    assert compose_cfg("train").trainer.max_epochs == 4
    assert compose_cfg("train", ["model=proprio_cnn", "data=proprio"]).trainer.max_epochs == 30
    cfg = compose_cfg("train", ["model=proprio_cnn", "data=proprio", "trainer.max_epochs=3"])
    assert cfg.trainer.max_epochs == 3
    cfg = compose_cfg("train", ["model=proprio_cnn", "data=proprio", "trainer=gpu"])
    assert cfg.trainer.max_epochs == 30 and cfg.trainer.accelerator == "gpu"
