"""Proprioceptive terrain-class data: labelled windows of the IMU (and motors) of recordings.

Pipeline, from configured folder to batches:

1. **Recordings.** ``recordings_dir`` holds recordings with an ``imu`` stream: imported from
   BorealTC (``python -m trav_nets import borealtc SRC OUT``: one class per recording, its
   ``meta.terrain``), from a bag, or simulated. When the folder holds none and it is the data
   config's own ``default_recordings_dir`` (a simulated park, Husky, random goals, camera
   off), they are simulated first, as every family's data is
   (:func:`trav_nets.data_modules.base.ensure_recordings`).
2. **Windows.** :func:`trav_nets.data_modules.vibration.vibration_windows` cuts every
   recording into windows of ``window_s`` every ``hop_s`` at ``rate_hz`` (default: the
   recordings' common IMU rate) on the ``channels`` (``auto``: ``imu`` plus ``motors`` when
   every recording has a motors stream), each labelled with its terrain class (``meta.terrain``
   or the simulated truth under the wheels); drops are counted by reason.
3. **Cache.** The windows are saved in ``cache_dir`` under a fingerprint of the content of
   every file they are read from and of the window settings
   (:mod:`trav_nets.data_modules.cache`).
4. **Split** (``split``):

   - ``recordings`` (default, the honest protocol): whole recordings go to train, val or test
     (:func:`split_by_recording`: every class gets a recording in each split where it has three or
     more, then the rest are shared out per dominant class by ``val_fraction`` and
     ``test_fraction``); no recording is in two splits.
   - ``partitions`` (BorealTC's protocol, the one to compare with the paper's figures;
     :mod:`trav_nets.data_modules.partitions`): every recording is cut into partitions of
     ``partition_s`` (5 s), the partitions are dealt to ``n_folds`` folds stratified by
     class (:func:`stratified_folds`); fold ``fold`` is the test split and ``val_fraction``
     of each class's other partitions the validation split (BorealTC takes 10 % of the
     training windows at random instead, which neighbour training windows). Windows of
     ``window_s`` are cut inside each partition every ``partition_hop_s`` (0.1 s) for the
     class with the fewest partitions, more sparsely for the others so that the classes
     balance (BorealTC's cut), in every split alike; no window
     crosses a partition border, so no sample is in two splits.
   - ``windows`` (random windows to folds): non-overlapping windows dealt to 5 folds
     stratified over windows (:func:`stratified_folds`); fold ``fold`` is the test split, and
     ``val_fraction`` of the other folds' windows, stratified, the validation split
     (:func:`windows_split`). Every test window neighbours training windows of its own drive,
     which inflates accuracy more than ``partitions`` does. ``hop_s < window_s`` is refused
     here: overlapping windows would share samples across splits.

   With ``train_hop_s`` set, the training split is cut again every ``train_hop_s``
   (overlapping windows, as BorealTC trains): its windows are those of the denser cut that
   overlap no validation or test window (:func:`admissible_windows`), so no sample of a
   held-out window is ever trained on; validation and test keep the ``hop_s`` windows.

   A class without windows in every split (too few recordings for ``recordings``, too few windows
   for ``windows``) is left out: logged, reported in :meth:`ProprioDataModule.summary` under
   ``left_out_classes`` with the reason, and its windows are in no split.

The classes (any names) are those of the recordings, sorted; the layout the tasks learn from
(:meth:`ProprioDataModule.layout`) is the classes, channels, units, rate and window length.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from torch.utils.data import Dataset

from trav_nets.data_modules.base import RecordingDataModule
from trav_nets.data_modules.partitions import partition_windows
from trav_nets.data_modules.vibration import vibration_windows
from trav_nets.recordings.format import read_json

log = logging.getLogger(__name__)

BUILD_VERSION = 1
SPLITS = ("train", "val", "test")
PROTOCOLS = ("recordings", "windows", "partitions")


def _streams_of(path: Path) -> dict[str, Any]:
    info = read_json(path / "recording.json", f"recording '{path.name}'")
    streams = info.get("streams", {})
    return streams if isinstance(streams, dict) else {}


def resolve_channels(paths: Sequence[Path], channels: str | Sequence[str]) -> list[str]:
    """The channel specs of the windows: ``channels`` as given, or for ``"auto"`` ``imu``
    plus ``motors`` when every recording has a motors stream (else logged why not)."""
    if channels != "auto":
        if isinstance(channels, str):
            return [channels]
        return [str(c) for c in channels]
    with_motors = [p.name for p in paths if "motors" in _streams_of(p)]
    if paths and len(with_motors) == len(paths):
        return ["imu", "motors"]
    if with_motors:
        without = sorted({p.name for p in paths} - set(with_motors))
        log.warning(
            "data.channels=auto: %d of %d recordings have no motors stream (%s%s): using the "
            "imu channels only",
            len(without),
            len(paths),
            ", ".join(without[:5]),
            ", ..." if len(without) > 5 else "",
        )
    return ["imu"]


def _files_read(path: Path) -> list[str]:
    """The files of a recording that its windows are made from (the cache fingerprint)."""
    files = ["recording.json", "calibration.json", "truth/world.json", "truth/world.npz"]
    for name, info in sorted(_streams_of(path).items()):
        file = info.get("file", f"streams/{name}.csv") if isinstance(info, dict) else None
        if file:
            files.append(str(file))
    return files


def build_proprio_dataset(
    paths: Sequence[Path],
    *,
    window_s: float,
    hop_s: float | None,
    rate_hz: float | None,
    channels: Sequence[str],
    min_class_share: float,
    max_yaw_rate: float | None,
) -> dict[str, Any]:
    """Windows and labels of all recordings (what is cached).

    Returns:
        dict with windows (N, C, T) float32, SI units; labels (N,) int64 into
        ``class_names``; recording (N,) int64 into ``recordings``; t_start_s, speed_m_s,
        yaw_rate_rad_s (N,) float64; channels, units, class_names, recordings,
        motion_sources (lists of str); rate_hz, window_s (float); dropped {reason: count}.
    """
    w = vibration_windows(
        list(paths),
        window_s=window_s,
        hop_s=hop_s,
        rate_hz=rate_hz,
        channels=channels,
        min_class_share=min_class_share,
        max_yaw_rate=max_yaw_rate,
    )
    return {
        "windows": torch.from_numpy(np.ascontiguousarray(w.windows, dtype=np.float32)),
        "labels": torch.from_numpy(w.labels.astype(np.int64)),
        "recording": torch.from_numpy(w.recording.astype(np.int64)),
        "t_start_s": torch.from_numpy(w.t_start.astype(np.float64)),
        "speed_m_s": torch.from_numpy(w.speed_m_s.astype(np.float64)),
        "yaw_rate_rad_s": torch.from_numpy(w.yaw_rate_rad_s.astype(np.float64)),
        "channels": list(w.channels),
        "units": list(w.units),
        "class_names": list(w.class_names),
        "recordings": list(w.recording_names),
        "motion_sources": list(w.motion_sources),
        "rate_hz": float(w.rate_hz),
        "window_s": float(w.window_s),
        "dropped": {k: int(v) for k, v in w.dropped.items()},
    }


# ---------------------------------------------------------------------- splits


def _share(n: int, fraction: float) -> int:
    return max(1, int(round(fraction * n)))


def split_by_recording(
    counts: np.ndarray, val_fraction: float, test_fraction: float, seed: int
) -> np.ndarray:
    """Recordings to splits, stratified by class, no recording in two splits.

    1. Classes, the rarest (fewest recordings holding it) first: each class held by three
       recordings or more gets one in every split it is not in yet (test, then val, then
       train), from recordings not assigned yet, in a seeded random order.
    2. The remaining recordings, grouped by dominant class (the class with most windows),
       fill each group's test and val shares (``round(fraction n)``, at least one, of the
       group's n recordings, counting those assigned in step 1); the rest go to train.

    Args:
        counts: (R, K) windows of each class in each recording.
        val_fraction, test_fraction: shares of each group's recordings.
        seed: seed of the random order.

    Returns:
        (R,) int64: 0 train, 1 val, 2 test.
    """
    counts = np.asarray(counts)
    r, k = counts.shape
    rng = np.random.default_rng(seed)
    order = rng.permutation(r)
    split = np.full(r, -1, dtype=np.int64)
    holders = [[int(i) for i in order if counts[i, c] > 0] for c in range(k)]
    for c in sorted(range(k), key=lambda c: (len(holders[c]), c)):
        if len(holders[c]) < 3:
            continue
        for s in (2, 1, 0):
            if any(split[i] == s for i in holders[c]):
                continue
            free = [i for i in holders[c] if split[i] < 0]
            if free:
                split[free[0]] = s
    dominant = counts.argmax(1)
    for c in range(k):
        group = [int(i) for i in order if dominant[i] == c and counts[i].sum() > 0]
        n = len(group)
        if n == 0:
            continue
        want = {2: _share(n, test_fraction), 1: _share(n, val_fraction)} if n >= 3 else {}
        for i in group:
            if split[i] >= 0:
                continue
            short = [s for s in (2, 1) if s in want and int((split[group] == s).sum()) < want[s]]
            split[i] = short[0] if short else 0
    split[split < 0] = 0  # recordings without windows: nothing to split
    return split


def stratified_folds(labels: np.ndarray, n_folds: int, seed: int) -> np.ndarray:
    """(N,) int64 fold of each sample: each class's samples, in a seeded random order, dealt
    to the folds in turn (a class's counts differ by at most one between folds)."""
    labels = np.asarray(labels)
    rng = np.random.default_rng(seed)
    fold = np.empty(labels.shape[0], dtype=np.int64)
    start = 0
    for c in np.unique(labels):
        idx = rng.permutation(np.flatnonzero(labels == c))
        fold[idx] = (start + np.arange(idx.size)) % n_folds
        start = (start + idx.size) % n_folds  # keeps the fold sizes level across classes
    return fold


def windows_split(
    labels: np.ndarray, n_folds: int, fold: int, val_fraction: float, seed: int
) -> np.ndarray:
    """(N,) int64 split of each window (``split=windows``) or partition
    (``split=partitions``): fold ``fold`` of :func:`stratified_folds` is test (2); of the
    other folds' items, ``val_fraction`` of each class (rounded, at least one when the class
    has two or more) is val (1), the rest train (0)."""
    labels = np.asarray(labels)
    folds = stratified_folds(labels, n_folds, seed)
    split = np.where(folds == fold, 2, 0).astype(np.int64)
    rng = np.random.default_rng([seed, fold])
    for c in np.unique(labels):
        idx = np.flatnonzero((labels == c) & (split == 0))
        if idx.size >= 2:
            n_val = min(idx.size - 1, max(1, int(round(val_fraction * idx.size))))
            split[rng.permutation(idx)[:n_val]] = 1
    return split


def admissible_windows(
    recording: np.ndarray,
    t_start: np.ndarray,
    held_recording: np.ndarray,
    held_t_start: np.ndarray,
    window_s: float,
) -> np.ndarray:
    """(N,) bool: windows ``[t, t + window_s)`` that share no instant with a held-out window.

    Args:
        recording, t_start: (N,) recording index and start time (s) of candidate windows.
        held_recording, held_t_start: (M,) the same of the held-out (val, test) windows.
        window_s: the length of every window, seconds.
    """
    recording, t_start = np.asarray(recording), np.asarray(t_start, dtype=np.float64)
    ok = np.ones(recording.shape[0], dtype=bool)
    # windows of one length overlap iff their starts are less than a window apart; a margin of
    # a microsecond keeps windows that only touch end to start
    reach = float(window_s) - 1e-6
    for r in np.unique(held_recording):
        held = np.sort(np.asarray(held_t_start, dtype=np.float64)[held_recording == r])
        mine = np.flatnonzero(recording == r)
        t = t_start[mine]
        first = np.searchsorted(held, t - reach, side="right")
        last = np.searchsorted(held, t + reach, side="left")
        ok[mine] = last <= first
    return ok


def check_split_options(
    split: str,
    window_s: float,
    hop_s: float | None,
    train_hop_s: float | None,
    partition_s: float,
    partition_hop_s: float | None,
) -> None:
    """Refuse, naming the keys, settings that would put a sample in two splits or that the
    protocol does not read (ValueError)."""
    if split == "windows" and hop_s is not None and float(hop_s) < float(window_s):
        raise ValueError(
            f"data.hop_s={hop_s} < data.window_s={window_s} with data.split=windows: "
            "overlapping windows dealt to different folds share samples between train and "
            "test; use data.train_hop_s (overlapping training windows, none touching a "
            "held-out one) or data.split=partitions (BorealTC's protocol)"
        )
    if split != "partitions":
        return
    for name, h in (("hop_s", hop_s), ("train_hop_s", train_hop_s)):
        if h is not None:
            raise ValueError(
                f"data.{name}={h} with data.split=partitions: that protocol cuts its windows "
                "inside each partition every data.partition_hop_s; leave data.hop_s and "
                "data.train_hop_s null"
            )
    if partition_hop_s is None or not float(partition_hop_s) > 0.0:
        raise ValueError(f"data.partition_hop_s={partition_hop_s}: expected a time > 0 s")
    if not float(partition_s) >= float(window_s):
        raise ValueError(
            f"data.partition_s={partition_s} < data.window_s={window_s} with "
            "data.split=partitions: a window must fit inside a partition"
        )


class WindowDataset(Dataset):
    """(window (C, T) float32, label ()) pairs; fetches whole batches via ``__getitems__``."""

    def __init__(self, windows: torch.Tensor, labels: torch.Tensor) -> None:
        self.windows = windows
        self.labels = labels

    def __len__(self) -> int:
        return int(self.labels.shape[0])

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor]:
        return self.windows[i], self.labels[i]

    def __getitems__(self, idx: list[int]) -> tuple[torch.Tensor, torch.Tensor]:
        ii = torch.as_tensor(idx)
        return self.windows[ii], self.labels[ii]


