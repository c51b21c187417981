"""Sarvadevabhatla's k-means desirable regions (section 4.2.1): per-pixel features, k-means
clusters grown from the patches the accelerometric classifier calls desirable, and their
IoU with the desirable class's ground pixels.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import torch

from trav_nets.baselines.kmeans import KMeans
from trav_nets.eval.sarvadevabhatla_classifiers import Classifier, fit_classifier
from trav_nets.eval.sarvadevabhatla_data import SPLITS, PooledPatches, _Context
from trav_nets.eval.sarvadevabhatla_report import _fmt_pct, _Section, _skipped
from trav_nets.features.vibration import fourier_features
from trav_nets.features.visual_colour import rgb_to_hsv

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
    """Sarvadevabhatla's section 4.2.1: grow desirable regions from desirable patches.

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
        raise ValueError(
            f"sarvadevabhatla.desirable={o['desirable']!r}: expected 'path' or 'smoothest'"
        )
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
        "sarvadevabhatla/kmeans/iou_seed_clusters": seed_iou,
        "sarvadevabhatla/kmeans/iou_grown": float(iou_test[best]),
        "sarvadevabhatla/kmeans/threshold": thr[best],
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
    fig.suptitle("Sarvadevabhatla section 4.2.1: desirable regions", fontsize=9)
    fig.tight_layout()
    return fig
