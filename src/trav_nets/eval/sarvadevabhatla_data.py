"""The data Sarvadevabhatla's experiments read: every labelled patch of a data module pooled with
its visual and Fourier features, the split by world, and the context handed to each
experiment.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import torch

from trav_nets.features.vibration import fourier_features
from trav_nets.features.visual import sarvadevabhatla_visual_features

log = logging.getLogger(__name__)

SPLITS = ("train", "val", "test")


@dataclass
class PooledPatches:
    """The labelled patches of every split of a data module, with their features.

    Attributes:
        vis: (N, 114) float64 visual features. acc: (N, 267) float64 Fourier features.
        y: (N,) class ids. lighting, recording, frame: (N,) int64. world: (N,) int64 index
        into ``worlds``. split: (N,) int64 index into :data:`SPLITS`; index: (N,) the
        patch's row in its split. cost: (N,) float32 (NaN: none).
    """

    vis: torch.Tensor
    acc: torch.Tensor
    y: torch.Tensor
    lighting: torch.Tensor
    recording: torch.Tensor
    frame: torch.Tensor
    world: torch.Tensor
    worlds: list[str]
    split: torch.Tensor
    index: torch.Tensor
    cost: torch.Tensor


def _split_columns(datamodule: Any, split: str) -> dict[str, torch.Tensor] | None:
    ds = datamodule.datasets.get(split)
    if ds is None or len(ds.patches) == 0:
        return None
    cols = {
        key: torch.as_tensor(datamodule.split_field(split, key))
        for key in ("terrain_class", "lighting", "recording", "frame")
    }
    cols["patches"] = ds.patches
    cols["cost"] = torch.as_tensor(ds.cost).float()
    cols["index"] = torch.arange(len(ds.patches))
    return cols


def pool_patches(datamodule: Any, max_patches: int | None, seed: int) -> PooledPatches:
    """:class:`PooledPatches` of every labelled patch (``terrain_class >= 0``) of the data
    module's splits, at most ``max_patches`` of them (a seeded random subset)."""
    parts, where = [], []
    for s, split in enumerate(SPLITS):
        cols = _split_columns(datamodule, split)
        if cols is None:
            continue
        keep = cols["terrain_class"] >= 0
        parts.append({k: v[keep] for k, v in cols.items()})
        where.append(torch.full((int(keep.sum()),), s, dtype=torch.int64))
    if not parts or sum(len(w) for w in where) == 0:
        raise ValueError(
            f"sarvadevabhatla_experiments: data {getattr(datamodule, 'recordings_dir', '?')} holds no "
            "patch with a known terrain class (terrain_class >= 0)"
        )
    cols = {k: torch.cat([p[k] for p in parts]) for k in parts[0]}
    split = torch.cat(where)
    n = split.numel()
    keep = torch.arange(n)
    if max_patches is not None and n > int(max_patches):
        g = torch.Generator().manual_seed(int(seed))
        keep = torch.sort(torch.randperm(n, generator=g)[: int(max_patches)]).values
    cols = {k: v[keep] for k, v in cols.items()}
    accel = _accel_of(datamodule, split[keep], cols["index"])
    names = [str(w) for w in datamodule.data["worlds"]]
    worlds = sorted(set(names))
    world = torch.tensor(
        [worlds.index(names[int(r)]) for r in cols["recording"]], dtype=torch.int64
    )
    log.info("Sarvadevabhatla: visual features of %d patches", len(keep))
    return PooledPatches(
        vis=sarvadevabhatla_visual_features(cols["patches"]).double(),
        acc=fourier_features(accel.double()),
        y=cols["terrain_class"].long(),
        lighting=cols["lighting"].long(),
        recording=cols["recording"].long(),
        frame=cols["frame"].long(),
        world=world,
        worlds=worlds,
        split=split[keep],
        index=cols["index"],
        cost=cols["cost"],
    )


def _accel_of(datamodule: Any, split: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    out = None
    for s, name in enumerate(SPLITS):
        m = split == s
        if not bool(m.any()):
            continue
        a = torch.as_tensor(datamodule.split_field(name, "accel"))[index[m]]
        if out is None:
            out = torch.zeros((split.numel(), *a.shape[1:]), dtype=torch.float32)
        out[m] = a.float()
    return out


def world_split(world: torch.Tensor, test_fraction: float, seed: int) -> torch.Tensor:
    """(N,) bool, True for the patches of a seeded random ``test_fraction`` of the worlds
    (at least one world on each side when there are two or more).

    Args:
        world: (N,) int64 world index of each patch.
    """
    if not 0 < float(test_fraction) < 1:
        raise ValueError(
            f"sarvadevabhatla.test_fraction={test_fraction}: expected a fraction in (0, 1)"
        )
    ids = torch.unique(world)
    if ids.numel() < 2:
        raise ValueError(
            f"sarvadevabhatla.split=worlds: the data holds {ids.numel()} world(s); a split by world needs "
            "two or more (or use split=datamodule)"
        )
    n_test = min(max(1, round(float(test_fraction) * ids.numel())), ids.numel() - 1)
    g = torch.Generator().manual_seed(int(seed))
    test_worlds = ids[torch.randperm(ids.numel(), generator=g)[:n_test]]
    return torch.isin(world, test_worlds)


def _test_mask(pool: PooledPatches, o: Mapping[str, Any]) -> torch.Tensor:
    if o["split"] == "worlds":
        return world_split(pool.world, float(o["test_fraction"]), int(o["split_seed"]))
    if o["split"] == "datamodule":
        return pool.split == SPLITS.index("test")
    raise ValueError(f"sarvadevabhatla.split={o['split']!r}: expected 'worlds' or 'datamodule'")


@dataclass
class _Context:
    """What every experiment reads."""

    dm: Any
    pool: PooledPatches
    test: torch.Tensor  # (N,) bool
    classes: list[str]
    o: dict[str, Any]
    uniform: int | None
    nonuniform: int | None
    model_probs: Mapping[str, torch.Tensor] | None

    @property
    def k(self) -> int:
        return len(self.classes)
