"""Two terrain_image methods compared patch by patch, with a bootstrap over recordings and seeds.

    PYTHONPATH=src .venv/bin/python benchmarks/paired_patches.py \
        --a runs/eval{1,3,5,7}_ada_s{0,1,2} --b runs/eval{1,3,5,7}_cnn_s{0,1,2} \
        [--lighting nonuniform] [--purity all|pure|mixed] [--replicates 10000] [--rng 0]

Each folder is an ``evaluate.py`` output folder (its ``predictions.csv``: one row per test
patch, the label ``class``, ``lighting``, ``purity`` and ``<method> [checkpoint]/class``).
Folders are grouped into held-out sets by the recordings their patches come from, and
paired between ``--a`` and ``--b`` by set and by the seed in the folder's name
(``..._s<seed>...``); within a pair the two must hold the same patches, row for row.

The statistic is the class accuracy of A minus that of B on the selected patches: within a
set pooled over its patches and averaged over the seeds, then averaged over the sets (each
set counts once, whatever its size). The mean over seeds of per-seed differences is what
``patch_table.py`` prints per set; here the uncertainty comes with it.

Patches of one recording are not independent draws (one stretch of road, one shadow, seen
in frame after frame), so the bootstrap resamples whole recordings, within each set, and,
independently, the seeds (the same draw of seeds for every set: a seed is one world split
and one training run, shared by the sets). Each replicate recomputes the statistic; the
95 % interval is the replicates' 2.5 and 97.5 percentiles, and ``P(A > B)`` the fraction of
replicates above zero. Also printed: the interval with the seeds held fixed (recordings
only), which asks whether these trained models differ on the worlds such sets are drawn
from, and the per-seed differences of each set.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from patch_table import _seed, read_method_rows  # noqa: E402  (seeds, an evaluate folder's rows)

LIGHTINGS = ("all", "uniform", "nonuniform")
PURITIES = ("all", "pure", "mixed")
_KEY = ("recording", "frame", "centre_x", "centre_y")


@dataclass
class Predictions:
    """One folder's test patches: identity, label, lighting, purity, and one method's class."""

    folder: Path
    method: str
    keys: list[tuple[str, ...]]
    recording: np.ndarray  # (P,) str
    label: np.ndarray  # (P,) str
    lighting: np.ndarray  # (P,) str
    purity: np.ndarray  # (P,) float
    predicted: np.ndarray  # (P,) str


def seed_of(folder: Path) -> str:
    """The seed in a folder's name (``..._s<seed>...``), as ``patch_table.py`` reads it."""
    seed = _seed(Path(folder.name))
    if not seed.isdigit():
        raise SystemExit(f"paired_patches: no seed (_s<N>) in the folder name {folder}")
    return seed


def read_predictions(folder: str | Path, method: str | None = None) -> Predictions:
    """The ``predictions.csv`` of an ``evaluate.py`` folder, for ``method`` (the name before
    `` [checkpoint]/class`` or `` [predictor]/class``; None: the folder's only method)."""
    folder = Path(folder)
    path, rows, method, column = read_method_rows(
        folder, method, "paired_patches", " (--method-a / --method-b)"
    )
    missing = [c for c in (*_KEY, "class", "lighting", "purity") if c not in rows[0]]
    if missing:
        raise SystemExit(f"paired_patches: {path} lacks the columns {missing}")
    col = column + "/class"
    return Predictions(
        folder=folder,
        method=method,
        keys=[tuple(r[k] for k in _KEY) for r in rows],
        recording=np.array([r["recording"] for r in rows]),
        label=np.array([r["class"] for r in rows]),
        lighting=np.array([r["lighting"] for r in rows]),
        purity=np.array([float(r["purity"]) if r["purity"] else np.nan for r in rows]),
        predicted=np.array([r[col] for r in rows]),
    )


def set_name(recordings: Iterable[str]) -> str:
    """A held-out set's name: its recordings' common prefix (``park-s3``), else a count."""
    names = sorted(set(recordings))
    prefix = names[0]
    for n in names[1:]:
        while not n.startswith(prefix):
            prefix = prefix[:-1]
    return prefix.rstrip("0123456789").rstrip("-_") or f"{len(names)} recordings"


