"""Exported heightmap predictor: time of 8 oriented maps of a 10 m x 10 m map at 2 cm.

    python benchmarks/predictor.py [--predictor runs/.../predictor.ts] [--threads 2]

Prints the wall time of ``oriented_traversability_maps`` with the TorchScript predictor
(median of --repeats), and in the same run the time of the network's convolutions alone
on the same rotated grids, and their ratio (the overhead of rotation, checks and
resampling). Without --predictor a freshly initialised CNN is exported (timings do not
depend on the weights).
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import torch


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--predictor", type=Path, default=None)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--headings", type=int, default=8)
    ap.add_argument("--size-m", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)

    from trav_nets.export import export_predictor, load_predictor, predictor_meta
    from trav_nets.maps import oriented_traversability_maps, rotated_grid
    from trav_nets.sim.terrain import generate_world
    from trav_nets.sim.world_config import load_world_config
    from trav_nets.tasks import HeightmapTraversabilityTask

    if args.predictor is None:
        task = HeightmapTraversabilityTask().eval()
        tmp = Path(tempfile.mkdtemp())
        export_predictor(
            task.build_predictor(json.dumps(predictor_meta(task.build_predictor()))),
            tmp,
            formats=("ts",),
        )
        args.predictor = tmp / "predictor.ts"
    predictor, meta = load_predictor(args.predictor)
    res = float(meta["resolution_m"])
    world = load_world_config("heightmap_mix")
    world.update(size_m=[args.size_m, args.size_m], resolution_m=res, texture_resolution_m=res)
    heights = generate_world(world, seed=0).heights_macro

    def run_maps() -> None:
        oriented_traversability_maps(predictor, heights, res, headings=args.headings, meta=meta)

    run_maps()  # warm-up (TorchScript profiling runs)
    t_maps = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        run_maps()
        t_maps.append(time.perf_counter() - t0)

    # the convolutions alone: the scorer's dense pass on the same rotated grids
    grids = [
        rotated_grid(heights, res, (0.0, 0.0), 2 * np.pi * k / args.headings, res)
        .heights[None, None]
        .contiguous()
        for k in range(args.headings)
    ]
    scorer = predictor.scorer
    with torch.no_grad():
        for g in grids[:1]:
            scorer.dense(g)
        t_conv = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            for g in grids:
                scorer.dense(g)
            t_conv.append(time.perf_counter() - t0)
    tm, tc = statistics.median(t_maps), statistics.median(t_conv)
    print(f"predictor: {args.predictor} ({meta.get('model')}), torch threads: {args.threads}")
    print(
        f"map: {heights.shape[1]} x {heights.shape[0]} cells at {res} m ({args.size_m:g} m x {args.size_m:g} m), headings: {args.headings}"
    )
    print("| figure | value |")
    print("|---|---|")
    print(
        f"| {args.headings} oriented maps, exported predictor (median of {args.repeats}) | {tm:.3f} s |"
    )
    print(f"| convolutions alone on the same rotated grids | {tc:.3f} s |")
    print(f"| ratio maps / convolutions | {tm / tc:.2f} |")
    print(f"| target | < 2 s: {'met' if tm < 2.0 else 'NOT met'} |")
    print("SUMMARY " + json.dumps({  # one line for benchmarks/run_all.py
        "figure": f"{args.headings} oriented maps, {args.size_m:g} m square", "value": tm,
        "unit": "s", "reference": "convolutions alone", "ratio": tm / tc,
    }))  # fmt: skip


if __name__ == "__main__":
    main()
