"""Whole-frame pixel accuracy of a dense terrain predictor by ground distance, with the frame
enlarged before the net, and the cost of each enlargement, in one run.

    PYTHONPATH=src .venv/bin/python benchmarks/frame_scale.py PREDICTOR.ts [PREDICTOR.ts ...]
        --recordings-dir data/patches_park_s3 [--scales 1,2,3] [--every 12] [--threads 2]
        [--top-down 0.3,10,6]

The patch CNN is trained on rectified patches of 0.3 m at 64 px (213 px/m), while a camera
frame shows ground beyond about 1.5 m at a smaller scale, and smaller the farther it is.
This measures what that costs: for every ``--every``-th frame of each simulated recording
in ``--recordings-dir``, the frame is enlarged by each factor of ``--scales`` (bilinear,
rounded back to uint8), the predictor (``load_predictor``: ``.ts`` or ``.pt2``) runs on it,
and its class probabilities are brought back to the frame's size (bilinear). Over the
pixels that see ground of a known class (``frame_truth``: depth and the simulator's class
map) it prints, per predictor and factor, the pixel accuracy, the balanced accuracy, the
accuracy in bands of true distance from the camera (``--bins``, m) and each class's recall,
and the median latency of one predictor call against the factor 1 call of the same frames
(the reference, timed in the same loop). The predictor itself is not changed. A predictor
exported distance-matched (``export.py frame_factors=[1,2,3]``: ``frame_predictor.ts``,
which enlarges each band of rows by its own factor) is measured with ``--scales 1``; give
the plain one beside it for the comparison in the same run.

``--top-down X0,X1,Y`` adds a reading that also undoes the foreshortening: the ground from
X0 to X1 m ahead of the base and Y m to each side, on the flat-ground plane of the base
(as the distance-matched plan assumes), is warped into one top-down image at the training
scale (``patch_size_px / patch_size_m``, 213 px/m; row 0 the far edge, column 0 the left,
like the training patches; ``cv2.remap``, bilinear; with 36 px of the ground before X0 as
context, and mid-grey where the camera does not see), the predictor runs on it, and every
frame pixel whose ray meets that ground reads its class there (bilinear); the other
pixels, the ground nearer than X0 among them, keep the x1 reading. (Read down to the
robot, the narrow wedge of near ground it sees is mostly grey fill to the net: with X0 =
0.3 m the accuracy under 1.5 m fell from 0.98 to 0.73 on a trial run.) It is a measurement of what a whole-ground warp would give, at the
cost of an image of (X1 - X0) x 2 Y m at 213 px/m, not a deployable reading.

``--depth-plan`` adds, for a distance-matched predictor, a reading whose plan is made for
each frame from its own depth image instead of from flat ground: each row's factor from
the median depth of the row's pixels that have one (any surface, as a depth camera sees
it; rows without depth at the smallest factor), cut into bands by the exported plan's
rule (:func:`trav_nets.export.frame_scales.plan_bands`, with the predictor's context,
smallest input and stride) and set on the loaded ``.ts`` (its ``bands`` attribute) for that
frame only. It measures what a plan per frame would add (``benchmarks/frame_plan_fit.py``
counts the rows it changes); the exported predictor does not read depth. Its latencies,
and those of the exported plan in the same run, are not the predictor's: crops of other
sizes on every call keep TorchScript from settling on one optimised graph
(``benchmarks/dense_predictor.py`` times the exported plan alone).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import cv2
import numpy as np
import torch
import torch.nn.functional as F

from trav_nets.data_modules.patches import frame_truth
from trav_nets.export.exporter import load_predictor
from trav_nets.export.frame_scales import factor_levels, median_depth_per_row, plan_bands
from trav_nets.recordings import open_recording


def enlarged_probs(predict, frame: torch.Tensor, factor: float) -> tuple[torch.Tensor, float]:
    """Class probabilities (1, K, H, W) of ``frame`` (1, 3, H, W) uint8 enlarged by
    ``factor`` before the predictor, back at (H, W); and the call's seconds."""
    x = frame
    if factor != 1:
        x = F.interpolate(frame.float(), scale_factor=factor, mode="bilinear", align_corners=False)
        x = x.round().clamp(0, 255).to(torch.uint8)
    t0 = time.perf_counter()
    with torch.no_grad():
        probs = predict(x)[0]
    seconds = time.perf_counter() - t0
    if factor != 1:
        probs = F.interpolate(probs, size=frame.shape[-2:], mode="bilinear", align_corners=False)
    return probs, seconds


