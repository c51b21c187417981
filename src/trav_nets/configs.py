"""Finding and loading the project's YAML configs (``conf/``) without Hydra.

Hydra composes these files for the command-line entry points; library users and tests
load them directly with these helpers.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml
from omegaconf import DictConfig, ListConfig, OmegaConf


def conf_dir() -> Path:
    """The project's ``conf/`` folder (``TRAV_NETS_CONF_DIR`` overrides it)."""
    override = os.environ.get("TRAV_NETS_CONF_DIR")
    if override:
        return Path(override)
    # src/trav_nets/configs.py -> the repository root
    return Path(__file__).resolve().parents[2] / "conf"


def load_yaml(path: Path) -> dict[str, Any]:
    """Read a YAML mapping, failing with the file's name when it is missing or not a mapping."""
    if not path.is_file():
        raise FileNotFoundError(f"config file not found: {path}")
    with open(path) as f:
        data = yaml.safe_load(f)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ValueError(
            f"config file {path}: expected a mapping at the top level, got {type(data).__name__}"
        )
    return data


def load_group(group: str, name: str, conf: str | Path | None = None) -> dict[str, Any]:
    """Load ``conf/<group>/<name>.yaml``, listing the available names when it does not exist."""
    folder = Path(conf or conf_dir()) / group
    path = folder / f"{name}.yaml"
    if not path.is_file():
        names = sorted(p.stem for p in folder.glob("*.yaml")) if folder.is_dir() else []
        raise FileNotFoundError(f"no {group} config named '{name}' in {folder}; available: {names}")
    return load_yaml(path)


def load_robot_config(
    robot: str | Mapping[str, Any], conf: str | Path | None = None
) -> dict[str, Any]:
    """A robot description: the name of a file in ``<conf>/robot`` or an already loaded mapping.

    A file may hold the description at the top level or under a ``robot:`` key.
    """
    if isinstance(robot, Mapping):
        return to_plain(robot)
    cfg = load_group("robot", robot, conf)
    if "name" not in cfg and isinstance(cfg.get("robot"), dict):
        cfg = cfg["robot"]
    cfg.setdefault("name", robot)
    return cfg


def to_plain(cfg: Any) -> Any:
    """Convert OmegaConf containers (or nested mappings) to plain dicts and lists."""
    if isinstance(cfg, DictConfig | ListConfig):
        return OmegaConf.to_container(cfg, resolve=True)
    if isinstance(cfg, Mapping):
        return {k: to_plain(v) for k, v in cfg.items()}
    if isinstance(cfg, list | tuple):
        return [to_plain(v) for v in cfg]
    return cfg


class UnknownKeyError(ValueError):
    """A command-line override adds a key that the config does not declare."""


def added_keys(overrides: list[str]) -> list[tuple[str, str]]:
    """(override, key) of each ``+key=value`` / ``++key=value`` (or ``+group@pkg=name``).

    The overrides are those Hydra has already accepted, so the key is what lies between the
    plus signs and the first ``=`` or ``@`` (neither can occur in a key). Parsed here rather
    than with Hydra's grammar because library packages do not import Hydra (``lint-imports``).
    """
    found = []
    for line in overrides:
        text = line.strip()
        if not text.startswith("+"):
            continue
        key = text.lstrip("+").split("=", 1)[0].split("@", 1)[0].strip()
        found.append((line, key))
    return found


def reject_added_keys(overrides: list[str], conf: str | Path, config_name: str) -> None:
    """Refuse ``+key=value`` / ``++key=value`` overrides that add a key the config lacks.

    Hydra accepts such additions and the entry point would silently ignore them (a typo
    such as ``+duratoin_s=5``). Allowed are: adding a config group (``+world=park``, any
    folder of ``conf``), and keys under a top-level key the primary config declares or takes
    from its defaults list (``++world.zero_mean=false``: the world's own validation checks
    the nested key).

    Args:
        overrides: the task overrides, e.g. ``HydraConfig.get().overrides.task``.
        conf: the config folder the entry point composes from.
        config_name: the primary config (``simulate`` for ``conf/simulate.yaml``).

    Raises:
        UnknownKeyError: naming the override and key, and listing the valid top-level keys.
    """
    conf = Path(conf)
    primary_path = conf / f"{config_name}.yaml"
    primary = load_yaml(primary_path)
    declared = set(primary) - {"defaults"}
    for item in primary.get("defaults", []) or []:
        names = list(item) if isinstance(item, Mapping) else [item]
        for name in names:
            if isinstance(name, str) and name != "_self_":
                declared.add(name.split("@")[0].lstrip("/").split("/")[0])
    for line, key in added_keys(overrides):
        if "." not in key and (conf / key).is_dir():  # a config group
            continue
        if key.split(".")[0] in declared:
            continue
        raise UnknownKeyError(
            f"override '{line}': '{key}' is not a key of {config_name}.yaml ({primary_path}); "
            f"valid top-level keys: {sorted(declared)}"
        )


def require(cfg: Mapping[str, Any], key: str, where: str) -> Any:
    """``cfg[key]`` or a KeyError that names the config and the missing key."""
    if key not in cfg:
        raise KeyError(f"{where}: missing required key '{key}' (have: {sorted(cfg)})")
    return cfg[key]
