"""Image patches paired with what the wheels felt there: the data of the ``terrain_image`` family.

Pipeline, from configured folder to batches (seeds 000 and 001's self-supervision):

1. **Recordings** with camera frames and a pose (or odometry) stream: simulated (the default
   data set, a park driven under both lightings, simulated into ``default_recordings_dir``
   when absent, as the heightmap data is) or imported from a bag.
2. **Association** (:mod:`trav_nets.labels.footprint`): for every ``frame_stride``-th frame,
   ground patches along the wheels' future paths over ``lookahead_m`` (seed 000's grid
   cells, ``patch_kind=cell``, or seed 001's wheel-track ROIs, ``wheel_track``), on the
   ground model ``ground`` (the recorded pose heights, or seed 000's flat ground), from the
   robot's own ``pose_stream``, never from ``truth/``. A patch is kept when its whole
   rectangle is in view, its centre is not occluded in the depth image (where the recording
   has depth), its camera distance is within ``[min_distance_m, max_distance_m]`` and its
   crossing ended inside the recording; the others are counted by reason. Of the kept ones,
   at most ``patches_per_frame`` per frame, spread evenly over distance.
3. **Rectified top-down patches** of ``patch_px`` x ``patch_px`` pixels over the patch's
   ``patch_m`` (seed 000's cell: ``patch_m`` x ``patch_m``), so the scale does not change
   with distance. With ``margin_px`` > 0 each image holds, at the same scale, a margin of
   that many pixels of the ground around the patch on every side (where that ground is out
   of view: the mean colour, :data:`MARGIN_FILL`): the patch CNN then trains with real
   neighbours under its receptive field, as the dense predictor sees them in a frame, and
   pools only the patch's own cells. Which patches are kept does not change (the patch
   itself must be in view), nor does the patch inside the margin: pixel for pixel it is
   the image cut without a margin.
4. **Vibration target** (the previous issue's): the vertical acceleration in a window of
   ``window_s`` centred on the time the patch's wheel crossed its centre, its cost
   (:func:`trav_nets.features.vibration_cost`, ``cost``) and that cost normalised for the
   window's mean speed by the robot's measured power law (``speed_normalisation``:
   ``auto`` reads ``conf/vibration/<robot>.yaml``; a path; or ``none``). Patches crossed
   slower than ``min_speed_m_s`` (default 0.2 m/s: the simulator's normalised cost is flat
   within 15 % from 0.18 m/s up, and starts and stops shake more than the power law says)
   are dropped (``slow``).
5. **Per patch** besides the pixels and the cost: the terrain class of the ground (the
   ``truth/`` class map at the patch centre in simulation, for evaluation and for
   ``target=class``; ``meta.terrain`` for imported recordings), the camera distance, the
   lighting (``meta.lighting.mode``), the speed, the recording and frame, and the three
   accelerometer axes in the same window (``accel``: seed 000's accelerometric features).
   With ``class_labels=cells`` also the class under every pixel of the patch's image
   (``pixel_class``, the same class map looked up at each pixel's ground point), from
   which a training patch's cells take their labels (:class:`PatchDataset`).
6. **Cache** under a fingerprint of every file read and of the settings.
7. **Split by world** (all recordings of one simulated world, both of its lightings, go to
   one split; an imported recording is a world of its own), as the heightmap data:
   ``val_worlds`` and ``test_worlds``.

``target`` selects what the batches carry as ``y``: ``vibration`` (self-supervised: the
normalised cost, the default) or ``class``. Every batch is ``(patches, cost, class)``:
``patches (B, 3, S + 2 m, S' + 2 m)`` uint8 RGB (m = ``margin_px``), ``cost (B,)`` float32
(NaN: none), ``class (B,)`` int64 (-1: none); the task picks what it learns from. With
``class_labels=cells`` the training batches' ``class`` is ``(B, h, w)``: the class of each
cell of the patch CNN's map (cell u centred on pixel 8 u).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from torch.utils.data import Dataset
from torchvision import tv_tensors

from trav_nets.data_modules.augment import check_border_paste, paste_borders
from trav_nets.data_modules.base import SPLITS, RecordingDataModule, world_of
from trav_nets.data_modules.vibration import load_speed_normalisation, recording_samples
from trav_nets.features.vibration import VIBRATION_COST_KINDS, vibration_cost
from trav_nets.labels.footprint import (
    PATCH_KINDS,
    GroundPatches,
    PoseTrack,
    RobotGeometry,
    camera_pose,
    ground_cell_patches,
    project_points,
    rectify_patches,
    wheel_track_patches,
)
from trav_nets.labels.vibration import (
    SpeedFit,
    imu_rate_hz,
    resolve_rate_hz,
    speed_normalised_cost,
)
from trav_nets.nets.patch_cnn import RGB_MEAN, STRIDE, crop_margin
from trav_nets.recordings import Recording, RecordingError, open_recording
from trav_nets.recordings.format import read_json

log = logging.getLogger(__name__)

BUILD_VERSION = 2  # 2: accel windows per patch
TARGETS = ("vibration", "class")
#: what a training patch's class label is (``data.class_labels``): the class under its
#: centre, or the class under each of its cells (module docstring)
CLASS_LABELS = ("patch", "cells")
POSE_STREAMS = ("pose", "odometry")
#: why a candidate patch was not kept (counted in ``dropped``)
DROP_REASONS = (
    "not_in_view",  # a corner behind the camera or outside the image
    "occluded",  # the centre is behind something in the depth image
    "too_near",
    "too_far",
    "crossing_unfinished",  # the recording ended with a wheel still on it
    "window_outside_imu",  # the vibration window leaves the IMU stream
    "slow",  # crossed slower than min_speed_m_s (or than the speed fit covers)
    "over_per_frame",  # more kept patches than patches_per_frame
)


@dataclass(frozen=True)
class PatchSettings:
    """Everything that shapes the built patches (the cache fingerprint holds it)."""

    patch_kind: str = "cell"
    patch_m: float = 0.3
    patch_px: int = 64
    lookahead_m: float = 5.0
    min_distance_m: float = 1.0
    max_distance_m: float = 6.0
    patches_per_frame: int = 6
    frame_stride: int = 1
    ground: str = "pose"
    pose_stream: str = "pose"
    window_s: float = 1.7
    rate_hz: float | None = None
    cost: str = "amplitude_distance"
    min_speed_m_s: float = 0.2
    wheels: tuple[str, ...] = ("fl", "fr")
    margin_px: int = 0
    pixel_classes: bool = False  # also the class map of every pixel (data.class_labels=cells)

    def __post_init__(self) -> None:
        if self.patch_kind not in PATCH_KINDS:
            raise ValueError(f"data.patch_kind={self.patch_kind!r}: expected one of {PATCH_KINDS}")
        if self.pose_stream not in POSE_STREAMS:
            raise ValueError(
                f"data.pose_stream={self.pose_stream!r}: expected one of {POSE_STREAMS}"
            )
        if self.cost not in VIBRATION_COST_KINDS:
            raise ValueError(f"data.cost={self.cost!r}: expected one of {VIBRATION_COST_KINDS}")
        self._check_numbers()

    def _check_numbers(self) -> None:
        for name in ("patch_m", "lookahead_m", "window_s", "max_distance_m"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"data.{name}={getattr(self, name)}: expected a value > 0")
        if not float(self.min_speed_m_s) >= 0:
            raise ValueError(f"data.min_speed_m_s={self.min_speed_m_s}: expected a speed >= 0")
        if not 0 <= float(self.min_distance_m) < float(self.max_distance_m):
            raise ValueError(
                f"data.min_distance_m={self.min_distance_m}: expected 0 <= min_distance_m < "
                f"max_distance_m={self.max_distance_m}"
            )
        for name in ("patch_px", "patches_per_frame", "frame_stride"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"data.{name}={v!r}: expected a whole number >= 1")
        if self.patch_px < 8:
            raise ValueError(f"data.patch_px={self.patch_px}: expected at least 8 pixels")
        m = self.margin_px
        if isinstance(m, bool) or not isinstance(m, int) or m < 0:
            raise ValueError(f"data.margin_px={m!r}: expected a whole number of pixels >= 0")

    def to_json(self) -> dict[str, Any]:
        d = dict(self.__dict__)
        d["wheels"] = list(self.wheels)
        for key in ("margin_px", "pixel_classes"):  # off: the fingerprint from before them
            if not d[key]:
                del d[key]
        return d


@dataclass
class _Collected:
    """Per-patch arrays of one recording, while building."""

    patches: list[np.ndarray] = field(default_factory=list)
    columns: dict[str, list[np.ndarray]] = field(default_factory=dict)

    def add(self, images: np.ndarray, **cols: np.ndarray) -> None:
        self.patches.append(images)
        for k, v in cols.items():
            self.columns.setdefault(k, []).append(np.asarray(v))


def _files_read(path: Path) -> list[str]:
    """The files of a recording its patches are made from (the cache fingerprint)."""
    files = ["recording.json", "calibration.json", "frames/frames.csv"]
    files += ["truth/world.json", "truth/world.npz"]
    info = read_json(path / "recording.json", f"recording '{path.name}'")
    for name, stream in sorted(info.get("streams", {}).items()):
        if isinstance(stream, dict):
            files.append(str(stream.get("file", f"streams/{name}.csv")))
    index = path / "frames" / "frames.csv"
    if index.is_file():
        for line in index.read_text().splitlines()[1:]:
            parts = line.split(",")
            files += [f"frames/{p}" for p in parts[2:4] if p]
    return files


def _pose_track(rec: Recording, stream: str) -> PoseTrack:
    if not rec.has_stream(stream):
        raise RecordingError(
            f"recording '{rec.name}': no '{stream}' stream for the footprint (data.pose_stream; "
            f"it has {sorted(rec.streams())})"
        )
    s = rec.stream(stream)
    return PoseTrack(
        t=s.t,
        positions=np.column_stack([s["x"], s["y"], s["z"]]),
        quats=np.column_stack([s["qw"], s["qx"], s["qy"], s["qz"]]),
    )


def _lighting(rec: Recording) -> str:
    light = rec.user_meta.get("lighting")
    if isinstance(light, dict) and isinstance(light.get("mode"), str):
        return light["mode"]
    return str(light) if isinstance(light, str) else "unknown"


def _patches_of_frame(
    poses: PoseTrack,
    t: float,
    robot: RobotGeometry,
    T_base_cam: np.ndarray,
    s: PatchSettings,
    i: int,
) -> GroundPatches:
    if s.patch_kind == "cell":
        return ground_cell_patches(
            poses,
            t,
            robot,
            T_base_cam,
            cell_m=s.patch_m,
            lookahead_m=s.lookahead_m,
            wheels=s.wheels,
            ground=s.ground,
            frame_index=i,
        )
    count = max(1, int(s.lookahead_m // s.patch_m))
    return wheel_track_patches(
        poses,
        t,
        robot,
        T_base_cam,
        start_m=0.0,
        length_m=s.patch_m,
        count=count,
        wheels=s.wheels,
        ground=s.ground,
        frame_index=i,
    )


def spread_over_distance(distance_m: np.ndarray, n: int) -> np.ndarray:
    """Indices of at most ``n`` of the (P,) distances, evenly spread from nearest to farthest
    (all when P <= n), in increasing distance."""
    order = np.argsort(distance_m, kind="stable")
    if order.size <= n:
        return order
    picks = np.unique(np.round(np.linspace(0, order.size - 1, n)).astype(int))
    return order[picks]


#: RGB of the margin's pixels whose ground is out of view: the nets' mean input colour
#: (:data:`trav_nets.nets.patch_cnn.RGB_MEAN`), which normalises to zero, as zero padding
MARGIN_FILL = tuple(round(255 * c) for c in RGB_MEAN)


def patch_size_px(s: PatchSettings, robot: RobotGeometry) -> tuple[int, int]:
    """(h, w) pixels of a rectified patch without its margin: ``patch_px`` square for a
    cell; for a wheel-track ROI ``patch_px`` along the track by the tyre's width across it
    at the same scale (at least 8)."""
    if s.patch_kind == "cell":
        return s.patch_px, s.patch_px
    return s.patch_px, max(8, round(s.patch_px * robot.wheel_width_m / s.patch_m))


def _frame_patches(
    rec: Recording,
    i: int,
    poses: PoseTrack,
    robot: RobotGeometry,
    s: PatchSettings,
    dropped: dict[str, int],
) -> tuple[GroundPatches, np.ndarray, np.ndarray | None] | None:
    """The kept patches of frame ``i``, their (P, S, S', 3) uint8 images (with the margin)
    and, with ``pixel_classes``, the (P, S, S', 2) world x, y of the ground at each of
    their pixels (else None); None when the frame has no kept patch."""
    t = float(rec.frame_times[i])
    if not poses.t[0] <= t <= poses.t[-1]:
        return None
    T_base_cam = rec.T_base_cam
    gp = _patches_of_frame(poses, t, robot, T_base_cam, s, i)
    if len(gp) == 0:
        return None
    frame = rec.frames[i]
    cam = rec.camera
    T_world_cam = camera_pose(poses, t, T_base_cam)
    corners = project_points(gp.corners_world().reshape(-1, 3), cam, T_world_cam)
    keep = corners.kept.reshape(-1, 4).all(axis=1)  # the whole rectangle in view
    dropped["not_in_view"] += int((~keep).sum())
    depth = frame.depth()
    if depth is not None:
        proj = project_points(gp.center_world, cam, T_world_cam, depth)
        occluded = keep & ~proj.kept
        dropped["occluded"] += int(occluded.sum())
        keep &= proj.kept
    d = gp.camera_distance_m
    for reason, bad in (("too_near", d < s.min_distance_m), ("too_far", d > s.max_distance_m)):
        dropped[reason] += int((keep & bad).sum())
        keep &= ~bad
    unfinished = ~np.isfinite(gp.t_exit)
    dropped["crossing_unfinished"] += int((keep & unfinished).sum())
    keep &= ~unfinished
    idx = np.flatnonzero(keep)
    if idx.size == 0:
        return None
    chosen = idx[spread_over_distance(d[idx], s.patches_per_frame)]
    dropped["over_per_frame"] += int(idx.size - chosen.size)
    picked = _select(gp, chosen)
    px = patch_size_px(s, robot)
    m = s.margin_px
    cut, size = (picked.with_margin(px, m), (px[0] + 2 * m, px[1] + 2 * m)) if m else (picked, px)
    fill = {"border_value": MARGIN_FILL} if m else {}
    rect = rectify_patches(frame.rgb(), cut, cam, T_world_cam, size_px=size, **fill)
    ground_xy = cut.grid_world(size)[..., :2] if s.pixel_classes else None
    return picked, rect.images, ground_xy


def _select(gp: GroundPatches, idx: np.ndarray) -> GroundPatches:
    """The patches ``idx`` of ``gp``."""
    fields_ = {}
    for k, v in gp.__dict__.items():
        fields_[k] = v[idx] if isinstance(v, np.ndarray) else v
    return GroundPatches(**fields_)


#: the IMU channels kept per patch (seed 000's accelerometric classifier reads them)
ACCEL_CHANNELS = ("imu.ax", "imu.ay", "imu.az")


def _vibration_targets(
    rec: Recording,
    t_center: np.ndarray,
    s: PatchSettings,
    rate_hz: float,
    fit: SpeedFit | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(cost_raw, cost, speed_m_s, inside, accel (P, 3, T) float32) of the windows centred
    on each time: T = round(window_s rate_hz) samples from the first at or after
    ``t - window_s / 2``."""
    samples = recording_samples(rec, rate_hz, [*ACCEL_CHANNELS, "a_vertical"])
    times, az = samples.times, samples.values[3]
    n = int(round(s.window_s * rate_hz))
    # T samples from the first at or after t - window_s / 2 (1 ns: float round-off)
    first = np.searchsorted(times, t_center - 0.5 * s.window_s - 1e-9)
    inside = (first >= 0) & (first + n <= times.size)
    first = np.where(inside, first, 0)
    cols = first[:, None] + np.arange(n)[None, :]
    cols = np.minimum(cols, times.size - 1)
    win = az[cols]
    raw = vibration_cost(torch.from_numpy(win), rate_hz, s.cost).numpy()
    speed = np.nanmean(samples.speed_m_s[cols], axis=1) if cols.size else np.zeros(0)
    cost = raw if fit is None else speed_normalised_cost(raw, speed, fit)
    cost = np.where(speed >= s.min_speed_m_s, cost, np.nan)
    accel = samples.values[:3][:, cols].transpose(1, 0, 2).astype(np.float32)
    return raw, cost, speed, inside & np.isfinite(win).all(axis=1), accel


def recording_patches(
    path: Path,
    s: PatchSettings,
    rate_hz: float,
    fit: SpeedFit | None,
    dropped: dict[str, int],
    class_names: dict[str, int],
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The patches of one recording: (P, 3, S, S') uint8 and their per-patch columns."""
    rec = open_recording(path)
    if not rec.has_camera or len(rec.frames) == 0:
        raise RecordingError(f"recording '{rec.name}': no camera frames; patches need them")
    poses = _pose_track(rec, s.pose_stream)
    robot = RobotGeometry.from_robot(rec.robot)
    got = _Collected()
    for i in range(0, len(rec.frames), s.frame_stride):
        out = _frame_patches(rec, i, poses, robot, s, dropped)
        if out is None:
            continue
        gp, images, ground_xy = out
        more = {}
        if ground_xy is not None:  # the class under every pixel, as the centre's (int8)
            ids = _terrain_classes(rec, ground_xy.reshape(-1, 2), class_names)
            more["pixel_class"] = ids.reshape(ground_xy.shape[:-1]).astype(np.int8)
        got.add(
            images,
            **more,
            t_center=gp.t_center,
            center_world=gp.center_world,
            distance_m=gp.camera_distance_m,
            frame=gp.frame_index,
            t_frame=gp.t_frame,
            heading_rad=gp.heading_rad,
        )
    if not got.patches:
        h, w = patch_size_px(s, robot)
        return np.zeros((0, 3, h + 2 * s.margin_px, w + 2 * s.margin_px), np.uint8), {}
    cols = {k: np.concatenate(v) for k, v in got.columns.items()}
    images = np.concatenate(got.patches)
    raw, cost, speed, inside, accel = _vibration_targets(rec, cols["t_center"], s, rate_hz, fit)
    dropped["window_outside_imu"] += int((~inside).sum())
    slow = inside & ~np.isfinite(cost)
    dropped["slow"] += int(slow.sum())
    ok = inside & ~slow
    cols = {k: v[ok] for k, v in cols.items()}
    cols.update(cost_raw=raw[ok], cost=cost[ok], speed_m_s=speed[ok], accel=accel[ok])
    cols["terrain_class"] = _terrain_classes(rec, cols["center_world"], class_names)
    return np.ascontiguousarray(images[ok].transpose(0, 3, 1, 2)), cols


def _terrain_classes(rec: Recording, xyz: np.ndarray, names: dict[str, int]) -> np.ndarray:
    """(P,) ids into ``names`` (grown as classes appear) of the ground's class; -1 unknown."""
    terrain = rec.user_meta.get("terrain")
    if isinstance(terrain, str):
        ids = np.full(xyz.shape[0], names.setdefault(terrain, len(names)), dtype=np.int64)
        return ids
    truth = rec.truth
    if truth is None:
        return np.full(xyz.shape[0], -1, dtype=np.int64)
    raw = np.asarray(truth.class_at(xyz[:, 0], xyz[:, 1]), dtype=np.int64)
    out = np.full(raw.shape, -1, dtype=np.int64)
    for cid in np.unique(raw[raw >= 0]):
        out[raw == cid] = names.setdefault(str(truth.classes[int(cid)]), len(names))
    return out


def ground_class_purity(
    class_at: Callable[[np.ndarray, np.ndarray], np.ndarray],
    centre_xy: np.ndarray,
    heading_rad: np.ndarray,
    size_m: tuple[float, float],
    grid: int = 16,
) -> np.ndarray:
    """(P,) fraction of each patch's ground rectangle whose class is the class at its centre.

    Args:
        class_at: class ids of world points ``(x, y)`` (e.g. ``truth.class_at``).
        centre_xy: (P, 2+) patch centres, world, m.
        heading_rad: (P,) world yaw of each patch's length axis.
        size_m: (length along the heading, width across it), m.
        grid: the rectangle is sampled at the centres of ``grid`` x ``grid`` equal cells.
    """
    if grid < 1:
        raise ValueError(f"ground_class_purity: grid must be >= 1, got {grid}")
    u = (np.arange(grid) + 0.5) / grid - 0.5  # cell centres in (-0.5, 0.5)
    du, dv = np.meshgrid(u * size_m[0], u * size_m[1], indexing="ij")
    du, dv = du.ravel()[None], dv.ravel()[None]
    cx, cy = centre_xy[:, 0:1], centre_xy[:, 1:2]
    c, s = np.cos(heading_rad)[:, None], np.sin(heading_rad)[:, None]
    classes = class_at(cx + c * du - s * dv, cy + s * du + c * dv)
    return (classes == class_at(cx, cy)).mean(axis=1)


def _resolve_rate(paths: Sequence[Path], rate_hz: float | None) -> float:
    names, rates = [], []
    for p in paths:
        rec = open_recording(p)
        if not rec.has_stream("imu"):
            raise RecordingError(f"recording '{rec.name}': no 'imu' stream for vibration targets")
        names.append(rec.name)
        rates.append(imu_rate_hz(rec.stream("imu").t))
    return resolve_rate_hz(names, rates, rate_hz)


def build_patch_dataset(
    paths: Sequence[Path],
    settings: PatchSettings,
    fit: SpeedFit | None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Patches and targets of all recordings (what is cached).

    Returns:
        dict with patches (N, 3, S, S') uint8 RGB; accel (N, 3, T) float32, m/s^2, the
        accelerometer (:data:`ACCEL_CHANNELS`, imu frame) in the cost's window at rate_hz;
        cost, cost_raw, speed_m_s, distance_m,
        t_frame, t_center, heading_rad (N,) float; center_world (N, 3) float64; frame,
        recording, terrain_class (-1: unknown), lighting (N,) int64; class_names,
        recordings, worlds, lighting_names (lists of str); rate_hz, window_s (float);
        dropped {reason: count}; settings (dict).
    """
    rate = _resolve_rate(paths, settings.rate_hz)
    dropped = dict.fromkeys(DROP_REASONS, 0)
    class_ids: dict[str, int] = {}
    lights: dict[str, int] = {}
    images, columns = [], []
    for r, path in enumerate(paths):
        imgs, cols = recording_patches(path, settings, rate, fit, dropped, class_ids)
        if progress is not None:
            progress(r + 1, len(paths))
        if not cols:
            continue
        n = imgs.shape[0]
        light = lights.setdefault(_lighting(open_recording(path)), len(lights))
        cols["recording"] = np.full(n, r, dtype=np.int64)
        cols["lighting"] = np.full(n, light, dtype=np.int64)
        images.append(imgs)
        columns.append(cols)
    if not images:
        raise ValueError(
            f"no patches in {len(paths)} recording(s) (dropped: {dropped}); check the camera "
            "calibration, data.min_distance_m / max_distance_m and data.lookahead_m"
        )
    # classes sorted by name: ids independent of the order recordings are read
    order = sorted(class_ids)
    if settings.pixel_classes and len(order) > 127:
        raise ValueError(
            f"data.class_labels=cells: {len(order)} terrain classes; the pixel class maps "
            "are int8 and hold at most 127"
        )
    remap = np.array([order.index(n) for n in sorted(class_ids, key=class_ids.get)] + [-1])
    out: dict[str, Any] = {"patches": torch.from_numpy(np.concatenate(images))}
    for key in columns[0]:
        v = np.concatenate([c[key] for c in columns])
        if key == "pixel_class":  # (N, S, S') int8 (-1: unknown), ids as terrain_class's
            out[key] = torch.from_numpy(remap[v.astype(np.int64)].astype(np.int8))
            continue
        if key == "terrain_class":
            v = remap[v]
        dtype = torch.int64 if v.dtype.kind in "iu" else torch.float64
        out[key] = torch.from_numpy(v).to(torch.float32 if key == "accel" else dtype)
    for key in ("cost", "cost_raw", "speed_m_s", "distance_m"):
        out[key] = out[key].float()
    out.update(
        class_names=order,
        recordings=[p.name for p in paths],
        worlds=[world_of(p) for p in paths],
        lighting_names=sorted(lights, key=lights.get),
        rate_hz=float(rate),
        window_s=float(settings.window_s),
        dropped=dropped,
        settings=settings.to_json(),
    )
    return out


def frame_truth(rec: Recording, i: int, classes: Sequence[str]) -> dict[str, Any]:
    """``rgb``, ``depth``, ``truth_class`` and ``ground`` of frame ``i`` of a simulated recording, as
    :meth:`PatchDataModule.example_frames` gives them (``classes``: the class names whose
    indices ``truth_class`` holds)."""
    frame = rec.frames[i]
    rgb = frame.rgb()
    depth = frame.depth()
    truth = rec.truth
    h, w = rgb.shape[:2]
    if depth is None or truth is None:
        unknown = np.full((h, w), -1, np.int64)
        return {"rgb": rgb, "depth": depth, "truth_class": unknown, "ground": None}
    cam = rec.camera
    p_cam = cam.rays() * depth[..., None]
    T = rec.T_world_cam(float(rec.frame_times[i]))
    p = p_cam.reshape(-1, 3) @ T[:3, :3].T + T[:3, 3]
    seen = np.isfinite(p).all(axis=1)
    x, y = np.where(seen, p[:, 0], 0.0), np.where(seen, p[:, 1], 0.0)
    ground = seen & (np.abs(p[:, 2] - truth.height_at(x, y)) < 0.15)
    raw = np.where(ground, truth.class_at(x, y), -1)
    ids = np.full(raw.shape, -1, dtype=np.int64)
    for cid, name in truth.classes.items():
        if name in classes:
            ids[raw == cid] = list(classes).index(name)
    return {
        "rgb": rgb,
        "depth": depth,
        "truth_class": ids.reshape(h, w),
        "ground": ground.reshape(h, w),
    }


class PatchDataset(Dataset):
    """(image (3, S + 2 m, S' + 2 m) uint8, cost () float32, class () int64) triples,
    batched by ``__getitems__``; ``transform`` (train only) maps each image, after
    ``batch_transform`` (train only) has mapped the batch.

    ``images`` are the patches with their margin of ``margin_px`` = m pixels of ground on
    every side (none by default), what the batches carry; ``patches`` are the patches
    alone, (N, 3, S, S') (a view of ``images``: what the hand-made features describe).

    With ``pixel_classes`` (N, S + 2 m, S' + 2 m) int8, the class under every pixel of
    ``images`` (-1: unknown), the class of a sample is instead its cells' classes:
    ``(ceil((S + 2 m) / c), ceil((S' + 2 m) / c))`` int64, the class at pixel ``c u`` of
    row and column, c = ``cell_px`` (where the patch CNN centres its cell u), read after
    ``transform`` has moved the map with its image (``transform(image, Mask)``:
    :mod:`trav_nets.data_modules.augment`). ``classes`` (the class at the patch's centre)
    stays the patch's label.
    """

    def __init__(
        self,
        images: torch.Tensor,
        cost: torch.Tensor,
        classes: torch.Tensor,
        transform: Callable[..., Any] | None = None,
        batch_transform: Callable[[torch.Tensor], torch.Tensor] | None = None,
        margin_px: int = 0,
        pixel_classes: torch.Tensor | None = None,
        cell_px: int = STRIDE,
    ) -> None:
        self.images, self.cost, self.classes = images, cost, classes
        self.margin_px = int(margin_px)
        self.transform = transform
        self.batch_transform = batch_transform
        if pixel_classes is not None and (
            pixel_classes.shape != images.shape[:1] + images.shape[2:]
            or batch_transform is not None
        ):
            raise ValueError(
                f"PatchDataset: pixel_classes must be (N, H, W) = "
                f"{tuple(images.shape[:1] + images.shape[2:])} and no batch_transform "
                f"(it would move pixels the class map does not follow); got "
                f"{tuple(pixel_classes.shape)}"
            )
        self.pixel_classes = pixel_classes
        self.cell_px = int(cell_px)

    @property
    def patches(self) -> torch.Tensor:
        """(N, 3, S, S') uint8: the patches without their margin."""
        return crop_margin(self.images, self.margin_px)

    def __len__(self) -> int:
        return int(self.cost.shape[0])

    def __getitems__(self, idx: list[int]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        ii = torch.as_tensor(idx)
        x = self.images[ii]
        if self.pixel_classes is not None:
            return self._with_cells(x, ii)
        if self.batch_transform is not None:
            x = self.batch_transform(x)
        if self.transform is not None:  # per patch: each draws its own factors
            x = torch.stack([self.transform(p) for p in x])
        return x, self.cost[ii], self.classes[ii]

    def _with_cells(
        self, x: torch.Tensor, ii: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The batch with its cells' classes (class docstring)."""
        maps = self.pixel_classes[ii]
        if self.transform is not None:  # per patch: the map follows its image's geometry
            pairs = [self.transform(p, tv_tensors.Mask(m)) for p, m in zip(x, maps)]
            x = torch.stack([p for p, _ in pairs])
            maps = torch.stack([m.as_subclass(torch.Tensor) for _, m in pairs])
        c = self.cell_px
        return x, self.cost[ii], maps[:, ::c, ::c].to(torch.int64)

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        x, c, y = self.__getitems__([i])
        return x[0], c[0], y[0]


def _check_class_labels(class_labels: str, target: str, border_paste_p: float) -> bool:
    """Whether ``data.class_labels`` asks for the cells' classes; a ValueError naming the
    key where it is unknown or cannot be learned with the other settings."""
    if class_labels not in CLASS_LABELS:
        raise ValueError(f"data.class_labels={class_labels!r}: expected one of {CLASS_LABELS}")
    if class_labels != "cells":
        return False
    if target != "class":
        raise ValueError(
            f"data.class_labels=cells labels the classes a net learns; data.target={target!r} "
            "learns none (set data.target=class)"
        )
    if float(border_paste_p) > 0:
        raise ValueError(
            f"data.class_labels=cells: data.border_paste_p={border_paste_p} pastes pixels "
            "whose classes the cell labels would not carry; set it to 0"
        )
    return True


def _remapped(ids: torch.Tensor, remap: torch.Tensor, chunk: int = 1024) -> torch.Tensor:
    """int8 class ids ``ids`` (any shape, -1: unknown) mapped through ``remap`` (K + 1,
    its last entry -1), in chunks: an int64 copy of a whole class map would be 8 times
    its size."""
    if torch.equal(remap[:-1], torch.arange(len(remap) - 1)):
        return ids
    out = torch.empty_like(ids)
    for i in range(0, ids.shape[0], chunk):
        out[i : i + chunk] = remap[ids[i : i + chunk].long()].to(ids.dtype)
    return out


class PatchDataModule(RecordingDataModule):
    """Rectified ground patches with vibration and class targets, split by world.

    Args:
        recordings_dir: folder of recordings with camera frames, IMU and pose.
        generate, default_recordings_dir, simulate: as the heightmap data (the default:
            a simulated park with the camera on, both lightings).
        cache_dir: where built patches are cached; None disables it.
        target: ``"vibration"`` or ``"class"`` (what ``y`` is; module docstring).
        patch_kind, patch_m, patch_px, lookahead_m, min_distance_m, max_distance_m,
            patches_per_frame, frame_stride, ground, pose_stream, window_s, rate_hz, cost,
            min_speed_m_s, wheels: :class:`PatchSettings` (module docstring).
        margin_px: pixels of the ground around each patch, at its scale, that its image
            also holds (module docstring, step 3); 0: none.
        speed_normalisation: ``"auto"`` (``conf/vibration/<robot>.yaml`` of the recordings'
            robot), a file, or ``"none"`` (raw costs).
        val_worlds, test_worlds: fractions (< 1) or counts (>= 1) of the worlds held out.
        split_seed: seed of the world shuffle.
        test_all_recordings: every patch in the test split (evaluating on a new folder).
        augment: photometric augmentation of training batches (a callable on (B, 3, S, S)
            uint8, e.g. :func:`trav_nets.data_modules.augment.photometric_augmentation`
            via Hydra); None: none.
        border_paste_p, border_paste_max: mixed-patch augmentation of training batches
            (:func:`trav_nets.data_modules.augment.paste_borders`: probability per patch
            and largest strip width as a fraction of the side); 0: off.
        class_labels: ``"patch"``: a training patch's class is the class under its
            centre; ``"cells"`` (``target=class`` only): the class under each of its
            cells (:class:`PatchDataset`), from the class under every pixel, built with
            the patches (the simulator's class map; ``meta.terrain`` for the whole
            patch). Validation and test patches keep the class under their centre.
        batch_size, num_workers, pin_memory: DataLoader settings.
    """

    family: ClassVar[str] = "terrain_image"
    config_name: ClassVar[str] = "patches"
    build_version: ClassVar[int] = BUILD_VERSION

    def __init__(
        self,
        recordings_dir: str,
        generate: bool | str = "auto",
        default_recordings_dir: str | None = None,
        simulate: dict[str, Any] | None = None,
        cache_dir: str | None = None,
        target: str = "vibration",
        patch_kind: str = "cell",
        patch_m: float = 0.3,
        patch_px: int = 64,
        lookahead_m: float = 5.0,
        min_distance_m: float = 1.0,
        max_distance_m: float = 6.0,
        patches_per_frame: int = 6,
        frame_stride: int = 1,
        ground: str = "pose",
        pose_stream: str = "pose",
        window_s: float = 1.7,
        rate_hz: float | None = None,
        cost: str = "amplitude_distance",
        min_speed_m_s: float = 0.2,
        wheels: Sequence[str] = ("fl", "fr"),
        margin_px: int = 0,
        speed_normalisation: str = "auto",
        val_worlds: float = 0.15,
        test_worlds: float = 0.2,
        split_seed: int = 0,
        test_all_recordings: bool = False,
        augment: Callable[[torch.Tensor], torch.Tensor] | None = None,
        border_paste_p: float = 0.0,
        border_paste_max: float = 0.4,
        class_labels: str = "patch",
        batch_size: int = 128,
        num_workers: int = 0,
        pin_memory: bool = False,
    ) -> None:
        super().__init__(recordings_dir, simulate)
        if target not in TARGETS:
            raise ValueError(f"data.target={target!r}: expected one of {TARGETS}")
        cells = _check_class_labels(class_labels, target, border_paste_p)
        self.settings = PatchSettings(
            patch_kind=patch_kind,
            patch_m=float(patch_m),
            patch_px=patch_px,
            lookahead_m=float(lookahead_m),
            min_distance_m=float(min_distance_m),
            max_distance_m=float(max_distance_m),
            patches_per_frame=patches_per_frame,
            frame_stride=frame_stride,
            ground=ground,
            pose_stream=pose_stream,
            window_s=float(window_s),
            rate_hz=None if rate_hz is None else float(rate_hz),
            cost=cost,
            min_speed_m_s=float(min_speed_m_s),
            wheels=tuple(wheels),
            margin_px=margin_px,
            # the pixels' classes are built only where a training split learns from them
            pixel_classes=cells and not test_all_recordings,
        )
        self.save_hyperparameters(logger=False, ignore=["augment"])
        self.augment = augment
        check_border_paste(border_paste_p, border_paste_max)
        self.normalisation: dict[str, Any] | None = None

    # ------------------------------------------------------------------ building
    def _speed_fit(self, paths: Sequence[Path]) -> SpeedFit | None:
        choice = str(self.hparams.speed_normalisation)
        if choice == "none":
            self.normalisation = None
            return None
        if choice == "auto":
            robots = {
                str(read_json(p / "recording.json", f"recording '{p.name}'")["robot"]["name"])
                for p in paths
            }
            if len(robots) != 1:
                raise ValueError(
                    f"data.speed_normalisation=auto: the recordings of {self.recordings_dir} "
                    f"come from robots {sorted(robots)}; name one file or set 'none'"
                )
            choice = robots.pop()
        norm = load_speed_normalisation(choice)
        cost = self.settings.cost
        if cost not in norm.fits:
            raise ValueError(
                f"data.speed_normalisation: {norm.path} has no fit for data.cost={cost!r} "
                f"(it has {sorted(norm.fits)})"
            )
        if abs(norm.window_s - self.settings.window_s) > 1e-9:
            log.warning(
                "data.window_s=%s but %s was fitted on %s s windows", self.settings.window_s,
                norm.path, norm.window_s,
            )  # fmt: skip
        fit = norm.fits[cost]
        self.normalisation = {
            "file": str(norm.path.name),
            "robot": norm.robot,
            "terrain_class": norm.terrain_class,
            "cost": cost,
            "a": fit.a,
            "b": fit.b,
            "reference_speed_m_s": fit.reference_speed_m_s,
            "min_speed_m_s": fit.min_speed_m_s,
        }
        return fit

    def files_read(self, path: Path) -> list[str]:
        return _files_read(path)

    def load(self, paths: list[Path]) -> dict[str, Any]:
        """The patches of ``paths`` (cached), their costs normalised by the speed fit."""
        fit = self._speed_fit(paths)
        config = {"settings": self.settings.to_json(), "normalisation": self.normalisation}

        def build() -> dict[str, Any]:
            log.info("building patches of %d recordings in %s", len(paths), self.recordings_dir)
            return build_patch_dataset(paths, self.settings, fit)

        return self.cached(paths, config, build)

    # ------------------------------------------------------------------ splitting
    def make_datasets(self, data: dict[str, Any]) -> None:
        self._make_datasets(list(data["class_names"]))

    def needed_splits(self) -> list[str]:
        """Training needs patches; an empty val or test split is reported by the run."""
        return [] if self.hparams.test_all_recordings else ["train"]

    def empty_split_message(self, empty: list[str]) -> str:
        return f"data.recordings_dir={self.recordings_dir}: no training patches"

    def _make_datasets(self, classes: list[str]) -> None:
        """Datasets of the splits, classes labelled by ``classes`` (-1: not among them).

        The training split carries class labels only under ``target=class``: with the
        default ``vibration`` target nothing but the self-supervised cost is learned, and the
        classes of val/test (the simulator's truth, where there is one) serve evaluation.
        """
        data = self.data
        names = list(data["class_names"])
        remap = torch.tensor([classes.index(n) if n in classes else -1 for n in names] + [-1])
        labels = remap[data["terrain_class"]]  # -1 indexes the trailing -1
        self.classes_ = list(classes)
        self.masks = self.split_masks(data["recording"])
        for name in SPLITS:
            mask = self.masks[name]
            y = labels[mask]
            train = name == "train"
            if train and self.hparams.target != "class":
                y = torch.full_like(y, -1)
            pixels = None
            if train and self.settings.pixel_classes:
                pixels = _remapped(data["pixel_class"][mask], remap)
            self.datasets[name] = PatchDataset(
                data["patches"][mask],
                data["cost"][mask],
                y,
                self.augment if train else None,
                self._border_paste if train and self.hparams.border_paste_p > 0 else None,
                margin_px=self.settings.margin_px,
                pixel_classes=pixels,
            )

    def _border_paste(self, batch: torch.Tensor) -> torch.Tensor:
        hp = self.hparams
        return paste_borders(batch, hp.border_paste_p, hp.border_paste_max, self.settings.margin_px)

    def align_classes(self, classes: Sequence[str]) -> None:
        """Label the patches by ``classes`` (a model's, in its output order)."""
        if self.data is None or not self.datasets:
            raise RuntimeError("align_classes: call setup() first")
        if list(classes) != self.classes_:
            self._make_datasets([str(c) for c in classes])

    # ------------------------------------------------------------------ what tasks read
    @property
    def class_names(self) -> list[str]:
        """The classes the datasets' labels index (the data's, or a model's)."""
        return list(getattr(self, "classes_", None) or self._load()["class_names"])

    def layout(self) -> dict[str, Any]:
        """What a patch task learns from its data: classes, patch geometry, cost."""
        data = self._load()
        s = self.settings
        return {
            "classes": list(data["class_names"]),
            "patch_px": int(s.patch_px),
            "patch_m": float(s.patch_m),
            "margin_px": int(s.margin_px),
            "cost": s.cost,
            "cost_unit": "m/s^2" if s.cost == "amplitude_distance" else "(m/s^2)^2",
            "speed_normalisation": self.normalisation,
        }

    def train_costs(self) -> torch.Tensor:
        """(N,) finite costs of the training split (the target's standardisation)."""
        c = self.datasets["train"].cost
        return c[torch.isfinite(c)]

    def train_patches(self) -> torch.Tensor:
        """(N, 3, S, S') uint8 patches of the training split (not augmented, no margin)."""
        return self.datasets["train"].patches

    def class_counts(self, split: str = "train") -> list[int]:
        """Patches per class (in class order) of a split (unknown classes left out)."""
        y = self.datasets[split].classes
        if split == "train" and self.hparams.target != "class":
            y = self.split_field("train", "terrain_class")
        return torch.bincount(y[y >= 0], minlength=len(self.class_names)).tolist()

    def split_field(self, split: str, key: str) -> torch.Tensor:
        """A per-patch field of the built data for the patches of ``split``."""
        if self.data is None or split not in self.masks:
            raise RuntimeError(f"split_field({split!r}, {key!r}): call setup() first")
        n = self.data["cost"].shape[0]
        have = sorted(
            k
            for k, v in self.data.items()
            if isinstance(v, torch.Tensor) and v.shape[:1] == (n,) and k != "patches"
        )
        if key not in have:
            raise KeyError(f"patch data of {self.recordings_dir}: no field {key!r}; has {have}")
        return self.data[key][self.masks[split]]

    def class_purity(self, split: str, grid: int = 16) -> torch.Tensor:
        """(N,) float64: for each patch of ``split``, the fraction of its ground that is of
        the class under its centre (its label); NaN where the recording has no class map.

        The ground is the patch's rectangle in the world (``patch_m`` along the heading by
        the rectified width across it), sampled at ``grid`` x ``grid`` points and looked up
        in the simulator's class map (``truth/``); a recording that names one terrain
        (``meta.terrain``) is pure throughout. 1 is a patch of one class; a patch that a
        gravel edge or a road's border crosses scores less. Evaluation only: the truth is
        never a training input.
        """
        if self.data is None or split not in self.masks:
            raise RuntimeError(f"class_purity({split!r}): call setup() first")
        mask = self.masks[split]
        rec = self.data["recording"][mask].numpy()
        centre = self.data["center_world"][mask].numpy()
        heading = self.data["heading_rad"][mask].numpy()
        s_px, w_px = (n - 2 * self.settings.margin_px for n in self.data["patches"].shape[-2:])
        size = (self.settings.patch_m, self.settings.patch_m * w_px / s_px)
        out = np.full(rec.shape, np.nan)
        for r in np.unique(rec):
            rows = np.flatnonzero(rec == r)
            recording = open_recording(self.recording_paths[int(r)])
            if isinstance(recording.user_meta.get("terrain"), str):
                out[rows] = 1.0
            elif recording.truth is not None:
                out[rows] = ground_class_purity(
                    recording.truth.class_at, centre[rows], heading[rows], size, grid
                )
        return torch.from_numpy(out)

    def summary(self) -> dict[str, Any]:
        """Patches, recordings, worlds, classes and lighting per split; drops."""
        out: dict[str, Any] = {}
        if self.data is None:
            return out
        lights = self.data["lighting_names"]
        for name, ds in self.datasets.items():
            light = self.split_field(name, "lighting")
            out[name] = {
                "recordings": len(self.splits[name]),
                "worlds": len({self.data["worlds"][i] for i in self.splits[name]}),
                "patches": len(ds),
                "patches_per_class": dict(zip(self.class_names, self.class_counts(name))),
                "patches_per_lighting": {n: int((light == i).sum()) for i, n in enumerate(lights)},
            }
        out["dropped_patches"] = dict(self.data["dropped"])
        out["speed_normalisation"] = self.normalisation
        return out

    def predictor_meta(self) -> dict[str, Any]:
        """Fields of meta.json that describe the training labels."""
        s = self.settings
        return {
            "labels": {
                "definition": f"vibration cost ({s.cost}) of the vertical acceleration in "
                f"{s.window_s} s centred on the wheel crossing the patch, normalised for speed",
                "patch_kind": s.patch_kind,
                "ground": s.ground,
                "pose_stream": s.pose_stream,
                "target": self.hparams.target,
                "class_labels": self.hparams.get("class_labels", "patch"),
            },
            "recordings_dir": str(self.recordings_dir),
        }

    def example_frames(self, split: str = "test", n: int = 4) -> list[dict[str, Any]]:
        """Up to ``n`` whole frames of a split's recordings, spread over them, with the
        ground truth a figure shows beside the predictions.

        Returns:
            dicts with ``rgb`` (H, W, 3) uint8; ``depth`` (H, W) float32 metres (None
            without a depth image); ``truth_class`` (H, W) int64 class ids
            (the split's classes) of the ground each pixel sees (from depth and the
            simulator's class map; -1 where unknown); ``ground`` (H, W) bool, pixels whose
            depth point lies within 0.15 m of the true terrain (None without depth or
            truth); ``recording`` and ``frame`` (its index).
        """
        if self.data is None or split not in self.splits:
            raise RuntimeError(f"example_frames({split!r}): call setup() first")
        recs = [self.recording_paths[i] for i in self.splits[split]]
        out: list[dict[str, Any]] = []
        if not recs or n < 1:
            return out
        picks = [(recs[j % len(recs)], j // len(recs)) for j in range(n)]
        for path, k in picks:
            rec = open_recording(path)
            count = len(rec.frames)
            if count == 0:
                continue
            i = int(round((k + 1) * count / (n // len(recs) + 2))) % count
            out.append({"recording": rec.name, "frame": i, **frame_truth(rec, i, self.class_names)})
        return out

    def example_inputs(self, split: str = "test", n: int = 2) -> torch.Tensor | None:
        """Up to ``n`` whole frames (N, 3, H, W) uint8 of a split's recordings, of the first
        one's size (the dense predictor's input; the exporter's parity check)."""
        if not self.splits.get(split):
            return None
        frames = [ex["rgb"] for ex in self.example_frames(split, n)]
        frames = [f for f in frames if f.shape == frames[0].shape]
        if not frames:
            return None
        return torch.from_numpy(np.ascontiguousarray(np.stack(frames).transpose(0, 3, 1, 2)))
