"""Image patches paired with what the wheels felt there: the data of the ``terrain_image`` family.

Pipeline, from configured folder to batches (Sarvadevabhatla's and TNUD's self-supervision):

1. **Recordings** with camera frames and a pose (or odometry) stream: simulated (the default
   data set, a park driven under both lightings, simulated into ``default_recordings_dir``
   when absent, as the heightmap data is) or imported from a bag.
2. **Association** (:mod:`trav_nets.labels.footprint`): for every ``frame_stride``-th frame,
   ground patches along the wheels' future paths over ``lookahead_m`` (Sarvadevabhatla's grid
   cells, ``patch_kind=cell``, or TNUD's wheel-track ROIs, ``wheel_track``), on the
   ground model ``ground`` (the recorded pose heights, or Sarvadevabhatla's flat ground), from the
   robot's own ``pose_stream``, never from ``truth/``. A patch is kept when its whole
   rectangle is in view, its centre is not occluded in the depth image (where the recording
   has depth), its camera distance is within ``[min_distance_m, max_distance_m]`` and its
   crossing ended inside the recording; the others are counted by reason. Of the kept ones,
   at most ``patches_per_frame`` per frame, spread evenly over distance.
3. **Rectified top-down patches** of ``patch_px`` x ``patch_px`` pixels over the patch's
   ``patch_m`` (Sarvadevabhatla's cell: ``patch_m`` x ``patch_m``), so the scale does not change
   with distance. With ``margin_px`` > 0 each image holds, at the same scale, a margin of
   that many pixels of the ground around the patch on every side (where that ground is out
   of view: the mean colour, :data:`MARGIN_FILL`): the patch CNN then trains with real
   neighbours under its receptive field, as the dense predictor sees them in a frame, and
   pools only the patch's own cells. Which patches are kept does not change (the patch
   itself must be in view), nor does the patch inside the margin: pixel for pixel it is
   the image cut without a margin.
4. **Vibration target** (the previous issue's): the vertical acceleration in a window of
   ``window_s`` centred on the time the patch's wheel crossed its centre, its cost
   (:func:`trav_nets.features.vibration_cost`, ``cost``) and that cost normalised for the
   window's mean speed by the robot's measured power law (``speed_normalisation``:
   ``auto`` reads ``conf/vibration/<robot>.yaml``; a path; or ``none``). Patches crossed
   slower than ``min_speed_m_s`` (default 0.2 m/s: the simulator's normalised cost is flat
   within 15 % from 0.18 m/s up, and starts and stops shake more than the power law says)
   are dropped (``slow``).
5. **Per patch** besides the pixels and the cost: the terrain class of the ground (the
   ``truth/`` class map at the patch centre in simulation, for evaluation and for
   ``target=class``; ``meta.terrain`` for imported recordings), the camera distance, the
   lighting (``meta.lighting.mode``), the speed, the recording and frame, and the three
   accelerometer axes in the same window (``accel``: Sarvadevabhatla's accelerometric features).
   With ``class_labels=cells`` also the class under every pixel of the patch's image
   (``pixel_class``, the same class map looked up at each pixel's ground point), from
   which a training patch's cells take their labels (:class:`PatchDataset`).
6. **Cache** under a fingerprint of every file read and of the settings.
7. **Split by world** (all recordings of one simulated world, both of its lightings, go to
   one split; an imported recording is a world of its own), as the heightmap data:
   ``val_worlds`` and ``test_worlds``.

``target`` selects what the batches carry as ``y``: ``vibration`` (self-supervised: the
normalised cost, the default) or ``class``. Every batch is ``(patches, cost, class)``:
``patches (B, 3, S + 2 m, S' + 2 m)`` uint8 RGB (m = ``margin_px``), ``cost (B,)`` float32
(NaN: none), ``class (B,)`` int64 (-1: none); the task picks what it learns from. With
``class_labels=cells`` the training batches' ``class`` is ``(B, h, w)``: the class of each
cell of the patch CNN's map (cell u centred on pixel 8 u).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from torch.utils.data import Dataset
from torchvision import tv_tensors

from trav_nets.data_modules.augment import check_border_paste, paste_borders
from trav_nets.data_modules.base import SPLITS, RecordingDataModule
from trav_nets.data_modules.patch_build import (  # re-exported: the build's public names
    BUILD_VERSION,
    DROP_REASONS,
    MARGIN_FILL,
    POSE_STREAMS,
    PatchSettings,
    _files_read,
    build_patch_dataset,
    frame_truth,
    ground_class_purity,
    patch_size_px,
    recording_patches,
    spread_over_distance,
)
from trav_nets.data_modules.vibration import load_speed_normalisation
from trav_nets.labels.vibration import SpeedFit
from trav_nets.nets.patch_cnn import STRIDE, crop_margin
from trav_nets.recordings import open_recording
from trav_nets.recordings.format import read_json

log = logging.getLogger(__name__)

TARGETS = ("vibration", "class")
#: what a training patch's class label is (``data.class_labels``): the class under its
#: centre, or the class under each of its cells (module docstring)
CLASS_LABELS = ("patch", "cells")

__all__ = [
    "BUILD_VERSION",
    "CLASS_LABELS",
    "DROP_REASONS",
    "MARGIN_FILL",
    "POSE_STREAMS",
    "TARGETS",
    "PatchDataModule",
    "PatchDataset",
    "PatchSettings",
    "build_patch_dataset",
    "frame_truth",
    "ground_class_purity",
    "patch_size_px",
    "recording_patches",
    "spread_over_distance",
]


class PatchDataset(Dataset):
    """(image (3, S + 2 m, S' + 2 m) uint8, cost () float32, class () int64) triples,
    batched by ``__getitems__``; ``transform`` (train only) maps each image, after
    ``batch_transform`` (train only) has mapped the batch.

    ``images`` are the patches with their margin of ``margin_px`` = m pixels of ground on
    every side (none by default), what the batches carry; ``patches`` are the patches
    alone, (N, 3, S, S') (a view of ``images``: what the hand-made features describe).

    With ``pixel_classes`` (N, S + 2 m, S' + 2 m) int8, the class under every pixel of
    ``images`` (-1: unknown), the class of a sample is instead its cells' classes:
    ``(ceil((S + 2 m) / c), ceil((S' + 2 m) / c))`` int64, the class at pixel ``c u`` of
    row and column, c = ``cell_px`` (where the patch CNN centres its cell u), read after
    ``transform`` has moved the map with its image (``transform(image, Mask)``:
    :mod:`trav_nets.data_modules.augment`). ``classes`` (the class at the patch's centre)
    stays the patch's label.
    """

    def __init__(
        self,
        images: torch.Tensor,
        cost: torch.Tensor,
        classes: torch.Tensor,
        transform: Callable[..., Any] | None = None,
        batch_transform: Callable[[torch.Tensor], torch.Tensor] | None = None,
        margin_px: int = 0,
        pixel_classes: torch.Tensor | None = None,
        cell_px: int = STRIDE,
    ) -> None:
        self.images, self.cost, self.classes = images, cost, classes
        self.margin_px = int(margin_px)
        self.transform = transform
        self.batch_transform = batch_transform
        if pixel_classes is not None and (
            pixel_classes.shape != images.shape[:1] + images.shape[2:]
            or batch_transform is not None
        ):
            raise ValueError(
                f"PatchDataset: pixel_classes must be (N, H, W) = "
                f"{tuple(images.shape[:1] + images.shape[2:])} and no batch_transform "
                f"(it would move pixels the class map does not follow); got "
                f"{tuple(pixel_classes.shape)}"
            )
        self.pixel_classes = pixel_classes
        self.cell_px = int(cell_px)

    @property
    def patches(self) -> torch.Tensor:
        """(N, 3, S, S') uint8: the patches without their margin."""
        return crop_margin(self.images, self.margin_px)

    def __len__(self) -> int:
        return int(self.cost.shape[0])

    def __getitems__(self, idx: list[int]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        ii = torch.as_tensor(idx)
        x = self.images[ii]
        if self.pixel_classes is not None:
            return self._with_cells(x, ii)
        if self.batch_transform is not None:
            x = self.batch_transform(x)
        if self.transform is not None:  # per patch: each draws its own factors
            x = torch.stack([self.transform(p) for p in x])
        return x, self.cost[ii], self.classes[ii]

    def _with_cells(
        self, x: torch.Tensor, ii: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The batch with its cells' classes (class docstring)."""
        maps = self.pixel_classes[ii]
        if self.transform is not None:  # per patch: the map follows its image's geometry
            pairs = [self.transform(p, tv_tensors.Mask(m)) for p, m in zip(x, maps)]
            x = torch.stack([p for p, _ in pairs])
            maps = torch.stack([m.as_subclass(torch.Tensor) for _, m in pairs])
        c = self.cell_px
        return x, self.cost[ii], maps[:, ::c, ::c].to(torch.int64)

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        x, c, y = self.__getitems__([i])
        return x[0], c[0], y[0]


def _check_class_labels(class_labels: str, target: str, border_paste_p: float) -> bool:
    """Whether ``data.class_labels`` asks for the cells' classes; a ValueError naming the
    key where it is unknown or cannot be learned with the other settings."""
    if class_labels not in CLASS_LABELS:
        raise ValueError(f"data.class_labels={class_labels!r}: expected one of {CLASS_LABELS}")
    if class_labels != "cells":
        return False
    if target != "class":
        raise ValueError(
            f"data.class_labels=cells labels the classes a net learns; data.target={target!r} "
            "learns none (set data.target=class)"
        )
    if float(border_paste_p) > 0:
        raise ValueError(
            f"data.class_labels=cells: data.border_paste_p={border_paste_p} pastes pixels "
            "whose classes the cell labels would not carry; set it to 0"
        )
    return True


def _remapped(ids: torch.Tensor, remap: torch.Tensor, chunk: int = 1024) -> torch.Tensor:
    """int8 class ids ``ids`` (any shape, -1: unknown) mapped through ``remap`` (K + 1,
    its last entry -1), in chunks: an int64 copy of a whole class map would be 8 times
    its size."""
    if torch.equal(remap[:-1], torch.arange(len(remap) - 1)):
        return ids
    out = torch.empty_like(ids)
    for i in range(0, ids.shape[0], chunk):
        out[i : i + chunk] = remap[ids[i : i + chunk].long()].to(ids.dtype)
    return out


class PatchDataModule(RecordingDataModule):
    """Rectified ground patches with vibration and class targets, split by world.

    Args:
        recordings_dir: folder of recordings with camera frames, IMU and pose.
        generate, default_recordings_dir, simulate: as the heightmap data (the default:
            a simulated park with the camera on, both lightings).
        cache_dir: where built patches are cached; None disables it.
        target: ``"vibration"`` or ``"class"`` (what ``y`` is; module docstring).
        patch_kind, patch_m, patch_px, lookahead_m, min_distance_m, max_distance_m,
            patches_per_frame, frame_stride, ground, pose_stream, window_s, rate_hz, cost,
            min_speed_m_s, wheels: :class:`PatchSettings` (module docstring).
        margin_px: pixels of the ground around each patch, at its scale, that its image
            also holds (module docstring, step 3); 0: none.
        speed_normalisation: ``"auto"`` (``conf/vibration/<robot>.yaml`` of the recordings'
            robot), a file, or ``"none"`` (raw costs).
        val_worlds, test_worlds: fractions (< 1) or counts (>= 1) of the worlds held out.
        split_seed: seed of the world shuffle.
        test_all_recordings: every patch in the test split (evaluating on a new folder).
        augment: photometric augmentation of training batches (a callable on (B, 3, S, S)
            uint8, e.g. :func:`trav_nets.data_modules.augment.photometric_augmentation`
            via Hydra); None: none.
        border_paste_p, border_paste_max: mixed-patch augmentation of training batches
            (:func:`trav_nets.data_modules.augment.paste_borders`: probability per patch
            and largest strip width as a fraction of the side); 0: off.
        class_labels: ``"patch"``: a training patch's class is the class under its
            centre; ``"cells"`` (``target=class`` only): the class under each of its
            cells (:class:`PatchDataset`), from the class under every pixel, built with
            the patches (the simulator's class map; ``meta.terrain`` for the whole
            patch). Validation and test patches keep the class under their centre.
        batch_size, num_workers, pin_memory: DataLoader settings.
    """

    family: ClassVar[str] = "terrain_image"
    config_name: ClassVar[str] = "terrain_image"
    build_version: ClassVar[int] = BUILD_VERSION

    def __init__(
        self,
        recordings_dir: str,
        generate: bool | str = "auto",
        default_recordings_dir: str | None = None,
        simulate: dict[str, Any] | None = None,
        cache_dir: str | None = None,
        target: str = "vibration",
        patch_kind: str = "cell",
        patch_m: float = 0.3,
        patch_px: int = 64,
        lookahead_m: float = 5.0,
        min_distance_m: float = 1.0,
        max_distance_m: float = 6.0,
        patches_per_frame: int = 6,
        frame_stride: int = 1,
        ground: str = "pose",
        pose_stream: str = "pose",
        window_s: float = 1.7,
        rate_hz: float | None = None,
        cost: str = "amplitude_distance",
        min_speed_m_s: float = 0.2,
        wheels: Sequence[str] = ("fl", "fr"),
        margin_px: int = 0,
        speed_normalisation: str = "auto",
        val_worlds: float = 0.15,
        test_worlds: float = 0.2,
        split_seed: int = 0,
        test_all_recordings: bool = False,
        augment: Callable[[torch.Tensor], torch.Tensor] | None = None,
        border_paste_p: float = 0.0,
        border_paste_max: float = 0.4,
        class_labels: str = "patch",
        batch_size: int = 128,
        num_workers: int = 0,
        pin_memory: bool = False,
    ) -> None:
        super().__init__(recordings_dir, simulate)
        if target not in TARGETS:
            raise ValueError(f"data.target={target!r}: expected one of {TARGETS}")
        cells = _check_class_labels(class_labels, target, border_paste_p)
        self.settings = PatchSettings(
            patch_kind=patch_kind,
            patch_m=float(patch_m),
            patch_px=patch_px,
            lookahead_m=float(lookahead_m),
            min_distance_m=float(min_distance_m),
            max_distance_m=float(max_distance_m),
            patches_per_frame=patches_per_frame,
            frame_stride=frame_stride,
            ground=ground,
            pose_stream=pose_stream,
            window_s=float(window_s),
            rate_hz=None if rate_hz is None else float(rate_hz),
            cost=cost,
            min_speed_m_s=float(min_speed_m_s),
            wheels=tuple(wheels),
            margin_px=margin_px,
            # the pixels' classes are built only where a training split learns from them
            pixel_classes=cells and not test_all_recordings,
        )
        self.save_hyperparameters(logger=False, ignore=["augment"])
        self.augment = augment
        check_border_paste(border_paste_p, border_paste_max)
        self.normalisation: dict[str, Any] | None = None

    # ------------------------------------------------------------------ building
    def _speed_fit(self, paths: Sequence[Path]) -> SpeedFit | None:
        choice = str(self.hparams.speed_normalisation)
        if choice == "none":
            self.normalisation = None
            return None
        if choice == "auto":
            robots = {
                str(read_json(p / "recording.json", f"recording '{p.name}'")["robot"]["name"])
                for p in paths
            }
            if len(robots) != 1:
                raise ValueError(
                    f"data.speed_normalisation=auto: the recordings of {self.recordings_dir} "
                    f"come from robots {sorted(robots)}; name one file or set 'none'"
                )
            choice = robots.pop()
        norm = load_speed_normalisation(choice)
        cost = self.settings.cost
        if cost not in norm.fits:
            raise ValueError(
                f"data.speed_normalisation: {norm.path} has no fit for data.cost={cost!r} "
                f"(it has {sorted(norm.fits)})"
            )
        if abs(norm.window_s - self.settings.window_s) > 1e-9:
            log.warning(
                "data.window_s=%s but %s was fitted on %s s windows", self.settings.window_s,
                norm.path, norm.window_s,
            )  # fmt: skip
        fit = norm.fits[cost]
        self.normalisation = {
            "file": str(norm.path.name),
            "robot": norm.robot,
            "terrain_class": norm.terrain_class,
            "cost": cost,
            "a": fit.a,
            "b": fit.b,
            "reference_speed_m_s": fit.reference_speed_m_s,
            "min_speed_m_s": fit.min_speed_m_s,
        }
        return fit

    def files_read(self, path: Path) -> list[str]:
        return _files_read(path)

    def load(self, paths: list[Path]) -> dict[str, Any]:
        """The patches of ``paths`` (cached), their costs normalised by the speed fit."""
        fit = self._speed_fit(paths)
        config = {"settings": self.settings.to_json(), "normalisation": self.normalisation}

        def build() -> dict[str, Any]:
            log.info("building patches of %d recordings in %s", len(paths), self.recordings_dir)
            return build_patch_dataset(paths, self.settings, fit)

        return self.cached(paths, config, build)

    # ------------------------------------------------------------------ splitting
    def make_datasets(self, data: dict[str, Any]) -> None:
        self._make_datasets(list(data["class_names"]))

    def needed_splits(self) -> list[str]:
        """Training needs patches; an empty val or test split is reported by the run."""
        return [] if self.hparams.test_all_recordings else ["train"]

    def empty_split_message(self, empty: list[str]) -> str:
        return f"data.recordings_dir={self.recordings_dir}: no training patches"

    def _make_datasets(self, classes: list[str]) -> None:
        """Datasets of the splits, classes labelled by ``classes`` (-1: not among them).

        The training split carries class labels only under ``target=class``: with the
        default ``vibration`` target nothing but the self-supervised cost is learned, and the
        classes of val/test (the simulator's truth, where there is one) serve evaluation.
        """
        data = self.data
        names = list(data["class_names"])
        remap = torch.tensor([classes.index(n) if n in classes else -1 for n in names] + [-1])
        labels = remap[data["terrain_class"]]  # -1 indexes the trailing -1
        self.classes_ = list(classes)
        self.masks = self.split_masks(data["recording"])
        for name in SPLITS:
            mask = self.masks[name]
            y = labels[mask]
            train = name == "train"
            if train and self.hparams.target != "class":
                y = torch.full_like(y, -1)
            pixels = None
            if train and self.settings.pixel_classes:
                pixels = _remapped(data["pixel_class"][mask], remap)
            self.datasets[name] = PatchDataset(
                data["patches"][mask],
                data["cost"][mask],
                y,
                self.augment if train else None,
                self._border_paste if train and self.hparams.border_paste_p > 0 else None,
                margin_px=self.settings.margin_px,
                pixel_classes=pixels,
            )

    def _border_paste(self, batch: torch.Tensor) -> torch.Tensor:
        hp = self.hparams
        return paste_borders(batch, hp.border_paste_p, hp.border_paste_max, self.settings.margin_px)

    def align_classes(self, classes: Sequence[str]) -> None:
        """Label the patches by ``classes`` (a model's, in its output order)."""
        if self.data is None or not self.datasets:
            raise RuntimeError("align_classes: call setup() first")
        if list(classes) != self.classes_:
            self._make_datasets([str(c) for c in classes])

    # ------------------------------------------------------------------ what tasks read
    @property
    def class_names(self) -> list[str]:
        """The classes the datasets' labels index (the data's, or a model's)."""
        return list(getattr(self, "classes_", None) or self._load()["class_names"])

    def layout(self) -> dict[str, Any]:
        """What a patch task learns from its data: classes, patch geometry, cost."""
        data = self._load()
        s = self.settings
        return {
            "classes": list(data["class_names"]),
            "patch_px": int(s.patch_px),
            "patch_m": float(s.patch_m),
            "margin_px": int(s.margin_px),
            "cost": s.cost,
            "cost_unit": "m/s^2" if s.cost == "amplitude_distance" else "(m/s^2)^2",
            "speed_normalisation": self.normalisation,
        }

    def train_costs(self) -> torch.Tensor:
        """(N,) finite costs of the training split (the target's standardisation)."""
        c = self.datasets["train"].cost
        return c[torch.isfinite(c)]

    def train_patches(self) -> torch.Tensor:
        """(N, 3, S, S') uint8 patches of the training split (not augmented, no margin)."""
        return self.datasets["train"].patches

    def class_counts(self, split: str = "train") -> list[int]:
        """Patches per class (in class order) of a split (unknown classes left out)."""
        y = self.datasets[split].classes
        if split == "train" and self.hparams.target != "class":
            y = self.split_field("train", "terrain_class")
        return torch.bincount(y[y >= 0], minlength=len(self.class_names)).tolist()

    def split_field(self, split: str, key: str) -> torch.Tensor:
        """A per-patch field of the built data for the patches of ``split``."""
        if self.data is None or split not in self.masks:
            raise RuntimeError(f"split_field({split!r}, {key!r}): call setup() first")
        n = self.data["cost"].shape[0]
        have = sorted(
            k
            for k, v in self.data.items()
            if isinstance(v, torch.Tensor) and v.shape[:1] == (n,) and k != "patches"
        )
        if key not in have:
            raise KeyError(f"patch data of {self.recordings_dir}: no field {key!r}; has {have}")
        return self.data[key][self.masks[split]]

    def class_purity(self, split: str, grid: int = 16) -> torch.Tensor:
        """(N,) float64: for each patch of ``split``, the fraction of its ground that is of
        the class under its centre (its label); NaN where the recording has no class map.

        The ground is the patch's rectangle in the world (``patch_m`` along the heading by
        the rectified width across it), sampled at ``grid`` x ``grid`` points and looked up
        in the simulator's class map (``truth/``); a recording that names one terrain
        (``meta.terrain``) is pure throughout. 1 is a patch of one class; a patch that a
        gravel edge or a road's border crosses scores less. Evaluation only: the truth is
        never a training input.
        """
        if self.data is None or split not in self.masks:
            raise RuntimeError(f"class_purity({split!r}): call setup() first")
        mask = self.masks[split]
        rec = self.data["recording"][mask].numpy()
        centre = self.data["center_world"][mask].numpy()
        heading = self.data["heading_rad"][mask].numpy()
        s_px, w_px = (n - 2 * self.settings.margin_px for n in self.data["patches"].shape[-2:])
        size = (self.settings.patch_m, self.settings.patch_m * w_px / s_px)
        out = np.full(rec.shape, np.nan)
        for r in np.unique(rec):
            rows = np.flatnonzero(rec == r)
            recording = open_recording(self.recording_paths[int(r)])
            if isinstance(recording.user_meta.get("terrain"), str):
                out[rows] = 1.0
            elif recording.truth is not None:
                out[rows] = ground_class_purity(
                    recording.truth.class_at, centre[rows], heading[rows], size, grid
                )
        return torch.from_numpy(out)

    def summary(self) -> dict[str, Any]:
        """Patches, recordings, worlds, classes and lighting per split; drops."""
        out: dict[str, Any] = {}
        if self.data is None:
            return out
        lights = self.data["lighting_names"]
        for name, ds in self.datasets.items():
            light = self.split_field(name, "lighting")
            out[name] = {
                "recordings": len(self.splits[name]),
                "worlds": len({self.data["worlds"][i] for i in self.splits[name]}),
                "patches": len(ds),
                "patches_per_class": dict(zip(self.class_names, self.class_counts(name))),
                "patches_per_lighting": {n: int((light == i).sum()) for i, n in enumerate(lights)},
            }
        out["dropped_patches"] = dict(self.data["dropped"])
        out["speed_normalisation"] = self.normalisation
        return out

    def predictor_meta(self) -> dict[str, Any]:
        """Fields of meta.json that describe the training labels."""
        s = self.settings
        return {
            "labels": {
                "definition": f"vibration cost ({s.cost}) of the vertical acceleration in "
                f"{s.window_s} s centred on the wheel crossing the patch, normalised for speed",
                "patch_kind": s.patch_kind,
                "ground": s.ground,
                "pose_stream": s.pose_stream,
                "target": self.hparams.target,
                "class_labels": self.hparams.get("class_labels", "patch"),
            },
            "recordings_dir": str(self.recordings_dir),
        }

    def example_frames(self, split: str = "test", n: int = 4) -> list[dict[str, Any]]:
        """Up to ``n`` whole frames of a split's recordings, spread over them, with the
        ground truth a figure shows beside the predictions.

        Returns:
            dicts with ``rgb`` (H, W, 3) uint8; ``depth`` (H, W) float32 metres (None
            without a depth image); ``truth_class`` (H, W) int64 class ids
            (the split's classes) of the ground each pixel sees (from depth and the
            simulator's class map; -1 where unknown); ``ground`` (H, W) bool, pixels whose
            depth point lies within 0.15 m of the true terrain (None without depth or
            truth); ``recording`` and ``frame`` (its index).
        """
        if self.data is None or split not in self.splits:
            raise RuntimeError(f"example_frames({split!r}): call setup() first")
        recs = [self.recording_paths[i] for i in self.splits[split]]
        out: list[dict[str, Any]] = []
        if not recs or n < 1:
            return out
        picks = [(recs[j % len(recs)], j // len(recs)) for j in range(n)]
        for path, k in picks:
            rec = open_recording(path)
            count = len(rec.frames)
            if count == 0:
                continue
            i = int(round((k + 1) * count / (n // len(recs) + 2))) % count
            out.append({"recording": rec.name, "frame": i, **frame_truth(rec, i, self.class_names)})
        return out

    def example_inputs(self, split: str = "test", n: int = 2) -> torch.Tensor | None:
        """Up to ``n`` whole frames (N, 3, H, W) uint8 of a split's recordings, of the first
        one's size (the dense predictor's input; the exporter's parity check)."""
        if not self.splits.get(split):
            return None
        frames = [ex["rgb"] for ex in self.example_frames(split, n)]
        frames = [f for f in frames if f.shape == frames[0].shape]
        if not frames:
            return None
        return torch.from_numpy(np.ascontiguousarray(np.stack(frames).transpose(0, 3, 1, 2)))
