"""A training run killed with SIGKILL and resumed ends exactly as an uninterrupted one."""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from helpers import ROOT, TINY_DATA_OVERRIDES, wait_for_last_checkpoint
from trav_nets.export import example_patches, load_predictor

EPOCHS = 4


def _train_cmd(tmp_path: Path, tiny_recordings: Path, *extra: str) -> list[str]:
    return [
        sys.executable,
        str(ROOT / "train.py"),
        f"paths.root_dir={tmp_path}",
        f"data.recordings_dir={tiny_recordings}",
        f"data.cache_dir={tmp_path / 'cache'}",
        *TINY_DATA_OVERRIDES,
        f"trainer.max_epochs={EPOCHS}",
        "trainer.limit_train_batches=8",
        "logger=[]",
        "callbacks.figures=null",
        "callbacks.lr_monitor=null",
        *extra,
    ]


def _run_dir(stdout: str) -> Path:
    last = stdout.strip().splitlines()[-1]
    assert last.startswith("run directory: "), stdout[-2000:]
    return Path(last.split(": ", 1)[1])


def _outcome(run: Path) -> dict:
    metrics = json.loads((run / "metrics.json").read_text())
    predictor, _ = load_predictor(run / "predictor.ts")
    with torch.no_grad():
        p = predictor(example_patches(24, 32, seed=9))
    last = torch.load(run / "checkpoints" / "last.ckpt", weights_only=False)
    return {
        "last_weights": last["state_dict"],
        "epochs": last["epoch"],
        "best": Path(metrics["best_checkpoint"]).name,
        "test": {k: v for k, v in metrics.items() if k.startswith("test/")},
        "p": p,
    }


@pytest.mark.slow
def test_sigkill_mid_epoch_then_resume_equals_uninterrupted(tiny_recordings, tmp_path):
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    full = subprocess.run(
        _train_cmd(tmp_path / "full", tiny_recordings),
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
        check=False,
    )
    assert full.returncode == 0, full.stderr[-3000:]
    reference = _outcome(_run_dir(full.stdout))

    # the same run, killed once the checkpoint of its second epoch exists
    root = tmp_path / "killed"
    proc = subprocess.Popen(
        _train_cmd(root, tiny_recordings),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
    )
    last = wait_for_last_checkpoint(proc, root, min_epoch=1)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    killed_at = torch.load(last, weights_only=False)["epoch"]
    assert killed_at < EPOCHS - 1

    resumed = subprocess.run(
        _train_cmd(root, tiny_recordings, f"ckpt_path={last}"),
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
        check=False,
    )
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    run = _run_dir(resumed.stdout)
    assert run == last.parent.parent  # resumed in the same run directory
    assert len(list(root.glob("runs/train/*"))) == 1
    got = _outcome(run)
    # the weights after the last epoch: the resumed epochs shuffled, dropped out and
    # augmented exactly as the uninterrupted ones
    assert got["epochs"] == reference["epochs"] == EPOCHS - 1
    for name, w in reference["last_weights"].items():
        torch.testing.assert_close(got["last_weights"][name], w, atol=0, rtol=0, msg=name)
    assert got["best"] == reference["best"]
    assert got["test"] == pytest.approx(reference["test"], abs=1e-6)
    torch.testing.assert_close(got["p"], reference["p"], atol=1e-6, rtol=0)
