"""Which model trains on which data: the family check made before anything is built.

A task class and a data module class each name their ``family`` (class attribute). A
``model=`` x ``data=`` pair composes only when the families agree; otherwise
:func:`check_compatible` fails at once, naming both config choices, instead of failing
deep inside the first training step.
"""

from __future__ import annotations

from typing import Any

from hydra.core.hydra_config import HydraConfig
from hydra.utils import get_class
from omegaconf import DictConfig


class IncompatibleConfigError(ValueError):
    """``model=`` and ``data=`` belong to different model families."""


def family_of(node: DictConfig, group: str) -> str:
    """The ``family`` of the class a ``model`` or ``data`` config node instantiates."""
    target = node.get("_target_")
    if not target:
        raise IncompatibleConfigError(f"{group}: no _target_ to instantiate")
    family = getattr(get_class(target), "family", "")
    if not family:
        raise IncompatibleConfigError(f"{group}: {target} names no model family")
    return family


def _choice(cfg: DictConfig, group: str) -> str:
    """``group=<name>`` as the user chose it (the _target_ when composed without Hydra's CLI)."""
    choices: dict[str, Any] = {}
    if HydraConfig.initialized():
        choices = dict(HydraConfig.get().runtime.choices)
    name = choices.get(group)
    return f"{group}={name}" if name else f"{group} ({cfg[group]._target_})"


def check_compatible(cfg: DictConfig) -> str:
    """The family of ``cfg.model`` and ``cfg.data``; raises when they differ."""
    model, data = family_of(cfg.model, "model"), family_of(cfg.data, "data")
    if model != data:
        raise IncompatibleConfigError(
            f"{_choice(cfg, 'model')} is a {model!r} model and cannot train on "
            f"{_choice(cfg, 'data')}, which is {data!r} data; pick a data config of the "
            f"{model!r} family or a model of the {data!r} family"
        )
    return model
