"""Shared fixtures: Hydra composition of the real config, tiny recordings, shared-data paths."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import DictConfig, open_dict

ROOT = Path(__file__).resolve().parents[1]
CONF_DIR = ROOT / "conf"
SHARED = ROOT.parent / "shared"


def compose_config(
    config_name: str, overrides: list[str] | None = None, output_dir: Path | None = None
) -> DictConfig:
    """Compose ``conf/<config_name>.yaml`` like the CLI would, with ``paths`` set to ``output_dir``.

    ``paths.output_dir`` (normally the Hydra run directory) and ``paths.root_dir`` point
    into ``output_dir`` so nothing is written outside the test's tmp_path.
    """
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            cfg = compose(config_name=config_name, overrides=list(overrides or []))
    finally:
        GlobalHydra.instance().clear()
    if output_dir is not None:
        with open_dict(cfg):
            cfg.paths.root_dir = str(output_dir)
            cfg.paths.output_dir = str(output_dir / "run")
    return cfg


@pytest.fixture
def compose_cfg(tmp_path: Path) -> Callable[..., DictConfig]:
    """``compose_cfg("train", [...overrides])`` with paths inside ``tmp_path``."""

    def _compose(config_name: str = "train", overrides: list[str] | None = None) -> DictConfig:
        return compose_config(config_name, overrides, tmp_path)

    return _compose


# tiny heightmap data: 4 maps of 4 m x 4 m at 4 cm, 24-cell patches (0.96 m)
TINY_MAPS = 4


@pytest.fixture(scope="session")
def tiny_recordings(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Kinematic-rover recordings shared by the tests of the heightmap pipeline."""
    from trav_nets.data_modules.kinematic import write_kinematic_recordings

    out = tmp_path_factory.mktemp("tiny_recordings")
    write_kinematic_recordings(
        out, maps=TINY_MAPS, seed=3, size_m=4.0, resolution_m=0.04, runs_per_recording=16
    )
    return out


@pytest.fixture
def tiny_data_overrides(tiny_recordings: Path, tmp_path: Path) -> list[str]:
    """Overrides that point any heightmap data config at the tiny recordings."""
    return [
        f"data.recordings_dir={tiny_recordings}",
        "data.source=kinematic",
        f"data.cache_dir={tmp_path / 'cache'}",
        "data.patch_size=24",
        "data.patch_resolution_m=0.04",
        "data.val_maps=1",
        "data.test_maps=1",
        "data.batch_size=64",
        "trainer.enable_progress_bar=false",
        "trainer.enable_model_summary=false",
    ]


@pytest.fixture
def shared_heightmaps() -> Path:
    """../shared/data/heightmaps, or skip."""
    path = SHARED / "data" / "heightmaps"
    if not path.is_dir():
        pytest.skip("../shared/data/heightmaps not present")
    return path
