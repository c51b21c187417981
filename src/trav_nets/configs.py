"""Finding and loading the project's YAML configs (``conf/``) without Hydra.

Hydra composes these files for the command-line entry points; library users and tests
load them directly with these helpers.

Where configs are found (the config search path, :func:`config_dirs`):

1. the project's ``conf/`` (:func:`conf_dir`): the top-level ``conf/`` of the checkout,
   which an installed wheel carries as the package ``trav_nets.conf`` (``setup.py`` maps
   it), so an editable install and a wheel resolve it the same way;
2. the folders in ``TRAV_NETS_CONFIG_PATH`` (separated by ``os.pathsep``), in order: a
   user's own configs (a robot, a world, a data module), which extend ours; the command
   line sets it from ``--config-dir`` too. Hydra searches in this order as well, so a user's
   file with the name of one of ours would be passed over: that is refused.
"""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml
from omegaconf import DictConfig, ListConfig, OmegaConf

#: the user's config folders, searched before the project's own ``conf/``
CONFIG_PATH_ENV = "TRAV_NETS_CONFIG_PATH"


def conf_dir() -> Path:
    """The project's ``conf/`` folder (``TRAV_NETS_CONF_DIR`` replaces it, for tests)."""
    override = os.environ.get("TRAV_NETS_CONF_DIR")
    if override:
        return Path(override)
    spec = importlib.util.find_spec("trav_nets.conf")
    if spec is not None and spec.submodule_search_locations:
        return Path(next(iter(spec.submodule_search_locations)))
    # not installed (src/ on PYTHONPATH): src/trav_nets/configs.py -> the repository root
    return Path(__file__).resolve().parents[2] / "conf"


def check_user_config_dir(folder: Path, what: str) -> Path:
    """``folder`` resolved, if it is a folder none of whose YAML files has a path of ours.

    Raises:
        NotADirectoryError naming ``what`` (the variable or flag it came from); ValueError
        naming a file of the user's that has the group and name of one of ours.
    """
    path = Path(folder).expanduser()
    if not path.is_dir():
        raise NotADirectoryError(
            f"{what}: {str(folder)!r} is not a folder (expected a config folder holding e.g. "
            "robot/<name>.yaml)"
        )
    ours = conf_dir()
    for file in sorted(path.rglob("*.yaml")):
        if (ours / file.relative_to(path)).is_file():
            raise ValueError(
                f"{what}: {file} has the name of one of trav_nets' configs "
                f"({ours / file.relative_to(path)}), which would be read instead; give yours "
                "a name of its own"
            )
    return path.resolve()


def user_config_dirs() -> list[Path]:
    """The folders of ``TRAV_NETS_CONFIG_PATH``, each checked (:func:`check_user_config_dir`)."""
    entries = os.environ.get(CONFIG_PATH_ENV, "").split(os.pathsep)
    return [check_user_config_dir(Path(e), CONFIG_PATH_ENV) for e in entries if e]


def config_dirs() -> list[Path]:
    """The config search path: the project's ``conf/``, then the user's folders."""
    return [conf_dir(), *user_config_dirs()]


def find_config(group: str, name: str, conf: str | Path | None = None) -> Path | None:
    """``<dir>/<group>/<name>.yaml`` in the first folder of the search path that has it.

    Args:
        group: a config group (a sub-folder, e.g. ``robot``).
        name: the file's stem.
        conf: search this one folder instead of the search path.
    """
    for folder in [Path(conf)] if conf is not None else config_dirs():
        path = folder / group / f"{name}.yaml"
        if path.is_file():
            return path
    return None


def group_names(group: str, conf: str | Path | None = None) -> list[str]:
    """The config names of ``group`` over the search path (or in ``conf`` alone)."""
    folders = [Path(conf)] if conf is not None else config_dirs()
    return sorted({p.stem for folder in folders for p in (folder / group).glob("*.yaml")})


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
    """Load ``<group>/<name>.yaml`` from the search path (or from ``conf`` alone), listing
    the available names when there is none."""
    path = find_config(group, name, conf)
    if path is None:
        folders = [Path(conf)] if conf is not None else config_dirs()
        where = ", ".join(str(f / group) for f in folders)
        raise FileNotFoundError(
            f"no {group} config named '{name}' in {where}; available: {group_names(group, conf)}"
        )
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


def reject_added_keys(
    overrides: list[str], conf: str | Path | Sequence[str | Path], config_name: str
) -> None:
    """Refuse ``+key=value`` / ``++key=value`` overrides that add a key the config lacks.

    Hydra accepts such additions and the entry point would silently ignore them (a typo
    such as ``+duratoin_s=5``). Allowed are: adding a config group (``+world=park``, any
    folder of ``conf``), and keys under a top-level key the primary config declares or takes
    from its defaults list (``++world.zero_mean=false``: the world's own validation checks
    the nested key).

    Args:
        overrides: the task overrides, e.g. ``HydraConfig.get().overrides.task``.
        conf: the config folder the entry point composes from, or the search path (the
            primary config is read from the first folder that has it).
        config_name: the primary config (``simulate`` for ``conf/simulate.yaml``).

    Raises:
        UnknownKeyError: naming the override and key, and listing the valid top-level keys.
    """
    folders = [Path(conf)] if isinstance(conf, str | Path) else [Path(c) for c in conf]
    primary_path = next(
        (f / f"{config_name}.yaml" for f in folders if (f / f"{config_name}.yaml").is_file()),
        folders[-1] / f"{config_name}.yaml",
    )
    primary = load_yaml(primary_path)
    declared = set(primary) - {"defaults"}
    for item in primary.get("defaults", []) or []:
        names = list(item) if isinstance(item, Mapping) else [item]
        for name in names:
            if isinstance(name, str) and name != "_self_":
                declared.add(name.split("@")[0].lstrip("/").split("/")[0])
    for line, key in added_keys(overrides):
        if "." not in key and any((f / key).is_dir() for f in folders):  # a config group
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
