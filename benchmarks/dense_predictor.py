"""Dense terrain-image predictor: frames per second on the CPU, against references, one run.

    PYTHONPATH=src .venv/bin/python benchmarks/dense_predictor.py [--height 240] [--width 320]
        [--threads 2,1] [--seconds 3] [--classes 5] [--net-width 32] [--no-sliding]
        [--frame-calibration data/patches_park] [--frame-factors 1,2,3] [--experts 16]

One (1, 3, H, W) uint8 frame (default 320 x 240), batch 1, for each ``--threads`` entry
(``torch.set_num_threads``):

* **predictor** ``eager``, ``.ts`` and ``.pt2``: the whole ``TerrainImagePredictor`` call
  (input checks, normalisation, the net with batch norm folded, upsampling of the maps to
  the frame and softmax), a freshly initialised :class:`PatchCNN` (timings do not depend
  on the weights), exported by ``export_predictor`` into a temporary folder;
* **net only** (eager): the net's dense maps, without the predictor's upsampling;
* reference **resnet18 to layer2**: torchvision's ResNet-18 (random weights, nothing is
  downloaded) truncated after ``layer2``, the usual stride-8 trunk of a segmentation net,
  on the same normalised frame;
* reference **sliding window**: the naive design the fully convolutional net replaces:
  every 64 x 64 px patch of the frame at stride 8 cut out and classified on its own
  (``PatchCNN.patch_outputs``, batches of 256 patches);
* with ``--frame-calibration`` (a calibration.json, a recording or a folder of recordings):
  **distance-matched** ``eager`` and ``.ts``, the same predictor reading the frame in bands
  enlarged by ``--frame-factors`` as that camera's plan says
  (:mod:`trav_nets.export.frame_scales`); the frame then has the camera's size, whatever
  ``--height`` and ``--width`` say;
* with ``--experts S``: **experts** ``eager``, ``.ts`` and ``.pt2``, the predictor of a
  product of two experts (:class:`trav_nets.nets.PatchCNNExperts`, ``experiment=
  terrain_image_class_experts``): the same PatchCNN and one without brightness at sigma S px.

The cases are called in turn, one call each per round, for about ``--seconds`` per case
(after a warm-up call each; the sliding window stops after 3 calls), so that load from other
processes hits them alike. Each row gives the median, best and 95th-percentile latency, frames per second (1 / median and 1 / best), the FLOPs of
one frame (``torch.utils.flop_counter.FlopCounterMode``: convolutions and matrix products;
the upsampling and softmax are not counted), the achieved FLOP/s at the best latency and
their ratio to the machine's float32 GEMM throughput measured in the same run
(``torch.mm`` of 1024 x 1024 matrices at the same thread count, best call), and the median
latency relative to the eager predictor's. The goal is 30 frames/s at 320 x 240 on 2
threads. On a machine shared with other work, 2-thread medians suffer most (a parallel
region waits for its slowest thread): compare the best column, and rerun at niceness 0.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import torch
from torch.utils.flop_counter import FlopCounterMode

from trav_nets.export import (
    TerrainImagePredictor,
    example_frames,
    export_predictor,
    load_predictor,
    predictor_meta,
    quiet_jit,
    read_camera,
)
from trav_nets.nets import PatchCNN, PatchCNNExperts, normalise_rgb

PATCH_PX = 64
GOAL_FPS = 30.0


def latencies_s(fn: Callable[[], object], seconds: float, warmup: int = 3) -> list[float]:
    """Wall times of the calls of ``fn`` made within ``seconds`` (at least 3)."""
    with torch.no_grad():
        for _ in range(warmup):
            fn()
        times: list[float] = []
        start = time.perf_counter()
        while len(times) < 3 or time.perf_counter() - start < seconds:
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
    return times


def interleaved_latencies_s(
    cases: dict[str, Callable[[], object]], seconds: float, max_slow_calls: int = 3
) -> dict[str, list[float]]:
    """Wall times per case, the cases called in turn (one call each per round) for about
    ``seconds``, so that load from other processes hits every case alike; cases slower
    than 0.1 s stop after ``max_slow_calls`` calls."""
    times: dict[str, list[float]] = {name: [] for name in cases}
    with torch.no_grad():
        for fn in cases.values():
            fn()  # warm-up
        start = time.perf_counter()
        while min(len(t) for t in times.values()) < 3 or time.perf_counter() - start < seconds:
            for name, fn in cases.items():
                if len(times[name]) >= max_slow_calls and min(times[name]) > 0.1:
                    continue
                t0 = time.perf_counter()
                fn()
                times[name].append(time.perf_counter() - t0)
    return times


def flops_of(fn: Callable[[], object]) -> int:
    with torch.no_grad(), FlopCounterMode(display=False) as counter:
        fn()
    return int(counter.get_total_flops())


def gemm_flops_per_s(seconds: float, n: int = 1024) -> float:
    """Best float32 ``torch.mm`` throughput (FLOP/s) of n x n matrices."""
    a, b = torch.randn(n, n), torch.randn(n, n)
    best = min(latencies_s(lambda: torch.mm(a, b), seconds))
    return 2.0 * n**3 / best


def build(
    classes: int,
    width: int,
    out: Path,
    calibration: Path | None = None,
    factors: tuple[float, ...] = (),
    experts_sigma: float = 0.0,
) -> tuple[PatchCNN, dict[str, Callable]]:
    """The net and the predictor's three forms (eager, .ts, .pt2), exported into ``out``;
    with ``calibration``, also its distance-matched eager and .ts forms; with
    ``experts_sigma`` > 0, the three forms of the product of the net and the net without
    brightness at that sigma."""
    torch.manual_seed(0)
    net = PatchCNN(classes, width=width).eval()
    args = dict(
        classes=[f"class{i}" for i in range(classes)],
        cost_mean=0.0,
        cost_std=1.0,
        cost_unit="m/s^2",
        speed_normalisation=None,
        patch_size_px=PATCH_PX,
        patch_size_m=0.3,
    )
    meta = predictor_meta(TerrainImagePredictor(net, **args))
    predictor = TerrainImagePredictor(net, **args, meta_json=json.dumps(meta))
    report = export_predictor(predictor, out)
    forms: dict[str, Callable] = {"predictor eager": predictor}
    for fmt, path in report["paths"].items():
        forms[f"predictor .{fmt}"] = load_predictor(path)[0]
    if calibration is not None:
        matched = predictor.matched_to(calibration, factors)
        matched.meta_json = json.dumps(predictor_meta(matched))
        forms["matched eager"] = matched
        path = export_predictor(matched, out, "matched", formats=("ts",))["paths"]["ts"]
        forms["matched .ts"] = load_predictor(path)[0]
    if experts_sigma > 0:
        torch.manual_seed(0)
        pair = PatchCNNExperts(
            classes, experts=[{}, {"local_norm_px": experts_sigma}], width=width
        ).eval()
        meta = predictor_meta(TerrainImagePredictor(pair, **args))
        both = TerrainImagePredictor(pair, **args, meta_json=json.dumps(meta))
        forms["experts eager"] = both
        for fmt, path in export_predictor(both, out, "experts")["paths"].items():
            forms[f"experts .{fmt}"] = load_predictor(path)[0]
    return net, forms


def resnet18_layer2() -> torch.nn.Module:
    from torchvision.models import resnet18

    m = resnet18(weights=None).eval()
    return torch.nn.Sequential(m.conv1, m.bn1, m.relu, m.maxpool, m.layer1, m.layer2)


def sliding_window(net: PatchCNN, x: torch.Tensor, batch: int = 256) -> torch.Tensor:
    """(1, 3, H, W) normalised frame -> (u, v, K) logits of every 64 px patch at stride 8."""
    patches = x.unfold(2, PATCH_PX, 8).unfold(3, PATCH_PX, 8)  # (1, 3, u, v, 64, 64)
    u, v = patches.shape[2], patches.shape[3]
    patches = patches.permute(0, 2, 3, 1, 4, 5).reshape(u * v, 3, PATCH_PX, PATCH_PX)
    out = [net.patch_outputs(patches[i : i + batch])[0] for i in range(0, u * v, batch)]
    return torch.cat(out).reshape(u, v, -1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--threads", default="2,1")
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--classes", type=int, default=5)
    ap.add_argument("--net-width", type=int, default=32)
    ap.add_argument("--no-sliding", action="store_true", help="skip the sliding-window row")
    ap.add_argument("--frame-calibration", type=Path, default=None)
    ap.add_argument("--frame-factors", default="1,2,3")
    ap.add_argument("--experts", type=float, default=0.0, help="sigma (px) of the 2nd expert")
    args = ap.parse_args()

    factors = tuple(float(f) for f in args.frame_factors.split(","))
    if args.frame_calibration is not None:
        camera = read_camera(args.frame_calibration)[0]
        args.height, args.width = camera.height, camera.width
    frame = example_frames(1, args.height, args.width, seed=0)
    x = normalise_rgb(frame)
    with tempfile.TemporaryDirectory() as tmp, quiet_jit():
        net, forms = build(
            args.classes, args.net_width, Path(tmp), args.frame_calibration, factors, args.experts
        )
        trunk = resnet18_layer2()
        cases: dict[str, Callable[[], object]] = {
            name: (lambda m=m: m(frame)) for name, m in forms.items()
        }
        cases["net only (eager)"] = lambda: net(x)
        cases["ref: resnet18 to layer2"] = lambda: trunk(x)
        if not args.no_sliding:
            cases["ref: sliding window 64/8"] = lambda: sliding_window(net, x)
        flops = {name: flops_of(fn) for name, fn in cases.items() if ".ts" not in name}
        flops["predictor .ts"] = flops["predictor eager"]  # the counter does not see inside
        flops["predictor .pt2"] = flops["predictor eager"]
        for fmt in (".ts", ".pt2"):
            if "experts eager" in flops:
                flops[f"experts {fmt}"] = flops["experts eager"]
        if "matched eager" in flops:
            flops["matched .ts"] = flops["matched eager"]
            plan = forms["matched eager"].frame_scales
            print(
                f"# distance-matched to {args.frame_calibration}: bands "
                + ", ".join(f"rows {b.row_start}-{b.row_end} x{b.factor:g}" for b in plan.bands)
                + f"; {plan.relative_cost():.2f}x the net input pixels of one x1 reading"
            )
        print(
            f"# frame {args.width} x {args.height} uint8, batch 1; PatchCNN(width="
            f"{args.net_width}, K={args.classes}); torch {torch.__version__}; niceness "
            f"{os.nice(0)}; {os.cpu_count()} CPUs seen; goal {GOAL_FPS:g} frames/s on 2 threads"
        )
        header = (
            f"{'threads':>7}  {'case':<26} {'median ms':>9} {'best ms':>8} {'p95 ms':>8} "
            f"{'fps med':>8} {'fps best':>8} {'GFLOP/frame':>11} {'GFLOP/s':>8} {'/ GEMM':>7} "
            f"{'vs pred':>8}"
        )
        summary: dict = {}
        for threads in (int(t) for t in args.threads.split(",")):
            torch.set_num_threads(threads)
            gemm = gemm_flops_per_s(min(args.seconds, 1.0))
            print(f"\n# {threads} thread(s): torch.mm 1024^2 float32 {gemm / 1e9:.1f} GFLOP/s")
            print(header)
            times = interleaved_latencies_s(cases, args.seconds * len(cases))
            reference_s = None
            for name in cases:
                med, best = statistics.median(times[name]), min(times[name])
                p95 = sorted(times[name])[int(0.95 * (len(times[name]) - 1))]
                reference_s = med if name == "predictor eager" else reference_s
                rate = flops[name] / best
                print(
                    f"{threads:>7}  {name:<26} {1e3 * med:>9.2f} {1e3 * best:>8.2f} "
                    f"{1e3 * p95:>8.2f} {1 / med:>8.1f} {1 / best:>8.1f} "
                    f"{flops[name] / 1e9:>11.3f} {rate / 1e9:>8.1f} {rate / gemm:>7.2f} "
                    f"{med / reference_s:>7.2f}x"
                )
            if not summary:  # the first thread count: one line for benchmarks/run_all.py
                ref = statistics.median(times["ref: resnet18 to layer2"])
                ts = statistics.median(times["predictor .ts"])
                summary = {
                    "figure": f"predictor .ts, {args.width}x{args.height}, {threads} thread(s)",
                    "value": 1e3 * ts, "unit": "ms", "reference": "resnet18 to layer2",
                    "ratio": ts / ref,
                }  # fmt: skip
        print("SUMMARY " + json.dumps(summary))


if __name__ == "__main__":
    main()
