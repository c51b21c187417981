"""Tables over seeds: the ``table.json`` of several ``evaluate.py`` folders, one per seed.

* :func:`patch_rows` / :func:`patch_table` (terrain_image models): rows grouped by method
  name (the ``[checkpoint]`` / ``[predictor]`` suffix dropped); every column the mean and
  sample standard deviation over the folders that have it: the cost's RMSE (all test
  patches, and per lighting), Pearson r, the class accuracy and balanced accuracy (all, and
  per lighting), the accuracy on pure and mixed patches (``class_by_purity``) and the
  whole-frame pixel accuracy (``frames pixel_acc``, ``frames pixel_bacc``, from
  ``metrics.json``). A folder given as ``LABEL=DIR`` names its methods ``<method> (LABEL)``,
  so that runs of one model trained another way get rows of their own. Then each method's
  difference to a reference method over the seeds both have (paired by the seed in the
  folder's name, ``..._s<seed>...``): mean, std and the per-seed values in seed order.
* :func:`heightmap_tables` / :func:`heightmap_spread` (heightmap models, Table 5): per table
  (``held_out`` and, where present, ``cross_validation``) each method's mean and population
  standard deviation of AUC, accuracy and balanced accuracy over the folders, and the paired
  difference of every method's AUC to the first row's (the trained model).

Bad input raises FileNotFoundError naming the missing ``table.json``.
"""

from __future__ import annotations

import json
from collections import defaultdict
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from trav_nets.eval.paired import method_name, seed_in

#: method -> column -> seed -> value
PatchRows = dict[str, dict[str, dict[str, float]]]

HEIGHTMAP_METRICS = ("auc", "acc", "bacc")


def _read_table(folder: Path) -> dict:
    path = Path(folder) / "table.json"
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found (an evaluate.py output folder?)")
    return json.loads(path.read_text())


def labelled(arg: str | Path) -> tuple[str, Path]:
    """``LABEL=DIR`` -> (label, DIR); a plain ``DIR`` (or one that exists) -> ("", DIR)."""
    label, sep, path = str(arg).partition("=")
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


def _table_columns(t: dict, method: Callable[[str], str]) -> dict[str, dict[str, float]]:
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


def patch_rows(dirs: Sequence[str | Path]) -> PatchRows:
    """method -> column -> seed -> value, of folders given as ``DIR`` or ``LABEL=DIR``."""
    out: PatchRows = defaultdict(lambda: defaultdict(dict))
    for arg in dirs:
        label, d = labelled(arg)
        t = _read_table(d)

        def method(name: str, label: str = label) -> str:
            return f"{method_name(name)} ({label})" if label else method_name(name)

        columns = _table_columns(t, method)
        if len(columns) == 1:  # the frame metrics are of the folder's one model
            next(iter(columns.values())).update(_frame_metrics(d))
        seed = seed_in(d)
        for m, values in columns.items():
            for c, v in values.items():
                out[m][c][seed] = v
    return out


def _cell(values: dict[str, float]) -> str:
    v = np.array([x for x in values.values() if np.isfinite(x)])
    if v.size == 0:
        return "-"
    return f"{v.mean():.3f} ± {v.std(ddof=1):.3f} (n={v.size})" if v.size > 1 else f"{v[0]:.3f}"


def _paired_line(cols: dict, ref: dict, columns: list[str]) -> str:
    parts = []
    for c in columns:
        seeds = sorted(set(cols.get(c, {})) & set(ref.get(c, {})), key=lambda s: (len(s), s))
        d = np.array([cols[c][s] - ref[c][s] for s in seeds])
        d = d[np.isfinite(d)]
        if d.size:
            sd = f" ± {d.std(ddof=1):.3f}" if d.size > 1 else ""
            each = ", ".join(f"{x:+.3f}" for x in d)
            parts.append(f"{c} {d.mean():+.3f}{sd} ({each})")
    return "; ".join(parts)


def patch_table(rows: PatchRows, paired_with: str = "patch_cnn") -> str:
    """The markdown table of :func:`patch_rows` and the paired differences to ``paired_with``
    (none when no row has that name)."""
    columns = sorted({c for m in rows.values() for c in m}, key=lambda c: (c[0] != "r", c))
    lines = ["| method | " + " | ".join(columns) + " |", "|---|" + "---|" * len(columns)]
    for m, cols in rows.items():
        lines.append(f"| {m} | " + " | ".join(_cell(cols.get(c, {})) for c in columns) + " |")
    ref = rows.get(paired_with)
    if ref:
        lines.append(f"\npaired differences to {paired_with} (method - {paired_with}):")
        for m, cols in rows.items():
            line = "" if m == paired_with else _paired_line(cols, ref, columns)
            if line:
                lines.append(f"  {m}: {line}")
    return "\n".join(lines)


def heightmap_tables(dirs: Sequence[str | Path]) -> list[dict]:
    """The ``table.json`` of each folder, as ``{"held_out": ..., "cross_validation": ...}``."""
    tables = []
    for d in dirs:
        t = _read_table(Path(d))
        tables.append(t if "held_out" in t else {"held_out": t})  # before the CV option
    return tables


def heightmap_spread(tables: list[dict], which: str) -> str:
    """The markdown section of table ``which`` over the folders that have it ("" if none)."""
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
        for k in HEIGHTMAP_METRICS:
            v = np.array([r[m][k] for r in rows], dtype=float)
            cells.append(f"{v.mean():.3f} ± {v.std():.3f}")
        d = np.array([r[m]["auc"] - r[model]["auc"] for r in rows], dtype=float)
        diff = "-" if m == model else f"{d.mean():+.3f} ± {d.std():.3f}"
        lines.append(f"| {m} | " + " | ".join(cells) + f" | {diff} |")
    return "\n".join(lines) + "\n"
