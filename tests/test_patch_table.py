"""``trav-nets table patches`` (:mod:`trav_nets.eval.over_seeds`): rows per method, labelled
variants, paired differences."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from trav_nets.cli import main
from trav_nets.eval.over_seeds import patch_rows


def _eval_folder(path: Path, acc_nonuniform: float, pixel_acc: float) -> Path:
    path.mkdir(parents=True)
    name = "patch_cnn [checkpoint]"
    table = {
        "cost": {name: {"rmse": 7.0, "r": 0.5}},
        "classes": {name: {"acc": 0.95, "bacc": 0.9}},
        "class_by_lighting": {name: {"nonuniform": {"acc": acc_nonuniform, "bacc": 0.8}}},
    }
    (path / "table.json").write_text(json.dumps(table))
    (path / "metrics.json").write_text(json.dumps({"test/frames/pixel_acc": pixel_acc}))
    return path


def test_a_labelled_variant_gets_its_own_row_and_is_paired_with_the_default_by_seed(
    tmp_path, capsys
):
    base = [_eval_folder(tmp_path / f"eval_cnn_s{s}", a, 0.8) for s, a in ((0, 0.90), (1, 0.92))]
    # the variant's folders list seed 1 first: pairing follows the seed in the name
    variant = [_eval_folder(tmp_path / f"eval_var_s{s}", a, 0.7) for s, a in ((1, 0.95), (0, 0.91))]
    rows = patch_rows([*base, *(f"margin={v}" for v in variant)])
    assert set(rows) == {"patch_cnn", "patch_cnn (margin)"}
    assert rows["patch_cnn (margin)"]["acc nonuniform"] == {"1": 0.95, "0": 0.91}
    assert rows["patch_cnn"]["frames pixel_acc"] == {"0": 0.8, "1": 0.8}

    assert main(["table", "patches", *map(str, base), *(f"margin={v}" for v in variant)]) == 0
    out = capsys.readouterr().out
    # per seed: 0.91 - 0.90 = +0.010, 0.95 - 0.92 = +0.030; mean +0.020, sample std 0.014
    assert "acc nonuniform +0.020 ± 0.014 (+0.010, +0.030)" in out
    assert "frames pixel_acc -0.100 ± 0.000 (-0.100, -0.100)" in out


def test_a_folder_without_a_table_is_named_in_the_error(tmp_path, capsys):
    with pytest.raises(FileNotFoundError, match=r"nowhere/table\.json not found"):
        patch_rows([f"x={tmp_path / 'nowhere'}"])
    assert main(["table", "patches", str(tmp_path / "nowhere")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("trav_nets table patches: ") and "nowhere/table.json not found" in err
