"""Per-patch predictions of ``evaluate.py`` folders: read, combined, compared pair by pair.

An ``evaluate.py`` output folder of a terrain_image model holds ``predictions.csv``: one row
per test patch, with its key (``recording``, ``frame``, ``centre_x``, ``centre_y``), the label
``class``, ``lighting``, ``purity`` and each method's ``<method> [checkpoint]/class`` and
``<method> [checkpoint]/p_<class>``. Here:

* :func:`read_method_rows` / :func:`read_predictions`: one method's rows of a folder;
* :func:`combine_predictions`: two methods' class probabilities combined patch by patch
  (``product``: the normalised product ``p_k = a_k b_k / sum_j a_j b_j``, a product of
  experts; ``mean``: ``(a_k + b_k) / 2``), written as a third method's ``predictions.csv``;
* :func:`count_sets`, :func:`difference`, :func:`bootstrap`, :func:`paired_report`: two
  methods compared patch by patch, with a bootstrap over recordings and seeds.

Pairing: folders are grouped into held-out sets by the recordings their patches come from,
and paired between A and B by set and by the seed in the folder's name (``..._s<seed>...``);
within a pair the two must hold the same patches, row for row. The statistic is the class
accuracy of A minus that of B on the selected patches: within a set pooled over its patches
and averaged over the seeds, then averaged over the sets (each set counts once, whatever its
size). Patches of one recording are not independent draws (one stretch of road, one shadow,
seen in frame after frame), so the bootstrap resamples whole recordings, within each set,
and, independently, the seeds (the same draw of seeds for every set: a seed is one world
split and one training run, shared by the sets). The 95 % interval is the replicates' 2.5
and 97.5 percentiles, ``P(A > B)`` the fraction of replicates above zero; with the seeds
held fixed (recordings only) the interval asks whether these trained models differ on the
worlds such sets are drawn from.

Bad input raises ValueError (or FileNotFoundError) naming the file and what is missing.
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trav_nets.atomic import write_text

LIGHTINGS = ("all", "uniform", "nonuniform")
PURITIES = ("all", "pure", "mixed")
RULES = ("product", "mean")
#: the columns that identify a patch
KEY = ("recording", "frame", "centre_x", "centre_y")
#: the columns a combined ``predictions.csv`` keeps from its inputs
KEEP = ("recording", "frame", "t_frame", "lighting", "distance_m", "centre_x", "centre_y")
KEEP += ("class", "purity")


def method_name(column: str) -> str:
    """A method's name without its `` [checkpoint]`` / `` [predictor]`` suffix."""
    return re.sub(r"\s*\[(checkpoint|predictor)\]$", "", column)


def seed_in(path: str | Path) -> str:
    """The seed in a path (the first ``_s<digits>``), else the path itself."""
    m = re.search(r"_s(\d+)", str(path))
    return m.group(1) if m else str(path)


def read_method_rows(
    folder: str | Path, method: str | None, hint: str = ""
) -> tuple[Path, list[dict[str, str]], str, str]:
    """One method's rows of an ``evaluate.py`` folder's ``predictions.csv``.

    Args:
        folder: the folder.
        method: the name before `` [checkpoint]/class`` or `` [predictor]/class``; None: the
            folder's only method.
        hint: follows "name one" in the error of a folder with several methods.

    Returns:
        ``(path, rows, method, column)``: the file, its rows, the method found and its column
        prefix (``<column>/class``, ``<column>/p_<class>``).

    Raises:
        FileNotFoundError naming the file; ValueError naming the file and what is missing.
    """
    path = Path(folder) / "predictions.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found (an evaluate.py output folder?)")
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{path} holds no patches")
    names = {
        method_name(c.removesuffix("/class")): c.removesuffix("/class")
        for c in rows[0]
        if c.endswith("/class")
    }
    if method is None:
        if len(names) != 1:
            raise ValueError(f"{path} has the methods {sorted(names)}; name one{hint}")
        method = next(iter(names))
    if method not in names:
        raise ValueError(f"{path} has no method {method!r}: {sorted(names)}")
    return path, rows, method, names[method]


# ---------------------------------------------------------------------- combined methods


