"""How well a camera's fixed distance-matched plan fits the ground the frames really show.

    PYTHONPATH=src .venv/bin/python benchmarks/frame_plan_fit.py
        --recordings-dir data/patches_park_s3 [--factors 1,2,3] [--every 12]

``export.py frame_factors=[...]`` plans each image row's enlargement once per camera, from
the depth at which the row would see flat ground with the robot level
(:func:`trav_nets.export.frame_scales.frame_plan`). On a slope ahead, over a bump or with
the robot pitched, a row sees ground at another depth. This measures how often that
changes the factor: for every ``--every``-th frame of each recording in
``--recordings-dir`` that has a depth image, every ground pixel (the simulator's truth
where there is one, else every pixel with a depth) gets the factor its own depth asks for
(``px_per_m * Z / fx`` rounded in log scale to the nearest of ``--factors``, the plan's
rule, :func:`~trav_nets.export.frame_scales.factor_levels`). It prints:

* the share of ground pixels whose factor is the plan's for their row, overall and in bands
  of true depth (``--bins``, m);
* the flat-ground depth error ``|log2(Z / Z_flat)|`` of those pixels (median, 90th and 99th
  percentile; 0.585 is a factor of 1.5, half-way in log scale between x2 and x3);
* the share of rows with a depth whose factor would change if the plan were made per frame
  from the depth image (each row's median depth over its pixels with one, as
  ``benchmarks/frame_scale.py --depth-plan`` makes it), and of frames with any such row;
* the robot's pitch and roll in the world (from the recording's pose stream), for context.

The pixel counts are of ground pixels, not of accuracy: what a wrong factor costs in
accuracy is ``benchmarks/frame_scale.py``'s measure (x2 against x3 differ by about one
point on the park sets).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from trav_nets.data_modules.patches import frame_truth
from trav_nets.export.frame_scales import (
    factor_levels,
    factors_argument,
    frame_plan,
    median_depth_per_row,
)
from trav_nets.recordings import list_recordings, open_recording


def pitch_roll(R_world_base: np.ndarray) -> tuple[float, float]:
    """(pitch, roll) in degrees of a base whose x is forward and z up."""
    x, y = R_world_base[:, 0], R_world_base[:, 1]
    pitch = np.degrees(np.arcsin(np.clip(x[2], -1.0, 1.0)))
    roll = np.degrees(np.arcsin(np.clip(y[2], -1.0, 1.0)))
    return float(pitch), float(roll)


def measure(recordings: list[Path], factors: tuple[float, ...], every: int, bins, px_per_m):
    nb = len(bins) - 1
    same = np.zeros((nb, 2))
    errors: list[np.ndarray] = []
    rows_changed = np.zeros(2)
    frames_changed = np.zeros(2)
    tilt: list[tuple[float, float]] = []
    for path in recordings:
        rec = open_recording(path)
        cam, T_bc = rec.camera, rec.T_base_cam
        plan = frame_plan(cam, T_bc, px_per_m, factors)
        row_level = np.zeros(cam.height, np.int64)
        for b in plan.bands:
            row_level[b.row_start : b.row_end] = factors.index(b.factor)
        flat = np.asarray(plan.ground_depth_m)
        fx = float(cam.K[0, 0])
        for i in range(every // 2, len(rec.frames), every):
            truth = frame_truth(rec, i, [])
            depth = truth["depth"]
            if depth is None:
                continue
            ground = (depth > 0) if truth["ground"] is None else truth["ground"] & (depth > 0)
            r, _ = np.nonzero(ground)
            z = depth[ground]
            level = factor_levels(z, px_per_m, fx, factors)
            band = np.clip(np.digitize(z, bins) - 1, 0, nb - 1)
            np.add.at(same, (band, 0), level == row_level[r])
            np.add.at(same, (band, 1), 1)
            ok = np.isfinite(flat[r])
            errors.append(np.abs(np.log2(z[ok] / flat[r][ok])))
            # a plan per frame, as frame_scale.py --depth-plan makes it: each row's median
            # depth over all its pixels with one (what a depth camera gives)
            med = median_depth_per_row(depth)
            has = np.isfinite(med)
            changed = factor_levels(med[has], px_per_m, fx, factors) != row_level[has]
            rows_changed += (int(changed.sum()), int(has.sum()))
            frames_changed += (int(changed.any()), 1)
            T_wc = rec.T_world_cam(float(rec.frame_times[i]))
            tilt.append(pitch_roll(T_wc[:3, :3] @ np.linalg.inv(T_bc)[:3, :3]))
    return (
        same,
        np.concatenate(errors) if errors else np.zeros(0),
        rows_changed,
        frames_changed,
        tilt,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--recordings-dir", type=Path, required=True)
    ap.add_argument("--factors", default="1,2,3", help="the plan's factors (frame_factors)")
    ap.add_argument("--every", type=int, default=12, help="every n-th frame of each recording")
    ap.add_argument("--bins", default="0,1.5,2.5,4,6,10,1000", help="depth bands, m")
    ap.add_argument("--patch-px", type=float, default=64.0, help="training patch side, px")
    ap.add_argument("--patch-m", type=float, default=0.3, help="training patch side, m")
    args = ap.parse_args()
    factors = tuple(sorted(set(factors_argument(args.factors.split(","), "--factors"))))
    bins = [float(b) for b in args.bins.split(",")]
    recordings = list_recordings(args.recordings_dir)
    if not recordings:
        raise SystemExit(f"--recordings-dir {args.recordings_dir}: no recordings")
    px_per_m = args.patch_px / args.patch_m
    same, err, rows, frames, tilt = measure(recordings, factors, args.every, bins, px_per_m)
    if not same[:, 1].sum():
        raise SystemExit(f"--recordings-dir {args.recordings_dir}: no frame has a depth image")
    n = int(frames[1])
    print(f"{args.recordings_dir}: {len(recordings)} recordings, {n} frames, "
          f"{int(same[:, 1].sum())} ground pixels; factors {list(factors)}, "
          f"{px_per_m:.1f} px/m")  # fmt: skip
    print(f"ground pixels whose own depth asks for the plan's factor: "
          f"{same[:, 0].sum() / same[:, 1].sum():.4f}")  # fmt: skip
    for k in range(len(bins) - 1):
        if same[k, 1]:
            print(f"  depth {bins[k]:g}-{bins[k + 1]:g} m: {same[k, 0] / same[k, 1]:.4f} "
                  f"of {int(same[k, 1])}")  # fmt: skip
    q = np.percentile(err, [50, 90, 99]) if err.size else [np.nan] * 3
    print(f"|log2(Z / Z_flat)|: median {q[0]:.3f}, p90 {q[1]:.3f}, p99 {q[2]:.3f} "
          f"(factor {2 ** q[0]:.3f}, {2 ** q[1]:.3f}, {2 ** q[2]:.3f})")  # fmt: skip
    print(f"a plan per frame from the depth image would change {rows[0] / max(rows[1], 1):.4f} "
          f"of the rows with a depth, in {frames[0] / max(frames[1], 1):.4f} of the frames")  # fmt: skip
    t = np.abs(np.asarray(tilt))
    print(f"|pitch| deg: median {np.median(t[:, 0]):.2f}, p90 {np.percentile(t[:, 0], 90):.2f}, "
          f"max {t[:, 0].max():.2f}; |roll| deg: median {np.median(t[:, 1]):.2f}, "
          f"p90 {np.percentile(t[:, 1], 90):.2f}, max {t[:, 1].max():.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
