"""Mean and spread of test metrics over the runs of a sweep, grouped by what varies.

    python train.py -m seed=0,1,2 'data.split_seed=${seed}' data.patch_offset_m=0,0.3
    python benchmarks/compare_runs.py runs/train/multirun_<date> [--by data.patch_offset_m]
        [--metric test/auc]

Reads every ``<run>/metrics.json`` and ``<run>/config.yaml`` below the folder, groups the
runs by the ``--by`` config keys (default: every key whose value differs between runs,
except the seeds), and prints one row per group: the number of runs, mean, standard
deviation, min and max of each metric, and, for two groups, the paired differences per
seed (a difference inside the spread is not a result).
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

SEED_KEYS = ("seed", "data.split_seed")


def _flat(d: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(d, dict):
        out: dict[str, Any] = {}
        for k, v in d.items():
            out.update(_flat(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: d}


def load_runs(folder: Path) -> list[dict[str, Any]]:
    """[{"config": flat config, "metrics": metrics.json}] of every finished run below."""
    runs = []
    for metrics in sorted(folder.rglob("metrics.json")):
        cfg_path = metrics.parent / "config.yaml"
        if not cfg_path.is_file():
            continue
        cfg = OmegaConf.to_container(OmegaConf.load(cfg_path), resolve=False)
        runs.append(
            {
                "config": _flat(cfg),
                "metrics": json.loads(metrics.read_text()),
                "dir": metrics.parent,
            }
        )
    return runs


def varying_keys(runs: list[dict[str, Any]]) -> list[str]:
    keys = set().union(*(r["config"] for r in runs))
    skip = {"paths.", "hydra.", "callbacks.", "logger.", "ckpt_path"}
    return sorted(
        k
        for k in keys
        if k not in SEED_KEYS
        and not any(k.startswith(s) for s in skip)
        and len({json.dumps(r["config"].get(k), default=str) for r in runs}) > 1
    )


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("folder", type=Path)
    ap.add_argument("--by", nargs="*", default=None, help="config keys to group by")
    ap.add_argument("--metric", nargs="*", default=["test/auc", "test/acc", "test/bacc"])
    args = ap.parse_args()
    runs = load_runs(args.folder)
    if not runs:
        raise SystemExit(
            f"compare_runs.py: no run with metrics.json and config.yaml in {args.folder}"
        )
    by = args.by if args.by is not None else varying_keys(runs)
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for r in runs:
        groups.setdefault(tuple(r["config"].get(k) for k in by), []).append(r)
    print(f"{len(runs)} runs in {args.folder}, grouped by {by or 'nothing'}")
    header = (
        "| "
        + " | ".join(by or ["all"])
        + " | runs | "
        + " | ".join(f"{m} mean +- std [min, max]" for m in args.metric)
        + " |"
    )
    print(header)
    print("|" + "---|" * (len(by or ["all"]) + 1 + len(args.metric)))
    for key, members in groups.items():
        cells = []
        for m in args.metric:
            v = [float(r["metrics"][m]) for r in members if m in r["metrics"]]
            sd = statistics.stdev(v) if len(v) > 1 else float("nan")
            cells.append(
                f"{statistics.mean(v):.4f} +- {sd:.4f} [{min(v):.4f}, {max(v):.4f}]" if v else "-"
            )
        print(
            "| "
            + " | ".join(str(k) for k in (key or ("all",)))
            + f" | {len(members)} | "
            + " | ".join(cells)
            + " |"
        )
    if len(groups) == 2:
        (ka, a), (kb, b) = groups.items()
        seed = {r["config"].get("seed"): r for r in a}
        for m in args.metric:
            diffs = [
                float(r["metrics"][m]) - float(seed[r["config"].get("seed")]["metrics"][m])
                for r in b
                if r["config"].get("seed") in seed
            ]
            if len(diffs) >= 2:
                print(
                    f"paired {m} ({kb} minus {ka}) per seed: "
                    + ", ".join(f"{d:+.4f}" for d in diffs)
                    + f"; mean {statistics.mean(diffs):+.4f} +- {statistics.stdev(diffs):.4f}"
                )


if __name__ == "__main__":
    main()
