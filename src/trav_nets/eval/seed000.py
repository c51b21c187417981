"""Seed 000's experiments (Tables 3-5, eq. 15 re-training, section 4.2.1) on the patch data.

:func:`seed000_experiments` runs each experiment of seed 000 the way the paper does it, on
the patches of a set-up patch data module (:class:`trav_nets.data_modules.PatchDataModule`,
or any object with its attributes: duck-typed, since ``eval`` may not import
``data_modules``):

- **classifiers**: the visual classifier is one-vs-all AdaBoost (eq. 6-8,
  :class:`trav_nets.baselines.AdaBoost`) on the 114 visual features of Table 2
  (:func:`trav_nets.features.seed000_visual_features`); the accelerometric classifier is
  the same AdaBoost on the Fourier features of the patch's three accelerometer axes
  (:func:`trav_nets.features.fourier_features`, 3 x 89). Labels are the true terrain
  classes (``terrain_class``), as the paper's hand labels.
- **split** (``split``): ``"worlds"`` (default), the paper's 70/30 random split made
  honest across worlds: the patches of every split of the data module are pooled and a
  seeded random 30 % of the *worlds* (every recording of a world, both lightings) is held
  out; or ``"datamodule"``: the data module's train + val splits against its test split.
- **Tables 3 and 4** (confusion matrices, rows = true class, % of the row): Table 3 trains
  and tests on uniformly lit patches only. The paper's Table 4 caption says "nonuniform
  lighting", its text says the lighting constraint is dropped: here Table 4 trains on all
  patches and is shown on all test patches and on the non-uniformly lit ones. Rows:
  visual, accelerometric, their product (eq. 9), and the lead's CNN where ``model_probs``
  is given.
- **Table 5** (eq. 10-14, ``P(m|x) = 1/2``): the prior fusion on Table 4's setting. The
  paper takes ``P(true_i | est_j, m)`` from a confusion matrix "(E.g. Table 4)", i.e. from
  the test results; we show that (optimistic, as the paper) and the honest variant whose
  confusion matrices are out-of-fold predictions on the training worlds (``cv_folds``
  folds by world). ``m_pq`` are joint counts (eq. 14 normalises a column of them).
- **re-training** (section 4.2.2, eq. 15): in every test recording under non-uniform
  light, the first ``adapt_fraction`` of its frames are "traversed": the accelerometric
  classifier labels their patches, and the patches the visual classifier got wrong by
  those labels form D^re-train; the visual classifier is refitted on D^old (its training
  patches, true labels) plus D^re-train with weights alpha / 100 and alpha (AdaBoost's
  initial distribution; only the ratio matters, as AdaBoost normalises it). Evaluated on
  the remaining frames' patches against the visual classifier before re-training, equal
  weights, and the oracle (D^re-train with its true labels). Done twice: D^old = all
  training patches, and D^old = the uniformly lit ones only (a classifier that never saw
  non-uniform light).
- **k-means desirable regions** (section 4.2.1): on whole test frames, per pixel
  (R, G, B, hue, g/b, row, column), standardised over the frame's kept rows (the paper does
  not scale them; unscaled, rows and columns in pixels would decide alone), the top
  ``crop_top_fraction`` of rows cropped, k-means with k = 10; the clusters that meet a
  ``seed_px`` square around the p = 3 nearest patches of the frame the accelerometric
  classifier calls desirable are desirable; the other clusters whose mean feature vector
  lies within a threshold (Euclidean) of the desirable clusters' mean are merged in.
  Which patches are desirable (``desirable``): ``"path"`` (default), those the
  accelerometric classifier puts in the class it gives the frame's nearest patch (the
  terrain the robot is about to drive on: the paper's patches along the path taken);
  ``"smoothest"``, those it puts in the class of the lowest mean training cost.
  The paper gives no figure of merit; ours is the intersection over union of the region
  with the pixels of the desirable class (ground pixels of known class below the crop),
  before (the seed clusters) and after merging, at the threshold that maximises the mean
  IoU on frames of the training worlds, and over a sweep of thresholds.

The paper's numbers are transcribed beside ours (:data:`PAPER_TABLES`); its classes are
road, grass, concrete, gravel (RD, GR, CO, GV); ours are matched by name and the paper's
per-class recall (the diagonal) is shown beside ours for the classes both have. Table 3's
accelerometric grass row is transcribed as printed (it sums to 106.4 %).

Everything goes to ``out/seed000/``: ``table3.md``, ``table4.md``, ``table5.md``,
``retrain.md``, ``kmeans.md`` (also printed), one ``table.json``, and a PNG per experiment
(also ``writer.add_figure("seed000/<name>", fig)`` with a TensorBoard writer).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import torch

from trav_nets.atomic import write_json, write_text
from trav_nets.baselines.adaboost import AdaBoost
from trav_nets.baselines.kmeans import KMeans
from trav_nets.eval.metrics import confusion_counts, confusion_metrics, confusion_percent
from trav_nets.features.vibration import fourier_features
from trav_nets.features.visual import seed000_visual_features
from trav_nets.features.visual_colour import rgb_to_hsv

log = logging.getLogger(__name__)

#: the paper's classes in its tables' order, and our class names for them
PAPER_CLASSES = ("road", "grass", "concrete", "gravel")
PAPER_CODES = {"road": "RD", "grass": "GR", "concrete": "CO", "gravel": "GV"}

#: seed 000's Tables 3-5 (rows = true class, % of the row, in PAPER_CLASSES order)
PAPER_TABLES: dict[str, dict[str, list[list[float]]]] = {
    "table3": {
        "visual": [
            [99.9401, 0.0599, 0, 0],
            [0, 99.3674, 0, 0.6326],
            [0, 0, 98.5877, 1.4123],
            [0.0155, 0, 0.1864, 99.7980],
        ],
        "accelerometric": [
            [100.0, 0, 0, 0],
            [0, 99.0438, 4.0972, 3.2873],
            [25.6610, 0.3629, 73.5614, 0.4147],
            [1.4043, 0.1404, 0, 98.4553],
        ],
    },
    "table4": {
        "visual": [
            [85.5211, 0.0597, 2.1281, 12.2912],
            [0.0541, 96.6619, 0.0, 3.2840],
            [3.6736, 0.0, 76.3621, 19.9642],
            [1.4651, 4.2135, 0.4630, 93.8584],
        ],
        "accelerometric": [
            [91.1392, 0.6426, 6.5044, 1.7137],
            [1.0640, 93.8683, 0.5771, 4.4905],
            [2.4167, 0.4306, 96.5833, 0.5694],
            [0.6345, 4.0125, 0.1116, 95.2415],
        ],
        "combined": [
            [91.6956, 0.0771, 5.0867, 3.1407],
            [0.0, 99.0952, 0.0, 0.9048],
            [0.8591, 0.0, 98.7391, 0.4018],
            [0.1355, 4.3845, 0.0236, 95.4564],
        ],
    },
    "table5": {
        "combined with prior": [
            [93.2370, 0.1156, 4.2389, 2.4085],
            [0.0362, 99.4752, 0.0, 0.4886],
            [0.8729, 0.0, 99.0439, 0.0831],
            [0.2770, 4.7616, 0.0648, 94.8966],
        ],
    },
}

#: the settings of :func:`seed000_experiments` (``options["seed000"]`` overrides them)
DEFAULTS: dict[str, Any] = {
    "split": "worlds",  # or "datamodule"
    "test_fraction": 0.3,  # of the worlds (split=worlds)
    "split_seed": 0,
    "max_patches": 4000,  # a seeded random subset of the pooled patches (None: all)
    "n_rounds": 100,  # AdaBoost rounds per one-vs-all classifier
    "softmax_k": 5.0,  # eq. 8
    "cv_folds": 3,  # Table 5's honest prior: folds by world of the training patches
    "adapt_fraction": 0.5,  # re-training: the traversed share of each test recording
    "retrain_old_factor": 0.01,  # eq. 15: D^old weighs alpha / 100
    "kmeans_frames": 10,  # frames per data-module split looked at
    "desirable": "path",  # or "smoothest" (module docstring)
    "kmeans_k": 10,
    "kmeans_seeds": 3,  # p, desirable patches per frame
    "seed_px": 5,  # side of the square around a desirable patch's centre
    "crop_top_fraction": 0.5,
    "kmeans_thresholds": [0.25 * i for i in range(17)],  # standardised feature units
    "kmeans_max_pixels": 40000,  # pixels clustered per frame at most (strided)
}

SPLITS = ("train", "val", "test")


# ---------------------------------------------------------------------- fusion (eq. 9-15)


def product_fusion(p_vis: torch.Tensor, p_acc: torch.Tensor) -> torch.Tensor:
    """Eq. 9: ``P(w_i | x) ∝ P_vis(w_i | x) P_acc(w_i | x)``, normalised over the classes.

    Args:
        p_vis, p_acc: (N, K) class probabilities of the two classifiers.

    Returns:
        (N, K) float64 probabilities (a row whose product is 0 everywhere is uniform).
    """
    p_vis, p_acc = _check_probs(p_vis, "p_vis"), _check_probs(p_acc, "p_acc")
    if p_vis.shape != p_acc.shape:
        raise ValueError(
            f"product_fusion: p_vis {tuple(p_vis.shape)} and p_acc {tuple(p_acc.shape)} differ"
        )
    return _normalise_rows(p_vis * p_acc)


def prior_matrix(cm: torch.Tensor) -> torch.Tensor:
    """Eq. 13-14: ``A[i, j] = P(true_i | est_j) = m_ij / sum_k m_kj`` of (K, K) confusion
    counts (rows = true class, columns = estimate); a never-predicted class's column is
    the identity (the estimate is taken at its word)."""
    cm = torch.as_tensor(cm, dtype=torch.float64)
    if cm.ndim != 2 or cm.shape[0] != cm.shape[1]:
        raise ValueError(f"prior_matrix: cm must be (K, K) counts, got shape {tuple(cm.shape)}")
    col = cm.sum(0, keepdim=True)
    eye = torch.eye(cm.shape[0], dtype=torch.float64)
    return torch.where(col > 0, cm / col.clamp_min(1e-300), eye)


def prior_fusion(
    p_vis: torch.Tensor,
    p_acc: torch.Tensor,
    cm_vis: torch.Tensor,
    cm_acc: torch.Tensor,
    weights: tuple[float, float] = (0.5, 0.5),
) -> torch.Tensor:
    """Eq. 10-14: ``P(true_i | x) ∝ sum_m P(m) sum_j P(true_i | est_j, m) P(est_j | m, x)``.

    Args:
        p_vis, p_acc: (N, K) probabilities of the two classifiers (term B of eq. 12).
        cm_vis, cm_acc: (K, K) confusion counts of each (rows = true class).
        weights: ``P(m | x)`` of the visual and accelerometric modality (the paper: 1/2).

    Returns:
        (N, K) float64 posterior, normalised over the classes.
    """
    p_vis, p_acc = _check_probs(p_vis, "p_vis"), _check_probs(p_acc, "p_acc")
    post = weights[0] * p_vis @ prior_matrix(cm_vis).T + weights[1] * p_acc @ prior_matrix(cm_acc).T
    return _normalise_rows(post)


def retrain_weights(
    n_old: int, n_retrain: int, alpha: float = 1.0, old_factor: float = 0.01
) -> torch.Tensor:
    """Eq. 15: (n_old + n_retrain,) float64 sample weights, ``old_factor * alpha`` for
    D^old (first) and ``alpha`` for D^re-train (after it); the paper: old_factor = 1/100."""
    if not alpha > 0 or not old_factor >= 0:
        raise ValueError(
            f"retrain_weights: alpha={alpha} must be > 0 and old_factor={old_factor} >= 0"
        )
    return torch.cat(
        [
            torch.full((int(n_old),), alpha * old_factor, dtype=torch.float64),
            torch.full((int(n_retrain),), float(alpha), dtype=torch.float64),
        ]
    )


def _check_probs(p: torch.Tensor, name: str) -> torch.Tensor:
    p = torch.as_tensor(p, dtype=torch.float64)
    if p.ndim != 2:
        raise ValueError(f"{name}: expected (N, K) probabilities, got shape {tuple(p.shape)}")
    return p


def _normalise_rows(p: torch.Tensor) -> torch.Tensor:
    s = p.sum(1, keepdim=True)
    uniform = torch.full_like(p, 1.0 / max(p.shape[1], 1))
    return torch.where(s > 0, p / s.clamp_min(1e-300), uniform)


# ---------------------------------------------------------------------- classifiers


@dataclass
class Classifier:
    """A fitted one-vs-all AdaBoost whose probabilities cover all K classes."""

    model: AdaBoost | None
    k: int
    only: int | None = None  # the single class of a one-class training set

    def proba(self, x: torch.Tensor) -> torch.Tensor:
        """(N, K) float64 probabilities (classes absent from training get 0)."""
        out = torch.zeros(x.shape[0], self.k, dtype=torch.float64)
        if self.model is None:
            out[:, self.only] = 1.0
            return out
        if x.shape[0]:
            cls = torch.as_tensor(np.asarray(self.model.classes_), dtype=torch.int64)
            out[:, cls] = torch.as_tensor(self.model.predict_proba(x), dtype=torch.float64)
        return out


def fit_classifier(
    x: torch.Tensor,
    y: torch.Tensor,
    k: int,
    n_rounds: int = 100,
    softmax_k: float = 5.0,
    sample_weight: torch.Tensor | None = None,
) -> Classifier:
    """Seed 000's one-vs-all AdaBoost (eq. 6-8) on (N, D) features and (N,) class ids in
    [0, K); a one-class training set gives a classifier that always says that class."""
    y = torch.as_tensor(y, dtype=torch.int64)
    if y.numel() == 0:
        raise ValueError("fit_classifier: no training samples")
    present = torch.unique(y)
    if present.numel() < 2:
        return Classifier(None, k, int(present[0]))
    model = AdaBoost(n_rounds=n_rounds, scheme="one_vs_all", softmax_k=softmax_k)
    model.fit(x, y, sample_weight=sample_weight)
    return Classifier(model, k)


# ---------------------------------------------------------------------- data


@dataclass
class PooledPatches:
    """The labelled patches of every split of a data module, with their features.

    Attributes:
        vis: (N, 114) float64 visual features. acc: (N, 267) float64 Fourier features.
        y: (N,) class ids. lighting, recording, frame: (N,) int64. world: (N,) int64 index
        into ``worlds``. split: (N,) int64 index into :data:`SPLITS`; index: (N,) the
        patch's row in its split. cost: (N,) float32 (NaN: none).
    """

    vis: torch.Tensor
    acc: torch.Tensor
    y: torch.Tensor
    lighting: torch.Tensor
    recording: torch.Tensor
    frame: torch.Tensor
    world: torch.Tensor
    worlds: list[str]
    split: torch.Tensor
    index: torch.Tensor
    cost: torch.Tensor


def _split_columns(datamodule: Any, split: str) -> dict[str, torch.Tensor] | None:
    ds = datamodule.datasets.get(split)
    if ds is None or len(ds.patches) == 0:
        return None
    cols = {
        key: torch.as_tensor(datamodule.split_field(split, key))
        for key in ("terrain_class", "lighting", "recording", "frame")
    }
    cols["patches"] = ds.patches
    cols["cost"] = torch.as_tensor(ds.cost).float()
    cols["index"] = torch.arange(len(ds.patches))
    return cols


def pool_patches(datamodule: Any, max_patches: int | None, seed: int) -> PooledPatches:
    """:class:`PooledPatches` of every labelled patch (``terrain_class >= 0``) of the data
    module's splits, at most ``max_patches`` of them (a seeded random subset)."""
    parts, where = [], []
    for s, split in enumerate(SPLITS):
        cols = _split_columns(datamodule, split)
        if cols is None:
            continue
        keep = cols["terrain_class"] >= 0
        parts.append({k: v[keep] for k, v in cols.items()})
        where.append(torch.full((int(keep.sum()),), s, dtype=torch.int64))
    if not parts or sum(len(w) for w in where) == 0:
        raise ValueError(
            f"seed000_experiments: data {getattr(datamodule, 'recordings_dir', '?')} holds no "
            "patch with a known terrain class (terrain_class >= 0)"
        )
    cols = {k: torch.cat([p[k] for p in parts]) for k in parts[0]}
    split = torch.cat(where)
    n = split.numel()
    keep = torch.arange(n)
    if max_patches is not None and n > int(max_patches):
        g = torch.Generator().manual_seed(int(seed))
        keep = torch.sort(torch.randperm(n, generator=g)[: int(max_patches)]).values
    cols = {k: v[keep] for k, v in cols.items()}
    accel = _accel_of(datamodule, split[keep], cols["index"])
    names = [str(w) for w in datamodule.data["worlds"]]
    worlds = sorted(set(names))
    world = torch.tensor(
        [worlds.index(names[int(r)]) for r in cols["recording"]], dtype=torch.int64
    )
    log.info("seed 000: visual features of %d patches", len(keep))
    return PooledPatches(
        vis=seed000_visual_features(cols["patches"]).double(),
        acc=fourier_features(accel.double()),
        y=cols["terrain_class"].long(),
        lighting=cols["lighting"].long(),
        recording=cols["recording"].long(),
        frame=cols["frame"].long(),
        world=world,
        worlds=worlds,
        split=split[keep],
        index=cols["index"],
        cost=cols["cost"],
    )