@dataclass
class SetCounts:
    """One held-out set's selected patches, counted per recording: ``n[r]`` patches,
    ``correct_a[s, r]`` / ``correct_b[s, r]`` of them right for seed ``s``."""

    name: str
    recordings: list[str]
    n: np.ndarray  # (R,)
    correct_a: np.ndarray  # (S, R)
    correct_b: np.ndarray  # (S, R)

    def accuracies(self) -> tuple[np.ndarray, np.ndarray]:
        """(S,) accuracies of A and of B per seed, pooled over the set's patches."""
        n = self.n.sum()
        return self.correct_a.sum(axis=1) / n, self.correct_b.sum(axis=1) / n


def _select(p: Predictions, lighting: str, purity: str) -> np.ndarray:
    keep = np.ones(len(p.keys), dtype=bool)
    if lighting != "all":
        keep &= p.lighting == lighting
    if purity == "pure":
        keep &= p.purity >= 1.0
    elif purity == "mixed":
        keep &= p.purity < 1.0
    return keep


Grouped = dict[tuple[str, ...], dict[str, dict[str, Predictions]]]


def _group(a: list[Predictions], b: list[Predictions]) -> tuple[Grouped, list[str]]:
    """recordings of a set -> seed -> "a" / "b" -> folder; and the seeds, in order. A set is
    the recordings its patches come from; its name, their common prefix."""
    grouped: Grouped = {}
    for side, preds in (("a", a), ("b", b)):
        for p in preds:
            key, seed = tuple(sorted(set(p.recording.tolist()))), seed_of(p.folder)
            slot = grouped.setdefault(key, {}).setdefault(seed, {})
            if side in slot:
                raise SystemExit(
                    f"paired_patches: two --{side} folders for the recordings of "
                    f"{set_name(key)} and seed {seed}: {slot[side].folder} and {p.folder}"
                )
            slot[side] = p
    seeds = sorted({seed for g in grouped.values() for seed in g}, key=lambda x: (len(x), x))
    return grouped, seeds


def _check_pairs(per_seed: dict[str, dict[str, Predictions]], seeds: list[str], name: str):
    """Every seed of both methods present, all with the same patches row for row."""
    lacking = [
        f"--{side} seed {seed}"
        for seed in seeds
        for side in ("a", "b")
        if side not in per_seed.get(seed, {})
    ]
    if lacking:
        raise SystemExit(f"paired_patches: set {name} lacks {', '.join(lacking)}")
    ref = per_seed[seeds[0]]["a"]
    for p in (per_seed[seed][side] for seed in seeds for side in ("a", "b")):
        if p.keys != ref.keys:
            raise SystemExit(
                f"paired_patches: {p.folder / 'predictions.csv'} does not hold the "
                f"patches of {ref.folder / 'predictions.csv'} row for row (set {name})"
            )


def count_sets(
    a: list[Predictions], b: list[Predictions], lighting: str = "all", purity: str = "all"
) -> tuple[list[str], list[SetCounts]]:
    """Pair the folders of A and B by set and seed, and count each set's correct patches per
    recording. Returns the seeds (in order) and the sets. Every set must have every seed,
    for both methods, with the same patches row for row."""
    if lighting not in LIGHTINGS:
        raise SystemExit(f"paired_patches: --lighting must be one of {LIGHTINGS}, got {lighting!r}")
    if purity not in PURITIES:
        raise SystemExit(f"paired_patches: --purity must be one of {PURITIES}, got {purity!r}")
    grouped, seeds = _group(a, b)
    sets = []
    for key in sorted(grouped):
        per_seed, name = grouped[key], set_name(key)
        _check_pairs(per_seed, seeds, name)
        ref = per_seed[seeds[0]]["a"]
        keep = _select(ref, lighting, purity)
        rec = ref.recording[keep]
        recordings = sorted(set(rec.tolist()))
        if not recordings:
            continue
        n = np.array([(rec == r).sum() for r in recordings])
        correct = {}
        for side in ("a", "b"):
            right = [(per_seed[seed][side].predicted == ref.label)[keep] for seed in seeds]
            correct[side] = np.array([[x[rec == r].sum() for r in recordings] for x in right])
        sets.append(SetCounts(name, recordings, n, correct["a"], correct["b"]))
    if not sets:
        raise SystemExit(f"paired_patches: no patch is {lighting} with purity {purity}")
    return seeds, sets


