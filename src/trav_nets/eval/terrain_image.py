"""The terrain_image family's evaluation: vibration cost and terrain class of ground patches,
and whole frames with the predictions over them.

:func:`evaluate_terrain_image` is what ``evaluate.py`` runs for a terrain_image model
(registered in :data:`trav_nets.eval.EVALUATIONS`). The model is a dense predictor
(``(N, 3, H, W)`` uint8 frames -> ``(probs (N, K, H, W), cost (N, 1, H, W))``); a patch's
cost is the mean over its pixels, and so are its class probabilities, or they are read at
its centre pixel when the net was trained that way (meta.json ``class_pool: centre``). On
the test split of the set-up patch data module:

- the cost's RMSE, MAE and Pearson r, overall and per terrain class, per lighting and per
  camera-distance bin (:data:`DISTANCE_BINS_M`);
- with classes learned (meta.json ``classes_learned``): accuracy, balanced accuracy, macro
  F1 and the confusion matrix in Sarvadevabhatla's form (rows = true class, percent), and where
  the recordings have a class map the accuracy on pure and on mixed patches, per lighting
  too (:func:`purity_groups`);
- reference rows (``compare``): the training split's mean cost (what a model that sees
  nothing scores) and :func:`reference_rows` (the papers' learners on their features);
- ``frames/<recording>_<frame>.png``: test frames with the predicted classes and cost over
  them beside the true classes (``frames``: how many); with classes learned, the per-pixel
  accuracy of the dense predictor over the ground pixels of ``pixel_frames`` test frames
  (:func:`frame_pixel_figures`);
- ``papers=[sarvadevabhatla, tnud]``: the papers' experiments on the same data with the model's
  row beside theirs (:func:`paper_experiments`).

Everything goes to ``out``: ``table.md`` / ``table.json``, ``confusion.png``, the frames,
and ``predictions.csv``: one row per test patch with where and how it was seen, its label,
class purity and measured cost, and each method's class, class probabilities and cost
(:func:`predictions_csv`), for error analysis outside this module.
"""

from __future__ import annotations

import csv
import io
import json
import logging
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import torch

from trav_nets.atomic import write_json, write_text
from trav_nets.eval.figures import class_confusion_figure, terrain_frame_figure
from trav_nets.eval.metrics import confusion_counts, confusion_percent, multiclass_metrics
from trav_nets.eval.sarvadevabhatla import sarvadevabhatla_experiments
from trav_nets.eval.tnud import tnud_experiments
from trav_nets.nets.patch_cnn import crop_margin

log = logging.getLogger(__name__)

#: camera-distance bins of the per-distance figures, m
DISTANCE_BINS_M = (1.0, 2.0, 3.0, 4.0, 6.0)

Predict = Callable[[torch.Tensor], tuple[torch.Tensor, torch.Tensor]]


#: how a patch's class probabilities are read from the dense predictor's maps (a net trained
#: with PatchCNN ``class_pool="centre"`` is read at the centre, any other at the mean)
DENSE_CLASS_POOLS = ("mean", "centre")


