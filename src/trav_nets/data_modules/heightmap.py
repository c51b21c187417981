"""Heightmap-patch traversal data (the Manta thesis and Chavez-Garcia et al. 2018).

Pipeline, from configured folder to batches:

1. **Recordings.** ``recordings_dir`` holds recordings, each driven in one world. When it
   holds none, they are produced first: by the physics simulator (``source: sim``,
   :func:`trav_nets.sim.simulate_recordings`) or by its kinematic stand-in
   (``source: kinematic``, :func:`trav_nets.sim.write_kinematic_recordings`), from the
   ``simulate`` block whose ``world``, ``robot`` and ``driver`` are the composed
   ``conf/world``, ``conf/robot`` and ``conf/driver`` groups.
2. **Labels.** Every ``straight_segments`` segment of the ``pose`` stream is labelled by
   advancement (:func:`trav_nets.labels.advancement_labels`); the threshold is derived
   from the segment's ``speed_m_s`` (falling back to the configured driver's speed).
   Windows leading into a capsize or getting stuck (the segment's ``outcome``) are
   negatives, as the Manta thesis counts those runs as failures.
3. **Patches.** For every labelled step, the oriented patch around the robot is cut from
   the recording's heightmap and centred on the height under the robot. The Manta thesis assumes
   the terrain map is known beforehand (an aerial or prior elevation map); in simulation
   that map is ``truth/heights``, read here and nowhere in the labels.
4. **Cache.** The built tensors are saved in ``cache_dir`` under a fingerprint of
   everything that produced them (:mod:`trav_nets.data_modules.cache`: the content of
   each recording's recording.json, pose stream and truth files, and the label and patch
   settings), so a second run with the same config loads them in a second, and an edited
   recording or setting rebuilds them (the log says which).
5. **Split by world.** Whole worlds (all recordings driven in one simulated world; an
   imported recording is a world of its own) go to train, val or test, never single
   patches or recordings, so no terrain seen in training is tested on.
"""

from __future__ import annotations

import copy
import functools
import logging
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from torch.utils.data import Dataset

from trav_nets.configs import load_group
from trav_nets.data_modules.base import RecordingDataModule, world_of
from trav_nets.features import centre_heights
from trav_nets.geometry import quat_to_yaw, quat_up_z
from trav_nets.labels import advancement_labels
from trav_nets.labels.advancement import PAPER_PROGRESS_RATIO, progress_threshold_m
from trav_nets.maps.grid import extract_patches
from trav_nets.recordings import open_recording
from trav_nets.recordings.format import read_json

log = logging.getLogger(__name__)

BUILD_VERSION = 4  # 4: worlds per recording; 3: 3: windows leading into a capsize or getting stuck are negatives


@functools.cache
def _data_config(name: str) -> dict[str, Any]:
    return load_group("data", name)


def default_data_config(name: str = "heightmap") -> dict[str, Any]:
    """``conf/data/<name>.yaml`` (a copy): the defaults of a data module."""
    return copy.deepcopy(_data_config(name))


def _straight_segments_duration_s(driver: dict[str, Any]) -> float:
    """Simulated time that lets the straight-segments driver finish all its segments."""
    per_segment = float(driver["segment_duration_s"]) + float(driver["settle_s"])
    # with slack: the driver itself ends the recording after its last segment
    return int(driver["segments_per_recording"]) * per_segment * 1.1 + 5.0


