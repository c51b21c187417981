"""The commands the docs give for a figure make the data set the figure was made with."""

from __future__ import annotations

import inspect
import re
import shlex

from hydra.utils import instantiate
from omegaconf import OmegaConf

from helpers import ROOT, compose_config
from trav_nets.configs import to_plain
from trav_nets.data_modules.base import simulation_arguments
from trav_nets.sim import simulate_recordings
from trav_nets.sim.resume import config_differences, data_set_config


def _documented(doc: str, pattern: str) -> list[str]:
    """The overrides of the one command in ``doc`` whose text matches ``pattern`` (a command
    in backticks may be broken over lines)."""
    text = (ROOT / "docs" / doc).read_text()
    found = [" ".join(m.split()) for m in re.findall(r"`(python [^`]+)`", text, re.S)]
    matching = [c for c in found if re.search(pattern, c)]
    assert len(matching) == 1, (pattern, matching)
    return shlex.split(matching[0])[2:]


def _signature_defaults() -> dict:
    return {
        k: p.default
        for k, p in inspect.signature(simulate_recordings).parameters.items()
        if p.default is not inspect.Parameter.empty
    }


def _data_set(args: dict) -> dict:
    """The index-independent generating config of ``simulate_recordings(**args)``."""
    full = {**_signature_defaults(), **args}
    keys = inspect.signature(data_set_config).parameters
    return data_set_config(**{k: full[k] for k in keys})


def test_manta_thesis_table5_data_command_makes_the_data_modules_410_worlds(tmp_path):
    sim = _documented("training.md", r"simulate\.py .*out=data/manta_thesis$")
    cfg = compose_config("simulate", sim, tmp_path)
    documented = to_plain(cfg)
    args = {
        "world": {**documented["world"], "name": cfg.world.name},
        **{k: documented[k] for k in ("robot", "driver", "duration_s", "camera", "seed")},
        **{k: documented[k] for k in ("lighting", "recordings_per_world", "physics")},
    }

    train = _documented("training.md", r"train\.py experiment=manta_thesis data\.recordings_dir")
    train = [o.replace("=S", "=0") for o in train]  # "per seed S"
    tcfg = compose_config("train", train, tmp_path)
    dm = instantiate(tcfg.data)
    own = simulation_arguments(to_plain(tcfg.data.simulate), dm.simulation_duration_s())
    assert config_differences(_data_set(args), _data_set(own)) == []
    # "410 recordings x 20 runs on 410 worlds"
    assert documented["recordings"] == 410
    assert documented["recordings"] // documented["recordings_per_world"] == 410
    assert OmegaConf.select(tcfg, "data.simulate.driver.trials_per_recording") == 20
    assert tcfg.data.recordings_dir == "data/manta_thesis"
