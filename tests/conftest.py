"""Shared fixtures: Hydra composition of the real config, tiny recordings, shared-data paths.

Plain helpers (compose_config, paths, tiny world configs) live in ``helpers.py``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import torch
from omegaconf import DictConfig

from _patch_factory import write_patch_recordings
from _proprio_factory import write_terrain_recordings
from helpers import (
    SHARED,
    TINY_DATA_OVERRIDES,
    TINY_RECORDINGS,
    TINY_TRAINER,
    compose_config,
    straight_segments_driver,
    tiny_world,
)
from trav_nets.configs import load_group
from trav_nets.sim import simulate_recordings, write_kinematic_recordings


def pytest_configure(config: pytest.Config) -> None:
    """Under pytest-xdist (``make test`` runs two workers on the two cores), torch in each
    worker on one intra-op thread: two workers of two threads each would only contend."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        torch.set_num_threads(1)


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


@pytest.fixture(scope="session")
def tiny_manta_thesis_recordings(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The Manta thesis's runs (Manta, Poisson/blur worlds): 4 worlds x 6 runs, MuJoCo, no camera.

    The relief is 2 m high instead of 1.8 m: about a fifth of the runs reach their goal,
    and every recording holds both labels, so a tiny split is never one class.
    """
    out = tmp_path_factory.mktemp("tiny_manta_thesis")
    world = load_group("world", "manta_thesis_poisson")
    world["relief"][0]["height_range_m"] = 2.0
    driver = load_group("driver", "manta_thesis_trials")
    driver["trials_per_recording"] = 6
    simulate_recordings(
        out,
        recordings=4,
        seed=1,
        world=world,
        robot="manta",
        driver=driver,
        duration_s=6 * (driver["settle_s"] + driver["time_limit_s"]) + 2.0,
        camera=False,
        workers=1,
        progress=False,
        summary=False,
    )
    return out


@pytest.fixture(scope="session")
def tiny_proprio_recordings(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Hand-built proprio recordings: 3 terrains x 3 recordings of 8 s (imu + motors)."""
    out = tmp_path_factory.mktemp("tiny_proprio")
    write_terrain_recordings(out, {"asphalt": 3, "gravel": 3, "grass": 3}, duration_s=8.0)
    return out


TINY_PROPRIO_OVERRIDES = ["data.window_s=1.0", "data.batch_size=32", *TINY_TRAINER]

TINY_PATCH_OVERRIDES = [
    "data.speed_normalisation=none",  # the hand-built robot has no measured normalisation
    "data.val_worlds=1",
    "data.test_worlds=1",
    "data.batch_size=64",
    *TINY_TRAINER,
]


@pytest.fixture(scope="session")
def tiny_patch_recordings(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Hand-built camera recordings: 4 two-class worlds x 2 lightings, 12 s each."""
    out = tmp_path_factory.mktemp("tiny_patches")
    write_patch_recordings(out, worlds=4)
    return out


@pytest.fixture
def tiny_overrides_for(
    tiny_data_overrides: list[str],
    tiny_manta_thesis_recordings: Path,
    tiny_proprio_recordings: Path,
    tiny_patch_recordings: Path,
    tmp_path: Path,
) -> Callable[[str], list[str]]:
    """``tiny_overrides_for(data_target)``: the tiny data overrides of a data module class."""

    def _for(target: str) -> list[str]:
        if target.endswith("PatchDataModule"):
            return [
                f"data.recordings_dir={tiny_patch_recordings}",
                f"data.cache_dir={tmp_path / 'cache'}",
                *TINY_PATCH_OVERRIDES,
            ]
        if target.endswith("ProprioDataModule"):
            return [
                f"data.recordings_dir={tiny_proprio_recordings}",
                f"data.cache_dir={tmp_path / 'cache'}",
                *TINY_PROPRIO_OVERRIDES,
            ]
        if target.endswith("MantaThesisDataModule"):
            return [
                f"data.recordings_dir={tiny_manta_thesis_recordings}",
                f"data.cache_dir={tmp_path / 'cache'}",
                "data.patch_size=24",
                "data.patch_resolution_m=0.125",  # 3 m / 24 cells
                "data.patch_offset_m=1.5",  # the tiny recordings hold 3 m runs
                "data.simulate.driver.goal_distance_m=3.0",
                "data.val_worlds=1",
                "data.test_worlds=1",
                "data.batch_size=64",
                *TINY_TRAINER,
            ]
        return tiny_data_overrides

    return _for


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
