"""``trav-nets table runs`` (:mod:`trav_nets.eval.runs`) and ``trav-nets table heightmap``
(:mod:`trav_nets.eval.over_seeds`): means, spreads and paired differences against hand
computations."""

from __future__ import annotations

import json
import statistics
from pathlib import Path

import numpy as np
import pytest

from trav_nets.cli import main
from trav_nets.eval.over_seeds import heightmap_tables
from trav_nets.eval.runs import load_runs, varying_keys

#: (seed, patch_offset_m) -> test/auc
AUC = {
    (0, 0.0): 0.80,
    (1, 0.0): 0.84,
    (2, 0.0): 0.78,
    (0, 0.3): 0.83,
    (1, 0.3): 0.85,
    (2, 0.3): 0.84,
}


def _sweep(root: Path) -> Path:
    """A ``train.py -m`` folder: one run per (seed, offset), config.yaml and metrics.json."""
    for i, ((seed, offset), auc) in enumerate(AUC.items()):
        run = root / str(i)
        run.mkdir(parents=True)
        (run / "config.yaml").write_text(
            f"seed: {seed}\ndata:\n  split_seed: {seed}\n  patch_offset_m: {offset}\n"
            f"  batch_size: 64\npaths:\n  output_dir: /runs/{i}\n"
        )
        (run / "metrics.json").write_text(json.dumps({"test/auc": auc, "test/acc": 0.5}))
    (root / "unfinished").mkdir()
    (root / "unfinished" / "metrics.json").write_text("{}")  # no config.yaml: not a run
    return root


def test_runs_are_grouped_by_what_varies_with_mean_spread_and_paired_differences(tmp_path, capsys):
    folder = _sweep(tmp_path / "multirun")
    runs = load_runs(folder)
    assert len(runs) == 6 and varying_keys(runs) == ["data.patch_offset_m"]
    assert main(["table", "runs", str(folder), "--metric", "test/auc"]) == 0
    out = capsys.readouterr().out
    assert "6 runs in" in out and "grouped by ['data.patch_offset_m']" in out
    for offset in (0.0, 0.3):
        v = [auc for (_, o), auc in AUC.items() if o == offset]
        row = (
            f"| {offset} | 3 | {statistics.mean(v):.4f} +- {statistics.stdev(v):.4f} "
            f"[{min(v):.4f}, {max(v):.4f}] |"
        )
        assert row in out
    d = [AUC[(s, 0.3)] - AUC[(s, 0.0)] for s in (0, 1, 2)]  # +0.03, +0.01, +0.06
    assert (
        "paired test/auc ((0.3,) minus (0.0,)) per seed: +0.0300, +0.0100, +0.0600; "
        f"mean {statistics.mean(d):+.4f} +- {statistics.stdev(d):.4f}"
    ) in out


def test_a_folder_without_runs_is_named(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["table", "runs", str(tmp_path / "empty")]) == 2
    err = capsys.readouterr().err.strip()
    assert (
        err
        == f"trav_nets table runs: no run with metrics.json and config.yaml in {tmp_path / 'empty'}"
    )


def _evaluation(path: Path, aucs: dict[str, float], cv: bool) -> Path:
    path.mkdir(parents=True)
    held_out = {m: {"auc": a, "acc": a - 0.1, "bacc": a - 0.2} for m, a in aucs.items()}
    table = {"held_out": held_out, **({"cross_validation": held_out} if cv else {})}
    (path / "table.json").write_text(json.dumps(table))
    return path


def test_the_heightmap_table_gives_population_spread_and_auc_to_the_first_row(tmp_path, capsys):
    model = [0.90, 0.86, 0.88]
    svm = [0.80, 0.84, 0.79]
    dirs = [
        _evaluation(tmp_path / f"eval_s{s}", {"cnn": model[s], "svm": svm[s]}, cv=s == 0)
        for s in range(3)
    ]
    assert main(["table", "heightmap", *map(str, dirs)]) == 0
    out = capsys.readouterr().out
    assert "### held_out (3 runs)" in out and "### cross_validation (1 runs)" in out
    m, s = np.mean(svm), np.std(svm)  # population std, as the module says
    d = np.array(svm) - np.array(model)
    assert (
        f"| svm | {m:.3f} ± {s:.3f} | {m - 0.1:.3f} ± {s:.3f} | {m - 0.2:.3f} ± {s:.3f} | "
        f"{d.mean():+.3f} ± {d.std():.3f} |"
    ) in out
    assert f"| cnn | {np.mean(model):.3f} ± {np.std(model):.3f} |" in out


def test_the_heightmap_table_names_a_folder_without_table_json(tmp_path, capsys):
    with pytest.raises(FileNotFoundError, match="nothing/table.json not found"):
        heightmap_tables([tmp_path / "nothing"])
    assert main(["table", "heightmap", str(tmp_path / "nothing")]) == 2
    assert "trav_nets table heightmap: " in capsys.readouterr().err
