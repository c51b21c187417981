"""Sarvadevabhatla's experiments (Tables 3-5, eq. 15 re-training, section 4.2.1) on the patch data.

:func:`sarvadevabhatla_experiments` runs each experiment of Sarvadevabhatla the way the paper does it, on
the patches of a set-up patch data module (:class:`trav_nets.data_modules.PatchDataModule`,
or any object with its attributes: duck-typed, since ``eval`` may not import
``data_modules``):

- **classifiers**: the visual classifier is one-vs-all AdaBoost (eq. 6-8,
  :class:`trav_nets.baselines.AdaBoost`) on the 114 visual features of Table 2
  (:func:`trav_nets.features.sarvadevabhatla_visual_features`); the accelerometric classifier is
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

Everything goes to ``out/sarvadevabhatla/``: ``table3.md``, ``table4.md``, ``table5.md``,
``retrain.md``, ``kmeans.md`` (also printed), one ``table.json``, and a PNG per experiment
(also ``writer.add_figure("sarvadevabhatla/<name>", fig)`` with a TensorBoard writer).

This module runs the experiments and re-exports the public names of their parts:
``sarvadevabhatla_classifiers`` (AdaBoost and the fusion, eq. 6-15), ``sarvadevabhatla_data`` (the pooled
patches and the split by world), ``sarvadevabhatla_tables`` (Tables 3-5), ``sarvadevabhatla_retrain``
(eq. 15's re-training), ``sarvadevabhatla_kmeans`` (section 4.2.1) and ``sarvadevabhatla_report`` (the
paper's numbers, markdown, figures and the written sections).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

from trav_nets.eval.sarvadevabhatla_classifiers import (
    Classifier,
    fit_classifier,
    prior_fusion,
    prior_matrix,
    product_fusion,
    retrain_weights,
)
from trav_nets.eval.sarvadevabhatla_data import (
    SPLITS,
    PooledPatches,
    _Context,
    _test_mask,
    pool_patches,
    world_split,
)
from trav_nets.eval.sarvadevabhatla_kmeans import (
    PIXEL_FEATURES,
    DesirableRegions,
    _kmeans,
    desirable_class,
    desirable_regions,
    patch_pixels,
    pixel_features,
    region_iou,
)
from trav_nets.eval.sarvadevabhatla_report import (
    PAPER_CLASSES,
    PAPER_CODES,
    PAPER_TABLES,
    confusion_block,
    confusion_grid_figure,
    paper_block,
    paper_recall,
    recall_comparison,
    save_figure,
    write_sections,
)

# the sections' private parts stay importable from here, as before the split
from trav_nets.eval.sarvadevabhatla_report import _Section as _Section
from trav_nets.eval.sarvadevabhatla_report import _skipped as _skipped
from trav_nets.eval.sarvadevabhatla_retrain import (
    RETRAIN_SHORT,
    _retrain,
    retrain_visual,
    traversed_split,
)
from trav_nets.eval.sarvadevabhatla_tables import (
    PAPER_NAMES,
    SHORT,
    _table3,
    _table4,
    _table4_settings,
    _table5,
    cv_confusions,
)

#: the settings of :func:`sarvadevabhatla_experiments` (``options["sarvadevabhatla"]`` overrides them)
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


def _lighting_id(datamodule: Any, name: str) -> int | None:
    names = [str(n) for n in datamodule.data.get("lighting_names", [])]
    return names.index(name) if name in names else None


# ---------------------------------------------------------------------- the experiments


def _options(options: Mapping[str, Any] | None, key: str, defaults: Mapping[str, Any]) -> dict:
    given = dict((options or {}).get(key) or {})
    unknown = sorted(set(given) - set(defaults))
    if unknown:
        raise ValueError(f"{key}: unknown option(s) {unknown}; expected some of {sorted(defaults)}")
    return {**defaults, **given}


def sarvadevabhatla_experiments(
    datamodule: Any,
    options: Mapping[str, Any] | None,
    out: str | Path,
    writer: Any = None,
    model_probs: Mapping[str, torch.Tensor] | None = None,
) -> dict[str, float]:
    """Sarvadevabhatla's Tables 3-5, re-training and k-means experiments (module docstring).

    Args:
        datamodule: a set-up patch data module (or an object with its attributes).
        options: the evaluate config; ``options["sarvadevabhatla"]`` overrides :data:`DEFAULTS`.
        out: folder; everything is written to ``out/sarvadevabhatla/``.
        writer: a ``torch.utils.tensorboard.SummaryWriter`` or None.
        model_probs: the lead's CNN's probabilities, split name -> (N_split, K) in the order
            of ``datamodule.datasets[split]`` and of ``datamodule.class_names``; the CNN's
            row covers the test patches of its non-training splits.

    Returns:
        flat figures ``sarvadevabhatla/<experiment>/<subset>/<classifier>/acc|bacc`` and
        ``sarvadevabhatla/kmeans/*`` (fractions, not percent).
    """
    o = _options(options, "sarvadevabhatla", DEFAULTS)
    classes = [str(c) for c in datamodule.class_names]
    pool = pool_patches(datamodule, o["max_patches"], int(o["split_seed"]))
    test = _test_mask(pool, o)
    if not bool(test.any()) or bool(test.all()):
        raise ValueError(
            f"sarvadevabhatla.split={o['split']!r}: the training or the test side is empty"
        )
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
        f"Sarvadevabhatla on {getattr(datamodule, 'recordings_dir', 'the patch data')}: {n_tr} training "
        f"and {n_te} test patches ({split}); classes {classes}"
    )
    results = write_sections(
        sections, Path(out) / "sarvadevabhatla", writer, "sarvadevabhatla", header
    )
    results["sarvadevabhatla/train_patches"] = float(n_tr)
    results["sarvadevabhatla/test_patches"] = float(n_te)
    return results


__all__ = [
    "Classifier",
    "DEFAULTS",
    "DesirableRegions",
    "PAPER_CLASSES",
    "PAPER_CODES",
    "PAPER_NAMES",
    "PAPER_TABLES",
    "PIXEL_FEATURES",
    "PooledPatches",
    "RETRAIN_SHORT",
    "SHORT",
    "SPLITS",
    "confusion_block",
    "confusion_grid_figure",
    "cv_confusions",
    "desirable_class",
    "desirable_regions",
    "fit_classifier",
    "paper_block",
    "paper_recall",
    "patch_pixels",
    "pixel_features",
    "pool_patches",
    "prior_fusion",
    "prior_matrix",
    "product_fusion",
    "recall_comparison",
    "region_iou",
    "retrain_visual",
    "retrain_weights",
    "save_figure",
    "sarvadevabhatla_experiments",
    "traversed_split",
    "world_split",
    "write_sections",
]