class ProprioDataModule(RecordingDataModule):
    """Labelled proprioceptive windows of a folder of recordings (module docstring).

    Args:
        recordings_dir: folder of recordings (each with an ``imu`` stream).
        generate: simulate missing recordings: "auto" (only into ``default_recordings_dir``),
            True (into ``recordings_dir``) or False.
        default_recordings_dir: the folder of the data config's own simulated data set.
        simulate: recordings, seed, duration_s, workers, progress, and the composed
            ``world``, ``robot`` and ``driver`` configs (camera off).
        cache_dir: where built windows are cached; None disables the cache.
        window_s: window length, seconds (T = round(window_s rate_hz) samples).
        hop_s: time between window starts, seconds; None: ``window_s`` (no overlap).
        train_hop_s: time between the training split's window starts (overlapping windows
            for training only, module docstring); None: ``hop_s``.
        rate_hz: the windows' rate, Hz; None: the recordings' common IMU rate.
        channels: ``"auto"`` or a list of channel specs (``"imu"``, ``"motors"``,
            ``"a_vertical"``, ``"stream.column"``: ``trav_nets.data_modules.vibration``).
        min_class_share: windows whose majority class covers less are dropped (counted).
        max_yaw_rate: windows turning faster (mean |yaw rate|, rad/s) are dropped; None keeps.
        split: ``"recordings"``, ``"partitions"`` or ``"windows"`` (module docstring).
        fold: the test fold under ``split=partitions|windows``, 0 .. n_folds - 1.
        n_folds: folds under ``split=partitions|windows`` (BorealTC: 5).
        val_fraction, test_fraction: shares of the recordings (``recordings``) or of the training
            folds' partitions or windows (``partitions``, ``windows``: val only) held out.
        partition_s: ``split=partitions``: length of a partition, seconds (BorealTC: 5).
        partition_hop_s: ``split=partitions``: time between window starts inside a partition
            of the class with the fewest partitions (BorealTC: 0.1), the others' spaced out.
        split_seed: seed of the split.
        test_all_recordings: every window in the test split (evaluating on a new folder).
        batch_size, num_workers, pin_memory: DataLoader settings.
    """

    family: ClassVar[str] = "proprio"
    config_name: ClassVar[str] = "proprio"
    build_version: ClassVar[int] = BUILD_VERSION

    def __init__(
        self,
        recordings_dir: str,
        generate: bool | str = "auto",
        default_recordings_dir: str | None = None,
        simulate: dict[str, Any] | None = None,
        cache_dir: str | None = None,
        window_s: float = 1.7,
        hop_s: float | None = None,
        train_hop_s: float | None = None,
        rate_hz: float | None = None,
        channels: str | Sequence[str] = "auto",
        min_class_share: float = 0.75,
        max_yaw_rate: float | None = None,
        split: str = "recordings",
        fold: int = 0,
        n_folds: int = 5,
        val_fraction: float = 0.15,
        test_fraction: float = 0.2,
        split_seed: int = 0,
        partition_s: float = 5.0,
        partition_hop_s: float = 0.1,
        test_all_recordings: bool = False,
        batch_size: int = 64,
        num_workers: int = 0,
        pin_memory: bool = False,
    ) -> None:
        super().__init__(recordings_dir, simulate)
        if split not in PROTOCOLS:
            raise ValueError(f"data.split={split!r}: expected one of {list(PROTOCOLS)}")
        if int(n_folds) < 2:
            raise ValueError(f"data.n_folds={n_folds}: expected at least 2 folds")
        if not 0 <= int(fold) < int(n_folds):
            raise ValueError(f"data.fold={fold}: expected 0 .. {int(n_folds) - 1} (data.n_folds)")
        for name, h in (("hop_s", hop_s), ("train_hop_s", train_hop_s)):
            if h is not None and not float(h) > 0.0:
                raise ValueError(f"data.{name}={h}: expected a time > 0 s (or null)")
        for name, f in (("val_fraction", val_fraction), ("test_fraction", test_fraction)):
            if not 0.0 < float(f) < 1.0:
                raise ValueError(f"data.{name}={f}: expected a fraction in (0, 1)")
        check_split_options(split, window_s, hop_s, train_hop_s, partition_s, partition_hop_s)
        self.save_hyperparameters(logger=False)
        self.train_data: dict[str, Any] | None = None  # the train_hop_s cut (None: not set)
        self.window_split: torch.Tensor | None = None  # (N,) 0/1/2, -1: left out
        self.class_names: list[str] = []
        self.class_map: torch.Tensor | None = None  # built class id -> kept class id (-1)
        self.left_out: dict[str, str] = {}
        self.partitions: dict[str, Any] | None = None  # split=partitions: the built partitions
        self.partition_split: np.ndarray | None = None  # (Np,) 0/1/2 of each partition
        self._partition_window_split: np.ndarray | None = None  # (N,) of its windows

    # ------------------------------------------------------------------ building
    def build_config(
        self, channels: Sequence[str], hop_s: float | None = None, window_s: float | None = None
    ) -> dict[str, Any]:
        """The settings that shape the windows (part of the cache fingerprint); ``hop_s`` and
        ``window_s`` replace the configured ones (the training cut, the partitions)."""
        hp = self.hparams
        hop = hp.hop_s if hop_s is None else hop_s
        return {
            "window_s": float(hp.window_s if window_s is None else window_s),
            "hop_s": None if hop is None else float(hop),
            "rate_hz": None if hp.rate_hz is None else float(hp.rate_hz),
            "channels": list(channels),
            "min_class_share": float(hp.min_class_share),
            "max_yaw_rate": None if hp.max_yaw_rate is None else float(hp.max_yaw_rate),
        }

    def files_read(self, path: Path) -> list[str]:
        return _files_read(path)

    def load(self, paths: list[Path]) -> dict[str, Any]:
        """The windows of ``paths`` (cached), and the denser training cut of
        ``train_hop_s`` into ``self.train_data`` when it is set; under ``split=partitions``
        the windows cut inside the partitions (:meth:`_partition_windows`)."""
        channels = resolve_channels(paths, self.hparams.channels)
        if self.hparams.split == "partitions" and not self.hparams.test_all_recordings:
            return self._partition_windows(paths, channels)
        data = self._built(paths, self.build_config(channels))
        train_hop = self.hparams.get("train_hop_s")
        if train_hop is not None and not self.hparams.test_all_recordings:
            self.train_data = self._built(paths, self.build_config(channels, float(train_hop)))
        return data

    def _partition_windows(self, paths: list[Path], channels: list[str]) -> dict[str, Any]:
        """``split=partitions``: the partitions of ``paths`` (cached), dealt to folds, and the
        windows cut inside them (:mod:`trav_nets.data_modules.partitions`); keeps the
        partitions and their split in ``self.partitions`` and ``self.partition_split``."""
        hp = self.hparams
        part_s = float(hp.partition_s)
        parts = self._built(paths, self.build_config(channels, hop_s=part_s, window_s=part_s))
        rate = float(parts["rate_hz"])
        self.partitions = parts
        self.partition_split = windows_split(
            parts["labels"].numpy(), int(hp.n_folds), int(hp.fold), float(hp.val_fraction),
            int(hp.split_seed),
        )  # fmt: skip
        data, self._partition_window_split = partition_windows(
            parts,
            self.partition_split,
            max(2, int(round(float(hp.window_s) * rate))),
            max(1, int(round(float(hp.partition_hop_s) * rate))),
        )
        return data

    def _built(self, paths: list[Path], config: dict[str, Any]) -> dict[str, Any]:
        """The windows of ``paths`` under ``config``, from the cache when it has them."""
        return self.cached(paths, config, lambda: build_proprio_dataset(paths, **config))

    # ------------------------------------------------------------------ splitting
    def _assign(self, data: dict[str, Any]) -> torch.Tensor:
        """(N,) split of every built window (0 train, 1 val, 2 test)."""
        labels = data["labels"].numpy()
        n = labels.shape[0]
        if self.hparams.test_all_recordings:
            return torch.full((n,), 2, dtype=torch.int64)
        if self.hparams.split == "partitions":
            return torch.from_numpy(self._partition_window_split)
        if self.hparams.split == "windows":
            s = windows_split(
                labels,
                int(self.hparams.n_folds),
                int(self.hparams.fold),
                float(self.hparams.val_fraction),
                int(self.hparams.split_seed),
            )
            return torch.from_numpy(s)
        k = len(data["class_names"])
        rec = data["recording"].numpy()
        counts = np.zeros((len(data["recordings"]), k), dtype=np.int64)
        np.add.at(counts, (rec, labels), 1)
        per_recording = split_by_recording(
            counts,
            float(self.hparams.val_fraction),
            float(self.hparams.test_fraction),
            int(self.hparams.split_seed),
        )
        return torch.from_numpy(per_recording[rec])

    def _left_out_reason(self, data: dict[str, Any], c: int, split: torch.Tensor) -> str | None:
        """Why class ``c`` cannot be kept (it lacks windows in some split), or None."""
        mine = data["labels"] == c
        needed = [2] if self.hparams.test_all_recordings else [0, 1, 2]
        missing = [SPLITS[s] for s in needed if not bool((mine & (split == s)).any())]
        if not missing:
            return None
        if self.hparams.split == "recordings":
            recs = sorted({data["recordings"][i] for i in data["recording"][mine].tolist()})
            shown = ", ".join(recs[:5]) + (", ..." if len(recs) > 5 else "")
            return (
                f"windows in {len(recs)} recording(s) ({shown}), none in the "
                f"{'/'.join(missing)} split; split=recordings needs a recording of the class in each "
                "of train, val and test (3 at least)"
            )
        if self.hparams.split == "partitions":
            n_parts = int(data["partition"][mine].unique().numel())
            return (
                f"{n_parts} partition(s) of {data['partition_s']:g} s, none in the "
                f"{'/'.join(missing)} split; split=partitions needs partitions of it in every "
                "fold and in val"
            )
        return (
            f"{int(mine.sum())} window(s), none in the {'/'.join(missing)} split; "
            f"split=windows needs windows of it in every fold and in val"
        )

    def setup(self, stage: str | None = None) -> None:
        if self.datasets:
            return
        data = self._load()
        split = self._assign(data)
        names = list(data["class_names"])
        kept: list[str] = []
        self.left_out = {}
        for c, name in enumerate(names):
            reason = self._left_out_reason(data, c, split)
            if reason is None:
                kept.append(name)
            else:
                self.left_out[name] = reason
                log.warning("data.recordings_dir=%s: class %r left out: %s",
                            self.recordings_dir, name, reason)  # fmt: skip
        needed = 1 if self.hparams.test_all_recordings else 2
        if len(kept) < needed:
            raise ValueError(
                f"data.recordings_dir={self.recordings_dir}: {len(kept)} class(es) left of "
                f"{names} ({len(data['labels'])} windows of {len(data['recordings'])} "
                f"recordings); left out: {self.left_out or 'none'}"
            )
        self._make_datasets(data, split, kept)
        log.info("proprio data: %s", json.dumps(self.summary()))

    def _make_datasets(self, data: dict[str, Any], split: torch.Tensor, kept: list[str]) -> None:
        names = list(data["class_names"])
        class_map = torch.tensor([kept.index(n) if n in kept else -1 for n in names])
        self.class_names = kept
        self.class_map = class_map
        labels = class_map[data["labels"]]
        split = torch.where(labels >= 0, split, torch.full_like(split, -1))
        self.window_split = split
        self.datasets, self.masks = {}, {}
        for s, name in enumerate(SPLITS):
            mask = split == s
            self.masks[name] = mask
            self.datasets[name] = WindowDataset(data["windows"][mask], labels[mask])
        if self.train_data is not None:
            dense = self.train_data
            if list(dense["recordings"]) != list(data["recordings"]) or list(
                dense["class_names"]
            ) != list(names):
                raise RuntimeError("data.train_hop_s: the two cuts disagree on recordings/classes")
            held = split >= 1
            mask = torch.from_numpy(
                admissible_windows(
                    dense["recording"].numpy(),
                    dense["t_start_s"].numpy(),
                    data["recording"][held].numpy(),
                    data["t_start_s"][held].numpy(),
                    float(data["window_s"]),
                )
            )
            dense_labels = class_map[dense["labels"]]
            mask &= dense_labels >= 0
            self.masks["train"] = mask
            self.datasets["train"] = WindowDataset(dense["windows"][mask], dense_labels[mask])

    def align_classes(self, classes: Sequence[str]) -> None:
        """Label the windows by ``classes`` (a model's, in its output order): the data's
        classes must all be among them (a test set may lack some)."""
        if self.data is None or self.window_split is None:
            raise RuntimeError("align_classes: call setup() first")
        unknown = sorted(set(self.class_names) - set(classes))
        if unknown:
            raise ValueError(
                f"data.recordings_dir={self.recordings_dir}: classes {unknown} are not among "
                f"the model's {list(classes)}"
            )
        if list(classes) != self.class_names:
            log.info("labelling %s by the model's classes %s", self.recordings_dir, list(classes))
            split = self.window_split.clone()
            self._make_datasets(self.data, split, [str(c) for c in classes])

    # ------------------------------------------------------------------ what tasks read
    def layout(self) -> dict[str, Any]:
        """Classes (output order), channels, units, rate_hz, window_samples of the windows."""
        if self.data is None or not self.class_names:
            raise RuntimeError("layout: call setup() first")
        return {
            "classes": list(self.class_names),
            "channels": list(self.data["channels"]),
            "units": list(self.data["units"]),
            "rate_hz": float(self.data["rate_hz"]),
            "window_samples": int(self.data["windows"].shape[-1]),
        }

    def train_windows(self) -> torch.Tensor:
        """(N, C, T) float32 windows of the training split (normalisation statistics)."""
        return self.datasets["train"].windows

    def class_counts(self, split: str = "train") -> list[int]:
        """Windows per class (in class order) of a split."""
        labels = self.datasets[split].labels
        return torch.bincount(labels, minlength=len(self.class_names)).tolist()

    def _source(self, split: str) -> dict[str, Any]:
        """The built windows that ``masks[split]`` indexes (the train_hop_s cut for train)."""
        if split == "train" and self.train_data is not None:
            return self.train_data
        return self.data

    def split_recordings(self, split: str) -> list[str]:
        """Names of the recordings with windows in ``split``."""
        data = self._source(split)
        rec = data["recording"][self.masks[split]]
        return sorted({data["recordings"][i] for i in rec.tolist()})

    def split_field(self, split: str, key: str) -> torch.Tensor:
        """A per-window field of the built data (``recording``, ``t_start_s``, ``speed_m_s``,
        ``yaw_rate_rad_s``) for the windows of ``split``, in dataset order."""
        if self.data is None or split not in self.masks:
            raise RuntimeError(f"split_field({split!r}, {key!r}): call setup() first")
        data = self._source(split)
        n = data["labels"].shape[0]
        fields = sorted(
            k
            for k, v in data.items()
            if isinstance(v, torch.Tensor) and v.shape[:1] == (n,) and k != "windows"
        )
        if key not in fields:
            raise KeyError(f"proprio data of {self.recordings_dir}: no field {key!r}; has {fields}")
        return data[key][self.masks[split]]

    def summary(self) -> dict[str, Any]:
        """Recordings and windows per class per split; classes left out and why; drops."""
        out: dict[str, Any] = {}
        for name, ds in self.datasets.items():
            counts = self.class_counts(name)
            out[name] = {
                "recordings": len(self.split_recordings(name)),
                "windows": len(ds),
                "windows_per_class": dict(zip(self.class_names, counts)),
            }
        if self.data is not None:
            out["protocol"] = (
                "test_all_recordings" if self.hparams.test_all_recordings else (self.hparams.split)
            )
            out["left_out_classes"] = dict(self.left_out)
            out["dropped_windows"] = dict(self.data["dropped"])
            out["channels"] = list(self.data["channels"])
            out["train_hop_s"] = self.hparams.get("train_hop_s")
            if self.partition_split is not None and "partition" in self.data:
                out["partitions"] = self._partition_summary()
                out["dropped_partitions"] = out.pop("dropped_windows")  # cut before windows
        return out

    def _partition_summary(self) -> dict[str, Any]:
        """``split=partitions``: partitions per split, their length, and the cut per class."""
        counts = np.bincount(self.partition_split, minlength=len(SPLITS))
        return {
            "partition_s": float(self.data["partition_s"]),
            **{name: int(counts[s]) for s, name in enumerate(SPLITS)},
            "windows_per_partition": dict(self.data["windows_per_partition"]),
            "hop_samples_per_class": dict(self.data["hop_samples_per_class"]),
        }

    def predictor_meta(self) -> dict[str, Any]:
        """Fields of meta.json that describe the training labels."""
        robot = self.simulate.get("robot")
        return {
            "labels": {
                "definition": "terrain class of the window (meta.terrain of imported "
                "recordings, the truth class under the robot in simulated ones)",
                "min_class_share": float(self.hparams.min_class_share),
                "split": self.hparams.split,
            },
            "robot": robot.get("name", "unknown") if isinstance(robot, dict) else "unknown",
            "recordings_dir": str(self.recordings_dir),
        }

    def example_inputs(self, split: str = "test", n: int = 64) -> torch.Tensor | None:
        """Up to ``n`` windows of a split (for the exporter's parity check)."""
        ds = self.datasets.get(split)
        if ds is None or len(ds) < 2:
            return None
        return ds.windows[: min(n, len(ds))]
