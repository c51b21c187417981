"""Distance-matched whole frames: which rows of a camera frame the terrain-image net reads
enlarged, and by how much, from the camera's calibration.

The patch CNN is trained on rectified top-down patches at ``px_per_m`` pixels per metre
(0.3 m at 64 px: 213 px/m). In a perspective frame the ground at optical depth ``Z`` is seen
at ``fx / Z`` pixels per metre across the image, so from about ``fx / px_per_m`` metres on
the net sees ground smaller than it learnt it; measured on four held-out sets, its pixel
accuracy falls from 0.95-0.97 under 1.5 m to 0.21-0.28 at 6-10 m (docs/vision.md, "Whole
frames by distance"). Enlarging the frame before the net restores the scale, but by a
factor that grows with distance: a fixed x3 gains far away and loses near the robot.

:func:`frame_plan` plans the enlargement per image row, assuming flat ground (the base's
z = 0 plane) and the robot level:

1. each row's ground depth: the median over its pixels of the depth at which the pixel's
   ray (through the distortion, if any) meets the plane (:func:`ground_depth_per_row`);
2. the factor that matches the training scale across the image there,
   ``px_per_m * Z / fx`` (at least 1), rounded to the nearest of ``factors`` in log
   scale (between 1 and 2 the boundary is at sqrt(2)); rows that see no ground (above the
   horizon) take the smallest factor, their outputs meaning nothing;
3. runs of rows with one factor become :class:`FrameBand` s. Each band is read with
   ``context_px`` pixels of the net's input (after enlargement) above and below it, so that
   its edge rows see what the net's receptive field needs, and at least ``min_side_px``
   enlarged rows in all; the crop starts on a multiple of the net's ``stride``, so that a x1
   band's cells lie where a reading of the whole frame puts them (a crop starting elsewhere
   would end with a cell centred on the frame's last row, half of what it sees padding).

Only the scale across the image is matched: the ground is also foreshortened along the
image's columns, which an isotropic enlargement cannot undo (a top-down warp of the ground
would; measured once, it is no better overall at about
30-55 times the latency, docs/vision.md section 7). The plan is for the calibrated frame
size; :class:`trav_nets.export.TerrainImagePredictor` with ``frame_scales`` accepts only
frames of that size.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from trav_nets.geometry.camera import PinholeCamera
from trav_nets.recordings import RecordingError, list_recordings

#: default enlargement factors (x3 is where the far bands' gain levels off against cost)
DEFAULT_FACTORS = (1.0, 2.0, 3.0)


@dataclass(frozen=True)
class FrameBand:
    """Rows ``[row_start, row_end)`` of the output are read from rows ``[crop_start,
    crop_end)`` of the frame (the band and its context) enlarged by ``factor``."""

    row_start: int
    row_end: int
    crop_start: int
    crop_end: int
    factor: float

    def as_tuple(self) -> tuple[int, int, int, int, float]:
        return (self.row_start, self.row_end, self.crop_start, self.crop_end, self.factor)


@dataclass(frozen=True)
class FrameScales:
    """A distance-matched reading plan for frames of ``height`` x ``width`` (module
    docstring): ``bands`` cover the rows in order; ``factors`` are the factors it could
    choose from; ``px_per_m`` the training scale matched; ``ground_depth_m`` (height,) the
    flat-ground depth of each row (inf above the horizon)."""

    height: int
    width: int
    bands: tuple[FrameBand, ...]
    factors: tuple[float, ...]
    px_per_m: float
    ground_depth_m: tuple[float, ...]
    #: where the camera calibration was read (meta.json)
    calibration: str = ""
    #: the camera planned for: width, height, K, D, T_base_cam (meta.json, so that a robot
    #: can check its camera is this one)
    camera: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        rows = 0
        for b in self.bands:
            if b.row_start != rows or not b.row_end > b.row_start:
                raise ValueError(
                    f"frame_scales: bands must cover rows 0..{self.height} in order, got "
                    f"{[x.as_tuple() for x in self.bands]}"
                )
            if not (0 <= b.crop_start <= b.row_start and b.row_end <= b.crop_end <= self.height):
                raise ValueError(f"frame_scales: band {b.as_tuple()} reads outside its rows' frame")
            if not b.factor >= 1:
                raise ValueError(f"frame_scales: band {b.as_tuple()}: factor must be >= 1")
            rows = b.row_end
        if rows != self.height:
            raise ValueError(f"frame_scales: bands end at row {rows}, the frame has {self.height}")

    def relative_cost(self) -> float:
        """Net input pixels per frame against reading the frame once at x1."""
        read = sum((b.crop_end - b.crop_start) * b.factor**2 for b in self.bands)
        return float(read / self.height)

    def to_json(self) -> dict[str, Any]:
        """The meta.json ``frame_scales`` object (docs/predictors.md)."""
        depth = [d if math.isfinite(d) else None for d in self.ground_depth_m]
        return {
            "frame_size": [self.height, self.width],
            "bands": [
                {
                    "rows": [b.row_start, b.row_end],
                    "crop_rows": [b.crop_start, b.crop_end],
                    "factor": b.factor,
                    "ground_depth_m": _depth_range(depth[b.row_start : b.row_end]),
                }
                for b in self.bands
            ],
            "factors": list(self.factors),
            "px_per_m": self.px_per_m,
            "relative_cost": self.relative_cost(),
            "calibration": self.calibration,
            "camera": None if self.camera is None else dict(self.camera),
            "rule": "each row's flat-ground depth Z (base z = 0, robot level); factor "
            "px_per_m * Z / fx rounded in log scale to the nearest of factors; rows above "
            "the horizon at the smallest",
        }


def factors_argument(value: Any, name: str = "frame_factors") -> list[float]:
    """``value`` (a config's list of enlargement factors) as floats, or a ValueError naming
    ``name`` and what was expected."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ValueError(f"{name}={value!r}: expected a list of factors >= 1, e.g. [1,2,3]")
    try:
        factors = [float(f) for f in value]
    except (TypeError, ValueError):
        raise ValueError(f"{name}={list(value)}: expected numbers >= 1, e.g. [1,2,3]") from None
    if not factors or not all(math.isfinite(f) and f >= 1 for f in factors):
        raise ValueError(f"{name}={list(value)}: expected finite factors >= 1, e.g. [1,2,3]")
    return factors


def _depth_range(depth: Sequence[float | None]) -> list[float] | None:
    seen = [d for d in depth if d is not None]
    return [round(min(seen), 4), round(max(seen), 4)] if seen else None


def ground_depth_per_row(camera: PinholeCamera, T_base_cam: np.ndarray) -> np.ndarray:
    """(H,) optical depth at which each image row's pixels see the base's z = 0 plane (their
    median; inf for a row whose pixels see no ground in front of the camera)."""
    T = np.asarray(T_base_cam, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f"T_base_cam: expected a finite 4x4 transform, got shape {T.shape}")
    rays = camera.rays()  # (H, W, 3), z = 1: the depth of a hit is its ray parameter
    dz = rays @ T[2, :3]  # the ray's rate of change of base z
    height = T[2, 3]
    if not height > 0:
        raise ValueError(
            f"T_base_cam: the camera is {height:.3f} m above the base's z = 0 plane (the "
            "ground); expected > 0"
        )
    hits = dz < -1e-9
    depth = np.where(hits, height / np.where(hits, -dz, 1.0), np.inf)
    return np.median(depth, axis=1)


def median_depth_per_row(depth: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
    """(H,) median of each row of a depth image (H, W) over its pixels with a depth (> 0)
    and in ``mask`` (all of them when None); inf for a row with none: the depth image's
    counterpart of :func:`ground_depth_per_row`, for a plan made per frame."""
    use = depth > 0 if mask is None else (depth > 0) & mask
    rows = np.full(depth.shape[0], np.inf)
    for r in np.flatnonzero(use.any(axis=1)):
        rows[r] = np.median(depth[r][use[r]])
    return rows


def factor_levels(
    depth: np.ndarray, px_per_m: float, fx: float, factors: Sequence[float]
) -> np.ndarray:
    """Index into the sorted ``factors`` of the enlargement each optical ``depth`` (m; any
    shape) asks for: ``px_per_m * Z / fx`` (at least 1) rounded in log scale to the nearest
    factor; 0 (the smallest) where the depth is not finite (no ground)."""
    z = np.asarray(depth, dtype=np.float64)
    finite = np.isfinite(z)
    want = np.maximum(px_per_m * np.where(finite, z, 0.0) / fx, 1.0)
    logs = np.log(np.asarray(factors, dtype=np.float64))
    level = np.abs(np.log(want)[..., None] - logs).argmin(-1)
    return np.where(finite, level, 0)


def frame_plan(
    camera: PinholeCamera,
    T_base_cam: np.ndarray,
    px_per_m: float,
    factors: Sequence[float] = DEFAULT_FACTORS,
    context_px: int = 36,
    min_side_px: int = 64,
    calibration: str = "",
    stride: int = 8,
) -> FrameScales:
    """The distance-matched plan of ``camera``'s frames (module docstring).

    Args:
        camera: the calibrated camera (its ``width`` x ``height`` is the frame size).
        T_base_cam: (4, 4) camera optical frame -> base; the ground is the base's z = 0.
        px_per_m: the scale the net was trained at (patch pixels per patch metre).
        factors: enlargement factors to choose from, each >= 1 (1 should be among them).
        context_px: net-input rows read above and below each band (half the receptive field).
        min_side_px: fewest enlarged rows a band's crop may have (the net's smallest input).
        calibration: where the calibration was read (kept in meta.json).
        stride: the net's output stride, pixels (crops start on a multiple of it).
    """
    fs = tuple(sorted(set(factors_argument(factors))))
    if not px_per_m > 0:
        raise ValueError(f"frame_scales: px_per_m must be > 0, got {px_per_m}")
    depth = ground_depth_per_row(camera, T_base_cam)
    level = factor_levels(depth, px_per_m, float(camera.K[0, 0]), fs)
    return FrameScales(
        height=camera.height,
        width=camera.width,
        bands=plan_bands(level, fs, context_px, min_side_px, stride),
        factors=fs,
        px_per_m=float(px_per_m),
        ground_depth_m=tuple(float(d) for d in depth),
        calibration=str(calibration),
        camera={
            "width": camera.width,
            "height": camera.height,
            "K": np.asarray(camera.K).tolist(),
            "D": None if camera.D is None else np.asarray(camera.D).tolist(),
            "T_base_cam": np.asarray(T_base_cam, dtype=np.float64).tolist(),
        },
    )


def plan_bands(
    level: np.ndarray,
    factors: Sequence[float],
    context_px: int = 36,
    min_side_px: int = 64,
    stride: int = 8,
) -> tuple[FrameBand, ...]:
    """The bands of a plan from each row's factor (``level`` (H,): indices into the sorted
    ``factors``): runs of rows with one factor, each read from a crop with ``context_px``
    net-input rows of context on both sides, at least ``min_side_px`` enlarged rows, and
    starting on a multiple of ``stride`` (:func:`frame_plan`'s arguments)."""
    fs = tuple(float(f) for f in factors)
    h = len(level)
    bands = []
    start = 0
    for r in range(1, h + 1):
        if r == h or level[r] != level[start]:
            f = fs[int(level[start])]
            margin = math.ceil(context_px / f)
            c0, c1 = max(0, start - margin), min(h, r + margin)
            need = math.ceil(min_side_px / f)
            while c1 - c0 < need and (c0 > 0 or c1 < h):  # widen to the net's smallest input
                c0, c1 = max(0, c0 - 1), min(h, c1 + 1)
            c0 -= c0 % stride
            bands.append(FrameBand(start, r, c0, c1, f))
            start = r
    return tuple(bands)


def read_camera(
    path: str | Path, label: str = "frame_calibration"
) -> tuple[PinholeCamera, np.ndarray, str]:
    """The camera and ``T_base_cam`` of ``path``: a ``calibration.json``, a recording, or a
    folder of recordings (which must all share one camera calibration); and where it was
    read (for meta.json). ``label`` names the argument in errors.

    Raises:
        FileNotFoundError / ValueError naming ``label``, the path and what was expected.
    """
    path = Path(path)
    if path.is_file():
        files = [path]
    elif (path / "calibration.json").is_file():
        files = [path / "calibration.json"]
    elif path.is_dir():
        try:
            files = [r / "calibration.json" for r in list_recordings(path, problems=[])]
        except RecordingError as e:
            raise FileNotFoundError(f"{label}={path}: {e}") from e
        files = [f for f in files if f.is_file()]
        if not files:
            raise FileNotFoundError(
                f"{label}={path}: no calibration.json in it or in its recordings"
            )
    else:
        raise FileNotFoundError(f"{label}={path}: no such file or folder")
    first = _camera_section(files[0])
    for other in files[1:]:
        key = _differing_field(first, _camera_section(other))
        if key is not None:
            raise ValueError(
                f"{label}={path}: {other} has another camera.{key} than {files[0]}; give "
                "the calibration.json of the camera to match (frame_calibration=)"
            )
    if "T_base_cam" not in first:
        raise ValueError(f"{files[0]}: camera.T_base_cam missing (where the camera is on the base)")
    camera = PinholeCamera.from_calibration(first)
    T = np.asarray(first["T_base_cam"], dtype=np.float64)
    return camera, T, str(files[0])


def _differing_field(a: Mapping[str, Any], b: Mapping[str, Any]) -> str | None:
    """The first camera field in which two calibrations differ (None: the same camera); no
    distortion and all-zero coefficients are the same."""
    for key in ("width", "height", "K", "T_base_cam"):
        x, y = a.get(key), b.get(key)
        if (x is None) != (y is None):
            return key
        if x is not None and (
            np.shape(x) != np.shape(y) or not np.allclose(x, y, rtol=0, atol=1e-9)
        ):
            return key
    da, db = _coefficients(a), _coefficients(b)
    if da.shape != db.shape or not np.allclose(da, db, rtol=0, atol=1e-12):
        return "D"
    if np.any(da) and a.get("distortion_model") != b.get("distortion_model"):
        return "distortion_model"
    return None


def _coefficients(camera: Mapping[str, Any]) -> np.ndarray:
    d = camera.get("D")
    return np.zeros(5) if d is None else np.asarray(d, dtype=np.float64).ravel()


def _camera_section(path: Path) -> Mapping[str, Any]:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise ValueError(f"{path}: not a readable calibration.json ({e})") from e
    camera = data.get("camera") if isinstance(data, dict) else None
    if not isinstance(camera, dict):
        raise ValueError(f"{path}: no 'camera' section (a calibration.json, docs/recordings.md)")
    return camera
