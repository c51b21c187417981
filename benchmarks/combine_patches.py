"""Two methods' class probabilities combined patch by patch, written as a third method's predictions.

    PYTHONPATH=src .venv/bin/python benchmarks/combine_patches.py A_DIR B_DIR OUT_DIR
        [--rule product|mean] [--name NAME] [--method-a M] [--method-b M]

``A_DIR`` and ``B_DIR`` are ``evaluate.py`` output folders of the same test patches (their
``predictions.csv``, row for row; ``benchmarks/paired_patches.py`` reads the same files).
For each patch the two methods' class probabilities (columns ``<method>/p_<class>``) are
combined:

* ``product`` (the default): the normalised product, ``p_k = a_k b_k / sum_j a_j b_j``, a
  product of experts: a class is likely only where both find it likely;
* ``mean``: ``(a_k + b_k) / 2``.

``OUT_DIR/predictions.csv`` then holds the patches' key columns, label, lighting and
purity, and the combined method's ``NAME/class`` and ``NAME/p_<class>``, so that
``patch_table.py`` and ``paired_patches.py`` read it as any other method. Give ``OUT_DIR``
the seed in its name (``..._s0``) as those scripts pair by it. The output is written to a
temporary file and renamed.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from patch_table import read_method_rows  # noqa: E402  (an evaluate folder's rows)

KEY = ("recording", "frame", "centre_x", "centre_y")
KEEP = ("recording", "frame", "t_frame", "lighting", "distance_m", "centre_x", "centre_y")
KEEP += ("class", "purity")
RULES = ("product", "mean")


def read_probabilities(
    folder: Path, method: str | None
) -> tuple[list[dict], list[str], np.ndarray]:
    """(rows, classes, probs (N, K)) of ``method`` in ``folder/predictions.csv``; a
    SystemExit naming the file and what is missing otherwise."""
    path, rows, _, column = read_method_rows(folder, method, "combine_patches")
    prefix = column + "/p_"
    columns = [c for c in rows[0] if c.startswith(prefix)]
    if not columns:
        raise SystemExit(f"combine_patches: {path}: method {method!r} has no class probabilities")
    missing = [c for c in KEEP if c not in rows[0]]
    if missing:
        raise SystemExit(f"combine_patches: {path} lacks the columns {missing}")
    classes = [c.removeprefix(prefix) for c in columns]
    probs = np.array([[float(r[c]) for c in columns] for r in rows], dtype=np.float64)
    return rows, classes, probs


def combine(a: np.ndarray, b: np.ndarray, rule: str) -> np.ndarray:
    """(N, K) combined probabilities of (N, K) ``a`` and ``b`` (module docstring)."""
    if rule not in RULES:
        raise SystemExit(f"combine_patches: --rule {rule!r}: expected one of {list(RULES)}")
    if a.shape != b.shape:
        raise SystemExit(f"combine_patches: probabilities of shapes {a.shape} and {b.shape}")
    if rule == "mean":
        return (a + b) / 2.0
    p = a * b
    total = p.sum(axis=1, keepdims=True)
    # both sure of different classes: no class left; fall back on the mean
    return np.where(total > 0, p / np.where(total > 0, total, 1.0), (a + b) / 2.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("a", type=Path)
    ap.add_argument("b", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--rule", default="product")
    ap.add_argument("--name", default=None)
    ap.add_argument("--method-a", default=None)
    ap.add_argument("--method-b", default=None)
    args = ap.parse_args()
    rows_a, classes_a, pa = read_probabilities(args.a, args.method_a)
    rows_b, classes_b, pb = read_probabilities(args.b, args.method_b)
    if classes_a != classes_b:
        raise SystemExit(
            f"combine_patches: classes {classes_a} in {args.a}, {classes_b} in {args.b}"
        )
    if [tuple(r[k] for k in KEY) for r in rows_a] != [tuple(r[k] for k in KEY) for r in rows_b]:
        raise SystemExit(f"combine_patches: {args.a} and {args.b} do not hold the same patches")
    p = combine(pa, pb, args.rule)
    name = args.name or f"{args.rule} of two"
    call = np.array(classes_a)[p.argmax(axis=1)]
    args.out.mkdir(parents=True, exist_ok=True)
    out = args.out / "predictions.csv"
    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
    header = [*KEEP, f"{name}/class", *(f"{name}/p_{c}" for c in classes_a)]
    with tmp.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r, c, q in zip(rows_a, call, p):
            w.writerow([*(r[k] for k in KEEP), c, *(f"{v:.7g}" for v in q)])
    tmp.replace(out)
    n = len(rows_a)
    acc = {
        who: float(
            (np.array(classes_a)[x.argmax(axis=1)] == np.array([r["class"] for r in rows_a])).mean()
        )
        for who, x in (("a", pa), ("b", pb), ("combined", p))
    }
    print(
        f"{out}: {n} patches; accuracy a {acc['a']:.4f}, b {acc['b']:.4f}, {name} {acc['combined']:.4f}"
    )


if __name__ == "__main__":
    main()
