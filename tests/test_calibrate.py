"""``trav-nets calibrate speed``: the speed normalisation fitted from a robot's own recordings.

The recordings are hand-made (no simulation): one terrain (``meta.terrain``), a constant
speed per recording (the ``motors`` stream's wheel speeds) and a vertical specific force of
``g + (A / 2) cos(2 pi 10 t)`` at 100 Hz with ``A = a speed^b``. Ten samples a period, so every
1.7 s window holds the cosine's peak and trough: its amplitude distance is A exactly and its
band power (A / 2)^2 / 2 within the 1-30 Hz band, the law ``a^2 / 8 speed^(2b)``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from trav_nets.cli import main
from trav_nets.data_modules.vibration import fit_speed_normalisation, load_speed_normalisation
from trav_nets.recordings import RecordingWriter

RATE_HZ = 100.0
A, B = 20.0, 1.3  # amplitude distance = A speed^B, m/s^2
SPEEDS = (0.1, 0.2, 0.3, 0.45, 0.6)
ROBOT = "calbot"


def _recording(out: Path, name: str, speed: float, robot: str = ROBOT, terrain="gravel") -> Path:
    """4 s on ``terrain`` at ``speed`` (two 1.7 s windows), vibration of the module's law."""
    t = np.arange(int(4.0 * RATE_HZ)) / RATE_HZ
    acc = np.zeros((t.size, 3))
    acc[:, 2] = 9.81 + 0.5 * A * speed**B * np.cos(2 * np.pi * 10.0 * t)
    tm = np.arange(41) / 10.0
    with RecordingWriter(
        out, name, robot={"name": robot, "wheel_radius_m": 0.1, "track_m": 0.4},
        source="borealtc", meta={"terrain": terrain}, created_utc="2026-01-01T00:00:00Z",
    ) as w:  # fmt: skip
        w.set_calibration(imu={"T_base_imu": np.eye(4), "rate_hz": RATE_HZ}, gravity_m_s2=9.81)
        w.add_stream("imu", t, np.column_stack([acc, np.zeros((t.size, 3))]), rate_hz=RATE_HZ)
        motors = np.column_stack([np.full((tm.size, 2), 3.0), np.full((tm.size, 2), speed)])
        w.add_stream("motors", tm, motors, rate_hz=None)
    return out / name


@pytest.fixture
def drives(tmp_path) -> Path:
    out = tmp_path / "drives"
    for i, v in enumerate(SPEEDS):
        _recording(out, f"gravel-{i:02d}", v)
    return out


@pytest.fixture
def user_conf(tmp_path, monkeypatch) -> Path:
    """A user's config folder with the robot, on TRAV_NETS_CONFIG_PATH."""
    conf = tmp_path / "my_conf"
    (conf / "robot").mkdir(parents=True)
    (conf / "robot" / f"{ROBOT}.yaml").write_text(f"name: {ROBOT}\nwheel_radius_m: 0.1\n")
    monkeypatch.setenv("TRAV_NETS_CONFIG_PATH", str(conf))
    return conf


def test_recordings_of_a_known_power_law_give_back_a_and_b(drives):
    norm = fit_speed_normalisation(sorted(drives.iterdir()), robot=ROBOT)
    amp, band = norm.fits["amplitude_distance"], norm.fits["band_power"]
    assert norm.terrain_class == "gravel" and norm.cost == "amplitude_distance"
    assert amp.a == pytest.approx(A, rel=1e-6) and amp.b == pytest.approx(B, rel=1e-6)
    assert amp.n_used == 2 * len(SPEEDS) and amp.rms_log_residual < 1e-6
    # band power of a cosine of amplitude A/2 at 10 Hz: (A/2)^2 / 2 = A^2 / 8 per speed^(2b);
    # Welch's Hann window spreads it over the bins around 10 Hz, all inside 1-30 Hz
    assert band.b == pytest.approx(2 * B, rel=1e-3)
    assert band.a == pytest.approx(A**2 / 8, rel=0.02)
    assert norm.speed_range_m_s["amplitude_distance"] == pytest.approx((SPEEDS[0], SPEEDS[-1]))
    # the reference speed: the median of the fitted windows' speeds
    assert amp.reference_speed_m_s == pytest.approx(np.median(SPEEDS))


