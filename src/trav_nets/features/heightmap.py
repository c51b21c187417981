"""The Manta thesis's six statistics of an oriented heightmap patch, in torch.

Mean and variance of the centred heights, and mean and variance of the x- and
y-gradients. The patch follows the predictor contract (docs/predictors.md): heading along
increasing column index, robot's left toward row 0. ``x`` is therefore the column
direction (forward) and ``y`` the row direction *reversed* (toward the robot's left), so a
slope rising to the robot's left has a positive mean y-gradient.

Gradients are forward differences divided by the resolution (dimensionless slopes), taken
inside the patch only, so the dense version below is exactly the patch version evaluated
at every window position. Everything is TorchScript- and torch.export-friendly.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

HEIGHTMAP_STAT_NAMES = ("mean", "var", "grad_x_mean", "grad_x_var", "grad_y_mean", "grad_y_var")


def centre_heights(heights: torch.Tensor) -> torch.Tensor:
    """Height at the centre of each patch (robot position).

    Args:
        heights: (N, 1, S, S) float, metres.

    Returns:
        (N, 1, 1, 1): the centre cell for odd S, the mean of the four central cells
        (bilinear value at the centre point) for even S.
    """
    s = heights.shape[-1]
    lo = (s - 1) // 2
    hi = s // 2 + 1
    return heights[:, :, lo:hi, lo:hi].mean(dim=(2, 3), keepdim=True)


def heightmap_stats(heights: torch.Tensor, resolution_m: float) -> torch.Tensor:
    """Six statistics per patch.

    Args:
        heights: (N, 1, S, S) float, metres (absolute; centred here).
        resolution_m: cell size in metres.

    Returns:
        (N, 6) in the order of :data:`HEIGHTMAP_STAT_NAMES`; variances are population
        variances (divide by the count).
    """
    p = heights - centre_heights(heights)
    gx = (p[:, :, :, 1:] - p[:, :, :, :-1]) / resolution_m
    gy = (p[:, :, :-1, :] - p[:, :, 1:, :]) / resolution_m  # toward row 0 = robot's left
    out = []
    for a in (p, gx, gy):
        m = a.mean(dim=(1, 2, 3))
        v = (a * a).mean(dim=(1, 2, 3)) - m * m
        out.append(m)
        out.append(v.clamp_min(0.0))
    return torch.stack(out, dim=1)


def _box_mean(a: torch.Tensor, kh: int, kw: int, stride: int) -> torch.Tensor:
    return F.avg_pool2d(a, kernel_size=(kh, kw), stride=stride)


def heightmap_stats_dense(
    heights: torch.Tensor, patch_size: int, resolution_m: float, stride: int
) -> torch.Tensor:
    """The six statistics of every patch of a map, without cutting patches out.

    Args:
        heights: (N, 1, H, W) float, metres, H and W >= patch_size.
        patch_size: S.
        resolution_m: cell size in metres.
        stride: step between windows, in cells.

    Returns:
        (N, 6, (H - S) // stride + 1, (W - S) // stride + 1); cell (u, v) equals
        ``heightmap_stats`` of the patch whose top-left cell is (stride u, stride v).
    """
    s = patch_size
    h64 = heights.double()  # box sums of squares lose precision in float32
    lo = (s - 1) // 2
    k = 2 - (s % 2)
    # centre height of each window: mean of a k x k block offset by lo from the corner
    c = F.avg_pool2d(h64[:, :, lo:, lo:], kernel_size=k, stride=1)
    hh = (heights.shape[-2] - s) // stride + 1
    ww = (heights.shape[-1] - s) // stride + 1
    c = c[:, :, : (hh - 1) * stride + 1 : stride, : (ww - 1) * stride + 1 : stride]
    m_h = _box_mean(h64, s, s, stride)
    v_h = _box_mean(h64 * h64, s, s, stride) - m_h * m_h
    gx = (h64[:, :, :, 1:] - h64[:, :, :, :-1]) / resolution_m
    gy = (h64[:, :, :-1, :] - h64[:, :, 1:, :]) / resolution_m
    m_x = _box_mean(gx, s, s - 1, stride)
    v_x = _box_mean(gx * gx, s, s - 1, stride) - m_x * m_x
    m_y = _box_mean(gy, s - 1, s, stride)
    v_y = _box_mean(gy * gy, s - 1, s, stride) - m_y * m_y
    out = torch.cat(
        [m_h - c, v_h.clamp_min(0.0), m_x, v_x.clamp_min(0.0), m_y, v_y.clamp_min(0.0)], dim=1
    )
    return out.to(heights.dtype)


def heightmap_stats_absolute(heights: torch.Tensor, resolution_m: float) -> torch.Tensor:
    """The Manta thesis's Table 4 statistics: :func:`heightmap_stats` with the mean of the heights
    themselves (not centred), as the thesis computes them on its grey-level patches.

    Args:
        heights: (N, 1, S, S) float, metres (absolute).
        resolution_m: cell size in metres.

    Returns:
        (N, 6) in the order of :data:`HEIGHTMAP_STAT_NAMES`; only column 0 differs from
        :func:`heightmap_stats` (by the centre height).
    """
    out = heightmap_stats(heights, resolution_m)
    mean = out[:, 0] + centre_heights(heights).reshape(-1)
    return torch.cat([mean[:, None], out[:, 1:]], dim=1)


def heightmap_stats_grey(
    heights: torch.Tensor,
    resolution_m: float,
    map_min_m: torch.Tensor,
    map_max_m: torch.Tensor,
    map_resolution_m: float,
) -> torch.Tensor:
    """Table 4's statistics in the thesis's units: the patch as grey levels of its map.

    The Manta thesis computes the six statistics on the grey-scale heightmap image (0 = the map's
    lowest point, 255 = its highest), with the mean of the grey levels themselves (not
    centred) and gradients per map pixel. Heights become grey levels
    ``255 (h - min) / (max - min)`` and slopes are scaled to grey levels per map pixel.

    Args:
        heights: (N, 1, S, S) float, absolute heights, metres.
        resolution_m: patch cell size, metres.
        map_min_m, map_max_m: (N,) lowest and highest height of each patch's map, metres.
        map_resolution_m: cell size of the maps (the thesis: 10 m / 512 px).

    Returns:
        (N, 6) in the order of :data:`HEIGHTMAP_STAT_NAMES`.
    """
    lo = map_min_m.reshape(-1, 1, 1, 1).to(heights.dtype)
    span = (map_max_m.reshape(-1, 1, 1, 1).to(heights.dtype) - lo).clamp_min(1e-9)
    grey = 255.0 * (heights - lo) / span
    # heightmap_stats divides cell differences by its resolution argument: in map pixels
    return heightmap_stats_absolute(grey, resolution_m / map_resolution_m)
