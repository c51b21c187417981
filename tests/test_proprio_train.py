"""The proprio path end to end: BorealTC-layout CSVs -> import -> train.py (both models,
both protocols) -> evaluate.py on the checkpoint, the exported predictor and a new folder;
TensorBoard figures. Plus the real BorealTC data when ../shared has it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from _proprio_factory import TERRAINS
from helpers import ROOT, SHARED, compose_config
from trav_nets.__main__ import main
from trav_nets.run import evaluate, train

BOREALTC = SHARED / "data" / "borealtc"
TINY = ["trainer.enable_progress_bar=false", "trainer.enable_model_summary=false"]


def write_borealtc_folder(src: Path, runs_per_terrain: int = 3, duration_s: float = 12.0) -> None:
    """CSV files in BorealTC's layout; the ASPHALT files list their columns in another order."""
    rng = np.random.default_rng(0)
    for k, (terrain, (noise, freq, amp, current)) in enumerate(TERRAINS.items()):
        if terrain == "sand":
            continue
        folder = src / terrain.upper()
        folder.mkdir(parents=True)
        for run in range(runs_per_terrain):
            t = np.arange(int(duration_s * 100)) / 100
            imu = {"time": t, "wx": 0.01 * rng.standard_normal(t.size),
                   "wy": 0.01 * rng.standard_normal(t.size), "wz": 0.01 * rng.standard_normal(t.size),
                   "ax": noise * rng.standard_normal(t.size), "ay": noise * rng.standard_normal(t.size),
                   "az": 9.81 + amp * np.sin(2 * np.pi * freq * t) + noise * rng.standard_normal(t.size)}  # fmt: skip
            tp = np.arange(int(duration_s * 6.5)) / 6.5
            pro = {"time": tp, "curL": current + 0.2 * rng.standard_normal(tp.size),
                   "curR": current + 0.2 * rng.standard_normal(tp.size),
                   "velL": np.full(tp.size, 0.5), "velR": np.full(tp.size, 0.5)}  # fmt: skip
            for name, table in (("imu", imu), ("pro", pro)):
                cols = list(table)[::-1] if k == 0 else list(table)
                rows = [",".join(cols)] + [
                    ",".join(f"{table[c][i]:.6f}" for c in cols) for i in range(t.size if name == "imu" else tp.size)
                ]  # fmt: skip
                (folder / f"{name}_{run:02d}.csv").write_text("\n".join(rows) + "\n")