def difference(sets: list[SetCounts], seed_idx=None, rec_idx=None) -> np.ndarray:
    """A's accuracy minus B's: per set pooled over its recordings, averaged over seeds, then
    over the sets. ``seed_idx`` (B, S') and ``rec_idx`` (one (B, R') array per set) draw
    seeds and recordings per replicate; None: all of them once. Returns (B,) (B = 1 if
    neither is given)."""
    total = 0.0
    for k, c in enumerate(sets):
        r = np.arange(len(c.n))[None] if rec_idx is None else rec_idx[k]
        s = np.arange(c.correct_a.shape[0])[None] if seed_idx is None else seed_idx
        n = c.n[r].sum(axis=1)  # (B,)
        diff = c.correct_a - c.correct_b  # (S, R)
        # per replicate b: sum over the drawn recordings, for each drawn seed
        per_seed = diff[s[:, :, None], r[:, None, :]].sum(axis=2)  # (B, S')
        total = total + per_seed.mean(axis=1) / n
    return np.atleast_1d(total / len(sets))


def bootstrap(
    sets: list[SetCounts], replicates: int, rng: np.random.Generator, resample_seeds: bool
) -> np.ndarray:
    """The statistic over ``replicates`` draws of recordings (within each set) and, when
    ``resample_seeds``, of seeds (shared by the sets), all with replacement."""
    n_seeds = sets[0].correct_a.shape[0]
    seed_idx = (
        rng.integers(0, n_seeds, size=(replicates, n_seeds))
        if resample_seeds
        else np.broadcast_to(np.arange(n_seeds), (replicates, n_seeds))
    )
    rec_idx = [rng.integers(0, len(c.n), size=(replicates, len(c.n))) for c in sets]
    return difference(sets, seed_idx, rec_idx)


def _interval(values: np.ndarray) -> str:
    lo, hi = np.percentile(values, [2.5, 97.5])
    return f"[{100 * lo:+.2f}, {100 * hi:+.2f}] points, P(A > B) = {np.mean(values > 0):.3f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--a", nargs="+", required=True, help="evaluate.py folders of method A")
    ap.add_argument("--b", nargs="+", required=True, help="evaluate.py folders of method B")
    ap.add_argument("--method-a", default=None, help="A's method name, if a folder has several")
    ap.add_argument("--method-b", default=None)
    ap.add_argument("--lighting", default="all", choices=LIGHTINGS)
    ap.add_argument("--purity", default="all", choices=PURITIES)
    ap.add_argument("--replicates", type=int, default=10000)
    ap.add_argument("--rng", type=int, default=0, help="the bootstrap's random seed")
    args = ap.parse_args()
    if args.replicates < 100:
        ap.error(f"--replicates must be at least 100, got {args.replicates}")
    a = [read_predictions(d, args.method_a) for d in args.a]
    b = [read_predictions(d, args.method_b) for d in args.b]
    seeds, sets = count_sets(a, b, args.lighting, args.purity)
    print(
        f"A = {a[0].method}, B = {b[0].method}; {args.lighting} light, {args.purity} patches; "
        f"seeds {', '.join(seeds)}"
    )
    print("| set | recordings | patches | acc A | acc B | A - B, points | per seed |")
    print("|---|---|---|---|---|---|---|")
    per_pair = []
    for c in sets:
        acc_a, acc_b = c.accuracies()
        d = 100 * (acc_a - acc_b)
        per_pair.append(d)
        print(
            f"| {c.name} | {len(c.recordings)} | {c.n.sum()} | {acc_a.mean():.4f} | "
            f"{acc_b.mean():.4f} | {d.mean():+.2f} | {', '.join(f'{x:+.2f}' for x in d)} |"
        )
    per_pair = np.concatenate(per_pair)
    print(
        f"\nA - B over the {len(sets)} sets: {100 * difference(sets)[0]:+.2f} points; "
        f"A ahead on {(per_pair > 0).sum()} of {per_pair.size} set-seed pairs, "
        f"level on {(per_pair == 0).sum()}"
    )
    rng = np.random.default_rng(args.rng)
    both = bootstrap(sets, args.replicates, rng, resample_seeds=True)
    fixed = bootstrap(sets, args.replicates, rng, resample_seeds=False)
    print(f"95 % interval, recordings and seeds resampled: {_interval(both)}")
    print(f"95 % interval, recordings resampled, seeds fixed: {_interval(fixed)}")
    print(f"({args.replicates} replicates, rng {args.rng})")


if __name__ == "__main__":
    main()
