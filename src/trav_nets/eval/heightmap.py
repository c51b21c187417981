"""The heightmap family's evaluation: Table 5, ROC / confusion / patch figures, oriented maps.

:func:`evaluate_heightmap` is what ``evaluate.py`` runs for a heightmap model (registered
in :data:`trav_nets.eval.EVALUATIONS`). It receives a prediction function (an eager or
exported predictor: (N, 1, S, S) heights -> (N,) probabilities), the set-up data module
(or None when only heightmap images are evaluated), the evaluation options and the
output folder, and writes everything there.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import torch

from trav_nets.atomic import write_json, write_text
from trav_nets.eval.compare import (
    compare_on_statistics,
    cross_validate_statistics,
    table_markdown,
)
from trav_nets.eval.directions import evaluate_directions
from trav_nets.eval.figures import confusion_figure, patch_grid_figure, roc_figure
from trav_nets.eval.metrics import binary_metrics
from trav_nets.features import heightmap_stats
from trav_nets.features.heightmap import heightmap_stats_grey
from trav_nets.maps import oriented_traversability_maps
from trav_nets.maps.heightmap_io import load_heightmap_image
from trav_nets.maps.render import save_map_outputs

log = logging.getLogger(__name__)

Predict = Callable[[torch.Tensor], torch.Tensor]


@torch.no_grad()
def predict_batched(predict: Predict, x: torch.Tensor, batch: int = 1024) -> torch.Tensor:
    """(N,) probabilities of (N, 1, S, S) patches, ``batch`` patches at a time."""
    if not len(x):
        return torch.zeros(0)
    return torch.cat([predict(x[a : a + batch]) for a in range(0, len(x), batch)])


def perturb_heights(
    heights: torch.Tensor, quantise_m: float = 0.0, noise_m: float = 0.0, seed: int = 0
) -> torch.Tensor:
    """Test patches as a real elevation map would give them: noisy and/or quantised.

    Args:
        heights: (N, 1, S, S) float32 patches, metres.
        quantise_m: height step of the map (e.g. 3 m / 255 = 1.2 cm for an 8-bit map of a
            3 m range); each patch gets a random datum in [0, step) first, as a map's
            quantisation grid does not line up with a patch's centre height. 0: none.
        noise_m: standard deviation of independent Gaussian height noise. 0: none.
        seed: generator seed (the same perturbation for every model evaluated).

    Returns:
        (N, 1, S, S) float32 perturbed patches.
    """
    g = torch.Generator().manual_seed(int(seed))
    x = heights.float()
    if noise_m > 0:
        x = x + noise_m * torch.randn(x.shape, generator=g)
    if quantise_m > 0:
        datum = torch.rand(x.shape[0], 1, 1, 1, generator=g) * quantise_m
        x = torch.round((x + datum) / quantise_m) * quantise_m - datum
    return x


FEATURES = ("relative", "thesis")


def split_statistics(
    datamodule: Any, split: str, x: torch.Tensor, features: str = "relative"
) -> np.ndarray:
    """(N, 6) float64 statistics of the patches ``x`` of ``split`` for Table 5.

    ``features="relative"``: :func:`heightmap_stats` of the centred patches, the models' own
    input. ``"thesis"``: Table 4's units (:func:`heightmap_stats_grey`: grey levels of the
    run's map, absolute mean, gradients per map pixel); needs a data set that keeps each
    patch's level and map range (``data=heightmap_manta_thesis``).
    """
    res = float(datamodule.hparams.patch_resolution_m)
    if features == "relative":
        return heightmap_stats(x, res).double().numpy()
    if features != "thesis":
        raise ValueError(f"compare_features={features!r}: expected one of {list(FEATURES)}")
    try:
        level = datamodule.split_field(split, "level_m")
        lo_hi = datamodule.split_field(split, "map_range_m")
        map_res = datamodule.split_field(split, "map_resolution_m")
    except KeyError as e:
        raise ValueError(
            f"compare_features=thesis: {e.args[0]}; the thesis's grey-level statistics need "
            "absolute heights and map ranges (data=heightmap_manta_thesis keeps them)"
        ) from None
    if not torch.allclose(map_res, map_res[:1]):
        raise ValueError("compare_features=thesis: the maps of this split differ in resolution")
    absolute = x.double() + level.double().reshape(-1, 1, 1, 1)
    stats = heightmap_stats_grey(
        absolute, res, lo_hi[:, 0].double(), lo_hi[:, 1].double(), float(map_res[0])
    )
    return stats.numpy()


def _table(
    name: str,
    results: dict[str, Any],
    datamodule: Any,
    x_test: torch.Tensor,
    y_test: torch.Tensor,
    options: Mapping[str, Any],
) -> dict[str, dict[str, float]]:
    """The Manta thesis's Table 5: the model's row, then the methods on the six statistics."""
    rows = {name: {k: results[f"test/{k}"] for k in ("auc", "acc", "bacc")}}
    train = datamodule.datasets.get("train")
    if options.get("compare", True) and train is not None and len(train) > 0:
        features = str(options.get("compare_features", "relative"))
        rows.update(
            compare_on_statistics(
                split_statistics(datamodule, "train", train.patches.float(), features),
                train.labels.numpy(),
                split_statistics(datamodule, "test", x_test, features),
                y_test.numpy(),
                int(options.get("compare_max_train", 5000)),
                int(options.get("seed", 0)),
                str(options.get("compare_scaling", "standard")),
            )
        )
    return rows


def _resubstitution_table(
    datamodule: Any, options: Mapping[str, Any]
) -> dict[str, dict[str, float]]:
    """Every method trained on (up to ``compare_max_train`` of) the training split and tested
    on the whole training split: what a protocol without a separate test set would report."""
    features = str(options.get("compare_features", "relative"))
    train = datamodule.datasets["train"]
    X = split_statistics(datamodule, "train", train.patches.float(), features)
    y = train.labels.numpy()
    return compare_on_statistics(
        X,
        y,
        X,
        y,
        int(options.get("compare_max_train", 5000)),
        int(options.get("seed", 0)),
        str(options.get("compare_scaling", "standard")),
    )


def _cv_table(datamodule: Any, options: Mapping[str, Any]) -> dict[str, dict[str, float]]:
    """The thesis's cross-validation over every sample of every split (worlds ignored)."""
    features = str(options.get("compare_features", "relative"))
    parts = [
        (split_statistics(datamodule, s, ds.patches.float(), features), ds.labels.numpy())
        for s, ds in datamodule.datasets.items()
        if len(ds) > 0
    ]
    X = np.concatenate([p[0] for p in parts])
    y = np.concatenate([p[1] for p in parts])
    return cross_validate_statistics(
        X,
        y,
        int(options["compare_cv_folds"]),
        int(options.get("compare_max_train", 5000)),
        int(options.get("seed", 0)),
        str(options.get("compare_scaling", "standard")),
    )