def label_recording(
    path: Path, labels: dict[str, Any], speed_m_s: float | None
) -> dict[str, np.ndarray]:
    """Advancement labels of every straight segment of one recording, concatenated.

    Args:
        path: the recording.
        labels: the ``labels`` config (window_s, progress_ratio, threshold_m, ...).
        speed_m_s: commanded speed for segments that do not record their own; None: every
            segment must carry ``speed_m_s`` unless ``labels.threshold_m`` is set.
    """
    rec = open_recording(path)
    pose = rec.stream("pose")
    xy = pose[["x", "y"]]
    q = pose[["qw", "qx", "qy", "qz"]]
    yaw = quat_to_yaw(q)
    up_z = quat_up_z(q)
    ratio = float(labels.get("progress_ratio", PAPER_PROGRESS_RATIO))
    window_s = float(labels["window_s"])
    parts = []
    for seg in rec.segments:
        if seg.get("driver") not in labels.get("drivers", ["straight_segments"]):
            continue
        thr = labels.get("threshold_m")
        if thr is None:
            speed = seg.get("speed_m_s", speed_m_s)
            if speed is None:
                raise ValueError(
                    f"recording '{path.name}': segment at t={seg['t_start']} has no speed_m_s "
                    "and no driver speed is configured; set data.labels.threshold_m"
                )
            thr = progress_threshold_m(float(speed), window_s, ratio)
        lab = advancement_labels(
            pose.t,
            xy,
            yaw,
            up_z,
            t_start=float(seg["t_start"]),
            t_end=float(seg["t_end"]),
            window_s=window_s,
            threshold_m=float(thr),
            skip_start_s=float(labels.get("skip_start_s", 1.0)),
            skip_end_s=float(labels.get("skip_end_s", 1.0)),
            stride_s=float(labels.get("stride_s", 0.25)),
            max_tilt_deg=float(labels.get("max_tilt_deg", 70.0)),
            outcome=seg.get("outcome"),
            failure_horizon_s=float(labels.get("failure_horizon_s", 1.0)),
        )
        if len(lab):
            parts.append(lab)
    keys = ("x", "y", "yaw", "advancement_m", "label")
    if not parts:
        return {k: np.zeros(0) for k in keys}
    return {k: np.concatenate([getattr(p, k) for p in parts]) for k in keys}


def build_heightmap_dataset(
    paths: list[Path],
    labels: dict[str, Any],
    patch_size: int,
    patch_resolution_m: float,
    speed_m_s: float | None,
    patch_offset_m: float = 0.0,
) -> dict[str, Any]:
    """Patches and labels of all recordings (see the module docstring).

    ``patch_offset_m``: each patch is centred this far ahead of the robot along its heading.

    Returns:
        dict with patches (N, 1, S, S) float16 centred heights, metres; label (N,) float32;
        recording_index (N,) int64 into ``recordings`` (names); advancement_m (N,);
        pose (N, 3) float32 x, y, yaw.
    """
    out: dict[str, list] = {
        "patches": [],
        "label": [],
        "recording_index": [],
        "advancement_m": [],
        "pose": [],
    }
    names = []
    for m, path in enumerate(paths):
        lab = label_recording(path, labels, speed_m_s)
        truth = open_recording(path).truth
        if truth is None:
            raise ValueError(f"recording '{path.name}': no truth/ heightmap to cut patches from")
        p, inside = extract_patches(
            truth.heights,
            truth.resolution_m,
            truth.origin_xy,
            lab["x"],
            lab["y"],
            lab["yaw"],
            patch_size,
            patch_resolution_m,
            offset_m=patch_offset_m,
        )
        keep = inside.numpy()
        p = p[inside]
        p = p - centre_heights(p)
        out["patches"].append(p.to(torch.float16))
        out["label"].append(torch.as_tensor(lab["label"][keep], dtype=torch.float32))
        out["recording_index"].append(torch.full((int(keep.sum()),), m, dtype=torch.int64))
        out["advancement_m"].append(
            torch.as_tensor(lab["advancement_m"][keep], dtype=torch.float32)
        )
        out["pose"].append(
            torch.as_tensor(
                np.column_stack([lab["x"], lab["y"], lab["yaw"]])[keep], dtype=torch.float32
            )
        )
        names.append(path.name)
    data = {k: torch.cat(v) if v else torch.zeros(0) for k, v in out.items()}
    data["recordings"] = names
    data["worlds"] = [world_of(p) for p in paths]
    return data


class PatchDataset(Dataset):
    """(patch (1, S, S) float32, label ()) pairs; fetches whole batches via ``__getitems__``."""

    def __init__(self, patches: torch.Tensor, labels: torch.Tensor) -> None:
        self.patches = patches
        self.labels = labels

    def __len__(self) -> int:
        return int(self.labels.shape[0])

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor]:
        return self.patches[i].float(), self.labels[i]

    def __getitems__(self, idx: list[int]) -> tuple[torch.Tensor, torch.Tensor]:
        ii = torch.as_tensor(idx)
        return self.patches[ii].float(), self.labels[ii]


