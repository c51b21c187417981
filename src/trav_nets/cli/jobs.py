"""The four Hydra-configured jobs: ``train``, ``evaluate``, ``export``, ``simulate``.

``trav-nets train model=... data=...`` (and ``python train.py ...``, which calls the same
function) composes ``conf/train.yaml`` from the config search path
(:func:`trav_nets.configs.config_dirs`: a user's ``--config-dir`` or
``TRAV_NETS_CONFIG_PATH`` folders first, then the installed ``conf/``), runs the job and
prints where its results went. Everything Hydra's command line offers works: ``--help``,
``--cfg job``, ``-m`` sweeps, ``hydra.searchpath=[...]``.

A user error is one line ``<prog>: <message>`` on stderr and exit status 2
(:func:`trav_nets.entry.report_errors`).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from trav_nets.atomic import create_unique_dir
from trav_nets.cli.numbers import check_config
from trav_nets.configs import (
    CONFIG_PATH_ENV,
    check_user_config_dir,
    conf_dir,
    config_dirs,
    reject_added_keys,
    to_plain,
    user_config_dirs,
)
from trav_nets.entry import report_errors

# conf/hydra/default.yaml's run directory, ${unique_dir:<runs>/<task>/<time>}: created here, at
# once, so that two jobs started in the same second get two directories (a suffix _2, _3...)
OmegaConf.register_new_resolver(
    "unique_dir", lambda base: str(create_unique_dir(base)), use_cache=True, replace=True
)

#: each job in a few words (the top-level command list)
SUMMARIES = {
    "train": "train a model, test it on held-out recordings, export its predictor",
    "evaluate": "evaluate a run or an exported predictor: metrics, tables, figures",
    "export": "export a checkpoint as TorchScript and torch.export predictors",
    "simulate": "simulate recordings of a rover driving generated worlds",
}

#: what each job reads and writes (its ``--help`` header)
DESCRIPTIONS = {
    "train": "Train a model on recordings (conf/train.yaml): fits, tests the best checkpoint "
    "on held-out recordings, exports predictor.ts/.pt2; writes a run directory "
    "runs/train/<time>/ (last line: 'run directory: <path>').",
    "evaluate": "Evaluate a run (ckpt_path=) or an exported predictor (predictor_path=) "
    "(conf/evaluate.yaml); writes metrics.json, tables and figures into runs/evaluate/<time>/.",
    "export": "Export a checkpoint (ckpt_path=) as self-contained predictors "
    "(conf/export.yaml): <name>.ts and <name>.pt2 with meta.json inside, parity-checked.",
    "simulate": "Simulate recordings (conf/simulate.yaml): a MuJoCo rover driving generated "
    "worlds; writes recording folders into out=.",
}


def _resume_in_place(argv: list[str]) -> list[str]:
    """``ckpt_path=<run>/checkpoints/last.ckpt`` continues in ``<run>`` (not a new directory).

    Resuming with another model or family's data is refused here, before Hydra writes into
    the run; Hydra's record of the resumed job goes to ``<run>/.hydra/resumed-<time>/``, so
    that the run's own ``.hydra/`` (its first command line) is kept.
    """
    ckpts = [a.split("=", 1)[1] for a in argv if a.startswith("ckpt_path=")]
    if not ckpts or not ckpts[-1] or ckpts[-1] == "null":
        return argv
    from trav_nets.run import check_resume, resumed_run_dir  # deferred: imports Lightning

    run_dir = resumed_run_dir(ckpts[-1])
    check_resume(run_dir, _compose("train", argv))
    stamp = time.strftime("%Y-%m-%d_%H-%M-%S")
    return [*argv, f"hydra.run.dir={run_dir}", f"hydra.output_subdir=.hydra/resumed-{stamp}"]


def _compose(name: str, argv: list[str]) -> DictConfig:
    """``name``'s config composed as the job will compose it (its overrides, the user's
    config folders), without running it; interpolations unresolved."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    flag = _config_dir_flag(argv)
    folders = ([flag] if flag else []) + [str(d) for d in user_config_dirs()]
    overrides = [
        a
        for a in argv
        if not a.startswith("-")
        and a != flag
        and (not a.startswith("hydra.") or a.startswith("hydra.searchpath="))
    ]
    if folders and not _sets_searchpath(argv):
        overrides.append(_searchpath_override(folders))
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(str(conf_dir()), version_base="1.3"):
            return compose(name, overrides=overrides)
    finally:
        GlobalHydra.instance().clear()


def _shorthand(argv: list[str]) -> list[str]:
    """``heightmap=<png>`` is shorthand for ``heightmap.path=<png>`` (evaluate)."""
    return [
        ("heightmap.path=" + a.split("=", 1)[1]) if a.startswith("heightmap=") else a for a in argv
    ]


def _config_dir_flag(argv: list[str]) -> str | None:
    """The value of Hydra's ``--config-dir DIR`` / ``-cd DIR`` / ``--config-dir=DIR``."""
    for i, arg in enumerate(argv):
        if arg in ("--config-dir", "-cd") and i + 1 < len(argv):
            return argv[i + 1]
        if arg.startswith("--config-dir="):
            return arg.split("=", 1)[1]
    return None