def _figures(
    out: Path, curves: dict, p: torch.Tensor, x: torch.Tensor, y: torch.Tensor, res: float
) -> None:
    for fname, fig in (
        ("roc.png", roc_figure(curves)),
        ("confusion.png", confusion_figure(p, y)),
        ("patches.png", patch_grid_figure(x[:24], y[:24], p[:24], resolution_m=res)),
    ):
        fig.savefig(out / fname, dpi=110, bbox_inches="tight")
        plt.close(fig)


def evaluate_test_split(
    predict: Predict,
    datamodule: Any,
    options: Mapping[str, Any],
    out: Path,
    name: str,
    results: dict[str, Any],
    meta: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Metrics (unless ``results`` has them), Table 5, figures and maps of the test split.

    ``options.perturb`` (``quantise_m``, ``noise_m``) evaluates on perturbed test patches
    (:func:`perturb_heights`); the metrics, the model's row and every Table 5 row then
    come from those patches (the methods are still trained on clean training patches).
    """
    test = datamodule.datasets["test"]
    x_test, y_test = test.patches.float(), test.labels
    perturb = dict(options.get("perturb") or {})
    q, sigma = float(perturb.get("quantise_m") or 0.0), float(perturb.get("noise_m") or 0.0)
    if q > 0 or sigma > 0:
        x_test = perturb_heights(x_test, q, sigma, int(options.get("seed", 0)))
        results = {k: v for k, v in results.items() if not k.startswith("test/")}
        results["perturb"] = {"quantise_m": q, "noise_m": sigma}
    p_test = predict_batched(predict, x_test)
    if "test/auc" not in results:
        results.update(binary_metrics(p_test, y_test, prefix="test/"))
    results["data"] = datamodule.summary()
    rows = _table(name, results, datamodule, x_test, y_test, options)
    n_rec = len(datamodule.splits["test"])
    md = table_markdown(
        rows, f"Table 5 on held-out recordings ({len(y_test)} test patches, {n_rec} recordings)"
    )
    tables = {"held_out": rows}
    if int(options.get("compare_cv_folds", 0) or 0) > 0 and options.get("compare", True):
        cv = _cv_table(datamodule, options)
        k = int(options["compare_cv_folds"])
        n_all = sum(len(ds) for ds in datamodule.datasets.values())
        md += "\n" + table_markdown(
            cv, f"Table 5 by {k}-fold cross-validation over all {n_all} samples (worlds ignored)"
        )
        tables["cross_validation"] = cv
        results["table_cv"] = cv
    if options.get("compare_resubstitution", False) and options.get("compare", True):
        resub = _resubstitution_table(datamodule, options)
        md += "\n" + table_markdown(
            resub,
            "Table 5 tested on its own training data (resubstitution: a diagnostic, not a result)",
        )
        tables["resubstitution"] = resub
    setting = (
        f"statistics: {options.get('compare_features', 'relative')}, "
        f"scaling: {options.get('compare_scaling', 'standard')}"
    )
    md += f"\n({setting})\n"
    write_text(out / "table.md", md)
    write_json(out / "table.json", tables)
    results["table"] = rows
    print(md)
    res = float(datamodule.hparams.patch_resolution_m)
    _figures(out, {name.split(" [")[0]: (p_test, y_test)}, p_test, x_test, y_test, res)
    headings = int(options.get("headings", 8))
    for i, rec in enumerate(datamodule.split_recordings("test")[: int(options.get("maps", 1))]):
        heights, res_m, origin = datamodule.heightmap("test", i)
        maps = oriented_traversability_maps(predict, heights, res_m, origin, headings, meta=meta)
        save_map_outputs(heights, res_m, origin, maps, out / "maps", rec)
    return results


def evaluate_heightmap_images(
    predict: Predict, hm: Mapping[str, Any], headings: int, out: Path, meta: dict | None
) -> dict[str, Any]:
    """Oriented maps of a heightmap PNG or a folder of them (``hm``: path, size_m, height_range_m)."""
    path = Path(hm["path"])
    paths = sorted(path.glob("*.png")) if path.is_dir() else [path]
    found: dict[str, Any] = {}
    for p in paths:
        heights, res = load_heightmap_image(p, hm.get("size_m"), hm.get("height_range_m"))
        maps = oriented_traversability_maps(predict, heights, res, (0.0, 0.0), headings, meta=meta)
        files = save_map_outputs(heights, res, (0.0, 0.0), maps, out / "maps", p.stem)
        known = maps.minimum[np.isfinite(maps.minimum)]  # NaN: too close to the map edge
        frac = float((known >= 0.5).mean()) if known.size else float("nan")
        found[p.name] = {
            "resolution_m": res,
            "traversable_fraction_min": frac,
            "files": [str(f) for f in files],
        }
        print(
            f"{p.name}: {heights.shape[1]}x{heights.shape[0]} cells at {res:.4f} m; "
            f"{frac:.1%} traversable in every heading -> {files[1]}"
        )
    return found


def evaluate_heightmap(
    predict: Predict,
    datamodule: Any | None,
    options: Mapping[str, Any],
    out: Path,
    name: str,
    results: dict[str, Any],
    meta: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Everything ``evaluate.py`` writes for a heightmap model; returns the updated results.

    Args:
        predict: (N, 1, S, S) float32 heights -> (N,) probabilities.
        datamodule: the set-up heightmap data module, or None (heightmap images only).
        options: evaluate.yaml's keys: compare, compare_max_train, seed, maps, headings,
            heightmap {path, size_m, height_range_m}, directions {worlds, seed, cell_m,
            headings}.
        out: output folder.
        name: the model's row name in Table 5.
        results: metrics known so far (a checkpoint's ``trainer.test`` metrics).
        meta: the predictor's meta.json (patch geometry when ``predict`` has none).
    """
    if datamodule is not None:
        results = evaluate_test_split(predict, datamodule, options, out, name, results, meta)
    hm = options.get("heightmap") or {}
    if hm.get("path"):
        headings = int(options.get("headings", 8))
        results["heightmaps"] = evaluate_heightmap_images(predict, hm, headings, out, meta)
    labels_meta = meta or (datamodule.predictor_meta() if datamodule is not None else None)
    directions = evaluate_directions(predict, options.get("directions") or {}, out, labels_meta)
    if directions:
        results["directions"] = directions
    return results
