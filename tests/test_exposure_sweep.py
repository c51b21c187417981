"""benchmarks/exposure_sweep.py: a predictor's class calls on patches under more or less light."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from torch import nn

ROOT = Path(__file__).resolve().parents[1]


def _script():
    spec = importlib.util.spec_from_file_location(
        "exposure_sweep", ROOT / "benchmarks" / "exposure_sweep.py"
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


class BrightIsGravel(nn.Module):
    """A stand-in predictor: every pixel brighter than ``level`` (mean of RGB, 0-255) is
    gravel, every other road; classes in the order ``("gravel", "road")``."""

    def __init__(self, level: float) -> None:
        super().__init__()
        self.level = level

    def forward(self, frames: torch.Tensor):
        bright = (frames.float().mean(dim=1, keepdim=True) > self.level).float()
        probs = torch.cat([bright, 1.0 - bright], dim=1)
        return probs, torch.zeros_like(bright)


def _data(values: list[int], classes: list[int], lights: list[int], recs: list[int]) -> dict:
    n = len(values)
    patches = torch.tensor(values, dtype=torch.uint8).reshape(n, 1, 1, 1).expand(n, 3, 8, 8)
    return {
        "patches": patches.contiguous(),
        "terrain_class": torch.tensor(classes),
        "lighting": torch.tensor(lights),
        "recording": torch.tensor(recs),
        "class_names": ["gravel", "road"],
        "lighting_names": ["uniform", "nonuniform"],
        "recordings": ["park-a", "park-b"],
    }


def test_brighten_scales_rounds_and_saturates_like_a_camera():
    sweep = _script()
    x = torch.tensor([[[[0, 10, 101, 200]]]], dtype=torch.uint8).expand(2, 3, 1, 4)
    y = sweep.brighten(x, 1.5)
    ref = np.clip(np.round(x.numpy().astype(np.float64) * 1.5), 0, 255).astype(np.uint8)
    np.testing.assert_array_equal(y.numpy(), ref)
    assert y[0, 0, 0, 3] == 255 and y.dtype == torch.uint8
    assert sweep.brighten(x, 1.0) is x
    with pytest.raises(ValueError, match="--gains"):
        sweep.brighten(x, 0.0)


def test_a_brightness_threshold_predictor_turns_dark_gravel_to_gravel_at_the_right_gain():
    sweep = _script()
    # four gravel patches of value 40, two road patches of 100; threshold 90:
    # gravel is called gravel from gain 90 / 40 = 2.25 up, road is called gravel from 0.9 up
    data = _data([40, 40, 40, 40, 100, 100], [0, 0, 0, 0, 1, 1], [1] * 6, [0, 0, 1, 1, 0, 1])
    meta = {"classes": ["gravel", "road"], "class_pool": "mean", "margin_px": 0}
    keep = sweep.select(data, None, None, None)
    rows = sweep.sweep(BrightIsGravel(90.0), meta, data, keep, [1.0, 2.0, 2.5])
    assert [r["calls"] for r in rows] == [
        {"gravel": 2, "road": 4},
        {"gravel": 2, "road": 4},
        {"gravel": 6, "road": 0},
    ]
    np.testing.assert_allclose([r["acc"] for r in rows], [0.0, 0.0, 4 / 6])
    only = sweep.select(data, "park-a", "gravel", "nonuniform")
    assert only.tolist() == [True, True, False, False, False, False]
    rows = sweep.sweep(BrightIsGravel(90.0), meta, data, only, [1.0, 3.0])
    assert [r["acc"] for r in rows] == [0.0, 1.0]


def test_a_class_the_predictor_does_not_know_is_never_right_and_filters_name_the_flag():
    sweep = _script()
    data = _data([200, 200], [0, 1], [0, 0], [0, 0])
    data["class_names"] = ["gravel", "sand"]
    meta = {"classes": ["gravel", "road"], "class_pool": "centre", "margin_px": 0}
    keep = sweep.select(data, None, None, None)
    (row,) = sweep.sweep(BrightIsGravel(90.0), meta, data, keep, [1.0])
    assert row["calls"] == {"gravel": 2, "road": 0} and row["acc"] == 0.5
    with pytest.raises(ValueError, match=r"--class 'grass'.*\['gravel', 'sand'\]"):
        sweep.select(data, None, "grass", None)
    with pytest.raises(ValueError, match="--recording 'park-z'"):
        sweep.select(data, "park-z", None, None)
    with pytest.raises(ValueError, match="--lighting 'dusk'"):
        sweep.select(data, None, None, "dusk")
