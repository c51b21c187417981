"""Whole-frame pixel accuracy of a dense terrain predictor by ground distance, with the frame
enlarged before the net, and the cost of each enlargement, in one run.

    PYTHONPATH=src .venv/bin/python benchmarks/frame_scale.py PREDICTOR.ts [PREDICTOR.ts ...]
        --recordings-dir data/patches_park_s3 [--scales 1,2,3] [--every 12] [--threads 2]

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
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from trav_nets.data_modules.patches import frame_truth
from trav_nets.export.exporter import load_predictor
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


def measure(path: Path, recordings: list[Path], scales: list[float], every: int, bins: list[float]):
    predict, meta = load_predictor(path)
    classes = list(meta["classes"])
    k, nb = len(classes), len(bins) - 1
    by_depth = {f: np.zeros((nb, 2)) for f in scales}
    by_class = {f: np.zeros((k, 2)) for f in scales}
    seconds: dict[float, list[float]] = {f: [] for f in scales}
    for rec_path in recordings:
        rec = open_recording(rec_path)
        for i in range(every // 2, len(rec.frames), every):
            truth = frame_truth(rec, i, classes)
            depth = truth["depth"]
            if truth["ground"] is None:  # no depth image or no simulator truth
                continue
            known = truth["ground"] & (truth["truth_class"] >= 0)
            t = truth["truth_class"][known]
            band = np.clip(np.digitize(depth[known], bins) - 1, 0, nb - 1)
            frame = torch.from_numpy(np.ascontiguousarray(truth["rgb"].transpose(2, 0, 1)))[None]
            for f in scales:
                probs, s = enlarged_probs(predict, frame, f)
                seconds[f].append(s)
                ok = probs[0].argmax(0).numpy()[known] == t
                np.add.at(by_depth[f], (band, 0), ok)
                np.add.at(by_depth[f], (band, 1), 1)
                np.add.at(by_class[f], (t, 0), ok)
                np.add.at(by_class[f], (t, 1), 1)
    return classes, by_depth, by_class, seconds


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
    args = ap.parse_args()
    scales = [float(v) for v in args.scales.split(",")]
    bins = [float(v) for v in args.bins.split(",")]
    if any(f < 1 for f in scales) or args.every < 1 or len(bins) < 2:
        raise SystemExit("frame_scale: --scales must be >= 1, --every >= 1, --bins 2 or more edges")
    recordings = sorted(p.parent for p in args.recordings_dir.glob("*/recording.json"))
    if not recordings:
        raise SystemExit(f"frame_scale: no recordings (*/recording.json) in {args.recordings_dir}")
    torch.set_num_threads(args.threads)
    bands = [f"{a:g}-{b:g} m" for a, b in zip(bins[:-1], bins[1:], strict=True)]
    for path in args.predictors:
        classes, by_depth, by_class, seconds = measure(path, recordings, scales, args.every, bins)
        ref = statistics.median(seconds[scales[0]])
        print(f"\n{path} on {args.recordings_dir} ({len(seconds[scales[0]])} frames)")
        print(
            "pixels per band: "
            + ", ".join(
                f"{b} {int(n)}" for b, n in zip(bands, by_depth[scales[0]][:, 1], strict=True)
            )
        )
        for f in scales:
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
            print(
                f"  x{f:g}: pixel acc {d[:, 0].sum() / d[:, 1].sum():.3f}, balanced {recall[present].mean():.3f}; "
                f"by distance: {acc_band}; recall: {rec}; "
                f"latency {1e3 * med:.1f} ms ({med / ref:.2f}x the x{scales[0]:g} call)"
            )


if __name__ == "__main__":
    main()