class TopDown:
    """The top-down reading of one camera (module docstring): the frame -> ground warp and
    the ground -> frame look-up, computed once."""

    def __init__(
        self, camera, T_base_cam: np.ndarray, px_per_m: float, extent, context_px: int = 36
    ) -> None:
        x0, x1, half = extent
        start = x0 - context_px / px_per_m  # ground below X0 too: context for the X0 edge
        rows, cols = int(round((x1 - start) * px_per_m)), int(round(2 * half * px_per_m))
        x = x1 - (np.arange(rows) + 0.5) / px_per_m  # row 0: the far edge
        y = half - (np.arange(cols) + 0.5) / px_per_m  # column 0: the left edge
        ground = np.stack(np.broadcast_arrays(x[:, None], y[None, :], 0.0), -1).reshape(-1, 3)
        T_cam_base = np.linalg.inv(T_base_cam)
        uv, in_front = camera.project(ground @ T_cam_base[:3, :3].T + T_cam_base[:3, 3])
        uv = np.where(in_front[:, None], uv, -1e6).astype(np.float32).reshape(rows, cols, 2)
        self.warp = uv
        # each frame pixel's flat-ground point, as a (column, row) of the top-down image
        rays = camera.rays()
        d = rays @ T_base_cam[:3, :3].T
        lam = np.where(d[..., 2] < -1e-9, -T_base_cam[2, 3] / np.minimum(d[..., 2], -1e-9), -1)
        p = T_base_cam[:3, 3] + lam[..., None] * d
        i = (x1 - p[..., 0]) * px_per_m - 0.5
        j = (half - p[..., 1]) * px_per_m - 0.5
        inside = (i >= 0) & (i <= rows - 1) & (j >= 0) & (j <= cols - 1)
        self.covered = (lam > 0) & inside & (p[..., 0] >= x0)
        self.lookup = np.stack([j, i], -1).astype(np.float32)
        self.size = (rows, cols)

    def probs(self, predict, rgb: np.ndarray, plain: torch.Tensor) -> tuple[torch.Tensor, float]:
        """(1, K, H, W) class probabilities of the frame ``rgb`` (H, W, 3) read top-down where
        its ground is covered and as ``plain`` (the x1 reading) elsewhere; the call's seconds."""
        top = cv2.remap(rgb, self.warp[..., 0], self.warp[..., 1], cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_CONSTANT, borderValue=(128, 128, 128))  # fmt: skip
        x = torch.from_numpy(np.ascontiguousarray(top.transpose(2, 0, 1)))[None]
        t0 = time.perf_counter()
        with torch.no_grad():
            p = predict(x)[0][0].numpy()
        seconds = time.perf_counter() - t0
        back = np.stack([cv2.remap(c, self.lookup[..., 0], self.lookup[..., 1], cv2.INTER_LINEAR)
                         for c in p])  # fmt: skip
        out = torch.where(torch.from_numpy(self.covered), torch.from_numpy(back), plain[0])
        return out[None], seconds


class DepthPlan:
    """The plan of one frame from its depth image, for a loaded distance-matched ``.ts``
    (module docstring): :meth:`probs` sets the frame's bands, reads it, and puts the
    exported plan back."""

    def __init__(self, predict, meta: dict, fx: float) -> None:
        fs = meta.get("frame_scales")
        if not fs or not hasattr(predict, "bands"):
            raise SystemExit("frame_scale: --depth-plan needs a distance-matched .ts predictor")
        self.factors = tuple(float(f) for f in fs["factors"])
        self.px_per_m, self.fx = float(fs["px_per_m"]), float(fx)
        self.context = (int(meta["receptive_field_px"]) + 1) // 2
        self.min_side = int(meta["input"]["min_size_px"])
        self.stride = int(meta["dense_stride"])
        self.fixed = list(predict.bands)

    def bands(self, depth: np.ndarray) -> list[tuple]:
        rows = median_depth_per_row(depth)
        level = factor_levels(rows, self.px_per_m, self.fx, self.factors)
        return [
            b.as_tuple()
            for b in plan_bands(level, self.factors, self.context, self.min_side, self.stride)
        ]

    def probs(self, predict, frame: torch.Tensor, depth: np.ndarray):
        predict.bands = self.bands(depth)
        try:
            return enlarged_probs(predict, frame, 1.0)
        finally:
            predict.bands = self.fixed


