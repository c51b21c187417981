"""The Manta thesis's own protocol as heightmap-family data: one path square per trial, labelled by
whether the robot reached its goal within the time limit.

The thesis's trials (driver ``manta_thesis_trials``: a random start, a goal ``goal_distance_m``
ahead, ``time_limit_s``, an area of interest) are recorded by the simulator like any
drive; each judged trial gives one sample (:mod:`trav_nets.labels.manta_thesis`): its label
(TRAVERSED) and the path square cut from ``truth/heights``, S x S cells of
``goal_distance_m / S``. The path square is the patch that
:func:`trav_nets.maps.extract_patches` cuts at the start pose with
``offset_m = goal_distance_m / 2``, so the CNN, the baselines, the exported predictor and
the oriented maps of the heightmap family work on it unchanged: the data config sets
``patch_resolution_m`` and ``patch_offset_m`` to those values, and this module refuses a
config where they disagree with the driver's goal distance.

Everything else (folders, generation, cache, split by world, summaries) is the heightmap
data module's.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch

from trav_nets.data_modules.base import world_of
from trav_nets.data_modules.heightmap import HeightmapTraversalDataModule
from trav_nets.features import centre_heights
from trav_nets.labels.manta_thesis import path_square_patch, trial_from_segment
from trav_nets.recordings import open_recording

log = logging.getLogger(__name__)

DRIVER = "manta_thesis_trials"


def build_manta_thesis_dataset(
    paths: list[Path], patch_size: int, trial_length_m: float | None = None
) -> dict[str, Any]:
    """Path squares and labels of every judged trial of every recording.

    ``trial_length_m`` (the data config's ``patch_size * patch_resolution_m``): every trial's
    start-to-goal distance must equal it, else the path squares would not have the cell size
    the model is told (an error names the recording and both lengths).

    Returns:
        the layout of :func:`trav_nets.data_modules.heightmap.build_heightmap_dataset`:
        patches (N, 1, S, S) float16 heights centred on the patch centre, metres; label (N,)
        float32 (1 = reached within the limit); recording_index (N,); advancement_m (N,)
        (here: distance from the final position to the goal); pose (N, 3) x, y, heading of
        the start; level_m (N,) the centre height taken off each patch (absolute heights
        are ``patches + level_m``); map_range_m (N, 2) lowest and highest height of the
        trial's map and map_resolution_m (N,) its cell size (the thesis's grey-level
        statistics, :func:`trav_nets.features.heightmap.heightmap_stats_grey`); recordings,
        worlds.
    """
    out: dict[str, list] = {
        k: []
        for k in (
            "patches", "label", "recording_index", "advancement_m", "pose", "map_range_m",
            "map_resolution_m",
        )
    }  # fmt: skip
    skipped = 0
    for m, path in enumerate(paths):
        skipped += _recording_samples(path, m, patch_size, trial_length_m, out)
    if skipped:
        log.info(
            "the Manta thesis data: %d trials not judged (unknown outcome or square off the map)",
            skipped,
        )
    patches = (
        torch.cat(out["patches"]) if out["patches"] else torch.zeros(0, 1, patch_size, patch_size)
    )
    level = centre_heights(patches)
    return {
        "patches": (patches - level).to(torch.float16),
        "level_m": level.reshape(-1),
        "label": torch.tensor(out["label"], dtype=torch.float32),
        "recording_index": torch.tensor(out["recording_index"], dtype=torch.int64),
        "advancement_m": torch.tensor(out["advancement_m"], dtype=torch.float32),
        "pose": torch.tensor(out["pose"], dtype=torch.float32).reshape(-1, 3),
        "map_range_m": torch.tensor(out["map_range_m"], dtype=torch.float32).reshape(-1, 2),
        "map_resolution_m": torch.tensor(out["map_resolution_m"], dtype=torch.float32),
        "recordings": [p.name for p in paths],
        "worlds": [world_of(p) for p in paths],
    }


def _recording_samples(
    path: Path, m: int, patch_size: int, trial_length_m: float | None, out: dict[str, list]
) -> int:
    """Append the samples of recording ``path`` (index ``m``) to ``out``; the trials skipped
    (outcome unknown, or the path square off the map)."""
    rec = open_recording(path)
    truth = rec.truth
    if truth is None:
        raise ValueError(f"recording '{path.name}': no truth/ heightmap to cut path squares from")
    skipped = 0
    for seg in rec.segments:
        if seg.get("driver") != DRIVER:
            continue
        trial = trial_from_segment(seg)
        if trial is None:
            skipped += 1
            continue
        _check_trial_length(path, trial, trial_length_m)
        patch, inside = path_square_patch(
            truth.heights, truth.resolution_m, truth.origin_xy, trial.start_xy, trial.goal_xy,
            patch_size,
        )  # fmt: skip
        if not inside:
            skipped += 1
            continue
        dx, dy = np.subtract(trial.goal_xy, trial.start_xy)
        out["patches"].append(torch.from_numpy(patch)[None, None])
        out["label"].append(float(trial.traversed))
        out["recording_index"].append(m)
        out["advancement_m"].append(float(np.hypot(*np.subtract(trial.goal_xy, trial.end_xy))))
        out["pose"].append([trial.start_xy[0], trial.start_xy[1], float(np.arctan2(dy, dx))])
        out["map_range_m"].append([float(truth.heights.min()), float(truth.heights.max())])
        out["map_resolution_m"].append(float(truth.resolution_m))
    return skipped


def _check_trial_length(path: Path, trial: Any, trial_length_m: float | None) -> None:
    """A trial whose start-to-goal distance is not the patch's side is an error naming both."""
    length = float(np.hypot(*(np.subtract(trial.goal_xy, trial.start_xy))))
    if trial_length_m is not None and abs(length - trial_length_m) > 1e-4 * trial_length_m:
        raise ValueError(
            f"recording '{path.name}': a trial of {length:g} m (start to goal), but "
            f"data.patch_size * data.patch_resolution_m = {trial_length_m:g} m; set "
            "data.simulate.driver.goal_distance_m and the patch geometry to the "
            "recordings' trial length"
        )


