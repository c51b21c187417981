"""Building the terrain_image family's samples from recordings: ground patches of camera
frames along the future wheel paths, rectified top-down, each with the vibration the wheels
felt there and the class of its ground (steps 2-5 of :mod:`trav_nets.data_modules.patches`,
whose data module caches and splits what :func:`build_patch_dataset` returns).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from trav_nets.data_modules.base import world_of
from trav_nets.data_modules.vibration import recording_samples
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
from trav_nets.nets.patch_cnn import RGB_MEAN
from trav_nets.recordings import Recording, RecordingError, open_recording
from trav_nets.recordings.format import read_json

log = logging.getLogger(__name__)

BUILD_VERSION = 2  # 2: accel windows per patch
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


#: the IMU channels kept per patch (Sarvadevabhatla's accelerometric classifier reads them)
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
