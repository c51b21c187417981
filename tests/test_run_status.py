"""Principles 4 and 7 of docs/reliability.md: a training stopped by SIGTERM exits non-zero and
its run directory says it is incomplete; evaluate says so; resuming with another model is
refused before anything is written into the run."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from helpers import ROOT, TINY_DATA_OVERRIDES, file_states, wait_for_last_checkpoint
from trav_nets.run import check_resume
from trav_nets.run.status import INCOMPLETE_JSON, SIGTERM_EXIT_STATUS, incomplete_reason, run_status

EPOCHS = 3


def _cmd(script: str, tmp_path: Path, *extra: str) -> list[str]:
    return [sys.executable, str(ROOT / script), f"paths.root_dir={tmp_path}", *extra]


def _train_args(tmp_path: Path, recordings: Path) -> list[str]:
    return [
        f"data.recordings_dir={recordings}",
        f"data.cache_dir={tmp_path / 'cache'}",
        *TINY_DATA_OVERRIDES,
        f"trainer.max_epochs={EPOCHS}",
        "trainer.limit_train_batches=4",
        "logger=[]",
        "callbacks.figures=null",
        "callbacks.lr_monitor=null",
    ]


def _run(cmd: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)


def _sigterm_once_a_checkpoint_exists(cmd: list[str], root: Path) -> tuple[int, Path]:
    """Start a training, send it SIGTERM once its first last.ckpt is written; (status, run)."""
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    last = wait_for_last_checkpoint(proc, root, min_epoch=0)
    proc.send_signal(signal.SIGTERM)
    return proc.wait(timeout=120), last.parent.parent


def test_sigterm_exits_143_the_run_says_incomplete_evaluate_warns_and_resume_completes(
    tiny_recordings, tmp_path
):
    status, run = _sigterm_once_a_checkpoint_exists(
        _cmd("train.py", tmp_path, *_train_args(tmp_path, tiny_recordings)), tmp_path
    )
    assert status == SIGTERM_EXIT_STATUS == 143
    marker = json.loads((run / INCOMPLETE_JSON).read_text())
    assert marker["state"] == "interrupted" and "SIGTERM" in marker["reason"]
    assert 0 <= marker["epoch"] < EPOCHS - 1
    assert marker["resume"] == f"ckpt_path={run / 'checkpoints' / 'last.ckpt'}"
    assert not (run / "metrics.json").exists() and not (run / "predictor.ts").exists()

    evaluated = _run(_cmd("evaluate.py", tmp_path, f"ckpt_path={run}", "frames=0"))
    assert evaluated.returncode == 0, evaluated.stderr[-3000:]
    warning = [x for x in evaluated.stderr.splitlines() if x.startswith("WARNING: ")]
    assert warning and f"run directory {run} is incomplete (interrupted at epoch" in warning[0]
    assert "resume it with train.py ckpt_path=" in warning[0]
    out = Path(evaluated.stdout.strip().splitlines()[-1].split(": ", 1)[1])
    assert "is incomplete" in json.loads((out / "metrics.json").read_text())["source_incomplete"]

    resumed = _run(
        _cmd(
            "train.py",
            tmp_path,
            *_train_args(tmp_path, tiny_recordings),
            f"ckpt_path={run / 'checkpoints' / 'last.ckpt'}",
        )
    )
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert not (run / INCOMPLETE_JSON).exists() and (run / "metrics.json").is_file()
    assert incomplete_reason(run) is None

    # principle 7: the finished run resumed with another model: refused, nothing written
    before = file_states(run)
    other = _run(
        _cmd(
            "train.py",
            tmp_path,
            *_train_args(tmp_path, tiny_recordings),
            "model=heightmap_logreg",
            f"ckpt_path={run / 'checkpoints' / 'last.ckpt'}",
        )
    )
    assert other.returncode == 2, other.stderr[-3000:]
    line = next(x for x in other.stderr.splitlines() if x.startswith("train.py: "))
    assert f"resuming continues the run {run}" in line
    assert (
        "model._target_: 'trav_nets.tasks.HeightmapTraversabilityTask' -> "
        "'trav_nets.tasks.BaselineTask'" in line
    )
    assert file_states(run) == before


def test_a_run_whose_process_is_gone_is_reported_ended_while_running(tmp_path):
    dead_pid = subprocess.Popen([sys.executable, "-c", "pass"])
    dead_pid.wait()
    marker = {"state": "running", "pid": dead_pid.pid, "host": socket.gethostname()}
    (tmp_path / INCOMPLETE_JSON).write_text(json.dumps(marker))
    assert run_status(tmp_path)["state"] == "ended while running"
    assert "ended while running" in incomplete_reason(tmp_path)
    marker["pid"] = os.getpid()  # this process: still running
    (tmp_path / INCOMPLETE_JSON).write_text(json.dumps(marker))
    assert run_status(tmp_path)["state"] == "running"


def test_a_run_without_metrics_or_marker_is_incomplete_and_one_with_metrics_is_not(tmp_path):
    assert "has no metrics.json" in incomplete_reason(tmp_path)
    (tmp_path / "metrics.json").write_text("{}")
    assert incomplete_reason(tmp_path) is None


def test_check_resume_refuses_another_model_and_returns_the_other_changes(tmp_path):
    """The library path (train(cfg) with ckpt_path) refuses too: check_resume."""
    run = tmp_path / "run"
    run.mkdir()
    base = {"data": {"_target_": "D", "target": "class"}, "model": {"_target_": "M", "lr": 1.0}}
    OmegaConf.save(OmegaConf.create(base), run / "config.yaml")
    same_but_lr = OmegaConf.create({**base, "model": {"_target_": "M", "lr": 2.0}})
    assert check_resume(run, same_but_lr) == ["model"]
    for key, value in [("data.target", "vibration"), ("model.net_kwargs", {"width": 8})]:
        other = OmegaConf.create(base)
        OmegaConf.update(other, key, value, force_add=True)
        with pytest.raises(ValueError, match=rf"resuming continues the run .*\({key}: "):
            check_resume(run, other)
