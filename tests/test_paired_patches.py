"""``trav-nets table paired`` (:mod:`trav_nets.eval.paired`): the paired accuracy difference
over sets and seeds, and its bootstrap over recordings and seeds, against hand counts and
closed forms."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from trav_nets.cli import main
from trav_nets.eval import paired as pp

HEADER = ["recording", "frame", "centre_x", "centre_y", "lighting", "class", "purity"]


def _folder(path: Path, rows: list[tuple], method: str = "m") -> Path:
    """An evaluate.py folder whose predictions.csv has ``rows`` of
    (recording, lighting, label, purity, predicted), one patch each."""
    path.mkdir(parents=True)
    with (path / "predictions.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow([*HEADER, f"{method} [checkpoint]/class", f"{method} [checkpoint]/p_grass"])
        for i, (rec, light, label, purity, pred) in enumerate(rows):
            w.writerow([rec, i, 0.1 * i, 0.0, light, label, purity, pred, 0.5])
    return path


def _patches(recording: str, n_right: int, n_wrong: int, light="nonuniform", purity=1.0):
    return [(recording, light, "grass", purity, "grass")] * n_right + [
        (recording, light, "grass", purity, "road")
    ] * n_wrong


def _all_right(rows: list[tuple]) -> list[tuple]:
    """The same patches, every one predicted as its label."""
    return [(rec, light, label, purity, label) for rec, light, label, purity, _ in rows]


def test_the_difference_is_pooled_within_a_set_averaged_over_seeds_then_over_sets(tmp_path):
    # set x (recordings x-01, x-02), set y (y-01); 10 patches per recording.
    # B (reference): all right. A: per seed, right counts below.
    a_right = {  # seed -> (x-01, x-02, y-01)
        "0": (10, 6, 9),
        "1": (8, 10, 10),
    }
    a, b = [], []
    for seed, (x1, x2, y1) in a_right.items():
        xs = _patches("x-01", x1, 10 - x1) + _patches("x-02", x2, 10 - x2)
        ys = _patches("y-01", y1, 10 - y1)
        for name, rows in (("x", xs), ("y", ys)):
            a.append(pp.read_predictions(_folder(tmp_path / f"a_{name}_s{seed}", rows)))
            b.append(pp.read_predictions(_folder(tmp_path / f"b_{name}_s{seed}", _all_right(rows))))
    seeds, sets = pp.count_sets(a, b, lighting="nonuniform")
    assert seeds == ["0", "1"] and [c.name for c in sets] == ["x", "y"]
    # set x: seed 0 (16 - 20) / 20 = -0.2, seed 1 (18 - 20) / 20 = -0.1 -> -0.15
    # set y: seed 0 -0.1, seed 1 0.0 -> -0.05; over the sets -0.10
    assert pp.difference(sets)[0] == pytest.approx(-0.10)
    # the light filter: none of the patches is under uniform light
    with pytest.raises(ValueError, match="no patch is uniform"):
        pp.count_sets(a, b, lighting="uniform")


def test_the_bootstrap_over_recordings_has_the_variance_of_a_mean_of_cluster_draws(tmp_path):
    # one set, one seed, 8 recordings of 20 patches each; B always right, A right on
    # k_r of recording r: the statistic is the mean of d_r = (k_r - 20) / 20 over the drawn
    # recordings, whose bootstrap variance is the population variance of d over 8.
    k = np.array([20, 18, 15, 20, 12, 19, 17, 10])
    rows_a = [p for r, kr in enumerate(k) for p in _patches(f"w-{r:02d}", int(kr), 20 - int(kr))]
    a = [pp.read_predictions(_folder(tmp_path / "a_s0", rows_a))]
    b = [pp.read_predictions(_folder(tmp_path / "b_s0", _all_right(rows_a)))]
    _, sets = pp.count_sets(a, b)
    d = (k - 20) / 20
    reps = pp.bootstrap(sets, 40000, np.random.default_rng(1), resample_seeds=False)
    assert reps.mean() == pytest.approx(d.mean(), abs=3e-3)
    # Monte Carlo error of a variance from 40,000 draws: about 0.7 %
    assert reps.var() == pytest.approx(d.var() / len(d), rel=0.04)


def test_resampling_seeds_adds_the_variance_of_the_seed_mean(tmp_path):
    # one recording (no recording variance), 4 seeds whose differences are -0.5, -0.3,
    # 0.0, +0.2: the bootstrap variance of their mean is their population variance over 4.
    right_a = {0: 5, 1: 7, 2: 10, 3: 10}
    right_b = {0: 10, 1: 10, 2: 10, 3: 8}
    a, b = [], []
    for s in range(4):
        ra, rb = (
            _patches("w-01", right_a[s], 10 - right_a[s]),
            _patches("w-01", right_b[s], 10 - right_b[s]),
        )
        a.append(pp.read_predictions(_folder(tmp_path / f"a_s{s}", ra)))
        b.append(pp.read_predictions(_folder(tmp_path / f"b_s{s}", rb)))
    _, sets = pp.count_sets(a, b)
    d = np.array([-0.5, -0.3, 0.0, 0.2])
    fixed = pp.bootstrap(sets, 1000, np.random.default_rng(2), resample_seeds=False)
    np.testing.assert_allclose(fixed, d.mean())  # one recording, seeds fixed: no spread
    both = pp.bootstrap(sets, 40000, np.random.default_rng(2), resample_seeds=True)
    assert both.var() == pytest.approx(d.var() / 4, rel=0.04)


def test_folders_whose_patches_differ_are_named(tmp_path):
    a = [pp.read_predictions(_folder(tmp_path / "a_s0", _patches("w-01", 3, 1)))]
    b = [pp.read_predictions(_folder(tmp_path / "b_s0", _patches("w-01", 2, 1)))]
    with pytest.raises(ValueError, match=r"b_s0/predictions\.csv does not hold the patches"):
        pp.count_sets(a, b)


def test_a_set_lacking_a_seed_of_one_method_is_refused(tmp_path):
    rows = _patches("w-01", 3, 1)
    a = [pp.read_predictions(_folder(tmp_path / f"a_s{s}", rows)) for s in (0, 1)]
    b = [pp.read_predictions(_folder(tmp_path / "b_s0", rows))]
    with pytest.raises(ValueError, match="set w lacks --b seed 1"):
        pp.count_sets(a, b)


def test_a_folder_with_several_methods_needs_one_named(tmp_path):
    folder = _folder(tmp_path / "a_s0", _patches("w-01", 1, 0))
    text = (folder / "predictions.csv").read_text().splitlines()
    text[0] = text[0].replace("m [checkpoint]/p_grass", "n [predictor]/class")
    (folder / "predictions.csv").write_text("\n".join(text) + "\n")
    with pytest.raises(ValueError, match=r"has the methods \['m', 'n'\]; name one"):
        pp.read_predictions(folder)
    assert pp.read_predictions(folder, "n").method == "n"
    with pytest.raises(ValueError, match="has no method 'x'"):
        pp.read_predictions(folder, "x")


def test_the_command_prints_the_per_set_table_and_both_intervals(tmp_path, capsys):
    def run(where: Path, recording_of_seed) -> int:
        for s in (0, 1, 2):
            rows = _patches(recording_of_seed(s), 8, 2) + _patches("w-09", 9, 1, purity=0.7)
            _folder(where / f"a_s{s}", rows)
            _folder(where / f"b_s{s}", _all_right(rows))
        return main([
            "table", "paired",
            "--a", *(str(where / f"a_s{s}") for s in (0, 1, 2)),
            "--b", *(str(where / f"b_s{s}") for s in (0, 1, 2)),
            "--purity", "mixed", "--replicates", "200",
        ])  # fmt: skip

    # every seed's recordings differ, so each seed's folders form a set of their own
    assert run(tmp_path / "apart", lambda s: f"w-0{s}") == 2
    assert "trav_nets table paired: set w lacks" in capsys.readouterr().err
    # the same recordings for every seed: one set
    assert run(tmp_path / "together", lambda s: "w-01") == 0
    out = capsys.readouterr().out
    # mixed patches only: w-09's 10, A right on 9, B on 10: -10 points on every seed
    assert "| w | 1 | 10 | 0.9000 | 1.0000 | -10.00 | -10.00, -10.00, -10.00 |" in out
    assert "A ahead on 0 of 3 set-seed pairs, level on 0" in out
    assert "recordings and seeds resampled: [-10.00, -10.00] points, P(A > B) = 0.000" in out