def test_the_command_writes_to_the_users_folder_what_load_speed_normalisation_reads(
    drives, user_conf, capsys
):
    assert main(["calibrate", "speed", str(drives), "--robot", ROBOT]) == 0
    path = user_conf / "vibration" / f"{ROBOT}.yaml"
    assert f"wrote {path}" in capsys.readouterr().out
    loaded = load_speed_normalisation(path)
    assert load_speed_normalisation(ROBOT).path == path  # found by name on the config path
    fitted = fit_speed_normalisation(sorted(drives.iterdir()), robot=ROBOT)
    assert loaded.fits == fitted.fits and loaded.speed_range_m_s == fitted.speed_range_m_s
    assert (loaded.robot, loaded.terrain_class, loaded.window_s) == (ROBOT, "gravel", 1.7)
    assert loaded.command == f"trav-nets calibrate speed {drives} --robot {ROBOT}"
    assert not list(path.parent.glob(".tmp-*"))  # written through a temporary file


def test_out_writes_elsewhere_and_an_existing_file_needs_overwrite(drives, user_conf, capsys):
    out = drives.parent / "elsewhere" / "norm.yaml"
    assert main(["calibrate", "speed", str(drives), "--robot", ROBOT, "--out", str(out)]) == 0
    assert load_speed_normalisation(out).fits["amplitude_distance"].b == pytest.approx(B)
    assert not (user_conf / "vibration").exists()
    before = out.read_text()
    assert main(["calibrate", "speed", str(drives), "--robot", ROBOT, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"trav_nets calibrate speed: --out '{out}' exists; give --overwrite to replace it"
    ]
    assert out.read_text() == before
    more = drives.parent / "more"  # a second folder: one more drive at 0.75 m/s
    _recording(more, "gravel-fast", 0.75)
    argv = ["calibrate", "speed", str(drives), str(more), "--robot", ROBOT, "--out", str(out)]
    assert main([*argv, "--overwrite", "--reference-speed", "0.4"]) == 0
    fit = load_speed_normalisation(out).fit
    assert fit.reference_speed_m_s == 0.4 and fit.n_used == 2 * len(SPEEDS) + 2
    assert (fit.a, fit.b) == (pytest.approx(A), pytest.approx(B))


def test_no_recordings_unknown_robot_or_another_robots_drives_name_the_argument(
    tmp_path, drives, user_conf, capsys
):
    def error(*argv: str) -> str:
        assert main(["calibrate", "speed", *argv]) == 2
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1, lines
        return lines[0]

    (tmp_path / "empty").mkdir()
    assert "RECORDINGS" in error(str(tmp_path / "empty"), "--robot", ROBOT)
    assert "no recordings" in error(str(tmp_path / "empty"), "--robot", ROBOT)
    assert "RECORDINGS" in error(str(tmp_path / "missing"), "--robot", ROBOT)
    msg = error(str(drives), "--robot", "nobot")
    assert "--robot 'nobot'" in msg and "pioneer3at" in msg and ROBOT in msg
    _recording(drives, "husky-00", 0.3, robot="husky")
    msg = error(str(drives), "--robot", ROBOT)
    assert "--robot calbot" in msg and "'husky-00'" in msg and "'husky'" in msg
    assert not (user_conf / "vibration").exists()


def test_several_classes_need_one_named_and_too_slow_drives_are_refused(
    tmp_path, user_conf, capsys
):
    out = tmp_path / "mixed"
    _recording(out, "a", 0.2)
    _recording(out, "b", 0.4, terrain="asphalt")
    assert main(["calibrate", "speed", str(out), "--robot", ROBOT]) == 2
    assert "['asphalt', 'gravel']; name one" in capsys.readouterr().err
    # one class at one speed: no law to fit
    argv = ["calibrate", "speed", str(out), "--robot", ROBOT, "--terrain-class", "gravel"]
    assert main(argv) == 2
    assert "different speeds" in capsys.readouterr().err
    assert not (user_conf / "vibration").exists()


def test_without_a_user_folder_or_for_a_robot_of_ours_the_default_target_is_refused(
    drives, monkeypatch, capsys
):
    """The package's conf/ is never the default target; a user's file named as one of ours
    would be refused on the config path, so that needs --out too."""
    monkeypatch.delenv("TRAV_NETS_CONFIG_PATH", raising=False)
    assert main(["calibrate", "speed", str(drives), "--robot", "pioneer3at"]) == 2
    assert "--out: not given and TRAV_NETS_CONFIG_PATH names no config folder" in (
        capsys.readouterr().err
    )
    conf = drives.parent / "conf_user"
    conf.mkdir()
    monkeypatch.setenv("TRAV_NETS_CONFIG_PATH", str(conf))
    assert main(["calibrate", "speed", str(drives), "--robot", "pioneer3at"]) == 2
    assert "--robot pioneer3at: trav_nets has its own" in capsys.readouterr().err
    assert not (conf / "vibration").exists()