def measure(
    path: Path,
    recordings: list[Path],
    scales: list[float],
    every: int,
    bins: list[float],
    top_down: tuple[float, float, float] | None = None,
    depth_plan: bool = False,
):
    predict, meta = load_predictor(path)
    classes = list(meta["classes"])
    k, nb = len(classes), len(bins) - 1
    readings: list = list(scales) + (["top-down"] if top_down else [])
    readings += ["depth-plan"] if depth_plan else []
    by_depth = {f: np.zeros((nb, 2)) for f in readings}
    by_class = {f: np.zeros((k, 2)) for f in readings}
    seconds: dict = {f: [] for f in readings}
    covered = np.zeros(2)  # known ground pixels the top-down image covers, and all of them
    px_per_m = float(meta["patch_size_px"]) / float(meta["patch_size_m"])
    for rec_path in recordings:
        rec = open_recording(rec_path)
        td = TopDown(rec.camera, rec.T_base_cam, px_per_m, top_down) if top_down else None
        dp = DepthPlan(predict, meta, rec.camera.K[0, 0]) if depth_plan else None
        for i in range(every // 2, len(rec.frames), every):
            truth = frame_truth(rec, i, classes)
            depth = truth["depth"]
            if truth["ground"] is None:  # no depth image or no simulator truth
                continue
            known = truth["ground"] & (truth["truth_class"] >= 0)
            t = truth["truth_class"][known]
            band = np.clip(np.digitize(depth[known], bins) - 1, 0, nb - 1)
            frame = torch.from_numpy(np.ascontiguousarray(truth["rgb"].transpose(2, 0, 1)))[None]
            plain = None
            for f in readings:
                if f == "top-down":
                    probs, s = td.probs(predict, truth["rgb"], plain)
                    covered += (int(td.covered[known].sum()), int(known.sum()))
                elif f == "depth-plan":
                    probs, s = dp.probs(predict, frame, depth)
                else:
                    probs, s = enlarged_probs(predict, frame, f)
                    plain = probs if f == 1 else plain
                seconds[f].append(s)
                ok = probs[0].argmax(0).numpy()[known] == t
                np.add.at(by_depth[f], (band, 0), ok)
                np.add.at(by_depth[f], (band, 1), 1)
                np.add.at(by_class[f], (t, 0), ok)
                np.add.at(by_class[f], (t, 1), 1)
    return classes, by_depth, by_class, seconds, covered, bool(meta.get("frame_scales"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("predictors", nargs="+", type=Path)
    ap.add_argument("--recordings-dir", type=Path, required=True)
    ap.add_argument(
        "--scales", default="1,2,3", help="enlargement factors, the first the reference"
    )
    ap.add_argument("--every", type=int, default=12, help="every n-th frame of each recording")
    ap.add_argument("--bins", default="0,1.5,2.5,4,6,10,1000", help="distance bands, m")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--top-down", default=None, help="X0,X1,Y m: add the top-down reading")
    ap.add_argument(
        "--depth-plan", action="store_true", help="add a plan per frame from its depth image"
    )
    args = ap.parse_args()
    scales = [float(v) for v in args.scales.split(",")]
    top_down = None
    if args.top_down:
        top_down = tuple(float(v) for v in args.top_down.split(","))
        if len(top_down) != 3 or not 0 <= top_down[0] < top_down[1] or top_down[2] <= 0:
            raise SystemExit("frame_scale: --top-down X0,X1,Y with 0 <= X0 < X1 and Y > 0, m")
        if 1.0 not in scales:
            raise SystemExit("frame_scale: --top-down needs 1 in --scales (its fallback)")
    bins = [float(v) for v in args.bins.split(",")]
    if any(f < 1 for f in scales) or args.every < 1 or len(bins) < 2:
        raise SystemExit("frame_scale: --scales must be >= 1, --every >= 1, --bins 2 or more edges")
    recordings = sorted(p.parent for p in args.recordings_dir.glob("*/recording.json"))
    if not recordings:
        raise SystemExit(f"frame_scale: no recordings (*/recording.json) in {args.recordings_dir}")
    torch.set_num_threads(args.threads)
    bands = [f"{a:g}-{b:g} m" for a, b in zip(bins[:-1], bins[1:], strict=True)]
    for path in args.predictors:
        classes, by_depth, by_class, seconds, covered, matched = measure(
            path, recordings, scales, args.every, bins, top_down, args.depth_plan
        )
        ref = statistics.median(seconds[scales[0]])
        print(f"\n{path} on {args.recordings_dir} ({len(seconds[scales[0]])} frames)")
        print(
            "pixels per band: "
            + ", ".join(
                f"{b} {int(n)}" for b, n in zip(bands, by_depth[scales[0]][:, 1], strict=True)
            )
        )
        for f in by_depth:
            d, c = by_depth[f], by_class[f]
            recall = c[:, 0] / np.maximum(c[:, 1], 1)
            present = c[:, 1] > 0
            acc_band = ", ".join(
                f"{b} {a:.3f}" for b, a in zip(bands, d[:, 0] / np.maximum(d[:, 1], 1), strict=True)
            )
            rec = ", ".join(
                f"{n} {r:.3f}" for n, r, p in zip(classes, recall, present, strict=True) if p
            )
            med = statistics.median(seconds[f])
            if f == "top-down":
                label = (f"top-down ({args.top_down} m, {100 * covered[0] / max(covered[1], 1):.0f} % "
                         "of the ground pixels; x1 elsewhere)")  # fmt: skip
            else:
                label = "plan per frame from depth" if f == "depth-plan" else f"x{f:g}"
                if f == 1 and matched:
                    label += " (its exported plan)"

            print(
                f"  {label}: pixel acc {d[:, 0].sum() / d[:, 1].sum():.3f}, balanced {recall[present].mean():.3f}; "
                f"by distance: {acc_band}; recall: {rec}; "
                f"latency {1e3 * med:.1f} ms ({med / ref:.2f}x the x{scales[0]:g} call)"
            )


if __name__ == "__main__":
    main()
