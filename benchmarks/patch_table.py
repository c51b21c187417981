"""The terrain_image comparison table over seeds: the patch CNN beside the papers' learners.

    PYTHONPATH=src .venv/bin/python benchmarks/patch_table.py EVAL_DIR [EVAL_DIR ...]
        [--paired-with patch_cnn]

Each EVAL_DIR is an ``evaluate.py`` output folder of a terrain_image model (its
``table.json``). Rows are grouped by method name (the ``[checkpoint]`` / ``[predictor]``
suffix dropped); every column is the mean and the standard deviation over the folders
(seeds) that have it: the cost's RMSE (all test patches, and per lighting), Pearson r, the
class accuracy and balanced accuracy (all, and per lighting), and the accuracy on pure and
mixed patches (``class_by_purity``, per lighting too). The last lines give, for
each method, its difference to ``--paired-with`` over the seeds both have (paired by the
folder's seed, read from the name ``..._s<seed>...``), mean and std.
"""

from __future__ import annotations

import argparse
import json
import re
from collections import defaultdict
from pathlib import Path

import numpy as np


def _method(name: str) -> str:
    return re.sub(r"\s*\[(checkpoint|predictor)\]$", "", name)


def _seed(path: Path) -> str:
    m = re.search(r"_s(\d+)", str(path))
    return m.group(1) if m else str(path)


def collect(dirs: list[Path]) -> dict[str, dict[str, dict[str, float]]]:
    """method -> column -> seed -> value."""
    out: dict[str, dict[str, dict[str, float]]] = defaultdict(lambda: defaultdict(dict))
    for d in dirs:
        t = json.loads((d / "table.json").read_text())
        seed = _seed(d)
        for name, f in t.get("cost", {}).items():
            m = _method(name)
            out[m]["rmse"][seed] = f["rmse"]
            out[m]["r"][seed] = f["r"]
            for light, g in t.get("lighting", {}).get(name, {}).items():
                out[m][f"rmse {light}"][seed] = g["rmse"]
        for name, f in t.get("classes", {}).items():
            m = _method(name)
            out[m]["acc"][seed] = f["acc"]
            out[m]["bacc"][seed] = f["bacc"]
            for light, g in t.get("class_by_lighting", {}).get(name, {}).items():
                out[m][f"acc {light}"][seed] = g["acc"]
                out[m][f"bacc {light}"][seed] = g["bacc"]
            for group, g in t.get("class_by_purity", {}).get(name, {}).items():
                out[m][f"acc {group}"][seed] = g["acc"]
    return out


def _cell(values: dict[str, float]) -> str:
    v = np.array([x for x in values.values() if np.isfinite(x)])
    if v.size == 0:
        return "-"
    return f"{v.mean():.3f} ± {v.std(ddof=1):.3f} (n={v.size})" if v.size > 1 else f"{v[0]:.3f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--paired-with", default="patch_cnn")
    args = ap.parse_args()
    table = collect(args.dirs)
    columns = sorted({c for m in table.values() for c in m}, key=lambda c: (c[0] != "r", c))
    print("| method | " + " | ".join(columns) + " |")
    print("|---|" + "---|" * len(columns))
    for m, cols in table.items():
        print(f"| {m} | " + " | ".join(_cell(cols.get(c, {})) for c in columns) + " |")
    ref = table.get(args.paired_with)
    if not ref:
        return
    print(f"\npaired differences to {args.paired_with} (method - {args.paired_with}):")
    for m, cols in table.items():
        if m == args.paired_with:
            continue
        parts = []
        for c in columns:
            seeds = sorted(set(cols.get(c, {})) & set(ref.get(c, {})))
            d = np.array([cols[c][s] - ref[c][s] for s in seeds])
            d = d[np.isfinite(d)]
            if d.size:
                sd = f" ± {d.std(ddof=1):.3f}" if d.size > 1 else ""
                parts.append(f"{c} {d.mean():+.3f}{sd} (n={d.size})")
        if parts:
            print(f"  {m}: " + "; ".join(parts))


if __name__ == "__main__":
    main()
