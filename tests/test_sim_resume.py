"""Nothing stale, nothing lost: the simulation's resume compares the stored generating config
and validates, overwrite redoes only what is wrong, killed runs leave no workers, and the
next run removes the temporary folders of dead writers."""

from __future__ import annotations

import filecmp
import json
import logging
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

import trav_nets
from trav_nets.recordings import validate_recording
from trav_nets.sim import (
    OutputConflictError,
    SimulateArgumentError,
    load_world_config,
    recording_name,
    simulate_recordings,
)

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "MUJOCO_GL": "egl"}


def _world() -> dict:
    world = load_world_config("flat_test")
    world["size_m"] = [12.0, 8.0]
    return world


def _kwargs(**changes) -> dict:
    kwargs = dict(
        recordings=2,
        seed=4,
        world=_world(),
        robot="pioneer3at",
        driver={"type": "random_goals", "goals": 3},
        duration_s=1.0,
        camera=True,
        progress=False,
        summary=False,
    )
    return {**kwargs, **changes}


@pytest.fixture(scope="module")
def camera_set(tmp_path_factory) -> Path:
    """Two 1 s recordings with camera frames, made once; tests work on copies."""
    out = tmp_path_factory.mktemp("camera_set")
    simulate_recordings(out, **_kwargs())
    return out


@pytest.fixture
def data_set(camera_set: Path, tmp_path: Path) -> Path:
    out = tmp_path / "set"
    shutil.copytree(camera_set, out)
    return out


def _names() -> list[str]:
    return [recording_name("flat_test", 4, i) for i in (0, 1)]


def _snapshot(folder: Path) -> dict[str, int]:
    return {
        str(p.relative_to(folder)): p.stat().st_mtime_ns for p in folder.rglob("*") if p.is_file()
    }


def _differing_keys(message: str, name: str) -> set[str]:
    """The config keys the conflict error lists for recording ``name``."""
    line = next(s for s in message.splitlines() if s.strip().startswith(f"{name}:"))
    listed = line.split("on disk -> this run: ", 1)[1]
    return {item.split(":", 1)[0].strip() for item in listed.split("; ")}


@pytest.mark.parametrize(
    ("changes", "keys"),
    [
        ({"duration_s": 12.0}, {"duration_s"}),
        ({"camera": False}, {"camera"}),
        ({"duration_s": 12.0, "camera": False}, {"duration_s", "camera"}),
        ({"driver": {"type": "random_goals", "goals": 4}}, {"driver.goals"}),
    ],
)
def test_rerun_with_another_config_stops_naming_recordings_and_keys(data_set, changes, keys):
    before = _snapshot(data_set)
    with pytest.raises(OutputConflictError) as err:
        simulate_recordings(data_set, **_kwargs(**changes))
    message = str(err.value)
    for name in _names():
        assert _differing_keys(message, name) == keys
    assert "overwrite" in message and "another folder" in message
    assert _snapshot(data_set) == before  # stopped before touching anything


def test_the_same_config_resumes_and_integral_floats_hash_alike(data_set, capsys):
    before = _snapshot(data_set)
    # 1 and 1.0, as Hydra gives `duration_s=1` and YAML `duration_s: 1.0`
    simulate_recordings(data_set, **_kwargs(duration_s=1, summary=True))
    assert "(0 new, 2 already complete)" in capsys.readouterr().out
    assert _snapshot(data_set) == before
    meta = json.loads((data_set / _names()[0] / "recording.json").read_text())["meta"]
    generator = meta["generator"]
    assert generator["config"]["duration_s"] == 1.0 and generator["config"]["camera"] is True
    assert generator["config"]["index"] == 0 and generator["config"]["seed"] == 4
    assert generator["config"]["robot"]["name"] == "pioneer3at"
    assert generator["trav_nets_version"] == trav_nets.__version__
    assert len(generator["config_sha1"]) == 40


def test_a_recording_without_a_stored_config_is_not_trusted(data_set):
    path = data_set / _names()[1] / "recording.json"
    rec = json.loads(path.read_text())
    del rec["meta"]["generator"]
    path.write_text(json.dumps(rec))
    with pytest.raises(OutputConflictError, match=rf"{_names()[1]}: .*no meta.generator") as err:
        simulate_recordings(data_set, **_kwargs())
    assert _names()[0] not in str(err.value)


def test_a_damaged_recording_is_not_complete_and_overwrite_redoes_only_it(data_set, tmp_path):
    damaged, intact = (data_set / n for n in reversed(_names()))
    original = tmp_path / "original"
    shutil.copytree(damaged, original)
    (damaged / "frames" / "rgb" / "000002.png").unlink()
    with pytest.raises(OutputConflictError) as err:
        simulate_recordings(data_set, **_kwargs())
    message = str(err.value)
    assert f"{damaged.name}: damaged" in message and "frames/rgb/000002.png missing" in message
    assert intact.name not in message
    intact_before = _snapshot(intact)
    (data_set / "notes").mkdir()  # not this run's: never touched
    (data_set / "notes" / "a.txt").write_text("keep")

    simulate_recordings(data_set, **_kwargs(overwrite=True))
    assert validate_recording(damaged) == []
    # redone from the same seed: the same frame and stream bytes as before the damage
    rgb = "frames/rgb/000002.png"
    assert filecmp.cmp(damaged / rgb, original / rgb, shallow=False)
    for f in (original / "streams").iterdir():
        assert filecmp.cmp(f, damaged / "streams" / f.name, shallow=False), f.name
    assert _snapshot(intact) == intact_before
    assert (data_set / "notes" / "a.txt").read_text() == "keep"


