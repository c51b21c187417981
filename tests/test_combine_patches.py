"""``trav-nets combine`` (:mod:`trav_nets.eval.paired`): two methods' class probabilities
combined patch by patch."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from trav_nets.cli import main
from trav_nets.eval.paired import combine, read_predictions


def _write(folder: Path, method: str, probs: list[list[float]], labels: list[str]) -> Path:
    folder.mkdir(parents=True)
    classes = ["gravel", "road"]
    head = ["recording", "frame", "t_frame", "lighting", "distance_m", "centre_x", "centre_y"]
    head += ["heading_rad", "class", "purity", f"{method} [checkpoint]/class"]
    head += [f"{method} [checkpoint]/p_{c}" for c in classes]
    with (folder / "predictions.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(head)
        for i, (p, lab) in enumerate(zip(probs, labels)):
            call = classes[int(np.argmax(p))]
            w.writerow(
                ["park-a", i, 0.25 * i, "nonuniform", 2.0, 0.1 * i, 0.0, 0.0, lab, 1, call, *p]
            )
    return folder


def _run(capsys, *args) -> tuple[int, str]:
    """``trav-nets combine ARGS``: the exit status and what it printed to stderr."""
    code = main(["combine", *map(str, args)])
    return code, capsys.readouterr().err


def test_product_and_mean_are_the_hand_computed_combinations(tmp_path, capsys):
    a = [[0.9, 0.1], [0.3, 0.7], [0.5, 0.5]]
    b = [[0.2, 0.8], [0.6, 0.4], [1.0, 0.0]]
    labels = ["gravel", "gravel", "road"]
    da = _write(tmp_path / "a_s0", "patch_cnn", a, labels)
    db = _write(tmp_path / "b_s0", "patch_cnn", b, labels)
    for rule, expected in (
        # 0.18 / (0.18 + 0.08), 0.18 / (0.18 + 0.28), 0.5 / 0.5
        ("product", [[0.18 / 0.26, 0.08 / 0.26], [0.18 / 0.46, 0.28 / 0.46], [1.0, 0.0]]),
        ("mean", [[0.55, 0.45], [0.45, 0.55], [0.75, 0.25]]),
    ):
        out = tmp_path / f"{rule}_s0"
        code, err = _run(capsys, da, db, out, "--rule", rule, "--name", "both")
        assert code == 0, err
        rows = list(csv.DictReader((out / "predictions.csv").open()))
        got = [[float(r["both/p_gravel"]), float(r["both/p_road"])] for r in rows]
        np.testing.assert_allclose(got, expected, rtol=1e-6)
        assert [r["both/class"] for r in rows] == [
            "gravel" if p[0] > p[1] else "road" for p in expected
        ]
        # the output is a method as `table paired` reads it
        pred = read_predictions(out)
        assert pred.method == "both" and list(pred.label) == labels


def test_two_sure_experts_of_different_classes_fall_back_on_the_mean():
    got = combine(np.array([[1.0, 0.0]]), np.array([[0.0, 1.0]]), "product")
    np.testing.assert_allclose(got, [[0.5, 0.5]])
    with pytest.raises(ValueError, match="--rule 'max'"):
        combine(np.ones((1, 2)), np.ones((1, 2)), "max")


def test_folders_of_different_patches_or_without_a_method_are_refused_naming_them(tmp_path, capsys):
    da = _write(tmp_path / "a_s0", "patch_cnn", [[0.9, 0.1], [0.3, 0.7]], ["gravel", "road"])
    db = _write(tmp_path / "b_s0", "patch_cnn", [[0.9, 0.1]], ["gravel"])
    code, err = _run(capsys, da, db, tmp_path / "out_s0")
    assert code == 2 and "do not hold the same patches" in err
    code, err = _run(capsys, da, da, tmp_path / "out_s0", "--method-a", "AdaBoost")
    assert code == 2 and "no method 'AdaBoost'" in err
    assert not (tmp_path / "out_s0" / "predictions.csv").exists()