def patch_predictions(
    predict: Predict,
    patches: torch.Tensor,
    batch: int = 256,
    class_pool: str = "mean",
    margin_px: int = 0,
) -> tuple[torch.Tensor, torch.Tensor]:
    """(probs (N, K), cost (N,)) of (N, 3, S, S') uint8 patches: the dense cost's mean over
    each patch's pixels, and the class probabilities' mean (``class_pool="mean"``) or their
    value at the patch's centre pixel (``"centre"``: ``((S - 1) / 2, (S' - 1) / 2)``, the mean
    of the central 2 x 2 pixels of an even side).

    With ``margin_px`` = m > 0 the patches come with m pixels of the ground around them
    (``PatchDataset.images``): the predictor sees the whole image and only the patch's own
    pixels are read (:func:`trav_nets.nets.patch_cnn.crop_margin`)."""
    if class_pool not in DENSE_CLASS_POOLS:
        raise ValueError(f"class_pool={class_pool!r}: expected one of {list(DENSE_CLASS_POOLS)}")
    probs, costs = [], []
    with torch.no_grad():
        for i in range(0, patches.shape[0], batch):
            p, c = predict(patches[i : i + batch])
            p, c = crop_margin(p, margin_px), crop_margin(c, margin_px)
            if class_pool == "centre":
                h, w = p.shape[-2:]
                rows = slice((h - 1) // 2, h // 2 + 1)
                cols = slice((w - 1) // 2, w // 2 + 1)
                probs.append(p[..., rows, cols].mean(dim=(2, 3)).float())
            else:
                probs.append(p.mean(dim=(2, 3)).float())
            costs.append(c.mean(dim=(1, 2, 3)).float())
    if not probs:
        return torch.zeros(0, 0), torch.zeros(0)
    return torch.cat(probs), torch.cat(costs)


def cost_figures(pred: torch.Tensor, target: torch.Tensor) -> dict[str, float]:
    """``rmse``, ``mae``, ``r`` (Pearson) and ``n`` of (N,) predicted against true costs."""
    ok = torch.isfinite(target)
    p, t = pred[ok].double(), target[ok].double()
    n = int(p.numel())
    if n == 0:
        return {"rmse": float("nan"), "mae": float("nan"), "r": float("nan"), "n": 0}
    r = (
        float(torch.corrcoef(torch.stack([p, t]))[0, 1])
        if n >= 2 and float(p.std()) > 0 and float(t.std()) > 0
        else float("nan")
    )
    return {
        "rmse": float(torch.sqrt(torch.mean((p - t) ** 2))),
        "mae": float(torch.mean(torch.abs(p - t))),
        "r": r,
        "n": n,
    }


def grouped_cost_figures(
    pred: torch.Tensor, target: torch.Tensor, groups: torch.Tensor, names: Sequence[str]
) -> dict[str, dict[str, float]]:
    """:func:`cost_figures` of each group ``g`` (``groups == g``, named ``names[g]``)."""
    return {
        str(name): cost_figures(pred[groups == g], target[groups == g])
        for g, name in enumerate(names)
        if bool((groups == g).any())
    }


def distance_groups(distance_m: torch.Tensor) -> tuple[torch.Tensor, list[str]]:
    """Bin index (-1 outside) of each distance, and the bins' names."""
    edges = torch.as_tensor(DISTANCE_BINS_M, dtype=torch.float64)
    idx = torch.bucketize(distance_m.double(), edges, right=True) - 1
    idx = torch.where((idx >= 0) & (idx < len(edges) - 1), idx, torch.full_like(idx, -1))
    names = [f"{a:g}-{b:g} m" for a, b in zip(DISTANCE_BINS_M[:-1], DISTANCE_BINS_M[1:])]
    return idx, names


def reference_rows(
    datamodule: Any, options: Mapping[str, Any]
) -> dict[str, tuple[torch.Tensor | None, torch.Tensor | None]]:
    """Test predictions of the reference methods fitted on the training split:
    ``{name: (probs (N, K) or None, cost (N,) or None)}``.

    The training split's mean cost (every test patch predicted at it); none without a
    training split (a test-only folder).
    """
    train_cost = datamodule.train_costs()
    if train_cost.numel() == 0:  # a test-only folder (recordings_dir=...): nothing to fit
        return {}
    test = datamodule.datasets["test"]
    return {"training mean cost": (None, torch.full((len(test),), float(train_cost.mean())))}


def _fmt(v: float) -> str:
    return "-" if v is None or not np.isfinite(v) else f"{v:.4g}"


def _cost_table(rows: Mapping[str, Mapping[str, float]], unit: str) -> str:
    lines = [f"| method | RMSE ({unit}) | MAE | r | patches |", "|---|---|---|---|---|"]
    for name, f in rows.items():
        lines.append(
            f"| {name} | {_fmt(f['rmse'])} | {_fmt(f['mae'])} | {_fmt(f['r'])} | {f['n']} |"
        )
    return "\n".join(lines) + "\n"


def _grouped_table(rows: Mapping[str, Mapping[str, Mapping[str, float]]], what: str) -> str:
    groups = list(dict.fromkeys(g for r in rows.values() for g in r))
    lines = ["| method | " + " | ".join(f"{what} {g}" for g in groups) + " |"]
    lines.append("|---|" + "---|" * len(groups))
    for name, r in rows.items():
        cells = [_fmt(r[g]["rmse"]) if g in r else "-" for g in groups]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _class_table(rows: Mapping[str, Mapping[str, float]], classes: Sequence[str]) -> str:
    lines = ["| method | acc | bacc | F1 | " + " | ".join(f"recall {c}" for c in classes) + " |"]
    lines.append("|---|---|---|---|" + "---|" * len(classes))
    for name, f in rows.items():
        # a class without test patches has no recall ("-"), not a recall of 0
        rec = [
            _fmt(f.get(f"recall/{c}", float("nan")) if f.get(f"support/{c}", 1) else None)
            for c in classes
        ]
        lines.append(
            f"| {name} | {_fmt(f['acc'])} | {_fmt(f['bacc'])} | {_fmt(f['f1'])} | "
            + " | ".join(rec)
            + " |"
        )
    return "\n".join(lines) + "\n"


def _grouped_class_table(
    rows: Mapping[str, Mapping[str, Mapping[str, float]]], counts: bool = False
) -> str:
    """Accuracy / balanced accuracy of each method (row) in each group (column), with the
    group's patch count (``n``) after them when ``counts``."""
    lights = list(dict.fromkeys(g for r in rows.values() for g in r))
    lines = ["| method | " + " | ".join(lights) + " |", "|---|" + "---|" * len(lights)]
    for name, r in rows.items():
        cells = [
            f"{_fmt(r[g]['acc'])} / {_fmt(r[g]['bacc'])}" + (f" ({r[g]['n']})" if counts else "")
            if g in r
            else "-"
            for g in lights
        ]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _confusion_markdown(cm: torch.Tensor, classes: Sequence[str], name: str) -> str:
    pct = confusion_percent(cm)
    lines = [f"**{name}** (rows = true class, % of the row)", ""]
    lines.append("| true \\ predicted | " + " | ".join(classes) + " |")
    lines.append("|---|" + "---|" * len(classes))
    for i, c in enumerate(classes):
        if int(cm[i].sum()) == 0:  # no test patches of the class
            lines.append(f"| {c} | " + " | ".join("-" for _ in classes) + " |")
            continue
        lines.append(f"| {c} | " + " | ".join(f"{float(v):.1f}" for v in pct[i]) + " |")
    return "\n".join(lines) + "\n"


def frame_figures(
    predict: Predict,
    datamodule: Any,
    classes: Sequence[str],
    n: int,
    out: Path | None,
    name: str,
    show_classes: bool,
    cost_unit: str,
) -> list[tuple[str, plt.Figure]]:
    """Test frames with the predictions over them (saved in ``out/frames`` when given)."""
    figs = []
    for ex in datamodule.example_frames("test", n):
        x = torch.from_numpy(np.ascontiguousarray(ex["rgb"].transpose(2, 0, 1)))[None]
        with torch.no_grad():
            probs, cost = predict(x)
        fig = terrain_frame_figure(
            ex["rgb"],
            probs[0].numpy(),
            cost[0, 0].numpy(),
            list(classes),
            truth_class=ex["truth_class"],
            ground=ex["ground"],
            cost_unit=cost_unit,
            title=f"{name}: {ex['recording']} frame {ex['frame']}",
            show_classes=show_classes,
        )
        tag = f"{ex['recording']}_{ex['frame']:06d}"
        if out is not None:
            (out / "frames").mkdir(parents=True, exist_ok=True)
            fig.savefig(out / "frames" / f"{tag}.png", dpi=100)
        figs.append((tag, fig))
    return figs


def frame_pixel_figures(
    predict: Predict, datamodule: Any, classes: Sequence[str], n: int
) -> dict[str, float]:
    """Per-pixel class figures of the dense predictor on ``n`` whole test frames: accuracy,
    balanced accuracy and each class's recall (``pixel_recall/<class>``, of the classes
    present) and pixel count (``pixel_support/<class>``) over the pixels that see ground of
    a known class (depth and the simulator's class map,
    :meth:`PatchDataModule.example_frames`), and their count."""
    k = len(classes)
    cm = torch.zeros(k, k, dtype=torch.int64)
    for ex in datamodule.example_frames("test", n):
        if ex["ground"] is None:
            continue
        x = torch.from_numpy(np.ascontiguousarray(ex["rgb"].transpose(2, 0, 1)))[None]
        with torch.no_grad():
            pred = predict(x)[0][0].argmax(0)
        truth = torch.from_numpy(ex["truth_class"])
        m = torch.from_numpy(ex["ground"]) & (truth >= 0)
        cm += confusion_counts(pred[m], truth[m], k)
    total = int(cm.sum())
    if total == 0:
        return {}
    support = cm.sum(1)
    recall = cm.diagonal()[support > 0].double() / support[support > 0]
    out = {
        "pixel_acc": float(cm.diagonal().sum()) / total,
        "pixel_bacc": float(recall.mean()),
        "pixels": float(total),
    }
    for i, c in enumerate(classes):
        out[f"pixel_support/{c}"] = float(support[i])
        if support[i] > 0:
            out[f"pixel_recall/{c}"] = float(cm[i, i]) / float(support[i])
    return out


def _readers(
    predict: Predict, meta: Mapping[str, Any], datamodule: Any, options: Mapping[str, Any]
) -> tuple[Predict, Predict, Predict | None]:
    """What reads the test patches, what reads whole frames, and (when the frames are read
    distance-matched) the plain x1 reading of frames to compare with.

    A predictor exported distance-matched (meta.json ``frame_scales``) reads frames in its
    forward and patches in ``unscaled``; ``frame_factors`` (an eager predictor, i.e. a
    checkpoint) matches it to the camera of the test recordings here."""
    factors = options.get("frame_factors")
    matched = meta.get("frame_scales")
    if matched:
        if factors is not None:
            raise ValueError(
                f"evaluate.py frame_factors={factors}: the predictor is already "
                "distance-matched (meta.json frame_scales); leave frame_factors out"
            )
        unscaled = getattr(predict, "unscaled", None)
        if unscaled is None:
            size = "x".join(str(v) for v in matched.get("frame_size", []))
            raise ValueError(
                f"evaluate.py: the predictor is distance-matched to {size} frames (meta.json "
                "frame_scales) and has no unscaled() to read patches with (a .pt2 holds only "
                "forward); evaluate its .ts or its checkpoint"
            )
        return unscaled, predict, unscaled
    if factors is None:
        return predict, predict, None
    if not hasattr(predict, "matched_to"):
        raise ValueError(
            f"evaluate.py frame_factors={factors}: only the dense predictor of a patch net's "
            "checkpoint (ckpt_path=) is read distance-matched here; an exported predictor is "
            "matched when exported (export.py frame_factors=), a patch baseline not at all"
        )
    frames = predict.matched_to(datamodule.recordings_dir, factors, "data.recordings_dir")
    return predict, frames, predict


def _pixel_text(pixels: Mapping[str, float], classes: Sequence[str], what: str, n: int) -> str:
    return (
        f"\n## Whole test frames, pixel by pixel, {what} ({int(pixels['pixels'])} ground "
        f"pixels of known class in up to {n} frames)\n\naccuracy {pixels['pixel_acc']:.4f}, "
        f"balanced accuracy {pixels['pixel_bacc']:.4f}\n\n"
        "| class | pixels | recall |\n|---|---|---|\n"
        + "".join(
            f"| {c} | {int(pixels[f'pixel_support/{c}'])} | {pixels[f'pixel_recall/{c}']:.4f} |\n"
            for c in classes
            if f"pixel_recall/{c}" in pixels
        )
    )


def _pixel_section(
    read_frames: Predict,
    read_x1: Predict | None,
    datamodule: Any,
    classes: Sequence[str],
    n: int,
    results: dict[str, Any],
) -> str:
    """:func:`frame_pixel_figures` of the frames as the predictor reads them
    (``test/frames/*``) and, when that is distance-matched, read as they are
    (``test/frames_x1/*``); their sections of table.md."""
    text = ""
    readers = [("test/frames", read_frames, "read as they are")]
    if read_x1 is not None:
        readers = [
            ("test/frames", read_frames, "read distance-matched"),
            ("test/frames_x1", read_x1, "read as they are (x1)"),
        ]
    for prefix, read, what in readers:
        pixels = frame_pixel_figures(read, datamodule, classes, n)
        results.update({f"{prefix}/{k}": v for k, v in pixels.items()})
        if pixels:
            text += _pixel_text(pixels, classes, what, n)
    return text


def _predictor_meta(predict: Predict, meta: Mapping[str, Any] | None) -> dict[str, Any]:
    """meta.json of a loaded predictor, or an eager one's contract and task fields."""
    if meta:
        return dict(meta)
    text = getattr(predict, "meta", lambda: "{}")()
    contract = getattr(predict, "contract", dict)()
    return {**contract, **(json.loads(text) if isinstance(text, str) else dict(text))}


def purity_of_test_patches(datamodule: Any) -> torch.Tensor:
    """(N,) class purity of the test patches (:meth:`PatchDataModule.class_purity`); NaN
    throughout for a data module without one."""
    if hasattr(datamodule, "class_purity"):
        return datamodule.class_purity("test")
    return torch.full((len(datamodule.datasets["test"]),), float("nan"), dtype=torch.float64)


def purity_groups(
    purity: torch.Tensor, light: torch.Tensor, lights: Sequence[str]
) -> dict[str, torch.Tensor]:
    """Masks of the test patches by class purity (``purity`` (N,), NaN where unknown):
    ``pure`` (the patch's whole ground of its label's class) and ``mixed``, each also per
    lighting (``pure/<lighting>``; ``light`` (N,) indexes ``lights``); {} where the data
    hold no class map (no purity known)."""
    if not bool(torch.isfinite(purity).any()):
        return {}
    out = {}
    for name, m in (("pure", purity >= 1.0), ("mixed", purity < 1.0)):
        out[name] = m
        for i, lt in enumerate(lights):
            out[f"{name}/{lt}"] = m & (light == i)
    return out


def predictions_csv(
    methods: Mapping[str, tuple[torch.Tensor | None, torch.Tensor | None]],
    datamodule: Any,
    classes: Sequence[str],
    purity: torch.Tensor,
) -> str:
    """The test patches as CSV text, one row each, in the test split's order.

    Columns: ``recording``, ``frame`` (index in its camera stream), ``t_frame`` (s),
    ``lighting``, ``distance_m`` (camera to patch centre), ``centre_x``, ``centre_y``
    (world, m), ``heading_rad``, ``speed_m_s``, ``class`` (the label's name; empty where
    unknown), ``purity`` (:func:`purity_of_test_patches`; empty without a class map) and
    ``cost`` (measured); then for each method ``<name>/class`` and ``<name>/p_<class>``
    (where it has class probabilities) and ``<name>/cost`` (where it predicts a cost).
    ``methods`` is ``{name: (probs (N, K) or None, cost (N,) or None)}``.
    """
    test = datamodule.datasets["test"]

    def field(key: str) -> np.ndarray:
        return datamodule.split_field("test", key).numpy()

    names, lights = datamodule.data["recordings"], datamodule.data["lighting_names"]
    centre = field("center_world")
    cols: dict[str, list] = {
        "recording": [names[i] for i in field("recording")],
        "frame": field("frame").tolist(),
        "t_frame": field("t_frame").tolist(),
        "lighting": [lights[i] for i in field("lighting")],
        "distance_m": field("distance_m").tolist(),
        "centre_x": centre[:, 0].tolist(),
        "centre_y": centre[:, 1].tolist(),
        "heading_rad": field("heading_rad").tolist(),
        "speed_m_s": field("speed_m_s").tolist(),
        "class": [classes[i] if i >= 0 else "" for i in test.classes.tolist()],
        "purity": purity.tolist(),
        "cost": test.cost.tolist(),
    }
    for name, (p, c) in methods.items():
        if p is not None:
            cols[f"{name}/class"] = [classes[i] for i in p.argmax(1).tolist()]
            for k, cls in enumerate(classes):
                cols[f"{name}/p_{cls}"] = p[:, k].tolist()
        if c is not None:
            cols[f"{name}/cost"] = c.tolist()

    def cell(v: Any) -> str:
        if isinstance(v, float):
            return "" if not np.isfinite(v) else f"{v:.7g}"
        return str(v)

    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(cols)
    writer.writerows([cell(v) for v in row] for row in zip(*cols.values(), strict=True))
    return buf.getvalue()


def _method_figures(
    methods: Mapping[str, tuple[torch.Tensor | None, torch.Tensor | None]],
    datamodule: Any,
    classes: Sequence[str],
    purity: torch.Tensor,
) -> dict[str, dict]:
    """Cost rows, per-group cost rows, class rows, class rows per lighting and per class
    purity (:func:`purity_groups` of ``purity``) and confusion counts of each method's test
    predictions ``{name: (probs or None, cost or None)}``."""
    test = datamodule.datasets["test"]
    target, y = test.cost, test.classes
    lights = datamodule.data["lighting_names"]
    light = datamodule.split_field("test", "lighting")
    dist_idx, dist_names = distance_groups(datamodule.split_field("test", "distance_m"))
    known = y >= 0
    k = len(classes)
    out: dict[str, dict] = {"cost": {}, "class": {}, "lighting": {}, "distance": {}}
    out.update(classes={}, class_by_lighting={}, class_by_purity={}, confusion={})
    learned = any(p is not None for p, _ in methods.values())
    purity_masks = purity_groups(purity, light, lights) if learned else {}
    for n, (p, c) in methods.items():
        if c is not None:
            out["cost"][n] = cost_figures(c, target)
            out["class"][n] = grouped_cost_figures(c, target, y, classes)
            out["lighting"][n] = grouped_cost_figures(c, target, light, lights)
            out["distance"][n] = grouped_cost_figures(c, target, dist_idx, dist_names)
        if p is None or not bool(known.any()):
            continue
        out["classes"][n] = multiclass_metrics(p[known], y[known], classes)
        out["class_by_lighting"][n] = {
            lights[i]: multiclass_metrics(p[m], y[m], classes)
            for i in range(len(lights))
            if bool((m := (light == i) & known).any())
        }
        out["class_by_purity"][n] = {
            g: {**multiclass_metrics(p[m], y[m], classes), "n": int(m.sum())}
            for g, mask in purity_masks.items()
            if bool((m := mask & known).any())
        }
        pred = p[known].argmax(1)
        out["confusion"][n] = confusion_counts(pred, y[known], k)
    return out


def _report(figs: Mapping[str, dict], name: str, title: str, unit: str, classes: list) -> str:
    text = (
        f"# {title}\n\n"
        + _cost_table(figs["cost"], unit)
        + "\n## RMSE per terrain class\n\n"
        + _grouped_table(figs["class"], "")
        + "\n## RMSE per lighting\n\n"
        + _grouped_table(figs["lighting"], "")
        + "\n## RMSE per camera distance\n\n"
        + _grouped_table(figs["distance"], "")
    )
    if figs["classes"]:
        text += "\n## Terrain classes\n\n" + _class_table(figs["classes"], classes)
        text += "\n## Terrain classes per lighting (accuracy / balanced accuracy)\n\n"
        text += _grouped_class_table(figs["class_by_lighting"])
        if any(figs["class_by_purity"].values()):
            text += (
                "\n## Terrain classes by class purity (accuracy / balanced accuracy, patches; "
                "pure: the patch's whole ground is of its label's class)\n\n"
            )
            text += _grouped_class_table(figs["class_by_purity"], counts=True)
        for n, cm in figs["confusion"].items():
            text += "\n" + _confusion_markdown(cm, classes, n)
    return text


def _headline(figs: Mapping[str, dict], name: str) -> dict[str, float]:
    """The model's own figures as metrics.json keys."""
    out = {f"test/{k}": v for k, v in figs["cost"].get(name, {}).items()}
    for group, f in figs["class"].get(name, {}).items():
        out[f"test/rmse/{group}"] = f["rmse"]
    for group, f in figs["lighting"].get(name, {}).items():
        out[f"test/rmse/lighting/{group}"] = f["rmse"]
    out.update({f"test/class/{k}": v for k, v in figs["classes"].get(name, {}).items()})
    for lt, f in figs["class_by_lighting"].get(name, {}).items():
        out[f"test/class/acc/lighting/{lt}"] = f["acc"]
        out[f"test/class/bacc/lighting/{lt}"] = f["bacc"]
    for g, f in figs["class_by_purity"].get(name, {}).items():
        out[f"test/class/acc/purity/{g}"] = f["acc"]
        out[f"test/class/bacc/purity/{g}"] = f["bacc"]
        out[f"test/class/n/purity/{g}"] = float(f["n"])
    return out


def _class_pool_and_margin(meta: Mapping[str, Any], datamodule: Any) -> tuple[str, int]:
    """How the model's class output is read (``"centre"`` or ``"mean"``) and the test
    patches' margin, px (a warning when it is not the one the model was trained with)."""
    # a net trained on its patches' centre cells is read there; every other pooling of
    # the net's (mean of logits, mean of probabilities) is read as the mean probability
    class_pool = "centre" if meta.get("class_pool") == "centre" else "mean"
    margin = int(datamodule.settings.margin_px)
    if margin != int(meta.get("margin_px") or 0):
        log.warning(
            "evaluate.py: the model was trained on patches with margin_px=%s, the test "
            "patches have data.margin_px=%s", meta.get("margin_px") or 0, margin,
        )  # fmt: skip
    return class_pool, margin


def _write_tables(
    out: Path, name: str, text: str, figs: Mapping[str, Any], classes: list, unit: str
) -> None:
    """``table.md``, ``table.json`` (the figures, confusion counts as lists) and the
    model's ``confusion.png``."""
    write_text(out / "table.md", text)
    saved = {k: v for k, v in figs.items() if k != "confusion"}
    saved.update(
        confusion_counts={n: m.tolist() for n, m in figs["confusion"].items()},
        class_names=classes,
        cost_unit=unit,
    )
    write_json(out / "table.json", saved)
    if name in figs["confusion"]:
        fig = class_confusion_figure(figs["confusion"][name], classes, f"{name}, test")
        fig.savefig(out / "confusion.png", dpi=120)
        plt.close(fig)


def evaluate_terrain_image(
    predict: Predict,
    datamodule: Any,
    options: Mapping[str, Any],
    out: Path,
    name: str,
    results: dict[str, Any],
    meta: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Figures of ``predict`` on the test split's patches, reference rows, tables and frame
    figures in ``out`` (module docstring). Returns ``results`` with ``test/*`` added.

    Args:
        predict: the dense predictor (module docstring).
        datamodule: the set-up patch data module (its test split is evaluated).
        options: the evaluate config (``compare``; ``frames``: frame figures to draw).
        out: the output folder.
        name: the model's name in the tables.
        results: metrics so far (a checkpoint's own test metrics).
        meta: the predictor's meta.json (None: the predictor's own ``meta()``).
    """
    if datamodule is None:
        raise ValueError(
            "evaluate.py: a terrain_image model is evaluated on recordings: give "
            "recordings_dir= or the training run's data config"
        )
    meta = _predictor_meta(predict, meta)
    classes = list(meta.get("classes") or getattr(predict, "classes", []))
    learned = bool(meta.get("classes_learned", True))
    unit = str(meta.get("cost_unit", ""))
    datamodule.align_classes(classes)
    test = datamodule.datasets["test"]
    if len(test) == 0:
        raise ValueError(
            f"data.recordings_dir={datamodule.recordings_dir}: the test split holds no patches"
        )
    class_pool, margin = _class_pool_and_margin(meta, datamodule)
    read_patches, read_frames, read_x1 = _readers(predict, meta, datamodule, options)
    probs, cost = patch_predictions(
        read_patches, test.images, class_pool=class_pool, margin_px=margin
    )
    has_cost = bool(torch.isfinite(cost).any())
    methods = {name: (probs if learned else None, cost if has_cost else None)}
    if options.get("compare", True):
        methods.update(reference_rows(datamodule, options))
    purity = purity_of_test_patches(datamodule)
    figs = _method_figures(methods, datamodule, classes, purity)
    results.update(_headline(figs, name))
    title = (
        f"{name}: vibration cost of ground patches on the test split ({len(test)} patches "
        f"of {len(datamodule.splits['test'])} recordings)"
    )
    text = _report(figs, name, title, unit, classes)
    n_pixel = int(options.get("pixel_frames", 20))
    if learned and getattr(predict, "dense", True) and n_pixel > 0:
        text += _pixel_section(read_frames, read_x1, datamodule, classes, n_pixel, results)
    print(text)
    _write_tables(out, name, text, figs, classes, unit)
    write_text(out / "predictions.csv", predictions_csv(methods, datamodule, classes, purity))
    n_frames = int(options.get("frames", 4)) if getattr(predict, "dense", True) else 0
    frames = frame_figures(read_frames, datamodule, classes, n_frames, out, name, learned, unit)
    for _, fig in frames:
        plt.close(fig)
    papers = [str(p) for p in (options.get("papers") or [])]
    if papers:
        model_cost = cost if has_cost else None
        results.update(
            paper_experiments(
                read_patches, datamodule, options, out, papers, learned, model_cost, class_pool
            )
        )
    return results


#: ``papers=[...]``: the paper experiments evaluate.py runs on a terrain_image model's data
PAPERS = ("sarvadevabhatla", "tnud")


def paper_experiments(
    predict: Predict,
    datamodule: Any,
    options: Mapping[str, Any],
    out: Path,
    papers: Sequence[str],
    learned: bool,
    model_cost: torch.Tensor | None,
    class_pool: str = "mean",
) -> dict[str, Any]:
    """Sarvadevabhatla's and TNUD's experiments (:mod:`trav_nets.eval.sarvadevabhatla`, ``tnud``) on the
    data module's patches with the model's row beside the papers' learners (its classes
    read from the dense maps as ``class_pool`` says, :func:`patch_predictions`); tables in
    ``out/<paper>/``, figures there and in ``out/tensorboard``."""
    unknown = sorted(set(papers) - set(PAPERS))
    if unknown:
        raise ValueError(f"evaluate.py papers={list(papers)}: unknown {unknown}; expected {PAPERS}")
    from torch.utils.tensorboard import SummaryWriter

    results: dict[str, Any] = {}
    writer = SummaryWriter(str(out / "tensorboard"))
    try:
        if "sarvadevabhatla" in papers:
            probs = None
            if learned:  # the model's class probabilities for every split's patches
                probs = {
                    split: patch_predictions(
                        predict, ds.images, class_pool=class_pool, margin_px=ds.margin_px
                    )[0]
                    for split, ds in datamodule.datasets.items()
                    if len(ds)
                }
            results.update(sarvadevabhatla_experiments(datamodule, options, out, writer, probs))
        if "tnud" in papers:
            results.update(tnud_experiments(datamodule, options, out, writer, model_cost))
    finally:
        writer.close()
    return results