def _search_path(argv: list[str]) -> tuple[list[str], str]:
    """Make Hydra and the library search the same user config folders.

    ``--config-dir DIR`` goes to Hydra as it is (which searches it after ``conf/``) and is put
    first in ``TRAV_NETS_CONFIG_PATH`` for the library's own look-ups (a robot or driver by
    name); the folders of ``TRAV_NETS_CONFIG_PATH`` go to Hydra as ``hydra.searchpath``,
    unless the command line sets that itself. Every folder is checked
    (:func:`trav_nets.configs.check_user_config_dir`).

    Returns:
        (the command line for Hydra, the value ``TRAV_NETS_CONFIG_PATH`` takes for the job).
    """
    flag = _config_dir_flag(argv)
    user = [str(d) for d in user_config_dirs()]
    if flag is not None:
        folder = check_user_config_dir(Path(flag), "--config-dir")
        env_value = os.pathsep.join([str(folder), *user])
    else:
        env_value = os.pathsep.join(user)
    if not user or _sets_searchpath(argv):
        return argv, env_value
    return [*argv, _searchpath_override(user)], env_value


def _sets_searchpath(argv: list[str]) -> bool:
    """Whether the command line sets ``hydra.searchpath`` itself."""
    return any(a.split("=", 1)[0].lstrip("+") == "hydra.searchpath" for a in argv)


def _searchpath_override(folders: list[str]) -> str:
    """``hydra.searchpath=[file://<folder>,...]``: Hydra searches ``folders`` too."""
    return "hydra.searchpath=[" + ",".join(f"file://{d}" for d in folders) + "]"


def _job_values(cfg: DictConfig) -> dict:
    """The job's config as plain values, interpolations resolved (a missing ``???`` kept)."""
    values = OmegaConf.to_container(cfg, resolve=True, throw_on_missing=False)
    values.pop("hydra", None)
    return values


def _train(cfg: DictConfig) -> None:
    from trav_nets.run import print_summary, train  # deferred: imports Lightning

    results = train(cfg)
    print_summary(results, Path(cfg.paths.output_dir))


def _evaluate(cfg: DictConfig) -> None:
    from trav_nets.run import evaluate  # deferred: imports Lightning

    results = evaluate(cfg)
    for k, v in sorted((k, v) for k, v in results.items() if k.startswith("test/")):
        print(f"  {k:12s} {v:.4f}")
    if results.get("source_incomplete"):
        print(f"WARNING: {results['source_incomplete']}", file=sys.stderr)
    print(f"run directory: {cfg.paths.output_dir}")


def _export(cfg: DictConfig) -> None:
    from trav_nets.run import export_checkpoint  # deferred: imports Lightning

    report = export_checkpoint(cfg)
    for fmt, path in report["paths"].items():
        d = report["max_abs_diff"].get(fmt)
        print(f"{fmt}: {path}" + (f" (max abs diff to eager {d:.2g})" if d is not None else ""))
    for fmt, why in report["skipped"].items():
        print(f"{fmt}: not written ({why})")


def _simulate(cfg: DictConfig) -> None:
    from trav_nets.sim import simulate_recordings  # deferred: imports MuJoCo

    world = to_plain(cfg.world)
    world.setdefault("name", cfg.world.get("name", "world"))
    simulate_recordings(
        cfg.out,
        recordings=cfg.recordings,
        seed=cfg.seed,
        start=cfg.start,
        world=world,
        robot=to_plain(cfg.robot),
        driver=to_plain(cfg.driver),
        duration_s=cfg.duration_s,
        camera=cfg.camera,
        lighting=cfg.lighting,
        recordings_per_world=cfg.recordings_per_world,
        physics=to_plain(cfg.physics),
        workers=cfg.workers,
        progress=cfg.progress,
        overwrite=cfg.overwrite,
    )
    print(f"recordings: {cfg.out}")


JOBS: dict[str, Callable[[DictConfig], None]] = {
    "train": _train,
    "evaluate": _evaluate,
    "export": _export,
    "simulate": _simulate,
}

#: each job's own rewriting of its command line, before Hydra parses it
ARGV_HOOKS: dict[str, Callable[[list[str]], list[str]]] = {
    "train": _resume_in_place,
    "evaluate": _shorthand,
}


def run_job(name: str, argv: list[str], prog: str | None = None) -> int:
    """Run job ``name`` with Hydra's command line ``argv``; the exit status.

    Args:
        name: a key of :data:`JOBS` (also the primary config's name).
        argv: what follows the command (``model=... data=...``, ``--help``, ``--cfg job``).
        prog: the name user errors are printed under (``train.py``, ``trav-nets train``).
    """
    prog = prog or f"trav-nets {name}"
    try:
        with report_errors(prog):
            argv = ARGV_HOOKS.get(name, lambda a: a)(list(argv))
            argv, config_path = _search_path(argv)
    except SystemExit as e:
        return int(e.code)
    job = JOBS[name]

    @hydra.main(version_base="1.3", config_path=str(conf_dir()), config_name=name)
    def app(cfg: DictConfig) -> None:
        with report_errors(prog):
            reject_added_keys(HydraConfig.get().overrides.task, config_dirs(), name)
            check_config(name, _job_values(cfg))
            job(cfg)

    saved_argv, saved_path = sys.argv, os.environ.get(CONFIG_PATH_ENV)
    sys.argv = [prog, *argv, f"hydra.job.name={name}", f"hydra.help.header={_help_header(name)}"]
    os.environ[CONFIG_PATH_ENV] = config_path
    try:
        app()
    except SystemExit as e:
        return e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    finally:
        sys.argv = saved_argv
        if saved_path is None:
            os.environ.pop(CONFIG_PATH_ENV, None)
        else:
            os.environ[CONFIG_PATH_ENV] = saved_path
    return 0


def _help_header(name: str) -> str:
    """The ``--help`` header, quoted for Hydra's override grammar."""
    text = f"trav-nets {name}: {DESCRIPTIONS[name]}"
    return "'" + text.replace("\\", "\\\\").replace("'", "\\'") + "'"
