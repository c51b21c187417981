"""The Manta thesis's direction experiments, as ``evaluate.py`` runs them (thesis Figures 12-15).

For each named world config (default for the Manta thesis models: ``manta_thesis_xwall``, the X-shaped
wall of Figure 12, and ``manta_thesis_poisson``, the realistic map of Figure 14, at a seed no
training set uses), the world's heightmap is built, the predictor judges the run across
each 1 m cell in each of 8 directions (:func:`trav_nets.maps.directions.direction_grid`),
and the result is written as ``directions/<world>.png`` (the compass figure),
``directions/<world>.npz`` (the probabilities) and a TensorBoard figure
(``directions/<world>``) in the evaluation's ``tensorboard/`` folder.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from trav_nets.atomic import npz_bytes, write_bytes
from trav_nets.maps.directions import DirectionGrid, direction_grid
from trav_nets.maps.render import direction_figure
from trav_nets.sim.terrain import generate_world
from trav_nets.sim.world_config import load_world_config

log = logging.getLogger(__name__)

#: the thesis's two test maps (Figures 12 and 14)
MANTA_THESIS_WORLDS = ("manta_thesis_xwall", "manta_thesis_poisson")
#: meta.json ``labels.definition`` of models trained on its trials (and the name trav_nets 0.2.0
#: wrote, before the papers had names)
MANTA_THESIS_DEFINITIONS = ("manta_thesis_reached", "seed004_reached")


def directions_worlds(options: Mapping[str, Any], meta: Mapping[str, Any] | None) -> list[str]:
    """World configs to run: ``directions.worlds``, or for "auto" the thesis's two maps when
    the model was trained on the Manta thesis's runs (its labels say so), else none."""
    worlds = options.get("worlds", "auto")
    if worlds == "auto":
        definition = ((meta or {}).get("labels") or {}).get("definition")
        return list(MANTA_THESIS_WORLDS) if definition in MANTA_THESIS_DEFINITIONS else []
    if isinstance(worlds, str):
        return [worlds]
    return [str(w) for w in worlds or []]


def save_direction_grid(grid: DirectionGrid, path: Path) -> None:
    """The grid as a compressed ``.npz`` (written atomically)."""
    arrays = {
        "probability": grid.probability,
        "headings_rad": grid.headings_rad,
        "centres_x": grid.centres_x,
        "centres_y": grid.centres_y,
        "cell_m": np.asarray(grid.cell_m),
        "patch_m": np.asarray(grid.patch_m),
        "offset_m": np.asarray(grid.offset_m),
    }
    write_bytes(path, npz_bytes(arrays))


def evaluate_directions(
    predict: Any,
    options: Mapping[str, Any],
    out: Path,
    meta: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Run the direction experiment on each world; returns per world the files and, per
    heading, the share of known cells judged traversable.

    Args:
        predict: a heightmap patch predictor (attributes or ``meta`` give its geometry).
        options: ``directions`` of evaluate.yaml: worlds ("auto", a name or a list), seed,
            cell_m, headings.
        out: the evaluation's output folder.
        meta: the predictor's meta.json (None for a checkpoint's eager predictor).
    """
    worlds = directions_worlds(options, meta)
    if not worlds:
        return {}
    from torch.utils.tensorboard import SummaryWriter  # deferred: only when figures are made

    seed = int(options.get("seed", 2026))
    folder = out / "directions"
    folder.mkdir(parents=True, exist_ok=True)
    found: dict[str, Any] = {}
    writer = SummaryWriter(str(out / "tensorboard"))
    try:
        for name in worlds:
            world = generate_world(load_world_config(name), seed)
            origin = (float(world.origin_xy[0]), float(world.origin_xy[1]))
            grid = direction_grid(
                predict,
                world.heights,
                world.resolution_m,
                origin,
                float(options.get("cell_m", 1.0)),
                int(options.get("headings", 8)),
                dict(meta) if meta else None,
            )
            fig = direction_figure(
                world.heights, world.resolution_m, origin, grid, f"{name} (seed {seed})"
            )
            png = folder / f"{name}.png"
            fig.savefig(png, dpi=110, bbox_inches="tight")
            writer.add_figure(f"directions/{name}", fig, global_step=0)
            plt.close(fig)
            save_direction_grid(grid, folder / f"{name}.npz")
            decided = grid.traversable()
            shares = {
                f"{np.rad2deg(a):.0f}": float(np.nanmean(decided[k]))
                if np.isfinite(decided[k]).any()
                else float("nan")
                for k, a in enumerate(grid.headings_rad)
            }
            found[name] = {
                "seed": seed,
                "run_m": grid.run_m,
                "known_cells": int(np.isfinite(grid.probability[0]).sum()),
                "traversable_share": shares,
                "files": [str(png), str(folder / f"{name}.npz")],
            }
            print(f"directions: {name} -> {png}")
    finally:
        writer.close()
    return found
