"""Heightmap-patch traversal data (seed 004 and Chavez-Garcia et al. 2018).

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
   negatives, as seed 004 counts those runs as failures.
3. **Patches.** For every labelled step, the oriented patch around the robot is cut from
   the recording's heightmap and centred on the height under the robot. Seed 004 assumes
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
import json
import logging
from pathlib import Path
from typing import Any, ClassVar

import lightning as L
import numpy as np
import torch
from torch.utils.data import Dataset

from trav_nets.configs import load_group
from trav_nets.data_modules.cache import fingerprint, load_or_build
from trav_nets.data_modules.loaders import SplitLoaders
from trav_nets.features import centre_heights
from trav_nets.geometry import quat_to_yaw, quat_up_z
from trav_nets.labels import advancement_labels
from trav_nets.labels.advancement import PAPER_PROGRESS_RATIO, progress_threshold_m
from trav_nets.maps.grid import extract_patches
from trav_nets.recordings import list_recordings, open_recording
from trav_nets.recordings.format import read_json
from trav_nets.sim import simulate_recordings, write_kinematic_recordings

log = logging.getLogger(__name__)

BUILD_VERSION = 4  # 4: worlds per recording; 3: 3: windows leading into a capsize or getting stuck are negatives

SOURCES = ("sim", "kinematic")


@functools.cache
def _data_config(name: str) -> dict[str, Any]:
    return load_group("data", name)


def default_data_config(name: str = "heightmap_sim") -> dict[str, Any]:
    """``conf/data/<name>.yaml`` (a copy): the defaults of a data module."""
    return copy.deepcopy(_data_config(name))


def _straight_segments_duration_s(driver: dict[str, Any]) -> float:
    """Simulated time that lets the straight-segments driver finish all its segments."""
    per_segment = float(driver["segment_duration_s"]) + float(driver["settle_s"])
    # with slack: the driver itself ends the recording after its last segment
    return int(driver["segments_per_recording"]) * per_segment * 1.1 + 5.0


def _may_generate(recordings_dir: Path, generate: bool | str, default_dir: str | None) -> bool:
    if generate == "auto":
        return default_dir is not None and recordings_dir.resolve() == Path(default_dir).resolve()
    if isinstance(generate, bool):
        return generate
    raise ValueError(f"data.generate={generate!r}: expected true, false or 'auto'")


def ensure_recordings(
    recordings_dir: Path,
    source: str,
    simulate: dict[str, Any] | None,
    generate: bool | str = "auto",
    default_dir: str | None = None,
    duration_s: float | None = None,
) -> list[Path]:
    """Recordings in ``recordings_dir``, simulating them first when there are none.

    Recordings are simulated only where asked: into ``default_dir`` (the data config's
    ``default_recordings_dir``) with ``generate="auto"``, or anywhere with ``generate=True``.
    A missing or empty folder elsewhere is an error naming it, so a mistyped path never
    fills an unrelated folder with simulated data. Where recordings may be simulated, a
    folder holding fewer than ``simulate["recordings"]`` is topped up: the simulator keeps
    the complete recordings of the same config and writes the missing ones (one that is of
    another config or damaged stops it with an error naming it), so a default data set
    made by an older, smaller config grows to the config's size instead of being used as
    it is. A folder of one's own recordings (no generation there) is used as it is.

    Args:
        recordings_dir: the data folder.
        source: "sim" (MuJoCo) or "kinematic" (the fast stand-in).
        simulate: recordings, seed, workers, progress and the composed world, robot and
            driver configs; optionally ``camera`` (default False: proprioception and
            geometry only), ``lighting`` and ``recordings_per_world`` (``simulate.py``'s).
        generate: True, False or "auto" (see above).
        default_dir: the folder "auto" generates into.
        duration_s: simulated time per recording (default: what the straight-segments
            driver needs for all its segments).
    """
    recordings_dir = Path(recordings_dir)
    may_generate = _may_generate(recordings_dir, generate, default_dir)
    if recordings_dir.is_dir():
        # Sub-folders that are not recordings are reported (warning), never silently dropped.
        found = list_recordings(recordings_dir)
        asked = int(simulate["recordings"]) if simulate and "recordings" in simulate else 0
        if found and (len(found) >= asked or not may_generate):
            return found
        if found:
            log.info(
                "%s holds %d of the %d recordings data.simulate.recordings asks for: "
                "simulating the missing ones",
                recordings_dir,
                len(found),
                asked,
            )
    state = "is an empty folder" if recordings_dir.is_dir() else "does not exist"
    if not may_generate:
        raise FileNotFoundError(
            f"data.recordings_dir={recordings_dir} {state} (no recordings); recordings are "
            f"simulated only into data.default_recordings_dir={default_dir} or with "
            "data.generate=true"
        )
    if not simulate:
        raise FileNotFoundError(
            f"data.recordings_dir={recordings_dir} holds no recordings and data.simulate is empty"
        )
    if source not in SOURCES:
        raise ValueError(f"data.source={source!r}: expected one of {list(SOURCES)}")
    sim = dict(simulate)
    log.info("producing the recordings of %s with the %s source", recordings_dir, source)
    common = {
        "recordings": int(sim["recordings"]),
        "seed": int(sim["seed"]),
        "world": sim["world"],
        "robot": sim["robot"],
        "driver": dict(sim["driver"]),
        "progress": bool(sim.get("progress", True)),
    }
    if source == "sim":
        extra = {k: sim[k] for k in ("lighting", "recordings_per_world") if k in sim}
        simulate_recordings(
            recordings_dir,
            duration_s=duration_s or _straight_segments_duration_s(common["driver"]),
            camera=bool(sim.get("camera", False)),
            workers=int(sim.get("workers", 2)),
            **extra,
            **common,
        )
    else:
        write_kinematic_recordings(recordings_dir, **common)
    return list_recordings(recordings_dir)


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


def world_of(path: Path) -> str:
    """The world a recording was driven in (``meta.world`` name and seed), else its own name.

    Recordings of one simulated world share terrain; imported recordings carry no world,
    so each counts as a world of its own.
    """
    world = read_json(path / "recording.json", f"recording '{path.name}'").get("meta", {})
    world = world.get("world") if isinstance(world, dict) else None
    if isinstance(world, dict) and "seed" in world:
        return f"{world.get('name', 'world')}/{world['seed']}"
    return f"recording/{path.name}"


def split_worlds(
    worlds: list[str], val_worlds: float, test_worlds: float, seed: int
) -> dict[str, list[int]]:
    """Recording indices per split, whole worlds to each split (no terrain in two splits).

    Args:
        worlds: (R,) the world of each recording.
        val_worlds, test_worlds: fractions (< 1) or counts (>= 1) of the worlds held out.
        seed: seed of the world shuffle.
    """
    unique = list(dict.fromkeys(worlds))
    n = len(unique)

    def count(f: float) -> int:
        return int(f) if f >= 1 else int(round(f * n))

    n_test, n_val = count(test_worlds), count(val_worlds)
    if n >= 3:
        n_test, n_val = max(n_test, 1), max(n_val, 1)
    if n_test + n_val >= n:
        raise ValueError(
            f"split: {n} worlds cannot give {n_val} val and {n_test} test worlds and keep one "
            "for training"
        )
    order = [unique[i] for i in np.random.default_rng(seed).permutation(n)]
    chosen = {
        "test": set(order[:n_test]),
        "val": set(order[n_test : n_test + n_val]),
        "train": set(order[n_test + n_val :]),
    }
    return {k: [i for i, w in enumerate(worlds) if w in v] for k, v in chosen.items()}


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


class HeightmapTraversalDataModule(SplitLoaders, L.LightningDataModule):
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
    ``conf/data/heightmap_sim.yaml``, their one home.
        split_seed: seed of the world shuffle.
        test_all_recordings: put every recording in the test split (evaluating on a new
            folder).
        batch_size, num_workers, pin_memory: DataLoader settings.
    """

    #: the model family this data feeds (tasks of the same family train on it)
    family: ClassVar[str] = "heightmap"
    #: conf/data/<name>.yaml: the home of this module's defaults
    config_name: ClassVar[str] = "heightmap_sim"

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
        super().__init__()
        # one home for the defaults of the data set: conf/data/heightmap_sim.yaml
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
        self.recordings_dir = Path(recordings_dir)
        self.simulate = dict(simulate or {})
        self.labels_cfg = {**defaults.get("labels", {}), **dict(resolved["labels"] or {})}
        self.data: dict[str, Any] | None = None
        self.splits: dict[str, list[int]] = {}
        self.masks: dict[str, torch.Tensor] = {}  # split -> (N,) bool over the built samples
        self.datasets: dict[str, PatchDataset] = {}
        self.recording_paths: list[Path] = []

    @property
    def speed_m_s(self) -> float | None:
        """The configured driver's commanded speed (None: no driver configured)."""
        speed = dict(self.simulate.get("driver") or {}).get("speed_m_s")
        return None if speed is None else float(speed)

    @staticmethod
    def files_read(path: Path) -> list[str]:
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

    def fingerprint(self, paths: list[Path]) -> dict[str, Any]:
        """Everything the built tensors depend on (contents, not names or sizes)."""
        return fingerprint(paths, self.files_read, self.build_config(), BUILD_VERSION)

    def simulation_duration_s(self) -> float | None:
        """Simulated time per recording when recordings are generated (None: the default)."""
        return None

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

    def prepare_data(self) -> None:
        self._load()

    def _load(self) -> dict[str, Any]:
        if self.data is not None:
            return self.data
        paths = ensure_recordings(
            self.recordings_dir,
            self.hparams.source,
            self.simulate,
            self.hparams.generate,
            self.hparams.default_recordings_dir,
            self.simulation_duration_s(),
        )
        self.recording_paths = paths
        self.data = load_or_build(
            self.hparams.cache_dir,
            self.config_name,
            self.recordings_dir,
            self.fingerprint(paths),
            lambda: self.build(paths),
        )
        return self.data

    def setup(self, stage: str | None = None) -> None:
        if self.datasets:
            return
        data = self._load()
        n = len(data["recordings"])
        if self.hparams.test_all_recordings:
            self.splits = {"train": [], "val": [], "test": list(range(n))}
        else:
            self.splits = split_worlds(
                data["worlds"],
                self.hparams.val_worlds,
                self.hparams.test_worlds,
                self.hparams.split_seed,
            )
        for name, members in self.splits.items():
            mask = torch.isin(data["recording_index"], torch.as_tensor(members, dtype=torch.int64))
            self.masks[name] = mask
            self.datasets[name] = PatchDataset(data["patches"][mask], data["label"][mask])
        log.info("heightmap data: %s", json.dumps(self.summary()))
        self._check_not_empty()

    def _check_not_empty(self) -> None:
        """A split without samples is an error naming the folder and what it holds."""
        needed = ["test"] if self.hparams.test_all_recordings else ["train", "val", "test"]
        empty = [s for s in needed if len(self.datasets[s]) == 0]
        if not empty:
            return
        drivers = sorted(
            {
                str(seg.get("driver"))
                for p in self.recording_paths
                for seg in open_recording(p).segments
            }
        )
        raise ValueError(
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

    def recording_names(self, split: str) -> list[str]:
        return [self.data["recordings"][i] for i in self.splits[split]]

    def heightmap(
        self, split: str = "val", index: int = 0
    ) -> tuple[np.ndarray, float, tuple[float, float]]:
        """(heights (H, W) float32, resolution_m, origin_xy) of one recording's world."""
        names = self.recording_names(split) or self.recording_names("test")
        truth = open_recording(self.recordings_dir / names[index]).truth
        return (
            np.asarray(truth.heights, dtype=np.float32),
            float(truth.resolution_m),
            truth.origin_xy,
        )
