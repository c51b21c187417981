"""benchmarks/combine_patches.py: two methods' class probabilities combined patch by patch."""

from __future__ import annotations

import csv
import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "combine_patches.py"


def _module(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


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


def _run(*args) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True, cwd=ROOT
    )


def test_product_and_mean_are_the_hand_computed_combinations(tmp_path):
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
        done = _run(da, db, out, "--rule", rule, "--name", "both")
        assert done.returncode == 0, done.stderr
        rows = list(csv.DictReader((out / "predictions.csv").open()))
        got = [[float(r["both/p_gravel"]), float(r["both/p_road"])] for r in rows]
        np.testing.assert_allclose(got, expected, rtol=1e-6)
        assert [r["both/class"] for r in rows] == [
            "gravel" if p[0] > p[1] else "road" for p in expected
        ]
        # the output is a method as paired_patches reads it
        pred = _module("paired_patches").read_predictions(out)
        assert pred.method == "both" and list(pred.label) == labels


def test_two_sure_experts_of_different_classes_fall_back_on_the_mean():
    combine = _module("combine_patches").combine
    got = combine(np.array([[1.0, 0.0]]), np.array([[0.0, 1.0]]), "product")
    np.testing.assert_allclose(got, [[0.5, 0.5]])
    with pytest.raises(SystemExit, match="--rule 'max'"):
        combine(np.ones((1, 2)), np.ones((1, 2)), "max")


def test_folders_of_different_patches_or_without_a_method_are_refused_naming_them(tmp_path):
    da = _write(tmp_path / "a_s0", "patch_cnn", [[0.9, 0.1], [0.3, 0.7]], ["gravel", "road"])
    db = _write(tmp_path / "b_s0", "patch_cnn", [[0.9, 0.1]], ["gravel"])
    done = _run(da, db, tmp_path / "out_s0")
    assert done.returncode != 0 and "do not hold the same patches" in done.stderr
    done = _run(da, da, tmp_path / "out_s0", "--method-a", "AdaBoost")
    assert done.returncode != 0 and "no method 'AdaBoost'" in done.stderr
    assert not (tmp_path / "out_s0" / "predictions.csv").exists()
