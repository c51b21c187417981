"""Seed 004's Table 5 over several evaluations: mean and spread per method.

Each argument is an ``evaluate.py`` run directory (holding ``table.json``): one per seed
(training seed, world split or data set). Prints, per table (``held_out`` and, where
present, ``cross_validation``), each method's mean and standard deviation (population) over
the runs of AUC, accuracy and balanced accuracy, and the paired difference of every method's
AUC to the first row's method (the trained model).

    python benchmarks/table5_spread.py runs/evaluate/<a> runs/evaluate/<b> runs/evaluate/<c>
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

METRICS = ("auc", "acc", "bacc")


def load_tables(dirs: list[Path]) -> list[dict]:
    tables = []
    for d in dirs:
        path = d / "table.json"
        if not path.is_file():
            sys.exit(f"table5_spread.py: {path}: no table.json (not an evaluate.py run directory)")
        t = json.loads(path.read_text())
        tables.append(t if "held_out" in t else {"held_out": t})  # before the CV option
    return tables


def spread(tables: list[dict], which: str) -> str:
    rows = [t[which] for t in tables if which in t]
    if not rows:
        return ""
    methods = [m for m in rows[0] if all(m in r for r in rows)]
    model = methods[0]
    lines = [
        f"### {which} ({len(rows)} runs)",
        "",
        "| method | AUC | accuracy | balanced accuracy | AUC minus first row |",
        "|---|---|---|---|---|",
    ]
    for m in methods:
        cells = []
        for k in METRICS:
            v = np.array([r[m][k] for r in rows], dtype=float)
            cells.append(f"{v.mean():.3f} ± {v.std():.3f}")
        d = np.array([r[m]["auc"] - r[model]["auc"] for r in rows], dtype=float)
        diff = "-" if m == model else f"{d.mean():+.3f} ± {d.std():.3f}"
        lines.append(f"| {m} | " + " | ".join(cells) + f" | {diff} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+", type=Path, help="evaluate.py run directories")
    args = ap.parse_args()
    tables = load_tables(args.runs)
    for which in ("held_out", "cross_validation"):
        text = spread(tables, which)
        if text:
            print(text)


if __name__ == "__main__":
    main()
