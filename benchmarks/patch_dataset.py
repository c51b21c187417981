"""Patch data set build rate: frames and patches per second, and where the time goes.

    PYTHONPATH=src .venv/bin/python benchmarks/patch_dataset.py DIR [--recordings 4]
        [--patch-kind cell] [--threads 1] [--margin-px 0] [--pixel-classes]
    PYTHONPATH=src .venv/bin/python benchmarks/patch_dataset.py --simulate-s 8   # make bench

Builds the patches of the first ``--recordings`` recordings of ``DIR`` (recordings with
camera frames, e.g. ``data/patches_park`` made by ``python train.py data=terrain_image`` or
``python simulate.py``) with the default ``data=terrain_image`` settings and no cache, and times,
in the same run, the stages of one frame on a sample of frames: decoding the frame (PNG RGB
and depth), cutting the ground patches along the future path
(``trav_nets.labels.footprint``), projecting their corners and centres (against the depth image), and
rectifying the ``patches_per_frame`` kept (``cv2.remap``). Prints the whole build's frames/s and patches/s and the
per-frame stage times. With ``--margin-px M`` > 0 the patches are cut with a margin of M
pixels (``data.margin_px``) and the same recordings are also built without one, in the
same run, for the ratio of the two build times; with ``--pixel-classes`` the patches also
carry the class under each pixel (``data.class_labels=cells``), with the same reference
build without them. The last line compares the build's time per frame with the reference
measured in the same run that every build pays: decoding a frame (PNG RGB and depth). Without
DIR, ``--simulate-s S`` first simulates one recording of S seconds of the default park
(``conf/simulate.yaml``'s world, robot and driver) into a temporary folder.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from trav_nets.data_modules.patch_build import (
    PatchSettings,
    _patches_of_frame,
    _pose_track,
    _select,
    build_patch_dataset,
    patch_size_px,
)
from trav_nets.data_modules.vibration import load_speed_normalisation
from trav_nets.labels.footprint import RobotGeometry, camera_pose, project_points, rectify_patches
from trav_nets.recordings import list_recordings, open_recording


def _stage_times(path: Path, s: PatchSettings, n: int) -> dict[str, float]:
    rec = open_recording(path)
    poses = _pose_track(rec, s.pose_stream)
    robot = RobotGeometry.from_robot(rec.robot)
    idx = np.linspace(0, len(rec.frames) - 1, min(n, len(rec.frames))).astype(int)
    times = dict.fromkeys(("decode", "footprint", "project", "rectify"), 0.0)
    for i in idx:
        t = float(rec.frame_times[i])
        t0 = time.perf_counter()
        rgb, depth = rec.frames[i].rgb(), rec.frames[i].depth()
        t1 = time.perf_counter()
        gp = _patches_of_frame(poses, t, robot, rec.T_base_cam, s, int(i))
        t2 = time.perf_counter()
        T = camera_pose(poses, t, rec.T_base_cam)
        project_points(gp.center_world, rec.camera, T, depth)
        t3 = time.perf_counter()
        # the build rectifies only the patches it keeps (at most patches_per_frame)
        keep = _select(gp, np.arange(min(len(gp), s.patches_per_frame)))
        m, (h, w) = s.margin_px, patch_size_px(s, robot)
        grown = keep.with_margin((h, w), m) if m else keep
        rectify_patches(rgb, grown, rec.camera, T, size_px=(h + 2 * m, w + 2 * m))
        t4 = time.perf_counter()
        for k, dt in zip(times, (t1 - t0, t2 - t1, t3 - t2, t4 - t3)):
            times[k] += dt / len(idx)
    return times


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dir", type=Path, nargs="?", default=None, help="a folder of recordings")
    ap.add_argument(
        "--simulate-s", type=float, default=0.0, help="without DIR: simulate one recording first"
    )
    ap.add_argument("--recordings", type=int, default=4)
    ap.add_argument("--patch-kind", default="cell")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--sample-frames", type=int, default=40)
    ap.add_argument("--margin-px", type=int, default=0)
    ap.add_argument("--pixel-classes", action="store_true", help="data.class_labels=cells")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    with tempfile.TemporaryDirectory() as tmp:
        if args.dir is None:
            if args.simulate_s <= 0:
                ap.error("give DIR (a folder of recordings with frames) or --simulate-s S")
            args.dir = simulate_one(Path(tmp), args.simulate_s)
        run(args)


def simulate_one(out: Path, duration_s: float) -> Path:
    """One recording of the default park (conf/simulate.yaml's choices) in ``out``."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from trav_nets.configs import conf_dir, load_yaml
    from trav_nets.sim import load_world_config, simulate_recordings
    from trav_nets.sim.drivers import driver_defaults

    cfg = load_yaml(conf_dir() / "simulate.yaml")
    groups = {k: v for d in cfg["defaults"] if isinstance(d, dict) for k, v in d.items()}
    simulate_recordings(
        out,
        recordings=1,
        seed=0,
        world=load_world_config(groups["world"]),
        robot=groups["robot"],
        driver=driver_defaults(groups["driver"]),
        duration_s=duration_s,
        physics=cfg["physics"],
        progress=False,
        summary=False,
    )
    return out


def run(args: argparse.Namespace) -> None:
    paths = list_recordings(args.dir)[: args.recordings]
    if not paths:
        raise SystemExit(f"{args.dir}: no recordings")
    s = PatchSettings(
        patch_kind=args.patch_kind, margin_px=args.margin_px, pixel_classes=args.pixel_classes
    )
    compared = args.margin_px > 0 or args.pixel_classes
    robot = open_recording(paths[0]).robot.get("name", "")
    try:
        fit = load_speed_normalisation(robot).fits[s.cost]
    except FileNotFoundError:
        fit = None
    frames = sum(len(open_recording(p).frames) for p in paths)
    reference = PatchSettings(patch_kind=args.patch_kind)  # without the margin and class maps
    ref = float("inf")
    if compared:  # the reference first: it also brings the files into the page cache
        ref = _timed(lambda: build_patch_dataset(paths, reference, fit))
    t0 = time.perf_counter()
    data = build_patch_dataset(paths, s, fit)
    dt = time.perf_counter() - t0
    n = int(data["patches"].shape[0])
    print(f"{len(paths)} recordings of {args.dir}, {frames} frames, {args.threads} thread(s)")
    print(f"whole build: {dt:.1f} s, {frames / dt:.1f} frames/s, {n / dt:.1f} patches/s kept")
    print(f"kept {n} patches of {tuple(data['patches'].shape[-2:])} px; dropped {data['dropped']}")
    if compared:  # a second build of each, both from a warm page cache: the best of 2
        ref = min(ref, _timed(lambda: build_patch_dataset(paths, reference, fit)))
        dt = min(dt, _timed(lambda: build_patch_dataset(paths, s, fit)))
        what = " and ".join(
            w
            for w, on in (("the margin", args.margin_px), ("class maps", args.pixel_classes))
            if on
        )
        print(f"best of 2: without {what} {ref:.1f} s, with {dt:.1f} s: "
              f"{dt / ref:.2f} x the time")  # fmt: skip
    stages = _stage_times(paths[0], s, args.sample_frames)
    total = sum(stages.values())
    print(f"per frame (mean of {args.sample_frames} frames of {paths[0].name}):")
    for k, v in stages.items():
        print(f"  {k:10s} {1e3 * v:7.2f} ms  {100 * v / total:5.1f} %")
    print(f"  {'sum':10s} {1e3 * total:7.2f} ms  (the rest of the build: IMU windows, costs)")
    per_frame = dt / frames
    print(f"build time per frame / decoding one frame: {per_frame / stages['decode']:.2f}x")
    print("SUMMARY " + json.dumps({  # one line for benchmarks/run_all.py
        "figure": f"patch build, {args.threads} thread(s)", "value": frames / dt,
        "unit": "frames/s", "reference": "decoding a frame alone",
        "ratio": stages["decode"] / per_frame,
    }))  # fmt: skip


if __name__ == "__main__":
    main()
