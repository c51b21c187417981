"""TNUD's experiments: TNUD routing of the GPs, RMSE (eq. 24) and the failed-case pick
against hand computations, the timing steps, and the whole run on a tiny fake patch data
module (tests/test_sarvadevabhatla_experiments.py's)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from test_sarvadevabhatla_experiments import FakePatchData, FakeWriter
from trav_nets.eval.tnud import (
    PAPER_TABLE4_MS,
    failed_cases,
    fit_tnud_gps,
    measure_timings,
    predict_tnud,
    rmse,
    tnud_experiments,
)


class Recorder:
    """A regressor that remembers its training rows and predicts their mean target."""

    fitted: list[torch.Tensor] = []

    def fit(self, x, y):
        self.rows = x[:, 0].clone()
        self.value = float(y.mean())
        Recorder.fitted.append(self.rows)
        return self

    def predict(self, x):
        return torch.full((x.shape[0],), self.value, dtype=torch.float64)


def test_tnud_routes_each_class_to_a_gp_fitted_on_that_class_only():
    x = torch.arange(6, dtype=torch.float64)[:, None]  # the row number as the feature
    y = torch.tensor([1.0, 1.0, 1.0, 5.0, 5.0, 5.0])
    uniform = torch.tensor([True, True, True, False, False, False])
    gps = fit_tnud_gps(x, y, uniform, min_per_class=2, make=Recorder)
    assert gps["uniform"].rows.tolist() == [0, 1, 2]
    assert gps["non_uniform"].rows.tolist() == [3, 4, 5]
    assert gps["all"].rows.tolist() == [0, 1, 2, 3, 4, 5]
    got = predict_tnud(gps, torch.zeros(3, 1), torch.tensor([False, True, False]))
    assert got.tolist() == [5.0, 1.0, 5.0]


def test_tnud_class_too_small_falls_back_to_the_gp_of_all():
    x = torch.arange(5, dtype=torch.float64)[:, None]
    y = torch.tensor([1.0, 1.0, 1.0, 1.0, 6.0])
    gps = fit_tnud_gps(x, y, torch.tensor([True] * 4 + [False]), min_per_class=2, make=Recorder)
    assert "non_uniform" not in gps
    got = predict_tnud(gps, torch.zeros(1, 1), torch.tensor([False]))
    assert got.tolist() == [pytest.approx(2.0)]  # the mean of all five


def test_rmse_is_eq24():
    assert rmse(torch.tensor([1.0, 2.0, 4.0]), torch.tensor([1.0, 0.0, 0.0])) == pytest.approx(
        math.sqrt((0 + 4 + 16) / 3)
    )
    assert math.isnan(rmse(torch.zeros(0), torch.zeros(0)))


def test_failed_cases_are_the_worst_errors_of_either_predictor():
    a = torch.tensor([0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 9.0])
    b = torch.tensor([5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    got = failed_cases([a, -b], 0.9)  # each one's worst 10 %: sample 9 and sample 0
    assert torch.nonzero(got).flatten().tolist() == [0, 9]


def test_measure_timings_times_every_step_of_table4():
    gps = fit_tnud_gps(torch.randn(8, 2, dtype=torch.float64), torch.randn(8, dtype=torch.float64),
                       torch.tensor([True] * 8), gp_kwargs={"restarts": 1})  # fmt: skip
    frame = torch.randint(0, 255, (1, 3, 64, 96), dtype=torch.uint8)
    patches = torch.randint(0, 255, (3, 3, 16, 16), dtype=torch.uint8)
    ms = measure_timings(frame, patches, torch.randn(1, 1, 64), gps, torch.zeros(1, 2), repeats=1)
    assert set(ms) == set(PAPER_TABLE4_MS)
    assert all(np.isfinite(v) and v > 0 for v in ms.values())


def test_tnud_experiments_end_to_end_on_fake_data(tmp_path):
    dm = FakePatchData()
    writer = FakeWriter()
    test_cost = dm.datasets["test"].cost
    opts = {"tnud": {"timings": False, "min_per_class": 4, "gp": {"restarts": 1}}}
    res = tnud_experiments(dm, opts, tmp_path, writer=writer, model_cost=test_cost)
    out = tmp_path / "tnud"
    for name in ("table2", "table3", "table4"):
        assert (out / f"{name}.md").is_file()
    assert (out / "table2.png").is_file() and "tnud/table2" in writer.tags
    assert res["tnud/table2/cnn/all/rmse"] == pytest.approx(0.0, abs=1e-6)  # its own costs
    mean = float(dm.datasets["train"].cost.double().mean())
    want = math.sqrt(float(((test_cost.double() - mean) ** 2).mean()))
    assert res["tnud/table2/train_mean/all/rmse"] == pytest.approx(want)
    table2 = (out / "table2.md").read_text()
    assert "0.2373" in table2 and "0.3567" in table2 and "RMSE g" in table2
    assert "0.6048" in (out / "table3.md").read_text()
    js = json.loads((out / "table.json").read_text())
    assert js["table4"] == {"skipped": "tnud.timings=false"}
    row = next(r for r in js["table2"]["rows"] if r["method"] == "without TNUD")
    assert row["rmse_g"] == pytest.approx(row["rmse_m_s2"] / 9.80665)
    assert row["test_patches"] == 16