def read_probabilities(
    folder: str | Path, method: str | None
) -> tuple[list[dict[str, str]], list[str], np.ndarray]:
    """``(rows, classes, probs)`` of ``method`` in ``folder/predictions.csv``; probs (N, K)."""
    path, rows, _, column = read_method_rows(folder, method)
    prefix = column + "/p_"
    columns = [c for c in rows[0] if c.startswith(prefix)]
    if not columns:
        raise ValueError(f"{path}: method {method!r} has no class probabilities")
    missing = [c for c in KEEP if c not in rows[0]]
    if missing:
        raise ValueError(f"{path} lacks the columns {missing}")
    classes = [c.removeprefix(prefix) for c in columns]
    probs = np.array([[float(r[c]) for c in columns] for r in rows], dtype=np.float64)
    return rows, classes, probs


def combine(a: np.ndarray, b: np.ndarray, rule: str) -> np.ndarray:
    """(N, K) combined probabilities of (N, K) ``a`` and ``b`` by ``rule`` (module docstring)."""
    if rule not in RULES:
        raise ValueError(f"--rule {rule!r}: expected one of {list(RULES)}")
    if a.shape != b.shape:
        raise ValueError(f"probabilities of shapes {a.shape} and {b.shape}")
    if rule == "mean":
        return (a + b) / 2.0
    p = a * b
    total = p.sum(axis=1, keepdims=True)
    # both sure of different classes: no class left; fall back on the mean
    return np.where(total > 0, p / np.where(total > 0, total, 1.0), (a + b) / 2.0)


def combine_predictions(
    a: str | Path,
    b: str | Path,
    out: str | Path,
    *,
    rule: str = "product",
    name: str | None = None,
    method_a: str | None = None,
    method_b: str | None = None,
) -> dict[str, float]:
    """Write ``out/predictions.csv``: the patches of ``a`` and ``b`` (the same, row for row)
    with the combined method's ``NAME/class`` and ``NAME/p_<class>``, atomically.

    Give ``out`` the seed in its name (``..._s0``): the comparisons pair folders by it.

    Returns:
        The class accuracy of ``"a"``, ``"b"`` and ``"combined"``, and ``"patches"``.
    """
    if rule not in RULES:
        raise ValueError(f"--rule {rule!r}: expected one of {list(RULES)}")
    rows_a, classes_a, pa = read_probabilities(a, method_a)
    rows_b, classes_b, pb = read_probabilities(b, method_b)
    if classes_a != classes_b:
        raise ValueError(f"classes {classes_a} in {a}, {classes_b} in {b}")
    if [tuple(r[k] for k in KEY) for r in rows_a] != [tuple(r[k] for k in KEY) for r in rows_b]:
        raise ValueError(f"{a} and {b} do not hold the same patches")
    p = combine(pa, pb, rule)
    name = name or f"{rule} of two"
    classes = np.array(classes_a)
    call = classes[p.argmax(axis=1)]
    text = io.StringIO()
    w = csv.writer(text)
    w.writerow([*KEEP, f"{name}/class", *(f"{name}/p_{c}" for c in classes_a)])
    for r, c, q in zip(rows_a, call, p):
        w.writerow([*(r[k] for k in KEEP), c, *(f"{v:.7g}" for v in q)])
    Path(out).mkdir(parents=True, exist_ok=True)
    write_text(Path(out) / "predictions.csv", text.getvalue())
    label = np.array([r["class"] for r in rows_a])
    acc = {
        who: float((classes[x.argmax(axis=1)] == label).mean())
        for who, x in (("a", pa), ("b", pb), ("combined", p))
    }
    return {**acc, "patches": float(len(rows_a))}


# ---------------------------------------------------------------------- paired comparison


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
    """The seed in a folder's name (``..._s<seed>...``)."""
    seed = seed_in(Path(folder).name)
    if not seed.isdigit():
        raise ValueError(f"no seed (_s<N>) in the folder name {folder}")
    return seed


