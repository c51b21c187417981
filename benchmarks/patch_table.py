"""The terrain_image comparison table over seeds: the patch CNN beside the papers' learners.

    PYTHONPATH=src .venv/bin/python benchmarks/patch_table.py EVAL_DIR [EVAL_DIR ...]
        [--paired-with patch_cnn]
    # two recipes of one model, told apart by a label:
    ... patch_table.py runs/eval_default_s{0,1,2} margin=runs/eval_margin_s{0,1,2}

Each EVAL_DIR is an ``evaluate.py`` output folder of a terrain_image model (its
``table.json``, and ``metrics.json`` for the whole-frame pixel accuracy). Written as
``LABEL=EVAL_DIR``, the folder's methods are named ``<method> (LABEL)``, so that runs of
one model trained another way get rows of their own. Rows are grouped by method name (the
``[checkpoint]`` / ``[predictor]`` suffix dropped); every column is the mean and the
standard deviation over the folders (seeds) that have it: the cost's RMSE (all test
patches, and per lighting), Pearson r, the class accuracy and balanced accuracy (all, and
per lighting), the accuracy on pure and mixed patches (``class_by_purity``, per lighting
too) and the whole-frame pixel accuracy (``frames pixel_acc``, ``frames pixel_bacc``).
The last lines give, for each method, its difference to ``--paired-with`` over the seeds
both have (paired by the folder's seed, read from the name ``..._s<seed>...``): mean, std
and the per-seed values in the order of the seeds.
"""

from __future__ import annotations

import argparse
import csv
import json
import re
from collections import defaultdict
from pathlib import Path

import numpy as np


def _method(name: str) -> str:
    return re.sub(r"\s*\[(checkpoint|predictor)\]$", "", name)


def read_method_rows(
    folder: str | Path, method: str | None, owner: str, hint: str = ""
) -> tuple[Path, list[dict[str, str]], str, str]:
    """``(path, rows, method, column)`` of an ``evaluate.py`` folder's ``predictions.csv`` for
    ``method`` (the name before `` [checkpoint]/class`` or `` [predictor]/class``; None: the
    folder's only method). ``method`` is the name found, ``column`` the method's column prefix (``<column>/class``,
    ``<column>/p_<class>``). A SystemExit names ``owner``, the file and what is missing;
    ``hint`` follows "name one" (e.g. the flags that name it)."""
    path = Path(folder) / "predictions.csv"
    if not path.is_file():
        raise SystemExit(f"{owner}: {path} not found (an evaluate.py output folder?)")
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"{owner}: {path} holds no patches")
    names = {
        _method(c.removesuffix("/class")): c.removesuffix("/class")
        for c in rows[0]
        if c.endswith("/class")
    }
    if method is None:
        if len(names) != 1:
            raise SystemExit(f"{owner}: {path} has the methods {sorted(names)}; name one{hint}")
        method = next(iter(names))
    if method not in names:
        raise SystemExit(f"{owner}: {path} has no method {method!r}: {sorted(names)}")
    return path, rows, method, names[method]


def _seed(path: Path) -> str:
    m = re.search(r"_s(\d+)", str(path))
    return m.group(1) if m else str(path)


def _labelled(arg: str) -> tuple[str, Path]:
    """``LABEL=DIR`` -> (label, DIR); a plain ``DIR`` -> ("", DIR)."""
    label, sep, path = arg.partition("=")
    if sep and label and not Path(arg).exists():
        return label, Path(path)
    return "", Path(arg)


def _frame_metrics(folder: Path) -> dict[str, float]:
    """The whole-frame pixel accuracies of ``folder/metrics.json`` (none if absent)."""
    path = folder / "metrics.json"
    if not path.is_file():
        return {}
    m = json.loads(path.read_text())
    m = m.get("metrics", m)
    keys = ("pixel_acc", "pixel_bacc")
    return {f"frames {k}": float(m[f"test/frames/{k}"]) for k in keys if f"test/frames/{k}" in m}


def _table_columns(t: dict, method) -> dict[str, dict[str, float]]:
    """method -> column -> value of one ``table.json``; ``method`` renames its methods."""
    out: dict[str, dict[str, float]] = defaultdict(dict)
    for name, f in t.get("cost", {}).items():
        m = method(name)
        out[m]["rmse"], out[m]["r"] = f["rmse"], f["r"]
        for light, g in t.get("lighting", {}).get(name, {}).items():
            out[m][f"rmse {light}"] = g["rmse"]
    for name, f in t.get("classes", {}).items():
        m = method(name)
        out[m]["acc"], out[m]["bacc"] = f["acc"], f["bacc"]
        for light, g in t.get("class_by_lighting", {}).get(name, {}).items():
            out[m][f"acc {light}"], out[m][f"bacc {light}"] = g["acc"], g["bacc"]
        for group, g in t.get("class_by_purity", {}).get(name, {}).items():
            out[m][f"acc {group}"] = g["acc"]
    return out


def collect(dirs: list[str | Path]) -> dict[str, dict[str, dict[str, float]]]:
    """method -> column -> seed -> value, of folders given as ``DIR`` or ``LABEL=DIR``."""
    out: dict[str, dict[str, dict[str, float]]] = defaultdict(lambda: defaultdict(dict))
    for arg in dirs:
        label, d = _labelled(str(arg))
        if not (d / "table.json").is_file():
            raise SystemExit(
                f"patch_table: {d / 'table.json'} not found (an evaluate.py output folder?)"
            )
        t = json.loads((d / "table.json").read_text())

        def method(name: str, label: str = label) -> str:
            return f"{_method(name)} ({label})" if label else _method(name)

        columns = _table_columns(t, method)
        if len(columns) == 1:  # the frame metrics are of the folder's one model
            next(iter(columns.values())).update(_frame_metrics(d))
        seed = _seed(d)
        for m, values in columns.items():
            for c, v in values.items():
                out[m][c][seed] = v
    return out


def _cell(values: dict[str, float]) -> str:
    v = np.array([x for x in values.values() if np.isfinite(x)])
    if v.size == 0:
        return "-"
    return f"{v.mean():.3f} ± {v.std(ddof=1):.3f} (n={v.size})" if v.size > 1 else f"{v[0]:.3f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dirs", nargs="+", help="evaluate.py output folders, each DIR or LABEL=DIR")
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
            seeds = sorted(set(cols.get(c, {})) & set(ref.get(c, {})), key=lambda s: (len(s), s))
            d = np.array([cols[c][s] - ref[c][s] for s in seeds])
            d = d[np.isfinite(d)]
            if d.size:
                sd = f" ± {d.std(ddof=1):.3f}" if d.size > 1 else ""
                each = ", ".join(f"{x:+.3f}" for x in d)
                parts.append(f"{c} {d.mean():+.3f}{sd} ({each})")
        if parts:
            print(f"  {m}: " + "; ".join(parts))


if __name__ == "__main__":
    main()