def test_overwrite_replaces_the_recordings_of_another_config(data_set):
    outside = data_set / recording_name("flat_test", 4, 7)  # not requested by this run
    shutil.copytree(data_set / _names()[0], outside)
    outside_before = _snapshot(outside)
    simulate_recordings(data_set, **_kwargs(duration_s=2.0, camera=False, overwrite=True))
    for name in _names():
        rec = json.loads((data_set / name / "recording.json").read_text())
        assert rec["meta"]["duration_budget_s"] == 2.0
        assert rec["frames"]["count"] == 0 and not (data_set / name / "frames").exists()
        assert validate_recording(data_set / name) == []
    assert _snapshot(outside) == outside_before
    assert not [p.name for p in data_set.iterdir() if p.name.startswith(".")]


def test_a_folder_that_is_not_a_recording_stops_the_run(tmp_path):
    (tmp_path / _names()[0]).mkdir()
    with pytest.raises(OutputConflictError, match=rf"{_names()[0]}: not a recording"):
        simulate_recordings(tmp_path, **_kwargs(camera=False))


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_stale_temporary_folders_are_removed_and_live_ones_kept(tmp_path, caplog):
    host = socket.gethostname()
    dead = tmp_path / f".tmp-{_names()[0]}-{_dead_pid()}@{host}"
    live = tmp_path / f".tmp-{_names()[1]}-{os.getpid()}@{host}"  # this process: alive
    remote = tmp_path / f".tmp-{_names()[1]}-{_dead_pid()}@not-{host}"
    old = tmp_path / f".old-{_names()[1]}-{_dead_pid()}@{host}"
    for folder in (dead, live, remote, old):
        (folder / "streams").mkdir(parents=True)
    (dead / "streams" / "imu.csv").write_bytes(b"x" * 2_500_000)
    (old / "recording.json").write_bytes(b"x" * 1_000_000)
    with caplog.at_level(logging.WARNING, logger="trav_nets.sim"):
        simulate_recordings(tmp_path, **_kwargs(recordings=0))
    assert not dead.exists() and not old.exists()
    assert live.is_dir() and remote.is_dir()
    text = caplog.text
    assert "removed 2 stale temporary folder(s) (3.5 MB)" in text
    assert "kept 2 temporary folder(s)" in text and live.name in text and remote.name in text


def _children(pid: int) -> list[int]:
    """Processes whose parent is ``pid`` (from /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rpartition(")")[2].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_a_killed_run_leaves_no_workers_and_the_rerun_completes(tmp_path, caplog):
    out = tmp_path / "set"
    world = _world()
    code = (
        "from trav_nets.sim import simulate_recordings\n"
        f"simulate_recordings({str(out)!r}, recordings=2, seed=4, world={world!r}, "
        "robot='pioneer3at', driver={'type': 'random_goals', 'goals': 1000}, "
        "duration_s=600.0, camera=False, workers=2, progress=False)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", code], env=ENV, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while len(list(out.glob(".tmp-*"))) < 2:  # both workers are writing
            assert parent.poll() is None, parent.stderr.read().decode()[-2000:]
            assert time.monotonic() < deadline, "the workers never started writing"
            time.sleep(0.05)
        workers = _children(parent.pid)
        assert len(workers) >= 2
        parent.send_signal(signal.SIGKILL)
        parent.wait()
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
    deadline = time.monotonic() + 10
    while any(_running(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [p for p in workers if _running(p)], "workers outlived their killed parent"

    stale = list(out.glob(".tmp-*"))
    assert len(stale) == 2
    with caplog.at_level(logging.WARNING, logger="trav_nets.sim"):
        paths = simulate_recordings(out, **_kwargs(camera=False))
    assert "removed 2 stale temporary folder(s)" in caplog.text
    assert not list(out.glob(".tmp-*"))
    assert sorted(p.name for p in out.iterdir()) == _names() == [p.name for p in paths]
    for p in paths:
        assert validate_recording(p) == []


def test_bad_arguments_are_named(tmp_path):
    with pytest.raises(SimulateArgumentError, match=r"recordings='abc': expected an integer >= 0"):
        simulate_recordings(tmp_path, **_kwargs(recordings="abc"))
    afile = tmp_path / "afile"
    afile.write_text("")
    with pytest.raises(SimulateArgumentError, match=rf"{afile} is a file, not a folder"):
        simulate_recordings(afile / "sub", **_kwargs())
    assert afile.read_text() == ""