def read_predictions(folder: str | Path, method: str | None = None) -> Predictions:
    """The ``predictions.csv`` of an ``evaluate.py`` folder, for ``method`` (the name before
    `` [checkpoint]/class`` or `` [predictor]/class``; None: the folder's only method)."""
    folder = Path(folder)
    path, rows, method, column = read_method_rows(folder, method, " (--method-a / --method-b)")
    missing = [c for c in (*KEY, "class", "lighting", "purity") if c not in rows[0]]
    if missing:
        raise ValueError(f"{path} lacks the columns {missing}")
    col = column + "/class"
    return Predictions(
        folder=folder,
        method=method,
        keys=[tuple(r[k] for k in KEY) for r in rows],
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
    """recordings of a set -> seed -> "a" / "b" -> folder; and the seeds, in order."""
    grouped: Grouped = {}
    for side, preds in (("a", a), ("b", b)):
        for p in preds:
            key, seed = tuple(sorted(set(p.recording.tolist()))), seed_of(p.folder)
            slot = grouped.setdefault(key, {}).setdefault(seed, {})
            if side in slot:
                raise ValueError(
                    f"two --{side} folders for the recordings of {set_name(key)} and seed "
                    f"{seed}: {slot[side].folder} and {p.folder}"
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
        raise ValueError(f"set {name} lacks {', '.join(lacking)}")
    ref = per_seed[seeds[0]]["a"]
    for p in (per_seed[seed][side] for seed in seeds for side in ("a", "b")):
        if p.keys != ref.keys:
            raise ValueError(
                f"{p.folder / 'predictions.csv'} does not hold the patches of "
                f"{ref.folder / 'predictions.csv'} row for row (set {name})"
            )


def count_sets(
    a: list[Predictions], b: list[Predictions], lighting: str = "all", purity: str = "all"
) -> tuple[list[str], list[SetCounts]]:
    """Pair the folders of A and B by set and seed, and count each set's correct patches per
    recording. Returns the seeds (in order) and the sets. Every set must have every seed,
    for both methods, with the same patches row for row."""
    if lighting not in LIGHTINGS:
        raise ValueError(f"--lighting must be one of {LIGHTINGS}, got {lighting!r}")
    if purity not in PURITIES:
        raise ValueError(f"--purity must be one of {PURITIES}, got {purity!r}")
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
        raise ValueError(f"no patch is {lighting} with purity {purity}")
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


def paired_report(
    a: list[Predictions],
    b: list[Predictions],
    *,
    lighting: str = "all",
    purity: str = "all",
    replicates: int = 10000,
    rng: int = 0,
) -> str:
    """The per-set table of A against B and both bootstrap intervals (module docstring)."""
    if replicates < 100:
        raise ValueError(f"--replicates must be at least 100, got {replicates}")
    seeds, sets = count_sets(a, b, lighting, purity)
    lines = [
        f"A = {a[0].method}, B = {b[0].method}; {lighting} light, {purity} patches; "
        f"seeds {', '.join(seeds)}",
        "| set | recordings | patches | acc A | acc B | A - B, points | per seed |",
        "|---|---|---|---|---|---|---|",
    ]
    per_pair = []
    for c in sets:
        acc_a, acc_b = c.accuracies()
        d = 100 * (acc_a - acc_b)
        per_pair.append(d)
        lines.append(
            f"| {c.name} | {len(c.recordings)} | {c.n.sum()} | {acc_a.mean():.4f} | "
            f"{acc_b.mean():.4f} | {d.mean():+.2f} | {', '.join(f'{x:+.2f}' for x in d)} |"
        )
    per_pair = np.concatenate(per_pair)
    lines.append(
        f"\nA - B over the {len(sets)} sets: {100 * difference(sets)[0]:+.2f} points; "
        f"A ahead on {(per_pair > 0).sum()} of {per_pair.size} set-seed pairs, "
        f"level on {(per_pair == 0).sum()}"
    )
    gen = np.random.default_rng(rng)
    both = bootstrap(sets, replicates, gen, resample_seeds=True)
    fixed = bootstrap(sets, replicates, gen, resample_seeds=False)
    lines.append(f"95 % interval, recordings and seeds resampled: {_interval(both)}")
    lines.append(f"95 % interval, recordings resampled, seeds fixed: {_interval(fixed)}")
    lines.append(f"({replicates} replicates, rng {rng})")
    return "\n".join(lines)
