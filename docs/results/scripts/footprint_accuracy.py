"""Footprint accuracy: projected future wheel contacts against the true ones, in simulation
(the study docs/results/footprint_accuracy.md).

    python docs/results/scripts/footprint_accuracy.py RECORDINGS... \\
        [--lookahead-m 7] [--step-m 0.1] [--figure out.png] [--figure-frame 20]

Simulate a few short recordings first, e.g.
``python simulate.py recordings=2 duration_s=20 out=/tmp/fp_sim``.

For every frame of every (simulated) recording, ``trav_nets.labels.footprint`` computes the
four wheels' future contacts from the recording's own streams, and they are projected into
the frame (:func:`project_points`, with the frame's depth for occlusion). The reference,
measured in the same run, uses the simulator's truth (allowed only in an evaluation like
this one): the true contact of a wheel at the same crossing time is the wheel centre's xy
(pose and robot geometry: the base-frame point ``(+-wheelbase/2, +-track/2,
wheel_radius)``) at the true terrain height there (``rec.truth.height_at``), projected
through the exact camera. Rows:

- ``pose / pose``: the ``pose`` stream, ground model ``pose`` (the default);
- ``pose / flat``: the ``pose`` stream, Sarvadevabhatla's flat ground at the frame time;
- ``odometry / pose``: wheel odometry (drifts; its own frame, camera pose from it too).

The table gives the pixel error (median, 90th percentile) per bin of distance from the
camera to the true contact, and the counts of points kept / dropped by reason. Goal: median
under 2 px at 2 m, under 5 px at 5 m.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from trav_nets.geometry import PinholeCamera
from trav_nets.labels.footprint import (
    PROJECTION_REASONS,
    WHEEL_NAMES,
    PoseTrack,
    RobotGeometry,
    camera_pose,
    future_wheel_contacts,
    ground_cell_patches,
    project_points,
    rectify_patches,
)
from trav_nets.recordings import list_recordings, open_recording

BINS_M = [(0.5, 1.5), (1.5, 2.5), (2.5, 3.5), (3.5, 4.5), (4.5, 5.5), (5.5, 6.5)]
GOALS_PX = {(1.5, 2.5): 2.0, (4.5, 5.5): 5.0}
VARIANTS = (("pose", "pose"), ("pose", "flat"), ("odometry", "pose"))


def pose_track(rec, stream: str) -> PoseTrack:
    s = rec.stream(stream)
    return PoseTrack(s.t, s["x", "y", "z"], s["qw", "qx", "qy", "qz"])


def true_contacts(rec, truth_poses: PoseTrack, times: np.ndarray, robot: dict) -> np.ndarray:
    """(W, K, 3) true contacts at crossing ``times`` (W, K): wheel-centre xy, terrain z."""
    geo = RobotGeometry.from_robot(robot)
    offsets = geo.wheel_offsets_m(WHEEL_NAMES)
    offsets[:, 2] = float(robot["wheel_radius_m"])
    ok = np.isfinite(times)
    lo, hi = truth_poses.t[0], truth_poses.t[-1]
    pos, R = truth_poses.at(np.clip(np.where(ok, times, lo), lo, hi).ravel())
    w, k = times.shape
    centres = pos.reshape(w, k, 3) + np.einsum("wkij,wj->wki", R.reshape(w, k, 3, 3), offsets)
    z = rec.truth.height_at(centres[..., 0], centres[..., 1])
    out = np.concatenate([centres[..., :2], z[..., None]], axis=-1)
    return np.where(ok[..., None], out, np.nan)


def evaluate(paths: list[Path], lookahead_m: float, step_m: float):
    """Per variant: errors (N,), distances (N,) and drop counts over all frames."""
    errors = {v: [] for v in VARIANTS}
    dists = {v: [] for v in VARIANTS}
    counts = {v: dict.fromkeys(PROJECTION_REASONS, 0) for v in VARIANTS}
    frames = 0
    for path in paths:
        rec = open_recording(path)
        if rec.truth is None or not rec.frames:
            print(f"skipped {path}: no truth or no frames")
            continue
        cam = PinholeCamera.from_calibration(rec.calibration["camera"])
        robot = RobotGeometry.from_robot(rec.robot)
        truth = pose_track(rec, "pose")  # exact in simulation: the reference's poses
        streams = {s: pose_track(rec, s) for s in ("pose", "odometry") if rec.has_stream(s)}
        for frame in rec.frames:
            t_f = float(frame.t)
            if not truth.t[0] <= t_f <= truth.t[-1]:
                continue
            depth = frame.depth()
            T_cam_true = camera_pose(truth, t_f, rec.T_base_cam)
            frames += 1
            for stream, ground in VARIANTS:
                poses = streams.get(stream)
                if poses is None or not poses.t[0] <= t_f <= poses.t[-1]:
                    continue
                c = future_wheel_contacts(
                    poses, t_f, robot, lookahead_m=lookahead_m, step_m=step_m, ground=ground
                )
                T_cam = camera_pose(poses, t_f, rec.T_base_cam)
                pr = project_points(c.points_world, cam, T_cam, depth)
                ref = project_points(
                    true_contacts(rec, truth, c.times, rec.robot), cam, T_cam_true, depth
                )
                for r in PROJECTION_REASONS:
                    counts[(stream, ground)][r] += pr.counts[r]
                both = pr.kept & ref.kept
                errors[(stream, ground)].append(np.linalg.norm(pr.uv[both] - ref.uv[both], axis=-1))
                t_world_cam = T_cam_true[:3, 3]
                pts = true_contacts(rec, truth, c.times, rec.robot)[both]
                dists[(stream, ground)].append(np.linalg.norm(pts - t_world_cam, axis=-1))
    return (
        {v: np.concatenate(e) if e else np.zeros(0) for v, e in errors.items()},
        {v: np.concatenate(d) if d else np.zeros(0) for v, d in dists.items()},
        counts,
        frames,
    )


def print_table(errors, dists, counts, frames: int) -> None:
    print(f"\n{frames} frames; pixel error of projected future wheel contacts vs truth")
    head = f"{'stream / ground':18s}" + "".join(
        f"  {f'{lo:.1f}-{hi:.1f} m':>20s}" for lo, hi in BINS_M
    )
    print(head)
    print(f"{'':18s}" + "".join(f"  {'median p90 (n)':>20s}" for _ in BINS_M))
    medians = {}
    for v in VARIANTS:
        e, d = errors[v], dists[v]
        cells = []
        for b in BINS_M:
            m = (d >= b[0]) & (d < b[1])
            if m.sum() == 0:
                cells.append(f"{'-':>20s}")
                continue
            med, p90 = np.median(e[m]), np.percentile(e[m], 90)
            medians[(v, b)] = med
            cells.append(f"{f'{med:.2f} {p90:.2f} ({int(m.sum())})':>20s}")
        print(f"{v[0] + ' / ' + v[1]:18s}" + "".join(f"  {c}" for c in cells))
    print(
        "\ngoal (median px): "
        + ", ".join(
            f"{lo:.1f}-{hi:.1f} m < {g:.0f} px: pose/pose "
            f"{medians.get((('pose', 'pose'), (lo, hi)), np.nan):.2f} "
            f"({'met' if medians.get((('pose', 'pose'), (lo, hi)), np.inf) < g else 'NOT met'})"
            for (lo, hi), g in GOALS_PX.items()
        )
    )
    print(
        "ratio of medians flat / pose: "
        + ", ".join(
            f"{lo:.1f}-{hi:.1f} m {medians[(('pose', 'flat'), (lo, hi))] / medians[(('pose', 'pose'), (lo, hi))]:.2f}"
            for lo, hi in BINS_M
            if (("pose", "flat"), (lo, hi)) in medians and (("pose", "pose"), (lo, hi)) in medians
        )
    )
    print("\nprojection counts (all frames, four wheels):")
    print(f"{'stream / ground':18s}" + "".join(f"{r:>10s}" for r in PROJECTION_REASONS))
    for v in VARIANTS:
        print(
            f"{v[0] + ' / ' + v[1]:18s}"
            + "".join(f"{counts[v][r]:>10d}" for r in PROJECTION_REASONS)
        )


def draw_figure(path: Path, out: Path, frame_index: int, lookahead_m: float) -> None:
    """The frame with projected contacts (pose: green, flat: red, truth: blue), the cells
    (yellow) and, below, the first 14 valid rectified cells (far edge up)."""
    rec = open_recording(path)
    cam = PinholeCamera.from_calibration(rec.calibration["camera"])
    robot = RobotGeometry.from_robot(rec.robot)
    poses = pose_track(rec, "pose")
    frame = rec.frames[min(frame_index, len(rec.frames) - 1)]
    t_f = float(frame.t)
    T_cam = camera_pose(poses, t_f, rec.T_base_cam)
    img = cv2.cvtColor(frame.rgb(), cv2.COLOR_RGB2BGR)
    img = cv2.resize(img, None, fx=2, fy=2, interpolation=cv2.INTER_NEAREST)
    c_pose = future_wheel_contacts(poses, t_f, robot, lookahead_m=lookahead_m, step_m=0.1)
    c_flat = future_wheel_contacts(
        poses, t_f, robot, lookahead_m=lookahead_m, step_m=0.1, ground="flat"
    )
    ref = true_contacts(rec, poses, c_pose.times, rec.robot)
    for pts, colour, r in (
        (ref, (255, 80, 0), 4),
        (c_flat.points_world, (0, 0, 255), 2),
        (c_pose.points_world, (0, 220, 0), 2),
    ):
        pr = project_points(pts, cam, T_cam, frame.depth())
        for u, v in pr.uv[pr.kept]:
            cv2.circle(img, (int(round(2 * u + 0.5)), int(round(2 * v + 0.5))), r, colour, -1)
    cells = ground_cell_patches(poses, t_f, robot, rec.T_base_cam, lookahead_m=lookahead_m)
    for corners in cells.corners_world():
        pr = project_points(corners, cam, T_cam)
        if pr.kept.all():
            cv2.polylines(img, [np.rint(2 * pr.uv + 0.5).astype(np.int32)], True, (0, 255, 255), 1)
    rect = rectify_patches(frame.rgb(), cells, cam, T_cam, size_px=(64, 64))
    tiles = [cv2.cvtColor(im, cv2.COLOR_RGB2BGR) for im, ok in zip(rect.images, rect.valid) if ok]
    tiles = tiles[:14] + [np.zeros((64, 64, 3), np.uint8)] * max(0, 14 - len(tiles))
    strip = np.concatenate(
        [np.concatenate(tiles[:7], axis=1), np.concatenate(tiles[7:14], axis=1)], axis=0
    )
    strip = cv2.resize(strip, (img.shape[1], int(strip.shape[0] * img.shape[1] / strip.shape[1])))
    figure = np.concatenate([img, strip], axis=0)
    figure = (figure // 16) * 16 + 8  # 16 levels per channel: a PNG under 100 KB for docs/
    cv2.imwrite(str(out), figure, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    print(f"figure: {out} (frame {frame.index} of {path.name}; green pose, red flat, blue truth)")


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("recordings", nargs="+", type=Path, help="recordings or folders of them")
    ap.add_argument("--lookahead-m", type=float, default=7.0)
    ap.add_argument("--step-m", type=float, default=0.1)
    ap.add_argument("--figure", type=Path, default=None, help="write a visual check PNG")
    ap.add_argument("--figure-frame", type=int, default=20)
    args = ap.parse_args()
    paths: list[Path] = []
    for p in args.recordings:
        paths += [p] if (p / "recording.json").is_file() else list_recordings(p)
    if not paths:
        raise SystemExit(f"footprint_accuracy: no recordings in {args.recordings}")
    errors, dists, counts, frames = evaluate(paths, args.lookahead_m, args.step_m)
    print_table(errors, dists, counts, frames)
    if args.figure is not None:
        draw_figure(paths[0], args.figure, args.figure_frame, args.lookahead_m)


if __name__ == "__main__":
    main()
