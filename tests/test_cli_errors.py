"""User errors of train.py / evaluate.py / export.py: one line naming the input, exit 2."""

import json
import shutil
import subprocess
import sys

import pytest
from omegaconf import OmegaConf

from helpers import DATA, ROOT, compose_config
from trav_nets.recordings import list_recordings
from trav_nets.run import train
from trav_nets.run.train import check_trainer_config, resumed_run_dir


def _error_line(stderr: str, prog: str) -> str:
    """The one line the entry point printed about the error (other lines are logging)."""
    lines = [line for line in stderr.splitlines() if line.startswith(f"{prog}: ")]
    assert lines, stderr[-2000:]
    return lines[0]


def _run(script: str, *args: str, cwd) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(ROOT / script), *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
        check=False,
    )


@pytest.mark.parametrize(
    "limits,message",
    [
        ({"max_epochs": -1, "max_steps": -1}, "trainer.max_epochs=-1: training without an epoch"),
        ({"max_epochs": 0, "max_steps": -1}, "trainer.max_epochs=0: expected a number of epochs"),
    ],
)
def test_epoch_limits_without_a_length_are_refused(limits, message):
    with pytest.raises(ValueError, match=message):
        check_trainer_config(OmegaConf.create(limits))
    check_trainer_config(OmegaConf.create({"max_epochs": -1, "max_steps": 100}))


def test_recordings_without_straight_segments_name_the_folder_and_drivers(
    tiny_recordings, tiny_data_overrides, tmp_path
):
    recs = tmp_path / "goal_seeking_only"
    shutil.copytree(tiny_recordings, recs)
    for rec in list_recordings(recs):
        meta = json.loads((rec / "recording.json").read_text())
        for seg in meta["segments"]:
            seg["driver"] = "goal_seeking"
        (rec / "recording.json").write_text(json.dumps(meta))
    cfg = compose_config(
        "train", [*tiny_data_overrides, f"data.recordings_dir={recs}", "debug=fdr"], tmp_path
    )
    with pytest.raises(ValueError, match=rf"recordings_dir={recs}: no labelled samples") as e:
        train(cfg)
    assert "['goal_seeking']" in str(e.value) and "['straight_segments']" in str(e.value)


def test_train_py_reports_a_bad_epoch_limit_in_one_line(tmp_path):
    res = _run("train.py", "trainer.max_epochs=-1", f"paths.root_dir={tmp_path}", cwd=tmp_path)
    assert res.returncode == 2
    assert _error_line(res.stderr, "train.py").startswith("train.py: trainer.max_epochs=-1:")
    assert "Traceback" not in res.stderr


def test_evaluate_py_names_a_file_that_is_not_a_predictor(tmp_path):
    notes = tmp_path / "thesis.ts"
    notes.write_text("chapter 1")
    res = _run("evaluate.py", f"predictor_path={notes}", f"paths.root_dir={tmp_path}", cwd=tmp_path)
    assert res.returncode == 2
    assert _error_line(res.stderr, "evaluate.py").startswith(
        f"evaluate.py: {notes}: not a trav_nets predictor"
    )
    assert "Traceback" not in res.stderr


def test_export_py_names_a_truncated_checkpoint(tmp_path):
    run = tmp_path / "run"
    shutil.copytree(DATA / "runs_v0.1.0" / "heightmap_cnn", run)
    ckpt = run / "checkpoints" / "best_epoch000.ckpt"
    ckpt.write_bytes(ckpt.read_bytes()[:2000])
    res = _run("export.py", f"ckpt_path={ckpt}", f"paths.root_dir={tmp_path}", cwd=tmp_path)
    assert res.returncode == 2
    assert _error_line(res.stderr, "export.py").startswith(
        f"export.py: ckpt_path={ckpt}: not a readable checkpoint"
    )
    assert "Traceback" not in res.stderr


@pytest.mark.parametrize(
    "script,args", [("train.py", []), ("evaluate.py", []), ("export.py", ["ckpt_path=x.ckpt"])]
)
def test_an_added_unknown_key_is_an_error_in_every_entry_point(script, args, tmp_path):
    res = _run(script, "+epochz=3", *args, f"paths.root_dir={tmp_path}", cwd=tmp_path)
    assert res.returncode == 2
    line = _error_line(res.stderr, script)
    assert "'epochz' is not a key of" in line and "valid top-level keys" in line
    assert "Traceback" not in res.stderr


def test_resuming_from_a_checkpoint_outside_a_run_directory_is_refused(tmp_path):
    stray = tmp_path / "somewhere" / "last.ckpt"
    stray.parent.mkdir()
    stray.write_bytes(b"not needed")
    with pytest.raises(FileNotFoundError, match=r"not in <run directory>/checkpoints/"):
        resumed_run_dir(stray)
    with pytest.raises(FileNotFoundError, match="no such checkpoint"):
        resumed_run_dir(tmp_path / "missing.ckpt")


def _files(root):
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in root.rglob("*") if p.is_file()}


def test_export_py_refuses_an_unknown_format_and_writes_nothing(tmp_path):
    """``formats=[unknown]`` once exported nothing with exit status 0."""
    run = tmp_path / "run"
    shutil.copytree(DATA / "runs_v0.1.0" / "heightmap_cnn", run)
    before = _files(run)
    ckpt = run / "checkpoints" / "best_epoch000.ckpt"
    res = _run("export.py", f"ckpt_path={ckpt}", "formats=[torchscript]",
               f"paths.root_dir={tmp_path}", cwd=tmp_path)  # fmt: skip
    assert res.returncode == 2
    line = _error_line(res.stderr, "export.py")
    assert "formats=['torchscript']: expected one or more of ['ts', 'pt2', 'onnx']" in line
    assert _files(run) == before


@pytest.mark.parametrize("formats", [[], ["ts", "tss"]])
def test_train_refuses_unknown_export_formats_before_training(
    tiny_data_overrides, tmp_path, formats
):
    cfg = compose_config(
        "train", [*tiny_data_overrides, f"export.formats={formats}", "debug=fdr"], tmp_path
    )
    with pytest.raises(ValueError, match=r"export.formats=.*: expected one or more of"):
        train(cfg)
    assert not (tmp_path / "run" / "checkpoints").exists()  # refused before the fit


def test_evaluate_py_refuses_a_checkpoint_and_a_predictor_at_once(tmp_path):
    """``ckpt_path=A predictor_path=B`` once evaluated A and ignored B."""
    run = DATA / "runs_v0.1.0" / "heightmap_cnn"
    res = _run("evaluate.py", f"ckpt_path={run}", f"predictor_path={run / 'predictor.ts'}",
               f"paths.root_dir={tmp_path}", cwd=tmp_path)  # fmt: skip
    assert res.returncode == 2
    line = _error_line(res.stderr, "evaluate.py")
    assert f"ckpt_path={run} and predictor_path={run / 'predictor.ts'}" in line
    assert "not both" in line