class HeightmapTraversalDataModule(RecordingDataModule):
    """Oriented heightmap patches labelled by simulated traversal, split by world.

    Args:
        recordings_dir: folder of recordings.
        source: what produces missing recordings: "sim" or "kinematic".
        generate: simulate missing recordings: "auto" (only into
            ``default_recordings_dir``), True (into ``recordings_dir`` wherever it is) or
            False (never).
        default_recordings_dir: the folder of the data config's own data set.
        simulate: how to produce them: recordings, seed, workers, progress, and the
            composed ``world``, ``robot`` and ``driver`` configs (conf/data composes them
            from the conf/world, conf/robot and conf/driver groups).
        cache_dir: where built tensors are cached; None disables the cache.
        patch_size: S, cells per patch side.
        patch_resolution_m: patch cell size, metres.
        patch_offset_m: the patch centre lies this far ahead of the robot along its
            heading (0: centred; the exported predictor's ``patch_offset_m``).
        labels: window_s, progress_ratio, threshold_m (None: derived), skip_start_s,
            skip_end_s, stride_s, max_tilt_deg, drivers (keys not given: the defaults).
        val_worlds, test_worlds: fractions (< 1) or counts (>= 1) of the worlds held out;
            all recordings of a world go to one split (:func:`split_worlds`).

    Patch, label and split settings left at None take their values from
    ``conf/data/heightmap.yaml``, their one home.
        split_seed: seed of the world shuffle.
        test_all_recordings: put every recording in the test split (evaluating on a new
            folder).
        batch_size, num_workers, pin_memory: DataLoader settings.
    """

    family: ClassVar[str] = "heightmap"
    config_name: ClassVar[str] = "heightmap"
    build_version: ClassVar[int] = BUILD_VERSION

    def __init__(
        self,
        recordings_dir: str,
        source: str = "sim",
        generate: bool | str = "auto",
        default_recordings_dir: str | None = None,
        simulate: dict[str, Any] | None = None,
        cache_dir: str | None = None,
        patch_size: int | None = None,
        patch_resolution_m: float | None = None,
        patch_offset_m: float | None = None,
        labels: dict[str, Any] | None = None,
        val_worlds: float | None = None,
        test_worlds: float | None = None,
        split_seed: int = 0,
        test_all_recordings: bool = False,
        batch_size: int = 128,
        num_workers: int = 0,
        pin_memory: bool = False,
    ) -> None:
        super().__init__(recordings_dir, simulate)
        # one home for the defaults of the data set: conf/data/heightmap.yaml
        given = {
            "patch_size": patch_size,
            "patch_resolution_m": patch_resolution_m,
            "patch_offset_m": patch_offset_m,
            "labels": labels,
            "val_worlds": val_worlds,
            "test_worlds": test_worlds,
        }
        defaults = {k: v for k, v in default_data_config(self.config_name).items() if k in given}
        resolved = {k: defaults[k] if v is None else v for k, v in given.items()}
        self.save_hyperparameters(logger=False)
        self.hparams.update(resolved)
        self.labels_cfg = {**defaults.get("labels", {}), **dict(resolved["labels"] or {})}

    @property
    def speed_m_s(self) -> float | None:
        """The configured driver's commanded speed (None: no driver configured)."""
        speed = dict(self.simulate.get("driver") or {}).get("speed_m_s")
        return None if speed is None else float(speed)

    def files_read(self, path: Path) -> list[str]:
        """The files of recording ``path`` that its labels and patches are built from."""
        streams = read_json(path / "recording.json", f"recording '{path.name}'").get("streams", {})
        pose = streams.get("pose", {}).get("file", "streams/pose.csv")
        return ["recording.json", pose, "truth/world.json", "truth/world.npz"]

    def build_config(self) -> dict[str, Any]:
        """The settings that shape the built tensors (part of the cache fingerprint)."""
        return {
            "labels": self.labels_cfg,
            "patch_size": int(self.hparams.patch_size),
            "patch_resolution_m": float(self.hparams.patch_resolution_m),
            "patch_offset_m": float(self.hparams.patch_offset_m),
            "speed_m_s": self.speed_m_s,
        }

    def recordings_source(self) -> str:
        return str(self.hparams.source)

    def simulation_duration_s(self) -> float | None:
        """Simulated time that lets the straight-segments driver finish all its segments."""
        driver = self.simulate.get("driver")
        if super().simulation_duration_s() or not driver:
            return super().simulation_duration_s()
        return _straight_segments_duration_s(dict(driver))

    def build(self, paths: list[Path]) -> dict[str, Any]:
        """Patches and labels of ``paths`` (the layout of :func:`build_heightmap_dataset`)."""
        return build_heightmap_dataset(
            paths,
            self.labels_cfg,
            int(self.hparams.patch_size),
            float(self.hparams.patch_resolution_m),
            self.speed_m_s,
            float(self.hparams.patch_offset_m),
        )

    def make_datasets(self, data: dict[str, Any]) -> None:
        self.masks = self.split_masks(data["recording_index"])
        for name, mask in self.masks.items():
            self.datasets[name] = PatchDataset(data["patches"][mask], data["label"][mask])

    def empty_split_message(self, empty: list[str]) -> str:
        """Which drivers the recordings' segments have, and which ones labels are made from."""
        drivers = sorted(
            {
                str(seg.get("driver"))
                for p in self.recording_paths
                for seg in open_recording(p).segments
            }
        )
        return (
            f"data.recordings_dir={self.recordings_dir}: no labelled samples in the "
            f"{'/'.join(empty)} split ({len(self.recording_paths)} recordings; their segments "
            f"are driven by {drivers or 'no driver'}, labels are made from "
            f"data.labels.drivers={list(self.labels_cfg.get('drivers', []))} segments longer "
            "than the skipped start and end)"
        )

    def summary(self) -> dict[str, Any]:
        """Samples, worlds, recordings and positive fraction per split (the class balance)."""
        out = {}
        for name, ds in self.datasets.items():
            n = len(ds)
            out[name] = {
                "worlds": len({self.data["worlds"][i] for i in self.splits[name]}),
                "recordings": len(self.splits[name]),
                "samples": n,
                "positive_fraction": float(ds.labels.mean()) if n else float("nan"),
            }
        return out

    def predictor_meta(self) -> dict[str, Any]:
        """Fields of meta.json that describe the training labels (what the output means)."""
        labels = self.labels_cfg
        window = float(labels["window_s"])
        thr = labels.get("threshold_m")
        speed = self.speed_m_s
        if thr is None and speed is not None:
            ratio = float(labels.get("progress_ratio", PAPER_PROGRESS_RATIO))
            thr = progress_threshold_m(speed, window, ratio)
        robot = self.simulate.get("robot")
        return {
            "labels": {
                "window_s": window,
                "threshold_m": None if thr is None else float(thr),
                "speed_m_s": speed,
                "definition": "advancement",
            },
            "robot": robot.get("name", "unknown")
            if isinstance(robot, dict)
            else robot or "unknown",
            "training_source": self.hparams.source,
        }

    def example_inputs(self, split: str = "test", n: int = 64) -> torch.Tensor | None:
        """Up to ``n`` input patches of a split (for the exporter's parity check)."""
        ds = self.datasets.get(split)
        if ds is None or len(ds) < 2:
            return None
        return ds.__getitems__(list(range(min(n, len(ds)))))[0]

    @property
    def pos_weight(self) -> float:
        """Negatives per positive in the training split (BCE ``pos_weight`` that balances them)."""
        y = self.datasets["train"].labels
        pos = float(y.sum())
        return float((len(y) - pos) / pos) if pos > 0 else 1.0

    def split_field(self, split: str, key: str) -> torch.Tensor:
        """A per-sample field of the built data set (e.g. ``pose``) for the samples of ``split``,
        in the order of ``datasets[split]``."""
        if self.data is None or split not in self.masks:
            raise RuntimeError(f"split_field({split!r}, {key!r}): call setup() first")
        if key not in self.data:
            fields = sorted(k for k, v in self.data.items() if isinstance(v, torch.Tensor))
            raise KeyError(
                f"data set of {self.recordings_dir} ({type(self).__name__}) has no per-sample "
                f"field {key!r}; it has {fields}"
            )
        return self.data[key][self.masks[split]]

    def heightmap(
        self, split: str = "val", index: int = 0
    ) -> tuple[np.ndarray, float, tuple[float, float]]:
        """(heights (H, W) float32, resolution_m, origin_xy) of one recording's world."""
        names = self.split_recordings(split) or self.split_recordings("test")
        truth = open_recording(self.recordings_dir / names[index]).truth
        return (
            np.asarray(truth.heights, dtype=np.float32),
            float(truth.resolution_m),
            truth.origin_xy,
        )
