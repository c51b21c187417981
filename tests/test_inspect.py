"""Vertical-acceleration statistics (hand-built IMU signals) and the inspect / CLI commands."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from _recording_factory import AMPLITUDE, TEST_ROBOT, G, make_recording
from trav_nets.__main__ import main
from trav_nets.cli import HYDRA_COMMANDS
from trav_nets.geometry import quat_multiply, quat_to_matrix, yaw_to_quat
from trav_nets.recordings import RecordingWriter, open_recording
from trav_nets.recordings.format import read_stream_csv, write_stream_csv
from trav_nets.recordings.stats import (
    accel_z_by_class,
    base_speed,
    group_stats,
    vertical_acceleration,
)


def _axis_quat(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])


TILT = quat_multiply(
    _axis_quat([1, 0, 0], 0.4), _axis_quat([0, 1, 0], -0.3)
)  # roll 0.4, pitch -0.3
# IMU mounted rotated 90 deg about z and upside down
R_BASE_IMU = quat_to_matrix(_axis_quat([0, 0, 1], np.pi / 2)) @ quat_to_matrix(
    _axis_quat([1, 0, 0], np.pi)
)


def test_static_tilted_imu_reads_zero():
    q = quat_multiply(yaw_to_quat(1.0), TILT)
    R_world_imu = quat_to_matrix(q) @ R_BASE_IMU
    f_imu = R_world_imu.T @ np.array([0.0, 0.0, G])  # specific force at rest: +g up, in imu axes
    t = np.linspace(0.0, 1.0, 11)
    acc = np.tile(f_imu, (11, 1))
    pose_t = np.array([0.0, 1.0])
    az = vertical_acceleration(t, acc, pose_t, np.zeros((2, 3)), np.stack([q, q]), R_BASE_IMU, G)
    assert np.allclose(az, 0.0, atol=1e-12)
    assert abs(f_imu[2]) < G - 1.0  # the raw z reading is far from g: the rotation matters
    # ignoring the mount gives a wrong answer, so the test can fail
    wrong = vertical_acceleration(t, acc, pose_t, np.zeros((2, 3)), np.stack([q, q]), np.eye(3), G)
    assert np.max(np.abs(wrong)) > 1.0


def test_known_oscillation_on_turning_tilted_robot():
    amp, freq = 1.5, 4.0
    t_imu = (np.arange(1000) + 0.5) / 200.0  # 5 s at 200 Hz: 20 full periods
    pose_t = np.linspace(0.0, 5.0, 51)  # 10 Hz poses: slerp between them must be exact here
    yaw = lambda t: 0.7 * t  # noqa: E731
    pose_q = quat_multiply(yaw_to_quat(yaw(pose_t)), np.tile(TILT, (51, 1)))
    q_imu = quat_multiply(yaw_to_quat(yaw(t_imu)), np.tile(TILT, (1000, 1)))
    a_vert = amp * np.sin(2 * np.pi * freq * t_imu)
    a_world = np.column_stack(
        [np.full(1000, 3.0), np.full(1000, -2.0), G + a_vert]
    )  # + horizontal accel
    R = quat_to_matrix(q_imu) @ R_BASE_IMU
    f_imu = np.einsum("nji,nj->ni", R, a_world)  # R^T a
    az = vertical_acceleration(t_imu, f_imu, pose_t, np.zeros((51, 3)), pose_q, R_BASE_IMU, G)
    assert np.allclose(az, a_vert, atol=1e-9)
    assert az.std() == pytest.approx(amp / np.sqrt(2), rel=1e-9)
    # samples outside the pose stream are NaN, not extrapolated
    out = vertical_acceleration(
        np.array([6.0]), f_imu[:1], pose_t, np.zeros((51, 3)), pose_q, R_BASE_IMU, G
    )
    assert np.isnan(out[0])


def test_base_speed_and_group_stats():
    t = np.linspace(0, 2, 21)
    xyz = np.column_stack([0.3 * t, 0.4 * t, np.zeros_like(t)])
    assert np.allclose(base_speed(t, xyz, np.array([0.55, 1.5])), 0.5)
    assert np.isnan(base_speed(t, xyz, np.array([3.0]))[0])
    bounce = np.column_stack([np.zeros((21, 2)), np.sin(5 * t)])  # settling in place is not driving
    assert np.allclose(base_speed(t, bounce, t), 0.0)
    stats = group_stats(
        np.array([1.0, 3.0, 10.0, np.nan, 7.0]), np.array([0, 0, 1, 1, -1]), {0: "a"}, 0.1
    )
    assert stats == {
        "a": {"mean": 2.0, "std": 1.0, "seconds": pytest.approx(0.2), "samples": 2},
        "1": {"mean": 10.0, "std": 0.0, "seconds": pytest.approx(0.1), "samples": 1},
    }


def test_accel_z_by_class_on_synthetic_drive(tmp_path: Path):
    stats = accel_z_by_class(open_recording(make_recording(tmp_path)))
    assert list(stats) == ["grass", "gravel"]
    for name, cls, n in (("grass", 0, 190), ("gravel", 1, 210)):
        s = stats[name]
        assert s["samples"] == n and s["seconds"] == pytest.approx(n / 100)
        assert s["mean"] == pytest.approx(0.0, abs=1e-12)
        assert s["std"] == pytest.approx(AMPLITUDE[cls] / np.sqrt(2), rel=1e-12)


def test_accel_z_by_class_ignores_standing_still(tmp_path: Path):
    """Robot stands 1 s shaking hard (amplitude 5), then drives 2 s on one class (amplitude 1)."""
    t_pose = np.linspace(0.0, 3.0, 301)
    x = np.where(t_pose < 1.0, 0.0, 0.5 * (t_pose - 1.0))
    pose = np.column_stack([x, np.zeros((301, 2)), np.ones(301), np.zeros((301, 3))])
    t_imu = (np.arange(300) + 0.5) / 100
    amp = np.where(t_imu < 1.0, 5.0, 1.0)
    acc = np.column_stack(
        [np.zeros((300, 2)), G + amp * np.sin(2 * np.pi * 10 * t_imu), np.zeros((300, 3))]
    )
    with RecordingWriter(tmp_path, "still", robot=TEST_ROBOT) as w:
        w.set_calibration(imu={}, gravity_m_s2=G)
        w.add_stream("pose", t_pose, pose)
        w.add_stream("imu", t_imu, acc)
        w.set_truth(
            heights=np.zeros((5, 5)), heights_macro=np.zeros((5, 5)), class_map=np.full((5, 5), 3),
            obstacle_map=np.zeros((5, 5)), resolution_m=1.0, origin_xy=(-1.0, -2.0), classes={3: "sand"},
        )  # fmt: skip
    rec = open_recording(tmp_path / "still")
    s = accel_z_by_class(rec)["sand"]
    assert s["seconds"] == pytest.approx(2.0, abs=0.02)
    assert s["std"] == pytest.approx(1 / np.sqrt(2), rel=0.02)
    everything = accel_z_by_class(rec, min_speed_m_s=-1.0)["sand"]
    assert everything["samples"] == 300 and everything["std"] > 2.0


# ---------------------------------------------------------------- command line
def test_inspect_json(tmp_path: Path, capsys):
    make_recording(tmp_path, "r0000")
    make_recording(tmp_path, "r0001", n_frames=0, with_truth=False)
    assert main(["inspect", str(tmp_path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [o["name"] for o in out] == ["r0000", "r0001"]
    a = out[0]
    assert a["duration_s"] == pytest.approx(4.0) and a["frames"] == 4 and a["outcome"] == "stuck"
    assert a["streams"]["imu"] == {
        "count": 400,
        "rate_hz": pytest.approx(100.0),
        "nominal_rate_hz": 100.0,
    }
    assert a["streams"]["pose"]["count"] == 201
    assert set(a["accel_z_by_class"]) == {"grass", "gravel"}
    assert set(a["accel_z_by_class"]["grass"]) >= {"mean", "std", "seconds"}
    assert out[1]["accel_z_by_class"] == {} and out[1]["frames"] == 0


def test_inspect_reports_strays_and_invalid(tmp_path: Path, capsys):
    rec = make_recording(tmp_path, "r0000", n_frames=0)
    (tmp_path / "notes").mkdir()
    header, data = read_stream_csv(rec / "streams" / "imu.csv", "imu")
    data[3, 3] = np.nan
    write_stream_csv(rec / "streams" / "imu.csv", data[:, 0], data[:, 1:], header[1:])
    assert main(["inspect", str(tmp_path)]) == 1
    captured = capsys.readouterr()
    assert "notes: not a recording" in captured.err
    assert "PROBLEM: recording 'r0000': stream 'imu': 1 sample(s) with NaN/inf" in captured.out
    assert (
        "grass" in captured.out
    )  # the NaN sample is left out of the statistics, the rest is shown
    assert main(["validate", str(rec)]) == 1
    assert main(["repair", str(rec)]) == 0
    assert (
        "imu: removed 1 NaN/inf and 0 non-increasing sample(s), kept 399" in capsys.readouterr().out
    )
    assert main(["validate", str(rec)]) == 0


def test_cli_bag_round_trip(tmp_path: Path, capsys):
    rec = make_recording(tmp_path / "recs")
    (tmp_path / "conf" / "robot").mkdir(parents=True)
    (tmp_path / "conf" / "robot" / "testbot.yaml").write_text(
        json.dumps(TEST_ROBOT)
    )  # JSON is YAML
    assert main(["bag", "export", str(rec), str(tmp_path / "d.mcap")]) == 0
    argv = [
        "bag",
        "import",
        str(tmp_path / "d.mcap"),
        str(tmp_path / "back"),
        "robot=testbot",
        "--conf-dir",
        str(tmp_path / "conf"),
    ]
    assert main(argv) == 0
    assert np.array_equal(
        open_recording(tmp_path / "back" / "r0000").stream("imu").values,
        open_recording(rec).stream("imu").values,
    )
    assert main(argv) == 2  # exists
    assert "already exists" in capsys.readouterr().err
    assert (
        main(
            [
                "bag",
                "import",
                str(tmp_path / "d.mcap"),
                str(tmp_path / "b2"),
                "robot=nobot",
                "--conf-dir",
                str(tmp_path / "conf"),
            ]
        )
        == 2
    )
    assert (
        "no robot config named 'nobot'" in (err := capsys.readouterr().err)
        and "available: ['testbot']" in err
    )


# Every command and the arguments its usage must name (docs/recordings.md, "Command line").
COMMAND_ARGUMENTS = {
    ("bag", "export"): ["recording", "out", "--storage", "--topic", "--overwrite", "--compress-rgb"],
    ("bag", "import"): ["bag", "out_dir", "robot=<name>", "--conf-dir", "--name", "--topic", "--overwrite", "--repair"],
    ("import", "borealtc"): ["src_dir", "out_dir", "--overwrite", "--repair"],
    ("inspect",): ["path", "--json", "--min-speed"],
    ("validate",): ["path", "--decode-frames"],
    ("repair",): ["recording", "--stream", "--max-removed-fraction", "--dry-run"],
    ("spectra",): ["--sim", "--real", "--out", "--half-width", "--speed-band", "--segment-samples", "--window-s"],
    ("experts",): ["runs", "--out", "--formats"],
    ("table", "runs"): ["folder", "--by", "--metric"],
    ("table", "heightmap"): ["dirs"],
    ("table", "patches"): ["dirs", "--paired-with"],
    ("table", "paired"): ["--a", "--b", "--method-a", "--method-b", "--lighting", "--purity", "--replicates", "--rng"],
    ("combine",): ["a", "b", "out", "--rule", "--name", "--method-a", "--method-b"],
    ("calibrate", "speed"): ["recordings", "--robot", "--out", "--overwrite", "--terrain-class", "--cost", "--window-s", "--min-speed", "--reference-speed"],
}  # fmt: skip


def _help(*cmd: str) -> tuple[str, list[str]]:
    """(usage text, the sub-commands it lists) of ``python -m trav_nets <cmd> --help``."""
    run = subprocess.run(
        [sys.executable, "-m", "trav_nets", *cmd, "--help"], capture_output=True, text=True
    )
    assert run.returncode == 0 and run.stderr == "", (cmd, run.stderr)
    usage = run.stdout.split("\n\n")[0]
    assert usage.startswith(" ".join(["usage: trav-nets", *cmd])), usage
    if cmd in COMMAND_ARGUMENTS:  # a command's help says what it reads and writes
        assert re.search(r"\b[Rr]eads\b", run.stdout) and "writes" in run.stdout.lower(), cmd
    listed = re.search(r"\{([a-z,]+)\}", usage)
    return usage, listed.group(1).split(",") if listed else []


def test_module_help_lists_commands_that_run():
    _, top = _help()
    assert top == [*HYDRA_COMMANDS, *dict.fromkeys(c[0] for c in COMMAND_ARGUMENTS)]
    for group in ("bag", "import", "table", "calibrate"):
        _, subs = _help(group)
        assert subs == [c[1] for c in COMMAND_ARGUMENTS if c[0] == group]
    for cmd, arguments in COMMAND_ARGUMENTS.items():
        usage, _ = _help(*cmd)
        words = set(re.findall(r"[\w=<>-]+", usage.replace("[", " ").replace("]", " ")))
        missing = [a for a in arguments if a not in words]
        assert not missing, (cmd, missing, usage)


@pytest.mark.parametrize("job", HYDRA_COMMANDS)
def test_hydra_jobs_help_says_what_they_read_and_write(job):
    """``python -m trav_nets <job> --help`` is Hydra's help with the job's own header."""
    run = subprocess.run(
        [sys.executable, "-m", "trav_nets", job, "--help"], capture_output=True, text=True
    )
    assert run.returncode == 0, run.stderr[-2000:]
    header = run.stdout.split("\n")[0]
    assert header.startswith(f"trav-nets {job}: ") and f"conf/{job}.yaml" in header, header
    assert "== Config groups ==" in run.stdout or "Configuration groups" in run.stdout