def _accel_of(datamodule: Any, split: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    out = None
    for s, name in enumerate(SPLITS):
        m = split == s
        if not bool(m.any()):
            continue
        a = torch.as_tensor(datamodule.split_field(name, "accel"))[index[m]]
        if out is None:
            out = torch.zeros((split.numel(), *a.shape[1:]), dtype=torch.float32)
        out[m] = a.float()
    return out


def world_split(world: torch.Tensor, test_fraction: float, seed: int) -> torch.Tensor:
    """(N,) bool, True for the patches of a seeded random ``test_fraction`` of the worlds
    (at least one world on each side when there are two or more).

    Args:
        world: (N,) int64 world index of each patch.
    """
    if not 0 < float(test_fraction) < 1:
        raise ValueError(f"seed000.test_fraction={test_fraction}: expected a fraction in (0, 1)")
    ids = torch.unique(world)
    if ids.numel() < 2:
        raise ValueError(
            f"seed000.split=worlds: the data holds {ids.numel()} world(s); a split by world needs "
            "two or more (or use split=datamodule)"
        )
    n_test = min(max(1, round(float(test_fraction) * ids.numel())), ids.numel() - 1)
    g = torch.Generator().manual_seed(int(seed))
    test_worlds = ids[torch.randperm(ids.numel(), generator=g)[:n_test]]
    return torch.isin(world, test_worlds)


def _test_mask(pool: PooledPatches, o: Mapping[str, Any]) -> torch.Tensor:
    if o["split"] == "worlds":
        return world_split(pool.world, float(o["test_fraction"]), int(o["split_seed"]))
    if o["split"] == "datamodule":
        return pool.split == SPLITS.index("test")
    raise ValueError(f"seed000.split={o['split']!r}: expected 'worlds' or 'datamodule'")


# ---------------------------------------------------------------------- tables


def _fmt_pct(v: float) -> str:
    return "-" if not np.isfinite(v) else f"{v:.2f}"


def confusion_block(matrices: Mapping[str, torch.Tensor], classes: Sequence[str]) -> str:
    """Markdown in seed 000's form: per classifier, row = true class, % of the row, and the
    patches of the row."""
    head = "| classifier | true \\ predicted | " + " | ".join(classes) + " | patches |"
    lines = [head, "|---|---|" + "---|" * (len(classes) + 1)]
    for name, cm in matrices.items():
        pct = confusion_percent(cm)
        rows = torch.as_tensor(cm).sum(1)
        for i, c in enumerate(classes):
            cells = " | ".join(_fmt_pct(v) for v in pct[i].tolist())
            lines.append(f"| {name if i == 0 else ''} | {c} | {cells} | {int(rows[i])} |")
    return "\n".join(lines) + "\n"


def paper_block(table: str) -> str:
    """The paper's matrices of ``table`` (``"table3"``...) in the same form."""
    codes = [PAPER_CODES[c] for c in PAPER_CLASSES]
    head = "| classifier | true \\ predicted | " + " | ".join(codes) + " |"
    lines = [head, "|---|---|" + "---|" * len(codes)]
    for name, rows in PAPER_TABLES[table].items():
        for i, r in enumerate(rows):
            cells = " | ".join(f"{v:.2f}" for v in r)
            lines.append(f"| {name if i == 0 else ''} | {codes[i]} | {cells} |")
    return "\n".join(lines) + "\n"


def paper_recall(table: str, name: str, cls: str) -> float:
    """The paper's diagonal (% of the class's patches classified right), NaN if it lacks
    the class or the classifier."""
    rows = PAPER_TABLES.get(table, {}).get(name)
    if rows is None or cls not in PAPER_CLASSES:
        return float("nan")
    i = PAPER_CLASSES.index(cls)
    return float(rows[i][i])


def recall_comparison(
    table: str,
    matrices: Mapping[str, torch.Tensor],
    classes: Sequence[str],
    paper_names: Mapping[str, str],
) -> tuple[str, dict[str, dict[str, float]]]:
    """Markdown and numbers: per class (ours matched to the paper's by name), the recall %
    of each of our classifiers beside the paper's, and the mean over the shared classes."""
    shared = [c for c in classes if c in PAPER_CLASSES]
    lines = [
        "| classifier | class | ours % | paper % |",
        "|---|---|---|---|",
    ]
    figures: dict[str, dict[str, float]] = {}
    for name, cm in matrices.items():
        pct = confusion_percent(cm)
        paper_name = paper_names.get(name)
        ours_all, paper_all = [], []
        for i, c in enumerate(classes):
            ours = float(pct[i, i])
            paper = paper_recall(table, paper_name, c) if paper_name else float("nan")
            lines.append(f"| {name} | {c} | {_fmt_pct(ours)} | {_fmt_pct(paper)} |")
            if c in shared and np.isfinite(ours):
                ours_all.append(ours)
                paper_all.append(paper)
        mean_ours = float(np.mean(ours_all)) if ours_all else float("nan")
        mean_paper = float(np.mean(paper_all)) if paper_all else float("nan")
        lines.append(
            f"| {name} | mean of shared classes | {_fmt_pct(mean_ours)} | {_fmt_pct(mean_paper)} |"
        )
        figures[name] = {"mean_recall": mean_ours, "paper_mean_recall": mean_paper}
    return "\n".join(lines) + "\n", figures


def _accuracy_figures(cm: torch.Tensor, classes: Sequence[str]) -> dict[str, float]:
    f = confusion_metrics(cm, list(classes))
    return {"acc": f["acc"], "bacc": f["bacc"], "patches": float(torch.as_tensor(cm).sum())}


# ---------------------------------------------------------------------- figures


def confusion_grid_figure(
    matrices: Mapping[str, torch.Tensor], classes: Sequence[str], title: str
) -> plt.Figure:
    """One panel per classifier: the confusion matrix in seed 000's form (% of the row)."""
    n = max(len(matrices), 1)
    k = len(classes)
    side = 1.0 + 0.6 * k
    fig, axes = plt.subplots(1, n, figsize=(side * n + 0.5, side + 0.6), squeeze=False)
    for ax, (name, cm) in zip(axes[0], matrices.items()):
        pct = np.nan_to_num(confusion_percent(cm).numpy())
        ax.imshow(pct, cmap="Blues", vmin=0, vmax=100)
        for i in range(k):
            for j in range(k):
                ax.text(j, i, f"{pct[i, j]:.1f}", ha="center", va="center", fontsize=7,
                        color="white" if pct[i, j] > 50 else "black")  # fmt: skip
        ax.set_xticks(range(k), classes, rotation=45, ha="right", fontsize=7)
        ax.set_yticks(range(k), classes, fontsize=7)
        acc = float(torch.as_tensor(cm).double().trace() / max(float(torch.as_tensor(cm).sum()), 1))
        ax.set_title(f"{name}\n(acc {acc:.1%})", fontsize=8)
    for ax in axes[0][len(matrices) :]:
        ax.axis("off")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def save_figure(fig: plt.Figure, out: Path, name: str, writer: Any, tag: str) -> None:
    """``out/<name>.png`` and, with a TensorBoard writer, ``add_figure(tag, fig)``."""
    fig.savefig(out / f"{name}.png", dpi=110)
    if writer is not None:
        writer.add_figure(tag, fig)
    plt.close(fig)


# ---------------------------------------------------------------------- Tables 3-5


@dataclass
class _Setting:
    """A training / test selection and its fitted classifiers' test probabilities."""

    vis: Classifier
    acc: Classifier
    p_vis: torch.Tensor
    p_acc: torch.Tensor
    y: torch.Tensor
    test_rows: torch.Tensor  # indices into the pool


def _fit_setting(
    pool: PooledPatches, train: torch.Tensor, test: torch.Tensor, k: int, o: Mapping[str, Any]
) -> _Setting:
    rounds, sk = int(o["n_rounds"]), float(o["softmax_k"])
    vis = fit_classifier(pool.vis[train], pool.y[train], k, rounds, sk)
    acc = fit_classifier(pool.acc[train], pool.y[train], k, rounds, sk)
    rows = torch.nonzero(test).flatten()
    return _Setting(
        vis, acc, vis.proba(pool.vis[rows]), acc.proba(pool.acc[rows]), pool.y[rows], rows
    )


def _model_rows(
    pool: PooledPatches, rows: torch.Tensor, model_probs: Mapping[str, torch.Tensor] | None
) -> tuple[torch.Tensor, torch.Tensor] | None:
    """(positions into ``rows``, (M, K) probabilities) of the test patches the model has
    probabilities for (from a data-module split other than train), or None."""
    if not model_probs:
        return None
    pos, probs = [], []
    for s, name in enumerate(SPLITS):
        if name == "train" or name not in model_probs or model_probs[name] is None:
            continue
        p = torch.as_tensor(model_probs[name], dtype=torch.float64)
        m = torch.nonzero(pool.split[rows] == s).flatten()
        if m.numel():
            pos.append(m)
            probs.append(p[pool.index[rows[m]]])
    if not pos:
        return None
    return torch.cat(pos), torch.cat(probs)


def _matrices(
    st: _Setting,
    subset: torch.Tensor,
    k: int,
    model: tuple[torch.Tensor, torch.Tensor] | None,
) -> dict[str, torch.Tensor]:
    y = st.y[subset]
    out = {
        "visual": confusion_counts(st.p_vis[subset].argmax(1), y, k),
        "accelerometric": confusion_counts(st.p_acc[subset].argmax(1), y, k),
        "combined": confusion_counts(product_fusion(st.p_vis, st.p_acc)[subset].argmax(1), y, k),
    }
    if model is not None:
        pos, p = model
        keep = torch.isin(pos, torch.nonzero(subset).flatten())
        if bool(keep.any()):
            out["CNN (model)"] = confusion_counts(p[keep].argmax(1), st.y[pos[keep]], k)
    return out


PAPER_NAMES = {
    "visual": "visual",
    "accelerometric": "accelerometric",
    "combined": "combined",
    "combined with prior (test confusion, as paper)": "combined with prior",
    "combined with prior (training CV)": "combined with prior",
}


def _table_section(
    title: str,
    table: str,
    matrices: Mapping[str, torch.Tensor],
    classes: Sequence[str],
    note: str = "",
) -> tuple[str, dict[str, dict[str, float]]]:
    comparison, recall = recall_comparison(table, matrices, classes, PAPER_NAMES)
    figures = {n: {**_accuracy_figures(cm, classes), **recall[n]} for n, cm in matrices.items()}
    lines = [f"## {title}", ""]
    if note:
        lines += [note, ""]
    lines += ["| classifier | accuracy % | balanced accuracy % | patches |", "|---|---|---|---|"]
    for n, f in figures.items():
        lines.append(
            f"| {n} | {_fmt_pct(100 * f['acc'])} | {_fmt_pct(100 * f['bacc'])} | {int(f['patches'])} |"
        )
    text = "\n".join(lines) + "\n\n" + confusion_block(matrices, classes)
    text += "\nPer-class recall beside the paper's (its diagonal):\n\n" + comparison
    return text, figures


def _lighting_id(datamodule: Any, name: str) -> int | None:
    names = [str(n) for n in datamodule.data.get("lighting_names", [])]
    return names.index(name) if name in names else None


#: short keys of the classifiers in the returned figures
SHORT = {
    "visual": "visual",
    "accelerometric": "accelerometric",
    "combined": "combined",
    "CNN (model)": "cnn",
    "combined with prior (test confusion, as paper)": "prior_test",
    "combined with prior (training CV)": "prior_cv",
}


def _headline(prefix: str, figures: Mapping[str, Mapping[str, float]]) -> dict[str, float]:
    out = {}
    for name, f in figures.items():
        key = SHORT.get(name, name.replace(" ", "_"))
        out[f"{prefix}/{key}/acc"] = f["acc"]
        out[f"{prefix}/{key}/bacc"] = f["bacc"]
    return out


@dataclass
class _Context:
    """What every experiment reads."""

    dm: Any
    pool: PooledPatches
    test: torch.Tensor  # (N,) bool
    classes: list[str]
    o: dict[str, Any]
    uniform: int | None
    nonuniform: int | None
    model_probs: Mapping[str, torch.Tensor] | None

    @property
    def k(self) -> int:
        return len(self.classes)


@dataclass
class _Section:
    name: str
    text: str
    json: dict[str, Any]
    results: dict[str, float]
    figures: list[tuple[str, plt.Figure]]


def _skipped(name: str, title: str, why: str) -> _Section:
    text = f"## {title}\n\nnot run: {why}\n"
    return _Section(name, text, {"skipped": why}, {}, [])


def _table3(ctx: _Context) -> _Section:
    title = "Table 3: uniform lighting (trained and tested on uniformly lit patches)"
    if ctx.uniform is None:
        return _skipped("table3", title, "the data has no 'uniform' lighting")
    light = ctx.pool.lighting == ctx.uniform
    train, test = ~ctx.test & light, ctx.test & light
    if not bool(train.any()) or not bool(test.any()):
        return _skipped("table3", title, "no uniformly lit patches in the training or test worlds")
    st = _fit_setting(ctx.pool, train, test, ctx.k, ctx.o)
    model = _model_rows(ctx.pool, st.test_rows, ctx.model_probs)
    mats = _matrices(st, torch.ones(st.y.numel(), dtype=torch.bool), ctx.k, model)
    text, figs = _table_section(title, "table3", mats, ctx.classes)
    text += "\nThe paper's Table 3:\n\n" + paper_block("table3")
    fig = confusion_grid_figure(mats, ctx.classes, "seed 000 Table 3 (uniform lighting), test")
    js = {"confusion_counts": {n: m.tolist() for n, m in mats.items()}, "figures": figs}
    return _Section("table3", text, js, _headline("seed000/table3", figs), [("table3", fig)])


def _table4_settings(ctx: _Context) -> tuple[_Setting, dict[str, torch.Tensor]]:
    st = _fit_setting(ctx.pool, ~ctx.test, ctx.test, ctx.k, ctx.o)
    subsets = {"all lightings": torch.ones(st.y.numel(), dtype=torch.bool)}
    if ctx.nonuniform is not None:
        nonuni = ctx.pool.lighting[st.test_rows] == ctx.nonuniform
        if bool(nonuni.any()):
            subsets["non-uniform lighting"] = nonuni
    return st, subsets


def _subset_key(name: str) -> str:
    return "all" if name == "all lightings" else "nonuniform"


def _table4(ctx: _Context, st: _Setting, subsets: Mapping[str, torch.Tensor]) -> _Section:
    model = _model_rows(ctx.pool, st.test_rows, ctx.model_probs)
    text, js, results, figures = "", {}, {}, []
    for sub, mask in subsets.items():
        mats = _matrices(st, mask, ctx.k, model)
        title = f"Table 4: trained on all lightings, tested on {sub}"
        t, figs = _table_section(title, "table4", mats, ctx.classes)
        text += t + "\n"
        js[sub] = {"confusion_counts": {n: m.tolist() for n, m in mats.items()}, "figures": figs}
        results.update(_headline(f"seed000/table4/{_subset_key(sub)}", figs))
        fig = confusion_grid_figure(mats, ctx.classes, f"seed 000 Table 4, test ({sub})")
        figures.append((f"table4_{_subset_key(sub)}", fig))
    text += "The paper's Table 4 (caption: non-uniform lighting; text: no lighting constraint):\n\n"
    text += paper_block("table4")
    return _Section("table4", text, js, results, figures)


def cv_confusions(
    pool: PooledPatches, train: torch.Tensor, k: int, o: Mapping[str, Any]
) -> tuple[torch.Tensor, torch.Tensor, str] | None:
    """Out-of-fold (K, K) confusion counts of the visual and accelerometric classifiers on
    the training patches (``cv_folds`` folds by world, or by recording with one world), and
    what the folds were; None with fewer than two groups."""
    rows = torch.nonzero(train).flatten()
    groups, what = pool.world[rows], "world"
    if torch.unique(groups).numel() < 2:
        groups, what = pool.recording[rows], "recording"
    ids = torch.unique(groups)
    if ids.numel() < 2:
        return None
    folds = min(int(o["cv_folds"]), ids.numel())
    g = torch.Generator().manual_seed(int(o["split_seed"]) + 1)
    fold_of_id = torch.empty(ids.numel(), dtype=torch.int64)
    fold_of_id[torch.randperm(ids.numel(), generator=g)] = torch.arange(ids.numel()) % folds
    fold = fold_of_id[torch.searchsorted(ids, groups)]
    cm_vis = torch.zeros(k, k, dtype=torch.int64)
    cm_acc = torch.zeros(k, k, dtype=torch.int64)
    for f in range(folds):
        tr, te = rows[fold != f], rows[fold == f]
        st = _fit_setting(pool, _mask_of(tr, pool), _mask_of(te, pool), k, o)
        cm_vis += confusion_counts(st.p_vis.argmax(1), st.y, k)
        cm_acc += confusion_counts(st.p_acc.argmax(1), st.y, k)
    return cm_vis, cm_acc, f"{folds} folds by {what}"


def _mask_of(rows: torch.Tensor, pool: PooledPatches) -> torch.Tensor:
    m = torch.zeros(pool.y.numel(), dtype=torch.bool)
    m[rows] = True
    return m


def _table5(ctx: _Context, st: _Setting, subsets: Mapping[str, torch.Tensor]) -> _Section:
    k = ctx.k
    probs = {"combined": product_fusion(st.p_vis, st.p_acc)}
    test_cm = (
        confusion_counts(st.p_vis.argmax(1), st.y, k),
        confusion_counts(st.p_acc.argmax(1), st.y, k),
    )
    probs["combined with prior (test confusion, as paper)"] = prior_fusion(
        st.p_vis, st.p_acc, *test_cm
    )
    cv = cv_confusions(ctx.pool, ~ctx.test, k, ctx.o)
    note = "training CV prior: not run (fewer than two training worlds or recordings)"
    if cv is not None:
        probs["combined with prior (training CV)"] = prior_fusion(st.p_vis, st.p_acc, cv[0], cv[1])
        note = f"training CV prior: out-of-fold confusion counts of the training patches, {cv[2]}"
    note += (
        "; test-confusion prior: the test matrices of Table 4 (all lightings) themselves, as "
        "the paper, so it has seen the test labels"
    )
    text, js, results, figures = "", {"note": note}, {}, []
    for sub, mask in subsets.items():
        mats = {n: confusion_counts(p[mask].argmax(1), st.y[mask], k) for n, p in probs.items()}
        t, figs = _table_section(f"Table 5: prior fusion (eq. 10-14), tested on {sub}", "table5",
                                 mats, ctx.classes, note)  # fmt: skip
        text += t + "\n"
        js[sub] = {"confusion_counts": {n: m.tolist() for n, m in mats.items()}, "figures": figs}
        results.update(_headline(f"seed000/table5/{_subset_key(sub)}", figs))
        fig = confusion_grid_figure(mats, ctx.classes, f"seed 000 Table 5, test ({sub})")
        figures.append((f"table5_{_subset_key(sub)}", fig))
    text += "The paper's Table 5:\n\n" + paper_block("table5")
    return _Section("table5", text, js, results, figures)


# ---------------------------------------------------------------------- re-training (eq. 15)


def traversed_split(recording: torch.Tensor, frame: torch.Tensor, fraction: float) -> torch.Tensor:
    """(N,) bool: True for the patches of the first ``fraction`` of each recording's frames
    (the stretch the robot has driven), False for the rest (the stretch ahead).

    Args:
        recording, frame: (N,) int64 recording and frame index of each patch.
    """
    if not 0 < float(fraction) < 1:
        raise ValueError(f"seed000.adapt_fraction={fraction}: expected a fraction in (0, 1)")
    out = torch.zeros(recording.numel(), dtype=torch.bool)
    for r in torch.unique(recording):
        m = recording == r
        frames = torch.unique(frame[m])
        cut = frames[min(int(len(frames) * float(fraction)), len(frames) - 1)]
        out |= m & (frame < cut)
    return out


def retrain_visual(
    x_old: torch.Tensor,
    y_old: torch.Tensor,
    x_new: torch.Tensor,
    y_new: torch.Tensor,
    k: int,
    o: Mapping[str, Any],
    old_factor: float | None = None,
) -> Classifier:
    """The visual classifier refitted on D^old + D^re-train with eq. 15's weights
    (``old_factor`` for D^old relative to D^re-train; default ``o["retrain_old_factor"]``)."""
    factor = float(o["retrain_old_factor"] if old_factor is None else old_factor)
    w = retrain_weights(len(y_old), len(y_new), 1.0, factor)
    return fit_classifier(
        torch.cat([x_old, x_new]),
        torch.cat([y_old, y_new]),
        k,
        int(o["n_rounds"]),
        float(o["softmax_k"]),
        sample_weight=w,
    )


def _retrain_variant(
    ctx: _Context, old: torch.Tensor, adapt: torch.Tensor, ahead: torch.Tensor
) -> tuple[dict[str, torch.Tensor], dict[str, float]]:
    p, k, o = ctx.pool, ctx.k, ctx.o
    rounds, sk = int(o["n_rounds"]), float(o["softmax_k"])
    vis = fit_classifier(p.vis[old], p.y[old], k, rounds, sk)
    acc = fit_classifier(p.acc[old], p.y[old], k, rounds, sk)
    acc_label = acc.proba(p.acc[adapt]).argmax(1)
    wrong = vis.proba(p.vis[adapt]).argmax(1) != acc_label
    x_re = p.vis[adapt][wrong]
    y_re, y_true = acc_label[wrong], p.y[adapt][wrong]
    models = {"visual (true labels, before re-training)": vis}
    if y_re.numel():
        x_old, y_old = p.vis[old], p.y[old]
        models["re-trained, eq. 15 (alpha, alpha/100)"] = retrain_visual(
            x_old, y_old, x_re, y_re, k, o
        )
        models["re-trained, equal weights"] = retrain_visual(x_old, y_old, x_re, y_re, k, o, 1.0)
        models["re-trained, eq. 15, true labels (oracle)"] = retrain_visual(
            x_old, y_old, x_re, y_true, k, o
        )
    y_ahead = p.y[ahead]
    mats = {
        n: confusion_counts(m.proba(p.vis[ahead]).argmax(1), y_ahead, k) for n, m in models.items()
    }
    mats["accelerometric (reference)"] = confusion_counts(
        acc.proba(p.acc[ahead]).argmax(1), y_ahead, k
    )
    stats = {
        "old_patches": int(old.sum()),
        "traversed_patches": int(adapt.sum()),
        "retrain_patches": int(y_re.numel()),
        "retrain_label_accuracy": float((y_re == y_true).double().mean())
        if y_re.numel()
        else float("nan"),
        "ahead_patches": int(ahead.sum()),
    }
    return mats, stats


RETRAIN_SHORT = {
    "visual (true labels, before re-training)": "before",
    "re-trained, eq. 15 (alpha, alpha/100)": "eq15",
    "re-trained, equal weights": "equal_weights",
    "re-trained, eq. 15, true labels (oracle)": "oracle",
    "accelerometric (reference)": "accelerometric",
}


def _retrain(ctx: _Context) -> _Section:
    title = "Re-training the visual classifier from accelerometric labels (eq. 15)"
    p = ctx.pool
    if ctx.nonuniform is None:
        return _skipped("retrain", title, "the data has no 'nonuniform' lighting")
    nonuni = ctx.test & (p.lighting == ctx.nonuniform)
    traversed = traversed_split(p.recording, p.frame, float(ctx.o["adapt_fraction"]))
    adapt, ahead = nonuni & traversed, nonuni & ~traversed
    if not bool(adapt.any()) or not bool(ahead.any()):
        return _skipped("retrain", title, "too few non-uniformly lit test patches to split")
    olds = {"all training patches": ~ctx.test}
    if ctx.uniform is not None and bool((~ctx.test & (p.lighting == ctx.uniform)).any()):
        olds["uniformly lit training patches"] = ~ctx.test & (p.lighting == ctx.uniform)
    text = f"## {title}\n\n" + (
        f"Test recordings under non-uniform light: the first {ctx.o['adapt_fraction']:.0%} of each "
        "recording's frames are traversed (the accelerometric classifier labels their patches; "
        "those the visual classifier gets wrong by those labels are D^re-train), the patches "
        "of the rest are evaluated. D^old keeps its true labels.\n\n"
    )
    js, results, figures = {}, {}, []
    for name, old in olds.items():
        if not bool(old.any()):
            continue
        mats, stats = _retrain_variant(ctx, old, adapt, ahead)
        figs = {n: _accuracy_figures(m, ctx.classes) for n, m in mats.items()}
        key = "all" if name.startswith("all") else "uniform"
        text += _retrain_text(name, stats, figs, mats, ctx.classes)
        js[name] = {
            "stats": stats,
            "figures": figs,
            "confusion_counts": {n: m.tolist() for n, m in mats.items()},
        }
        for n, f in figs.items():
            results[f"seed000/retrain/{key}/{RETRAIN_SHORT[n]}/acc"] = f["acc"]
            results[f"seed000/retrain/{key}/{RETRAIN_SHORT[n]}/bacc"] = f["bacc"]
        figures.append(
            (f"retrain_{key}", _bars_figure(figs, f"seed 000 re-training, D^old = {name}"))
        )
    text += (
        "The paper reports this experiment only as images (its Figure 7: the re-trained visual "
        "predictions agree with accelerometry); it gives no numbers to set beside ours.\n"
    )
    return _Section("retrain", text, js, results, figures)


def _retrain_text(
    name: str,
    stats: Mapping[str, float],
    figs: Mapping[str, Mapping[str, float]],
    mats: Mapping[str, torch.Tensor],
    classes: Sequence[str],
) -> str:
    lines = [
        f"### D^old = {name}",
        "",
        f"D^old {stats['old_patches']} patches; traversed {stats['traversed_patches']}; "
        f"D^re-train {stats['retrain_patches']} (accelerometric labels right on "
        f"{_fmt_pct(100 * stats['retrain_label_accuracy'])} %); evaluated ahead "
        f"{stats['ahead_patches']}.",
        "",
        "| visual classifier | accuracy % | balanced accuracy % |",
        "|---|---|---|",
    ]
    for n, f in figs.items():
        lines.append(f"| {n} | {_fmt_pct(100 * f['acc'])} | {_fmt_pct(100 * f['bacc'])} |")
    return "\n".join(lines) + "\n\n" + confusion_block(mats, classes) + "\n"


def _bars_figure(figs: Mapping[str, Mapping[str, float]], title: str) -> plt.Figure:
    names = list(figs)
    fig, ax = plt.subplots(figsize=(7, 0.5 + 0.45 * len(names)))
    y = np.arange(len(names))
    ax.barh(y - 0.18, [100 * figs[n]["acc"] for n in names], 0.36, label="accuracy")
    ax.barh(y + 0.18, [100 * figs[n]["bacc"] for n in names], 0.36, label="balanced accuracy")
    ax.set_yticks(y, names, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlim(0, 100)
    ax.set_xlabel("% of the patches ahead")
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------------- k-means (4.2.1)

#: the per-pixel features of section 4.2.1, step 2
PIXEL_FEATURES = ("r", "g", "b", "hue", "g_over_b", "row", "column")


def pixel_features(rgb: np.ndarray) -> np.ndarray:
    """Section 4.2.1 step 2: (H, W, 7) float64 R, G, B (0-1), hue (0-1, HSV), g / b (with
    1/255 added to both) and the pixel's row and column of an (H, W, 3) uint8 RGB image."""
    a = np.asarray(rgb)
    if a.ndim != 3 or a.shape[2] != 3:
        raise ValueError(f"pixel_features: rgb must be (H, W, 3), got shape {a.shape}")
    f = a.astype(np.float64) / (255.0 if a.dtype == np.uint8 else 1.0)
    hue = rgb_to_hsv(torch.from_numpy(f.transpose(2, 0, 1))[None])[0, 0].numpy()
    eps = 1.0 / 255.0
    rows, cols = np.mgrid[0 : a.shape[0], 0 : a.shape[1]].astype(np.float64)
    ratio = (f[..., 1] + eps) / (f[..., 2] + eps)
    return np.stack([f[..., 0], f[..., 1], f[..., 2], hue, ratio, rows, cols], axis=-1)


@dataclass
class DesirableRegions:
    """The result of :func:`desirable_regions` on one (H, W) image.

    Attributes:
        labels: (H, W) int64 cluster of each pixel (-1 in the cropped top rows).
        desirable: (k,) bool, clusters met by a desirable patch (step 4).
        distance: (k,) float64 distance of each cluster's mean feature vector to the
            desirable clusters' mean (step 6; 0 for the desirable ones).
        regions: (T, H, W) bool, the desirable region at each threshold (step 7).
        row0: first row kept.
    """

    labels: np.ndarray
    desirable: np.ndarray
    distance: np.ndarray
    regions: np.ndarray
    row0: int

    @property
    def seed_region(self) -> np.ndarray:
        """(H, W) bool: the pixels of the desirable clusters alone (step 4)."""
        return (self.labels >= 0) & self.desirable[np.maximum(self.labels, 0)]


def desirable_regions(
    rgb: np.ndarray,
    seeds_rc: np.ndarray,
    thresholds: Sequence[float],
    k: int = 10,
    crop_top_fraction: float = 0.5,
    seed_px: int = 5,
    max_pixels: int = 40000,
    seed: int = 0,
) -> DesirableRegions | None:
    """Seed 000's section 4.2.1: grow desirable regions from desirable patches.

    Args:
        rgb: (H, W, 3) uint8 image.
        seeds_rc: (P, 2) pixel (row, column) centres of the desirable patches.
        thresholds: distances (in standardised feature units) up to which clusters merge.
        k: k-means clusters (the paper: 10).
        crop_top_fraction: share of the rows at the top (towards the horizon) dropped.
        seed_px: side of the square around each seed that marks clusters desirable.
        max_pixels: pixels k-means is fitted on at most (a regular stride); every kept
            pixel is then assigned to its nearest centre.
        seed: k-means seed.

    Returns:
        :class:`DesirableRegions`, or None when no seed lies below the crop.
    """
    h, w = np.asarray(rgb).shape[:2]
    row0 = min(int(round(float(crop_top_fraction) * h)), h - 1)
    feats = pixel_features(rgb)[row0:]
    flat = feats.reshape(-1, feats.shape[-1])
    mean, std = flat.mean(0), flat.std(0)
    z = (flat - mean) / np.where(std > 0, std, 1.0)
    stride = max(1, int(np.ceil(np.sqrt(flat.shape[0] / max(int(max_pixels), 1)))))
    sample = z.reshape(feats.shape)[::stride, ::stride].reshape(-1, z.shape[1])
    km = KMeans(k=min(int(k), sample.shape[0]), n_init=3, seed=int(seed)).fit(sample)
    lab = np.asarray(km.predict(z)).astype(np.int64).reshape(h - row0, w)
    desirable = np.zeros(km.k, dtype=bool)
    half = int(seed_px) // 2
    for r, c in np.rint(np.asarray(seeds_rc, dtype=np.float64).reshape(-1, 2)).astype(int):
        if not (row0 <= r < h and 0 <= c < w):
            continue
        win = lab[max(r - row0 - half, 0) : r - row0 + half + 1, max(c - half, 0) : c + half + 1]
        desirable[np.unique(win)] = True
    if not desirable.any():
        return None
    counts = np.bincount(lab.ravel(), minlength=km.k)
    sums = np.stack([np.bincount(lab.ravel(), z[:, j], km.k) for j in range(z.shape[1])], 1)
    centres = sums / np.maximum(counts, 1)[:, None]
    target = z[desirable[lab.ravel()]].mean(0)
    distance = np.linalg.norm(centres - target, axis=1)
    distance[desirable] = 0.0
    labels = np.full((h, w), -1, dtype=np.int64)
    labels[row0:] = lab
    regions = np.zeros((len(thresholds), h, w), dtype=bool)
    for i, t in enumerate(thresholds):
        member = desirable | ((distance <= float(t)) & (counts > 0))
        regions[i, row0:] = member[lab]
    return DesirableRegions(labels, desirable, distance, regions, row0)


def region_iou(region: np.ndarray, truth: np.ndarray, valid: np.ndarray) -> float:
    """Intersection over union of two (H, W) bool masks over the ``valid`` pixels (NaN when
    both are empty there)."""
    r, t = region & valid, truth & valid
    union = int((r | t).sum())
    return float((r & t).sum() / union) if union else float("nan")


def patch_pixels(datamodule: Any, split: str, rows: torch.Tensor) -> np.ndarray:
    """(P, 2) float64 pixel (row, column) of the centres of the patches ``rows`` of
    ``split`` in the frame they were cut from (NaN where not in view).

    A data module with a ``patch_pixels(split)`` method ((N, 2) row, column) is asked;
    otherwise each patch's ``center_world`` is projected into its frame with the
    recording's camera (``datamodule.recording_paths``).
    """
    if hasattr(datamodule, "patch_pixels"):
        return np.asarray(datamodule.patch_pixels(split), dtype=np.float64)[rows.numpy()]
    from trav_nets.labels.footprint import project_points
    from trav_nets.recordings import open_recording

    rec_idx = datamodule.split_field(split, "recording")[rows].numpy()
    frames = datamodule.split_field(split, "frame")[rows].numpy()
    centres = datamodule.split_field(split, "center_world")[rows].numpy()
    out = np.full((rows.numel(), 2), np.nan)
    for r in np.unique(rec_idx):
        rec = open_recording(datamodule.recording_paths[int(r)])
        for i in np.unique(frames[rec_idx == r]):
            m = (rec_idx == r) & (frames == i)
            T = rec.T_world_cam(float(rec.frame_times[int(i)]))
            uv = project_points(centres[m], rec.camera, T).uv
            out[m] = uv[:, ::-1]
    return out


def _frame_patches(
    datamodule: Any, rec: int, frame: int
) -> tuple[torch.Tensor, torch.Tensor, np.ndarray] | None:
    """(accel (P, 3, T), distance_m (P,), pixel (row, column) (P, 2)) of every patch of a
    frame, over the data module's splits; None if it has none."""
    accel, dist, px = [], [], []
    for split in SPLITS:
        ds = datamodule.datasets.get(split)
        if ds is None or len(ds.patches) == 0:
            continue
        m = (datamodule.split_field(split, "recording") == rec) & (
            datamodule.split_field(split, "frame") == frame
        )
        rows = torch.nonzero(m).flatten()
        if rows.numel() == 0:
            continue
        accel.append(torch.as_tensor(datamodule.split_field(split, "accel"))[rows].double())
        dist.append(torch.as_tensor(datamodule.split_field(split, "distance_m"))[rows].double())
        px.append(patch_pixels(datamodule, split, rows))
    if not accel:
        return None
    return torch.cat(accel), torch.cat(dist), np.concatenate(px)


def desirable_class(pool: PooledPatches, train: torch.Tensor, k: int) -> int | None:
    """The class with the lowest mean training cost (the smoothest ride), None if no
    training patch has a cost."""
    cost, y = pool.cost[train].double(), pool.y[train]
    ok = torch.isfinite(cost)
    means = [
        float(cost[ok & (y == c)].mean()) if bool((ok & (y == c)).any()) else np.inf
        for c in range(k)
    ]
    return int(np.argmin(means)) if np.isfinite(min(means)) else None


@dataclass
class _FrameResult:
    side: str  # "train" or "test" worlds
    good: int  # the desirable class
    tag: str
    rgb: np.ndarray
    regions: DesirableRegions
    target: np.ndarray
    valid: np.ndarray
    iou: np.ndarray  # (T,)
    seed_iou: float
    seeds_rc: np.ndarray
    seeds_right: float  # share of the seeds truly of the desirable class


def _frame_result(
    ctx: _Context,
    frame: Mapping[str, Any],
    acc: Classifier,
    good: int | None,
    test_worlds: set[str],
) -> _FrameResult | None:
    dm_recs = [str(r) for r in ctx.dm.data["recordings"]]
    if str(frame["recording"]) not in dm_recs:
        return None
    r = dm_recs.index(str(frame["recording"]))
    got = _frame_patches(ctx.dm, r, int(frame["frame"]))
    if got is None:
        return None
    accel, dist, px = got
    pred = acc.proba(fourier_features(accel)).argmax(1).numpy()
    seen = np.isfinite(px).all(1)
    if good is None and seen.any():  # "path": the class of the nearest patch in view
        good = int(pred[seen][np.argmin(dist.numpy()[seen])])
    ok = (pred == good) & seen
    order = np.argsort(dist.numpy()[ok])[: int(ctx.o["kmeans_seeds"])]
    seeds = px[ok][order]
    if seeds.shape[0] == 0:
        return None
    o = ctx.o
    res = desirable_regions(frame["rgb"], seeds, o["kmeans_thresholds"], int(o["kmeans_k"]),
                            float(o["crop_top_fraction"]), int(o["seed_px"]),
                            int(o["kmeans_max_pixels"]), int(o["split_seed"]))  # fmt: skip
    if res is None:
        return None
    truth = np.asarray(frame["truth_class"])
    valid = truth >= 0
    valid[: res.row0] = False
    target = truth == good
    iou = np.array([region_iou(reg, target, valid) for reg in res.regions])
    rc = np.rint(seeds).astype(int)
    inside = (
        (rc[:, 0] >= 0)
        & (rc[:, 0] < truth.shape[0])
        & (rc[:, 1] >= 0)
        & (rc[:, 1] < truth.shape[1])
    )
    right = (
        float(np.mean(truth[rc[inside, 0], rc[inside, 1]] == good))
        if inside.any()
        else float("nan")
    )
    world = str(ctx.dm.data["worlds"][r])
    return _FrameResult(
        "test" if world in test_worlds else "train",
        good,
        f"{frame['recording']}_{int(frame['frame']):05d}",
        np.asarray(frame["rgb"]),
        res,
        target,
        valid,
        iou,
        region_iou(res.seed_region, target, valid),
        seeds,
        right,
    )


def _kmeans_frames(ctx: _Context, acc: Classifier, good: int | None) -> list[_FrameResult]:
    names = [str(w) for w in ctx.dm.data["worlds"]]
    test_worlds = {ctx.pool.worlds[int(w)] for w in torch.unique(ctx.pool.world[ctx.test])}
    if ctx.o["split"] == "datamodule":
        test_worlds = {names[i] for i in ctx.dm.splits.get("test", [])}
    out, seen = [], set()
    for split in SPLITS:
        if not ctx.dm.splits.get(split):
            continue
        for frame in ctx.dm.example_frames(split, int(ctx.o["kmeans_frames"])):
            key = (str(frame["recording"]), int(frame["frame"]))
            if key in seen:
                continue
            seen.add(key)
            res = _frame_result(ctx, frame, acc, good, test_worlds)
            if res is not None:
                out.append(res)
    return out


def _mean_iou(frames: Sequence[_FrameResult], n_t: int) -> np.ndarray:
    if not frames:
        return np.full(n_t, np.nan)
    with np.errstate(all="ignore"):
        return np.nanmean(np.stack([f.iou for f in frames]), axis=0)


def _kmeans(ctx: _Context) -> _Section:
    title = "k-means desirable regions (section 4.2.1, k = 10)"
    if not hasattr(ctx.dm, "example_frames"):
        return _skipped("kmeans", title, "the data module gives no whole frames (example_frames)")
    train = ~ctx.test
    o = ctx.o
    if o["desirable"] not in ("path", "smoothest"):
        raise ValueError(f"seed000.desirable={o['desirable']!r}: expected 'path' or 'smoothest'")
    good = desirable_class(ctx.pool, train, ctx.k) if o["desirable"] == "smoothest" else None
    if o["desirable"] == "smoothest" and good is None:
        return _skipped("kmeans", title, "no training patch has a cost to find the desirable class")
    acc = fit_classifier(ctx.pool.acc[train], ctx.pool.y[train], ctx.k, int(o["n_rounds"]),
                         float(o["softmax_k"]))  # fmt: skip
    frames = _kmeans_frames(ctx, acc, good)
    tests = [f for f in frames if f.side == "test"]
    trains = [f for f in frames if f.side == "train"]
    if not tests:
        return _skipped("kmeans", title, "no test frame with a desirable patch in view")
    thr = [float(t) for t in o["kmeans_thresholds"]]
    iou_train, iou_test = _mean_iou(trains, len(thr)), _mean_iou(tests, len(thr))
    if trains and np.isfinite(iou_train).any():
        best, how = (
            int(np.nanargmax(iou_train)),
            f"the best mean IoU on {len(trains)} training-world frames",
        )
    else:
        best, how = len(thr) // 2, "the middle of the sweep (no training-world frame)"
    seed_iou = float(np.nanmean([f.seed_iou for f in tests]))
    seeds_right = float(np.nanmean([f.seeds_right for f in tests]))
    named = ctx.classes[good] if good is not None else "per frame, the path's"
    counts = {ctx.classes[c]: sum(f.good == c for f in tests) for c in range(ctx.k)}
    figures = {
        "desirable_class": named,
        "test_frames_per_desirable_class": counts,
        "threshold": thr[best],
        "test_frames": len(tests),
        "train_frames": len(trains),
        "iou_seed_clusters": seed_iou,
        "iou_grown": float(iou_test[best]),
        "seeds_of_desirable_class": seeds_right,
        "sweep": {"threshold": thr, "iou_train": iou_train.tolist(), "iou_test": iou_test.tolist()},
    }
    text = _kmeans_text(title, figures, how)
    results = {
        "seed000/kmeans/iou_seed_clusters": seed_iou,
        "seed000/kmeans/iou_grown": float(iou_test[best]),
        "seed000/kmeans/threshold": thr[best],
    }
    fig = _kmeans_figure(tests[:3], best, thr, iou_train, iou_test, ctx.classes)
    return _Section("kmeans", text, figures, results, [("kmeans", fig)])


def _kmeans_text(title: str, f: Mapping[str, Any], how: str) -> str:
    lines = [
        f"## {title}",
        "",
        f"Desirable class: {f['desirable_class']} (test frames per class: "
        f"{f['test_frames_per_desirable_class']}). Per test frame, the nearest patches the "
        "accelerometric classifier puts in that class seed the region; "
        f"{_fmt_pct(100 * f['seeds_of_desirable_class'])} % of those seeds truly are. Threshold "
        f"{f['threshold']:g} (standardised feature units), chosen by {how}.",
        "",
        "The paper gives no figure of merit (its Figure 6 only shows the steps); ours is the "
        "IoU of the region with the desirable class's ground pixels below the crop.",
        "",
        "| region | test frames | mean IoU % |",
        "|---|---|---|",
        f"| desirable clusters (step 4) | {f['test_frames']} | {_fmt_pct(100 * f['iou_seed_clusters'])} |",
        f"| grown (step 7, threshold {f['threshold']:g}) | {f['test_frames']} | {_fmt_pct(100 * f['iou_grown'])} |",
        "",
        "| threshold | mean IoU % (training-world frames) | mean IoU % (test frames) |",
        "|---|---|---|",
    ]
    s = f["sweep"]
    for t, a, b in zip(s["threshold"], s["iou_train"], s["iou_test"]):
        lines.append(f"| {t:g} | {_fmt_pct(100 * a)} | {_fmt_pct(100 * b)} |")
    return "\n".join(lines) + "\n"


def _kmeans_figure(
    frames: Sequence[_FrameResult],
    best: int,
    thr: Sequence[float],
    iou_train: np.ndarray,
    iou_test: np.ndarray,
    classes: Sequence[str],
) -> plt.Figure:
    n = len(frames)
    fig, axes = plt.subplots(n + 1, 3, figsize=(10, 2.6 * (n + 1)), squeeze=False)
    for row, f in zip(axes, frames):
        row[0].imshow(f.rgb)
        row[0].plot(f.seeds_rc[:, 1], f.seeds_rc[:, 0], "y+", ms=10, mew=2)
        row[0].set_title(f"{f.tag}: frame, desirable patches", fontsize=8)
        row[1].imshow(np.ma.masked_less(f.regions.labels, 0), cmap="tab10", vmin=0, vmax=9)
        row[1].set_title("k-means clusters (k = 10)", fontsize=8)
        over = f.rgb.astype(np.float64) / 255.0 * 0.5
        over[..., 1] += 0.5 * f.regions.regions[best]
        over[..., 0] += 0.5 * (f.target & f.valid & ~f.regions.regions[best])
        row[2].imshow(np.clip(over, 0, 1))
        row[2].set_title(f"grown (green), missed {classes[f.good]} (red): IoU {f.iou[best]:.2f}",
                         fontsize=8)  # fmt: skip
        for ax in row:
            ax.axis("off")
    ax = axes[-1][0]
    ax.plot(thr, 100 * iou_train, "o-", label="training-world frames")
    ax.plot(thr, 100 * iou_test, "s-", label="test frames")
    ax.axvline(thr[best], color="grey", ls=":")
    ax.set_xlabel("merge threshold")
    ax.set_ylabel("mean IoU %")
    ax.legend(fontsize=7)
    for ax in axes[-1][1:]:
        ax.axis("off")
    fig.suptitle("seed 000 section 4.2.1: desirable regions", fontsize=9)
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------------- the experiments


def _options(options: Mapping[str, Any] | None, key: str, defaults: Mapping[str, Any]) -> dict:
    given = dict((options or {}).get(key) or {})
    unknown = sorted(set(given) - set(defaults))
    if unknown:
        raise ValueError(f"{key}: unknown option(s) {unknown}; expected some of {sorted(defaults)}")
    return {**defaults, **given}


def write_sections(
    sections: Sequence[Any], out: Path, writer: Any, prefix: str, header: str
) -> dict[str, Any]:
    """Print and write each section's markdown (``<name>.md``), its figures (PNG and
    TensorBoard ``<prefix>/<figure>``) and one ``table.json``; the merged results."""
    out.mkdir(parents=True, exist_ok=True)
    results: dict[str, Any] = {}
    js: dict[str, Any] = {}
    for sec in sections:
        text = f"# {header}\n\n{sec.text}"
        print(text)
        write_text(out / f"{sec.name}.md", text)
        js[sec.name] = sec.json
        results.update(sec.results)
        for name, fig in sec.figures:
            save_figure(fig, out, name, writer, f"{prefix}/{name}")
    write_json(out / "table.json", js)
    return results


def seed000_experiments(
    datamodule: Any,
    options: Mapping[str, Any] | None,
    out: str | Path,
    writer: Any = None,
    model_probs: Mapping[str, torch.Tensor] | None = None,
) -> dict[str, float]:
    """Seed 000's Tables 3-5, re-training and k-means experiments (module docstring).

    Args:
        datamodule: a set-up patch data module (or an object with its attributes).
        options: the evaluate config; ``options["seed000"]`` overrides :data:`DEFAULTS`.
        out: folder; everything is written to ``out/seed000/``.
        writer: a ``torch.utils.tensorboard.SummaryWriter`` or None.
        model_probs: the lead's CNN's probabilities, split name -> (N_split, K) in the order
            of ``datamodule.datasets[split]`` and of ``datamodule.class_names``; the CNN's
            row covers the test patches of its non-training splits.

    Returns:
        flat figures ``seed000/<experiment>/<subset>/<classifier>/acc|bacc`` and
        ``seed000/kmeans/*`` (fractions, not percent).
    """
    o = _options(options, "seed000", DEFAULTS)
    classes = [str(c) for c in datamodule.class_names]
    pool = pool_patches(datamodule, o["max_patches"], int(o["split_seed"]))
    test = _test_mask(pool, o)
    if not bool(test.any()) or bool(test.all()):
        raise ValueError(f"seed000.split={o['split']!r}: the training or the test side is empty")
    ctx = _Context(datamodule, pool, test, classes, o, _lighting_id(datamodule, "uniform"),
                   _lighting_id(datamodule, "nonuniform"), model_probs)  # fmt: skip
    st4, subsets = _table4_settings(ctx)
    sections = [_table3(ctx), _table4(ctx, st4, subsets), _table5(ctx, st4, subsets)]
    sections += [_retrain(ctx), _kmeans(ctx)]
    n_tr, n_te = int((~test).sum()), int(test.sum())
    split = (
        f"{int(torch.unique(pool.world[test]).numel())} of {len(pool.worlds)} worlds held out"
        if o["split"] == "worlds"
        else "the data module's train + val against its test split"
    )
    header = (
        f"Seed 000 on {getattr(datamodule, 'recordings_dir', 'the patch data')}: {n_tr} training "
        f"and {n_te} test patches ({split}); classes {classes}"
    )
    results = write_sections(sections, Path(out) / "seed000", writer, "seed000", header)
    results["seed000/train_patches"] = float(n_tr)
    results["seed000/test_patches"] = float(n_te)
    return results