@pytest.fixture(scope="module")
def imported(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("borealtc_layout")
    write_borealtc_folder(root / "src")
    assert main(["import", "borealtc", str(root / "src"), str(root / "recs")]) == 0
    return root / "recs"


def _overrides(recs: Path, tmp: Path, *extra: str) -> list[str]:
    return [
        "data=proprio",
        f"data.recordings_dir={recs}",
        f"data.cache_dir={tmp / 'cache'}",
        "data.window_s=1.0",
        "data.batch_size=32",
        *TINY,
        *extra,
    ]


def test_train_py_after_import_ends_with_the_run_directory(imported, tmp_path):
    """The commands of docs/proprioception.md on a folder in BorealTC's layout."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    out = subprocess.run(
        [sys.executable, str(ROOT / "train.py"), "model=proprio_adaboost", "data=proprio",
         f"data.recordings_dir={imported}", "data.split=windows", "data.window_s=1.0",
         f"paths.root_dir={tmp_path}",
         "model.baseline_kwargs.n_rounds=50", *TINY],
        capture_output=True, text=True, timeout=600, cwd=tmp_path, env=env, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    last = out.stdout.strip().splitlines()[-1]
    assert last.startswith("run directory: ")
    run = Path(last.removeprefix("run directory: "))
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["test/acc"] >= 0.85  # the three terrains' spectra differ clearly
    assert metrics["data"]["protocol"] == "windows"
    assert (run / "predictor.ts").is_file() and (run / "predictor.pt2").is_file()


def _images(run: Path) -> set[str]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    ea = EventAccumulator(str(run / "tensorboard"))
    ea.Reload()
    return set(ea.Tags()["images"])


def test_cnn_trains_evaluates_and_draws_its_figures(imported, tmp_path):
    cfg = compose_config(
        "train",
        ["model=proprio_cnn", "debug=limit", *_overrides(imported, tmp_path)],
        tmp_path / "train",
    )
    results = train(cfg)
    run = Path(cfg.paths.output_dir)
    assert {"test/acc", "test/f1", "test/recall/GRAVEL", "test/precision/ASPHALT"} <= set(results)
    assert results["data"]["protocol"] == "recordings" and results["data"]["left_out_classes"] == {}
    assert {
        "val/confusion",
        "test/confusion",
        "train/spectrograms",
        "test/spectrograms",
    } <= _images(run)
    # evaluate.py on the checkpoint: the same test accuracy as training, Sarvadevabhatla's tables
    ev = compose_config("evaluate", [f"ckpt_path={run}"], tmp_path / "ev_ckpt")
    metrics = evaluate(ev)
    assert metrics["test/acc"] == pytest.approx(results["test/acc"], abs=1e-6)
    out = Path(ev.paths.output_dir)
    table = (out / "table.md").read_text()
    assert "SVC (RBF) reference" in table and "| proprio_cnn [checkpoint] | ASPHALT |" in table
    counts = json.loads((out / "table.json").read_text())["confusion_counts"]
    cm = np.array(counts["proprio_cnn [checkpoint]"])
    assert cm.sum() == sum(results["data"]["test"]["windows_per_class"].values())
    assert metrics["test/acc"] == pytest.approx(np.trace(cm) / cm.sum())
    assert (out / "confusion.png").is_file()
    rows = [line for line in (out / "confusion.md").read_text().splitlines()[2:] if line]
    for line in rows:  # every row of Sarvadevabhatla's form sums to 100 %
        assert sum(float(v) for v in line.split("|")[3:-1]) == pytest.approx(100.0, abs=0.05)
    # the exported predictor gives the same figures
    ev = compose_config(
        "evaluate", [f"predictor_path={run / 'predictor.pt2'}"], tmp_path / "ev_pt2"
    )
    assert evaluate(ev)["test/acc"] == pytest.approx(results["test/acc"], abs=1e-6)


def test_evaluate_a_predictor_on_a_new_folder_with_fewer_classes(imported, tmp_path):
    cfg = compose_config(
        "train",
        ["model=proprio_adaboost", "model.baseline_kwargs.n_rounds=20",
         *_overrides(imported, tmp_path, "data.split=windows")],
        tmp_path / "train",
    )  # fmt: skip
    train(cfg)
    run = Path(cfg.paths.output_dir)
    new = tmp_path / "new"
    new.mkdir()
    for name in ("borealtc-gravel-00", "borealtc-gravel-01"):
        os.symlink(imported / name, new / name)
    ev = compose_config(
        "evaluate", [f"predictor_path={run / 'predictor.ts'}", f"recordings_dir={new}"],
        tmp_path / "ev",
    )  # fmt: skip
    metrics = evaluate(ev)
    # 12 windows of 1 s per 12 s run, the last one past the end of the 6.5 Hz motors stream
    assert metrics["test/support/GRAVEL"] == 2 * 11 and metrics["test/support/ASPHALT"] == 0
    assert metrics["reference/svc/note"].startswith("no SVC reference: no training split")


# ------------------------------------------------------------------ the real data
@pytest.fixture(scope="module")
def borealtc_recordings(tmp_path_factory) -> Path:
    if not BOREALTC.is_dir():
        pytest.skip("../shared/data/borealtc not present")
    out = tmp_path_factory.mktemp("borealtc")
    assert main(["import", "borealtc", str(BOREALTC), str(out)]) == 0
    return out


def test_borealtc_windows_under_both_protocols(borealtc_recordings, tmp_path):
    from trav_nets.data_modules import ProprioDataModule

    cache = str(tmp_path / "cache")  # the second protocol loads the windows from the cache
    runs = ProprioDataModule(
        str(borealtc_recordings), generate=False, split="recordings", cache_dir=cache
    )
    runs.setup()
    assert runs.class_names == ["ASPHALT", "FLOORING", "ICE", "SANDY_LOAM", "SNOW"]
    layout = runs.layout()
    assert layout["rate_hz"] == 100.0 and layout["window_samples"] == 170
    assert len(layout["channels"]) == 10  # imu + motors: every imported run has a pro file
    names = runs.data["recordings"]
    per = {s: {names[i] for i in runs.split_field(s, "recording").tolist()} for s in runs.datasets}
    assert not per["train"] & per["val"] and not per["train"] & per["test"]
    assert not per["val"] & per["test"]
    windows = ProprioDataModule(
        str(borealtc_recordings), generate=False, split="windows", cache_dir=cache
    )
    windows.setup()
    n = sum(len(d) for d in windows.datasets.values())
    assert n == sum(len(d) for d in runs.datasets.values()) and n > 2500
    assert min(windows.class_counts("test")) > 0 and windows.left_out == {}
