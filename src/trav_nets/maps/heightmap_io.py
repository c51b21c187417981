"""Reading heightmap images (PNG, 8 or 16 bit) into world grids.

Height = pixel / max value of the dtype * height_range_m. Image row 0 is the map's +y
(north) edge and column 0 its -x edge, so rows are flipped to get the world convention
``heights[i, j]`` at y = origin_y + i * res (row index grows with +y).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

# Real-terrain maps of ../shared/data/heightmaps (README there): file -> (size_m, height_range_m)
KNOWN_HEIGHTMAPS = {
    "quarry_cropped4_scaled2cm.png": (30.4, 10.0),
    "gravelpit1.png": (10.0, 3.0),
    "gravelpit5.png": (10.0, 3.0),
    "sullens_cropped.png": (10.0, 3.0),
}


def load_heightmap_image(
    path: str | Path, size_m: float | None = None, height_range_m: float | None = None
) -> tuple[np.ndarray, float]:
    """(heights (H, W) float32 metres in the world convention, resolution_m) of a PNG.

    Args:
        path: 8- or 16-bit single-channel (or grey RGB) image.
        size_m: ground width of the image (x extent), metres; default from
            :data:`KNOWN_HEIGHTMAPS`.
        height_range_m: height of full scale, metres; default from :data:`KNOWN_HEIGHTMAPS`.
    """
    path = Path(path)
    known = KNOWN_HEIGHTMAPS.get(path.name)
    if size_m is None or height_range_m is None:
        if known is None:
            raise ValueError(
                f"heightmap {path}: give heightmap.size_m and heightmap.height_range_m "
                f"(known defaults only for {sorted(KNOWN_HEIGHTMAPS)})"
            )
        size_m = known[0] if size_m is None else size_m
        height_range_m = known[1] if height_range_m is None else height_range_m
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise FileNotFoundError(f"heightmap {path}: not found or not an image")
    if img.ndim == 3:
        img = img[..., 0]
    if img.dtype not in (np.uint8, np.uint16):
        raise ValueError(f"heightmap {path}: expected an 8- or 16-bit image, got {img.dtype}")
    full = float(np.iinfo(img.dtype).max)
    heights = img[::-1].astype(np.float32) / full * float(height_range_m)
    return np.ascontiguousarray(heights), float(size_m) / img.shape[1]
