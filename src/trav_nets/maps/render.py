"""Pictures of heightmaps and traversability maps: hillshade and overlays (matplotlib)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402

from trav_nets.geometry.grid import Grid2D  # noqa: E402
from trav_nets.maps.directions import DirectionGrid  # noqa: E402
from trav_nets.maps.oriented import OrientedMaps  # noqa: E402


def hillshade(
    heights: np.ndarray, resolution_m: float, azimuth_deg: float = 315.0, altitude_deg: float = 45.0
) -> np.ndarray:
    """(H, W) shading in [0, 1] of a world-grid heightmap lit from ``azimuth_deg`` (from north, clockwise)."""
    gy, gx = np.gradient(np.asarray(heights, dtype=np.float64), resolution_m)
    az = np.deg2rad(azimuth_deg)
    alt = np.deg2rad(altitude_deg)
    light = np.array(
        [np.sin(az) * np.cos(alt), np.cos(az) * np.cos(alt), np.sin(alt)]
    )  # x east, y north, z up
    n = np.stack([-gx, -gy, np.ones_like(gx)], axis=-1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return np.clip(n @ light, 0.0, 1.0)


def _arrow(ax, yaw: float, extent: tuple[float, float, float, float]) -> None:
    x0, x1, y0, y1 = extent
    L = 0.08 * (x1 - x0)
    cx, cy = x0 + 0.1 * (x1 - x0), y1 - 0.1 * (y1 - y0)
    ax.annotate(
        "",
        xy=(cx + L * np.cos(yaw), cy + L * np.sin(yaw)),
        xytext=(cx, cy),
        arrowprops={"arrowstyle": "->", "color": "blue", "lw": 2},
    )


def overlay_figure(
    heights: np.ndarray,
    resolution_m: float,
    origin_xy: tuple[float, float],
    maps: OrientedMaps,
    title: str = "",
    alpha: float = 0.55,
) -> plt.Figure:
    """One panel per heading plus the minimum, probability (red 0, green 1) over hillshade."""
    shade = hillshade(heights, resolution_m)
    ext = Grid2D.of(heights, resolution_m, origin_xy).centre_extent_m
    mh, mw = maps.probability.shape[1:]
    mext = (
        maps.origin_xy[0] - maps.resolution_m / 2,
        maps.origin_xy[0] + (mw - 0.5) * maps.resolution_m,
        maps.origin_xy[1] - maps.resolution_m / 2,
        maps.origin_xy[1] + (mh - 0.5) * maps.resolution_m,
    )
    panels = [
        (maps.probability[k], f"heading {np.rad2deg(a):.0f} deg", a)
        for k, a in enumerate(maps.headings_rad)
    ]
    panels.append((maps.minimum, "minimum over headings", None))
    cols = min(len(panels), 5)
    rows = int(np.ceil(len(panels) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.2 * rows + 0.4), squeeze=False)
    im = None
    for ax, (p, name, yaw) in zip(axes.flat, panels):
        ax.imshow(shade, cmap="gray", origin="lower", extent=ext, vmin=0, vmax=1)
        im = ax.imshow(
            np.ma.masked_invalid(p),
            cmap="RdYlGn",
            origin="lower",
            extent=mext,
            vmin=0,
            vmax=1,
            alpha=alpha,
        )
        if yaw is not None:
            _arrow(ax, float(yaw), ext)
        ax.set_title(name, fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    for ax in list(axes.flat)[len(panels) :]:
        ax.axis("off")
    if im is not None:
        fig.colorbar(im, ax=axes.ravel().tolist(), shrink=0.6, label="P(traversable)")
    if title:
        fig.suptitle(title)
    return fig


def save_map_outputs(
    heights: np.ndarray,
    resolution_m: float,
    origin_xy: tuple[float, float],
    maps: OrientedMaps,
    out_dir: str | Path,
    name: str,
) -> list[Path]:
    """Write ``<name>_maps.npz``, ``<name>_overview.png`` and ``<name>_minimum.png``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / f"{name}_maps.npz"]
    maps.save_npz(paths[0])
    fig = overlay_figure(heights, resolution_m, origin_xy, maps, title=name)
    paths.append(out_dir / f"{name}_overview.png")
    fig.savefig(paths[-1], dpi=110, bbox_inches="tight")
    plt.close(fig)
    # the minimum panel alone, larger
    shade = hillshade(heights, resolution_m)
    ext = Grid2D.of(heights, resolution_m, origin_xy).centre_extent_m
    mh, mw = maps.minimum.shape
    mext = (
        maps.origin_xy[0] - maps.resolution_m / 2,
        maps.origin_xy[0] + (mw - 0.5) * maps.resolution_m,
        maps.origin_xy[1] - maps.resolution_m / 2,
        maps.origin_xy[1] + (mh - 0.5) * maps.resolution_m,
    )
    fig, ax = plt.subplots(figsize=(7, 6.5))
    ax.imshow(shade, cmap="gray", origin="lower", extent=ext)
    im = ax.imshow(
        np.ma.masked_invalid(maps.minimum),
        cmap="RdYlGn",
        origin="lower",
        extent=mext,
        vmin=0,
        vmax=1,
        alpha=0.55,
    )
    fig.colorbar(im, ax=ax, label="min over headings of P(traversable)")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{name}: minimum over {len(maps.headings_rad)} headings")
    paths.append(out_dir / f"{name}_minimum.png")
    fig.savefig(paths[-1], dpi=110, bbox_inches="tight")
    plt.close(fig)
    return paths


