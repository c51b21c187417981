"""What every family's data module shares: finding (or simulating) the recordings, the
cached build, splitting by world, and the split datasets' bookkeeping.

A family's data module subclasses :class:`RecordingDataModule` and holds only what is its
own: the files of a recording its build reads (:meth:`~RecordingDataModule.files_read`),
the settings that shape the built tensors (:meth:`~RecordingDataModule.build_config`), the
build itself (:meth:`~RecordingDataModule.build`) and the datasets it makes of a split
(:meth:`~RecordingDataModule.make_datasets`). The rest of the pipeline is here:

1. **Recordings.** :func:`ensure_recordings`: the recordings of ``recordings_dir``, or,
   where the config allows it, simulated into it first (never into a mistyped folder).
2. **Cache.** The build is cached under a fingerprint of the content of every file it reads
   and of its settings (:mod:`trav_nets.data_modules.cache`).
3. **Split by world.** :func:`split_worlds`: whole worlds (all recordings driven in one
   simulated world, :func:`world_of`; an imported recording is a world of its own) go to
   train, val or test, so no terrain seen in training is tested on.
4. **Datasets.** Per split, a mask over the built samples (:meth:`split_masks`) and the
   family's dataset; a split a run needs that holds no sample is an error naming it.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any, ClassVar

import lightning as L
import numpy as np
import torch

from trav_nets.data_modules.cache import fingerprint, load_or_build
from trav_nets.data_modules.loaders import SplitLoaders
from trav_nets.recordings import list_recordings
from trav_nets.recordings.format import read_json
from trav_nets.sim import simulate_recordings, write_kinematic_recordings

log = logging.getLogger(__name__)

#: what produces missing recordings: the MuJoCo simulator or its kinematic stand-in
SOURCES = ("sim", "kinematic")

SPLITS = ("train", "val", "test")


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
        duration_s: simulated time per recording (the simulator's default when None).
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
    _produce(recordings_dir, source, dict(simulate), duration_s)
    return list_recordings(recordings_dir)


def _produce(
    recordings_dir: Path, source: str, sim: dict[str, Any], duration_s: float | None
) -> None:
    """Simulate the recordings of ``sim`` (a data config's ``simulate`` block)."""
    log.info("producing the recordings of %s with the %s source", recordings_dir, source)
    args = simulation_arguments(sim, duration_s)
    if source == "kinematic":
        keep = ("recordings", "seed", "world", "robot", "driver", "progress")
        write_kinematic_recordings(recordings_dir, **{k: args[k] for k in keep})
        return
    simulate_recordings(recordings_dir, **args)


def simulation_arguments(sim: dict[str, Any], duration_s: float | None) -> dict[str, Any]:
    """The arguments of :func:`trav_nets.sim.simulate_recordings` a data config's
    ``simulate`` block stands for (``duration_s``: the data module's own): what
    ``simulate.py`` must be given to make the same data set."""
    args = {
        "recordings": int(sim["recordings"]),
        "seed": int(sim["seed"]),
        "world": sim["world"],
        "robot": sim["robot"],
        "driver": dict(sim["driver"]),
        "progress": bool(sim.get("progress", True)),
        "camera": bool(sim.get("camera", False)),
        "workers": int(sim.get("workers", 2)),
    }
    args.update({k: sim[k] for k in ("lighting", "recordings_per_world") if k in sim})
    if duration_s is not None:
        args["duration_s"] = duration_s
    return args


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


def _world_count(value: object, n: int, key: str) -> int:
    """Worlds held out by ``key``: a fraction in (0, 1) of the ``n`` worlds, or a whole count
    >= 1. Anything else (0, 1.5, NaN, a negative, a non-number) is refused, never rounded."""
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    f = float(value) if ok else float("nan")
    if 0.0 < f < 1.0:
        return int(round(f * n))
    if f >= 1.0 and f == int(f):
        return int(f)
    raise ValueError(
        f"{key}={value!r}: expected a fraction of the worlds in (0, 1) or a whole number of "
        "worlds >= 1"
    )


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
    n_test = _world_count(test_worlds, n, "data.test_worlds")
    n_val = _world_count(val_worlds, n, "data.val_worlds")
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


class RecordingDataModule(SplitLoaders, L.LightningDataModule):
    """The data module of a family that builds its samples from a folder of recordings.

    A subclass sets :attr:`family`, :attr:`config_name` and :attr:`build_version`, calls
    ``super().__init__(recordings_dir, simulate)`` and then ``save_hyperparameters`` (which
    must hold ``generate``, ``default_recordings_dir``, ``cache_dir``, ``val_worlds``,
    ``test_worlds``, ``split_seed``, ``test_all_recordings`` and the loader settings), and
    implements the hooks below. The built data is a dict holding ``recordings`` (names) and
    ``worlds`` (:func:`world_of` of each) beside the family's tensors.
    """

    #: the model family this data feeds (tasks of the same family train on it)
    family: ClassVar[str]
    #: conf/data/<name>.yaml: the home of this module's defaults; the cache's file prefix
    config_name: ClassVar[str]
    #: the builder's version, part of the cache key (bumped when the build's output changes)
    build_version: ClassVar[int]

    def __init__(self, recordings_dir: str, simulate: dict[str, Any] | None = None) -> None:
        super().__init__()
        self.recordings_dir = Path(recordings_dir)
        self.simulate = dict(simulate or {})
        self.data: dict[str, Any] | None = None
        self.recording_paths: list[Path] = []
        self.splits: dict[str, list[int]] = {}  # split -> recording indices
        self.masks: dict[str, torch.Tensor] = {}  # split -> (N,) bool over the built samples
        self.datasets: dict[str, Any] = {}

    # ------------------------------------------------------------------ hooks
    def files_read(self, path: Path) -> list[str]:
        """The files of recording ``path`` that the build reads (for the cache key)."""
        raise NotImplementedError

    def build_config(self) -> dict[str, Any]:
        """The settings that shape the built tensors (JSON; part of the cache key)."""
        raise NotImplementedError

    def build(self, paths: list[Path]) -> dict[str, Any]:
        """The built data of ``paths`` (see the class docstring for the keys it holds)."""
        raise NotImplementedError

    def make_datasets(self, data: dict[str, Any]) -> None:
        """Fill ``self.masks`` and ``self.datasets`` for every split of ``self.splits``."""
        raise NotImplementedError

    def recordings_source(self) -> str:
        """What simulates missing recordings (:data:`SOURCES`)."""
        return "sim"

    def simulation_duration_s(self) -> float | None:
        """Simulated time per recording when recordings are generated (None: the default)."""
        duration = self.simulate.get("duration_s")
        return float(duration) if duration else None

    # ------------------------------------------------------------------ loading
    def find_recordings(self) -> list[Path]:
        """The recordings of ``recordings_dir`` (simulated first where the config allows)."""
        return ensure_recordings(
            self.recordings_dir,
            self.recordings_source(),
            self.simulate,
            self.hparams.generate,
            self.hparams.default_recordings_dir,
            self.simulation_duration_s(),
        )

    def cached(self, paths: list[Path], config: dict[str, Any], build: Any) -> dict[str, Any]:
        """``build()`` of ``paths`` under ``config``, from the cache when it holds it."""
        return load_or_build(
            self.hparams.cache_dir,
            self.config_name,
            self.recordings_dir,
            self.fingerprint(paths, config),
            build,
        )

    def fingerprint(self, paths: list[Path], config: dict[str, Any] | None = None) -> dict:
        """Everything the build of ``paths`` depends on (contents, not names or sizes)."""
        config = self.build_config() if config is None else config
        return fingerprint(paths, self.files_read, config, self.build_version)

    def load(self, paths: list[Path]) -> dict[str, Any]:
        """The built data of ``paths`` (cached); a family that builds more overrides it."""
        return self.cached(paths, self.build_config(), lambda: self.build(paths))

    def _load(self) -> dict[str, Any]:
        if self.data is None:
            paths = self.find_recordings()
            self.recording_paths = paths
            self.data = self.load(paths)
        return self.data

    def prepare_data(self) -> None:
        self._load()

    # ------------------------------------------------------------------ splitting
    def setup(self, stage: str | None = None) -> None:
        if self.datasets:
            return
        data = self._load()
        self.splits = self.world_splits(data)
        self.make_datasets(data)
        self.check_splits()
        log.info("%s data: %s", self.family, json.dumps(self.summary()))

    def world_splits(self, data: dict[str, Any]) -> dict[str, list[int]]:
        """Recording indices per split: whole worlds (:func:`split_worlds`), or every
        recording in test with ``test_all_recordings``."""
        if self.hparams.test_all_recordings:
            return {"train": [], "val": [], "test": list(range(len(data["recordings"])))}
        return split_worlds(
            data["worlds"],
            self.hparams.val_worlds,
            self.hparams.test_worlds,
            int(self.hparams.split_seed),
        )

    def split_masks(self, recording_index: torch.Tensor) -> dict[str, torch.Tensor]:
        """(N,) bool per split over samples whose recording is ``recording_index``."""
        return {
            name: torch.isin(recording_index, torch.as_tensor(members, dtype=torch.int64))
            for name, members in self.splits.items()
        }

    def needed_splits(self) -> list[str]:
        """The splits a run cannot do without (only test when every recording is tested)."""
        return ["test"] if self.hparams.test_all_recordings else list(SPLITS)

    def check_splits(self) -> None:
        """A needed split without samples is an error naming it, the folder and the rule."""
        empty = [s for s in self.needed_splits() if len(self.datasets[s]) == 0]
        if empty:
            raise ValueError(self.empty_split_message(empty))

    def empty_split_message(self, empty: list[str]) -> str:
        """What :meth:`check_splits` says (a family may say more about its labels)."""
        counts = {s: len(self.splits.get(s, [])) for s in SPLITS}
        return (
            f"data.recordings_dir={self.recordings_dir}: no samples in the "
            f"{'/'.join(empty)} split ({len(self.recording_paths)} recordings; recordings per "
            f"split {counts}, split by world with data.val_worlds={self.hparams.val_worlds}, "
            f"data.test_worlds={self.hparams.test_worlds})"
        )

    def split_recordings(self, split: str) -> list[str]:
        """The names of the recordings of ``split``."""
        return [self.data["recordings"][i] for i in self.splits.get(split, [])]
