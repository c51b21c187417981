"""Shared fixtures: Hydra composition of the real config, tiny recordings, shared-data paths.

Plain helpers (compose_config, paths, tiny world configs) live in ``helpers.py``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import torch
from omegaconf import DictConfig

from helpers import (
    SHARED,
    TINY_DATA_OVERRIDES,
    TINY_RECORDINGS,
    compose_config,
    straight_segments_driver,
    tiny_world,
)
from trav_nets.sim import write_kinematic_recordings


@pytest.fixture
def compose_cfg(tmp_path: Path) -> Callable[..., DictConfig]:
    """``compose_cfg("train", [...overrides])`` with paths inside ``tmp_path``."""

    def _compose(config_name: str = "train", overrides: list[str] | None = None) -> DictConfig:
        return compose_config(config_name, overrides, tmp_path)

    return _compose


@pytest.fixture(scope="session")
def tiny_recordings(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Kinematic-rover recordings shared by the tests of the heightmap pipeline."""
    out = tmp_path_factory.mktemp("tiny_recordings")
    write_kinematic_recordings(
        out,
        recordings=TINY_RECORDINGS,
        seed=3,
        world=tiny_world(),
        robot="pioneer3at",
        driver=straight_segments_driver(segments_per_recording=16),
    )
    return out


@pytest.fixture
def tiny_data_overrides(tiny_recordings: Path, tmp_path: Path) -> list[str]:
    """Overrides that point any heightmap data config at the tiny recordings."""
    return [
        f"data.recordings_dir={tiny_recordings}",
        f"data.cache_dir={tmp_path / 'cache'}",
        *TINY_DATA_OVERRIDES,
    ]


@pytest.fixture(scope="module")
def one_thread() -> Iterator[None]:
    """torch on one intra-op thread (small fits on the shared 2-core CI box only contend)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture
def shared_heightmaps() -> Path:
    """../shared/data/heightmaps, or skip."""
    path = SHARED / "data" / "heightmaps"
    if not path.is_dir():
        pytest.skip("../shared/data/heightmaps not present")
    return path
