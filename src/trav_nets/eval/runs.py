"""Mean and spread of test metrics over the runs of a sweep, grouped by what varies.

:func:`load_runs` reads every ``<run>/metrics.json`` with its ``<run>/config.yaml`` below a
folder (a ``train.py -m`` multirun); :func:`runs_table` groups the runs by config keys
(default :func:`varying_keys`: every key whose value differs between runs, except the seeds
and the paths, loggers and callbacks) and gives one row per group: the number of runs and
each metric's mean, sample standard deviation, min and max; for two groups, the paired
differences per seed (a difference inside the spread is not a result).
"""

from __future__ import annotations

import json
import statistics
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

SEED_KEYS = ("seed", "data.split_seed")
DEFAULT_METRICS = ("test/auc", "test/acc", "test/bacc")
_SKIP = ("paths.", "hydra.", "callbacks.", "logger.", "ckpt_path")


def _flat(d: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(d, dict):
        out: dict[str, Any] = {}
        for k, v in d.items():
            out.update(_flat(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: d}


def load_runs(folder: str | Path) -> list[dict[str, Any]]:
    """``[{"config": flat config, "metrics": metrics.json, "dir": run}]`` of every finished
    run below ``folder`` (a folder with ``metrics.json`` and ``config.yaml``), in path order.

    Raises:
        FileNotFoundError naming the folder when it is missing or holds no finished run.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder} is not a folder (a train.py multirun folder?)")
    runs = []
    for metrics in sorted(folder.rglob("metrics.json")):
        cfg_path = metrics.parent / "config.yaml"
        if not cfg_path.is_file():
            continue
        runs.append(
            {
                "config": _flat(OmegaConf.to_container(OmegaConf.load(cfg_path), resolve=False)),
                "metrics": json.loads(metrics.read_text()),
                "dir": metrics.parent,
            }
        )
    if not runs:
        raise FileNotFoundError(f"no run with metrics.json and config.yaml in {folder}")
    return runs


def varying_keys(runs: list[dict[str, Any]]) -> list[str]:
    """The flat config keys whose value differs between runs (not seeds, paths, loggers)."""
    keys = set().union(*(r["config"] for r in runs))
    return sorted(
        k
        for k in keys
        if k not in SEED_KEYS
        and not any(k.startswith(s) for s in _SKIP)
        and len({json.dumps(r["config"].get(k), default=str) for r in runs}) > 1
    )


def group_runs(runs: list[dict[str, Any]], by: Sequence[str]) -> dict[tuple, list[dict[str, Any]]]:
    """The runs grouped by their values of the config keys ``by``, in order of appearance."""
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for r in runs:
        groups.setdefault(tuple(r["config"].get(k) for k in by), []).append(r)
    return groups


def _cell(values: list[float]) -> str:
    if not values:
        return "-"
    sd = statistics.stdev(values) if len(values) > 1 else float("nan")
    return f"{statistics.mean(values):.4f} +- {sd:.4f} [{min(values):.4f}, {max(values):.4f}]"


def paired_by_seed(a: list[dict[str, Any]], b: list[dict[str, Any]], metric: str) -> list[float]:
    """``metric`` of each run of ``b`` minus that of the run of ``a`` with the same seed."""
    seed = {r["config"].get("seed"): r for r in a}
    return [
        float(r["metrics"][metric]) - float(seed[r["config"].get("seed")]["metrics"][metric])
        for r in b
        if r["config"].get("seed") in seed
    ]


def runs_table(
    runs: list[dict[str, Any]],
    by: Sequence[str] | None = None,
    metrics: Sequence[str] | None = None,
    folder: str | Path = "",
) -> str:
    """The table of the runs grouped by ``by`` (None: :func:`varying_keys`), of ``metrics``
    (None: :data:`DEFAULT_METRICS`) (module docstring)."""
    metrics = list(DEFAULT_METRICS if metrics is None else metrics)
    by = list(varying_keys(runs) if by is None else by)
    groups = group_runs(runs, by)
    names = by or ["all"]
    lines = [
        f"{len(runs)} runs in {folder}, grouped by {by or 'nothing'}",
        "| " + " | ".join(names) + " | runs | "
        + " | ".join(f"{m} mean +- std [min, max]" for m in metrics) + " |",
        "|" + "---|" * (len(names) + 1 + len(metrics)),
    ]  # fmt: skip
    for key, members in groups.items():
        cells = [
            _cell([float(r["metrics"][m]) for r in members if m in r["metrics"]]) for m in metrics
        ]
        lines.append(
            "| " + " | ".join(str(k) for k in (key or ("all",)))
            + f" | {len(members)} | " + " | ".join(cells) + " |"
        )  # fmt: skip
    if len(groups) == 2:
        (ka, a), (kb, b) = groups.items()
        for m in metrics:
            diffs = paired_by_seed(a, b, m)
            if len(diffs) >= 2:
                lines.append(
                    f"paired {m} ({kb} minus {ka}) per seed: "
                    + ", ".join(f"{d:+.4f}" for d in diffs)
                    + f"; mean {statistics.mean(diffs):+.4f} +- {statistics.stdev(diffs):.4f}"
                )
    return "\n".join(lines)