#: compass position (row, column) in a 3 x 3 layout of the 8 headings 0, 45, ..., 315 deg
_COMPASS = {0: (1, 2), 1: (0, 2), 2: (0, 1), 3: (0, 0), 4: (1, 0), 5: (2, 0), 6: (2, 1), 7: (2, 2)}


def direction_figure(
    heights: np.ndarray,
    resolution_m: float,
    origin_xy: tuple[float, float],
    grid: DirectionGrid,
    title: str = "",
) -> plt.Figure:
    """The Manta thesis's Figures 13 and 15: each cell green (p >= 0.5) or red, grey where unknown.

    With 8 headings the panels sit where their direction points (0 deg right, 90 deg up)
    around the heightmap itself; other counts give one row.
    """
    shade = hillshade(heights, resolution_m)
    ext = Grid2D.of(heights, resolution_m, origin_xy).centre_extent_m
    half = grid.cell_m / 2
    cext = (
        grid.centres_x[0] - half,
        grid.centres_x[-1] + half,
        grid.centres_y[0] - half,
        grid.centres_y[-1] + half,
    )
    k = len(grid.headings_rad)
    compass = k == 8
    rows, cols = (3, 3) if compass else (1, k + 1)
    fig, axes = plt.subplots(rows, cols, figsize=(3.0 * cols, 3.0 * rows + 0.5), squeeze=False)
    decided = grid.traversable()
    colours = ListedColormap(["#d7301f", "#1a9850"])
    for i, yaw in enumerate(grid.headings_rad):
        ax = axes[_COMPASS[i]] if compass else axes[0, i + 1]
        ax.imshow(shade, cmap="gray", origin="lower", extent=ext, vmin=0, vmax=1)
        unknown = np.where(np.isfinite(grid.probability[i]), np.nan, 1.0)
        ax.imshow(unknown, cmap="Greys", origin="lower", extent=cext, vmin=0, vmax=2, alpha=0.6)
        ax.imshow(
            np.ma.masked_invalid(decided[i]),
            cmap=colours,
            origin="lower",
            extent=cext,
            vmin=0,
            vmax=1,
            alpha=0.5,
        )
        for c in grid.centres_x[:-1]:
            ax.axvline(c + half, color="k", lw=0.3)
        for c in grid.centres_y[:-1]:
            ax.axhline(c + half, color="k", lw=0.3)
        _arrow(ax, float(yaw), ext)
        ax.set_title(f"{np.rad2deg(yaw):.0f} deg", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    centre = axes[1, 1] if compass else axes[0, 0]
    im = centre.imshow(heights, cmap="terrain", origin="lower", extent=ext)
    centre.set_title("heightmap [m]", fontsize=9)
    fig.colorbar(im, ax=centre, shrink=0.8)
    run = f"{grid.run_m:g} m runs" if grid.run_m else f"{grid.patch_m:g} m patches"
    head = f"{title}: " if title else ""
    fig.suptitle(
        f"{head}{run} across {grid.cell_m:g} m cells; green traversable, red not, grey unknown"
    )
    return fig
