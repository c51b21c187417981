"""The predictor contract on patches whose answer is known, with a trained predictor (slow)."""

from pathlib import Path

import numpy as np
import pytest
import torch

from helpers import compose_config
from trav_nets.export import load_predictor
from trav_nets.run import train


def patch(kind: str, s: int = 60, res: float = 0.02, base: float = 3.0) -> torch.Tensor:
    """(1, 1, S, S) absolute heights: heading along +columns, left toward row 0."""
    h = np.full((s, s), base, np.float32)
    x = (np.arange(s) - (s - 1) / 2) * res  # forward
    y = ((s - 1) / 2 - np.arange(s)) * res  # left
    if kind == "wall_across":  # 0.3 m wall 0.35 m ahead, across the whole path
        h[:, (x > 0.35) & (x < 0.45)] += 0.3
    elif kind == "wall_beside":  # the same wall, parallel to the heading, 0.5 m to the left
        h[(y > 0.45) & (y < 0.55), :] += 0.3
    return torch.from_numpy(h)[None, None]


@pytest.mark.slow
def test_trained_predictor_answers_known_patches(tmp_path):
    cfg = compose_config(
        "train",
        [
            "data=heightmap_kinematic",
            "data.simulate.recordings=8",
            "data.simulate.world.size_m=[8.0,8.0]",
            "data.val_worlds=1",
            "data.test_worlds=1",
            "trainer.max_epochs=4",
            "logger=[]",
            "callbacks.lr_monitor=null",
            "callbacks.figures=null",
            "trainer.enable_progress_bar=false",
        ],
        tmp_path,
    )
    results = train(cfg)
    assert results["test/auc"] > 0.9
    predictor, meta = load_predictor(Path(cfg.paths.output_dir) / "predictor.ts")
    assert meta["patch_size"] == 60
    with torch.no_grad():
        p = {k: float(predictor(patch(k))) for k in ("flat", "wall_across", "wall_beside")}
    assert p["flat"] > 0.5, p
    assert p["wall_beside"] > 0.5, p
    assert p["wall_across"] < 0.5, p
    # absolute heights: the answer does not depend on the terrain's altitude
    with torch.no_grad():
        assert abs(float(predictor(patch("wall_across", base=-40.0))) - p["wall_across"]) < 1e-4