class MantaThesisDataModule(HeightmapTraversalDataModule):
    """The Manta thesis's trials: path squares labelled by reaching the goal (see the module docstring).

    Takes the arguments of :class:`HeightmapTraversalDataModule`; ``labels`` is not used,
    ``source`` must be "sim", and ``simulate.driver`` is the ``manta_thesis_trials`` driver. Defaults
    come from ``conf/data/manta_thesis.yaml``.
    """

    config_name: ClassVar[str] = "heightmap_manta_thesis"

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        driver = dict(self.simulate.get("driver") or {})
        if self.hparams.source != "sim":
            raise ValueError(
                f"data.source={self.hparams.source!r}: the Manta thesis's trials are simulated by 'sim' only"
            )
        if driver and driver.get("type") != DRIVER:
            raise ValueError(
                f"data.simulate.driver.type={driver.get('type')!r}: expected {DRIVER!r}"
            )
        length = driver.get("goal_distance_m")
        if length is not None:
            s = int(self.hparams.patch_size)
            expected = {
                "patch_resolution_m": float(length) / s,
                "patch_offset_m": float(length) / 2,
            }
            for key, value in expected.items():
                if abs(float(self.hparams[key]) - value) > 1e-9:
                    raise ValueError(
                        f"data.{key}={self.hparams[key]}: the path square of a "
                        f"{length} m trial in {s} cells needs data.{key}={value:g}"
                    )

    def build_config(self) -> dict[str, Any]:
        # layout 2: level_m, map_range_m and map_resolution_m per sample
        return {"protocol": DRIVER, "patch_size": int(self.hparams.patch_size), "layout": 2}

    def simulation_duration_s(self) -> float | None:
        d = dict(self.simulate["driver"])
        per_run = float(d["settle_s"]) + float(d["time_limit_s"])
        return int(d["trials_per_recording"]) * per_run * 1.1 + 5.0

    def build(self, paths: list[Path]) -> dict[str, Any]:
        s = int(self.hparams.patch_size)
        return build_manta_thesis_dataset(paths, s, s * float(self.hparams.patch_resolution_m))

    def predictor_meta(self) -> dict[str, Any]:
        driver = dict(self.simulate.get("driver") or {})
        robot = self.simulate.get("robot")
        return {
            "labels": {
                "definition": "manta_thesis_reached",
                "goal_distance_m": driver.get("goal_distance_m"),
                "time_limit_s": driver.get("time_limit_s"),
                "goal_radius_m": driver.get("goal_radius_m"),
                "speed_m_s": driver.get("speed_m_s"),
            },
            "robot": robot.get("name", "unknown")
            if isinstance(robot, dict)
            else robot or "unknown",
            "training_source": self.hparams.source,
        }
