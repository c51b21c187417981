"""Welch PSD, sim-vs-real spectra at matched speed, ``python -m trav_nets spectra``, and the
measured speed normalisation (conf/vibration/pioneer3at.yaml)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.signal
import torch

from trav_nets.__main__ import main
from trav_nets.data_modules.vibration import (
    load_speed_normalisation,
    speed_normalisation_path,
)
from trav_nets.eval.spectra import class_spectra, matched_speed_band
from trav_nets.features import psd_band_rms, welch_psd
from trav_nets.labels import VibrationWindows, speed_normalised_cost
from trav_nets.recordings import RecordingWriter

G = 9.81


@pytest.mark.parametrize("t, m", [(170, 64), (170, 32), (200, 50), (64, 64), (101, 17)])
def test_welch_psd_matches_scipy_welch_on_random_signals(t, m):
    x = np.random.default_rng(t + m).normal(size=(5, t)) + 3.0
    f, p = welch_psd(torch.from_numpy(x), 100.0, m)
    f_ref, p_ref = scipy.signal.welch(x, fs=100.0, nperseg=m)
    np.testing.assert_allclose(f, f_ref)
    np.testing.assert_allclose(p.numpy(), p_ref, rtol=1e-10, atol=1e-14)


def test_a_sine_integrates_to_its_mean_square_over_its_peak():
    rate, a, f0 = 100.0, 1.7, 12.5  # on a bin of 64-sample segments (1.5625 Hz)
    t = np.arange(170) / rate
    x = a * np.sin(2 * np.pi * f0 * t + 0.3)
    f, p = welch_psd(torch.from_numpy(x[None]), rate, 64)
    assert psd_band_rms(f, p, (f0 - 3.5, f0 + 3.5))[0] ** 2 == pytest.approx(a**2 / 2, rel=1e-6)
    assert psd_band_rms(f, p, (30.0, 50.0))[0] < 1e-6 * a


def _windows(speeds, labels, rate=100.0, t=170):
    n = len(speeds)
    x = np.random.default_rng(0).normal(size=(n, 1, t)).astype(np.float32)
    return VibrationWindows(
        windows=x,
        channels=("a_vertical",),
        units=("m/s^2",),
        rate_hz=rate,
        window_s=t / rate,
        class_names=("a", "b"),
        labels=np.asarray(labels),
        recording=np.zeros(n, dtype=np.int64),
        recording_names=("r",),
        motion_sources=("pose",),
        t_start=np.arange(n) * 1.7,
        speed_m_s=np.asarray(speeds, dtype=np.float64),
        yaw_rate_rad_s=np.zeros(n),
    )


def test_speed_matching_keeps_the_band_and_counts_the_rest():
    w = _windows([0.1, 0.2, 0.3, np.nan, 0.25, 0.6, 0.22], [0, 0, 1, 1, 1, 0, 0])
    s = class_spectra(w, (0.2, 0.3), source="x")
    assert s.counts == {"in_band": 4, "outside_band": 2, "no_speed": 1}
    assert s.windows == {"a": 2, "b": 2}
    _, p = welch_psd(torch.from_numpy(w.windows[:, 0].astype(np.float64)), 100.0, 64)
    np.testing.assert_allclose(s.psd["a"], p.numpy()[[1, 6]].mean(axis=0), rtol=1e-12)
    assert s.mean_speed_m_s["b"] == pytest.approx(0.275)
    # median of the moving windows (0.02 is standing still), +- 0.1
    assert matched_speed_band(np.array([0.02, 0.3, np.nan, 0.5, 0.4])) == pytest.approx((0.3, 0.5))
    with pytest.raises(ValueError, match="none of 2 windows"):
        matched_speed_band(np.array([np.nan, 0.0]))


# ---------------------------------------------------------------- the command


def _recording(out: Path, name: str, terrain: str, amp: float, hz: float, speed=0.3, imu=True):
    rate = 100.0
    t = (np.arange(1000) + 0.5) / rate
    z = np.zeros_like(t)
    az = G + amp * np.sin(2 * np.pi * hz * t)
    t_m = np.arange(0.0, 10.01, 0.15)
    v = np.full_like(t_m, speed)
    motors = np.column_stack([1.0 + 0 * t_m, 1.0 + 0 * t_m, v, v])
    with RecordingWriter(
        out,
        name,
        robot={"name": "testbot"},
        source="sim",
        meta={"terrain": terrain},
        created_utc="2026-01-01T00:00:00Z",
    ) as w:
        w.set_calibration(imu={"T_base_imu": np.eye(4), "rate_hz": rate}, gravity_m_s2=G)
        if imu:
            w.add_stream("imu", t, np.column_stack([z, z, az, z, z, z]))
        w.add_stream("motors", t_m, motors)


def test_spectra_command_writes_the_png_and_a_tensorboard_event_file(tmp_path, capsys):
    sim, real, out = tmp_path / "sim", tmp_path / "real", tmp_path / "out"
    _recording(sim, "s0", "gravel", 2.0, 20.0)
    _recording(sim, "s1", "road", 0.5, 20.0, speed=0.9)  # outside the matched band
    _recording(sim, "s2", "road", 0.5, 20.0)
    _recording(real, "r0", "ASPHALT", 1.0, 5.0)
    assert main(["spectra", "--sim", str(sim), "--real", str(real), "--out", str(out)]) == 0
    assert (out / "spectra.png").stat().st_size > 10_000
    assert list((out / "tensorboard").glob("events.out.tfevents.*"))
    table = (out / "spectra.md").read_text()
    # a sine of amplitude A has RMS A / sqrt(2) in the band holding it, ~0 elsewhere (leakage)
    rows = {tuple(r.split(" | ")[:2]): r.strip(" |").split(" | ")[2:] for r in table.splitlines()}
    assert rows[("| sim", "gravel")][:2] == ["5", "0.30"]
    np.testing.assert_allclose(
        [float(v) for v in rows[("| sim", "gravel")][2:]], [0, 2 / np.sqrt(2), 0], atol=0.02
    )
    np.testing.assert_allclose(
        [float(v) for v in rows[("| real", "ASPHALT")][2:]], [1 / np.sqrt(2), 0, 0], atol=0.02
    )
    assert "'in_band': 10, 'outside_band': 5" in table


def test_spectra_command_names_a_folder_without_imu_recordings(tmp_path, capsys):
    real, empty = tmp_path / "real", tmp_path / "no_imu"
    _recording(real, "r0", "ASPHALT", 1.0, 5.0)
    _recording(empty, "m0", "ASPHALT", 1.0, 5.0, imu=False)
    rc = main(["spectra", "--sim", str(empty), "--real", str(real), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2
    assert (
        "trav_nets spectra: --sim" in err
        and str(empty) in err
        and "no recordings with an 'imu'" in err
    )


# ---------------------------------------------------------------- the speed normalisation


def test_the_stored_speed_normalisation_loads():
    norm = load_speed_normalisation("pioneer3at")
    assert norm.path == speed_normalisation_path("pioneer3at")
    assert norm.terrain_class == "gravel" and norm.cost in norm.fits
    assert set(norm.fits) == {"amplitude_distance", "band_power"}
    for kind, fit in norm.fits.items():
        assert fit.a > 0 and 0.5 < fit.b < 4, kind
        lo, hi = norm.speed_range_m_s[kind]
        assert lo < fit.reference_speed_m_s < hi
    assert "vibration_speed_fit.py" in norm.command


def test_a_missing_or_malformed_normalisation_file_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="nobot.yaml.*robots with one: .*pioneer3at"):
        load_speed_normalisation("nobot")
    good = speed_normalisation_path("pioneer3at").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(good.replace("    b: ", "    bee: ", 1))
    with pytest.raises(ValueError, match=r"bad.yaml: fits.amplitude_distance: missing key 'b'"):
        load_speed_normalisation(bad)
    bad.write_text(good.replace("cost: amplitude_distance", "cost: loudness"))
    with pytest.raises(ValueError, match="bad.yaml: 'cost' is 'loudness'"):
        load_speed_normalisation(bad)
    bad.write_text("fits: [")
    with pytest.raises(ValueError, match="bad.yaml: not valid YAML"):
        load_speed_normalisation(bad)


def test_the_stored_normalisation_flattens_synthetic_costs_of_its_law():
    norm = load_speed_normalisation("pioneer3at")
    speed = np.repeat([0.15, 0.3, 0.6], 50)
    noise = np.exp(np.random.default_rng(0).normal(0, 0.2, speed.size))
    for fit in norm.fits.values():
        normed = speed_normalised_cost(fit.predict(speed) * noise, speed, fit)
        med = [np.median(normed[speed == v]) for v in (0.15, 0.3, 0.6)]
        assert max(med) / min(med) < 1.15
        assert np.median(normed) == pytest.approx(fit.predict(fit.reference_speed_m_s), rel=0.1)


def test_the_stored_normalisation_flattens_gravel_costs_on_a_short_simulation(tmp_path):
    """Gravel at 0.3 and 0.6 m/s commanded (20 s each, no camera, ~10 s): the raw cost of
    the faster drive is well above the slower one's; the normalised costs much closer."""
    from trav_nets.configs import conf_dir, load_yaml
    from trav_nets.data_modules.vibration import vibration_windows
    from trav_nets.features import vibration_cost
    from trav_nets.sim import load_world_config, simulate_recordings
    from trav_nets.sim.drivers import driver_defaults

    norm = load_speed_normalisation("pioneer3at")
    physics = load_yaml(conf_dir() / "simulate.yaml")["physics"]
    world = load_world_config("gravel_field")
    medians = {}
    for i, v in enumerate((0.3, 0.6)):
        paths = simulate_recordings(
            tmp_path / f"v{v}",
            recordings=1,
            seed=10 + i,
            world=world,
            robot="pioneer3at",
            driver={**driver_defaults("random_goals"), "speed_m_s": v},
            duration_s=20.0,
            camera=False,
            physics=physics,
            progress=False,
            summary=False,
        )
        w = vibration_windows(paths, channels=("a_vertical",))
        x = torch.from_numpy(w.channel("a_vertical").astype(np.float64))
        for kind, fit in norm.fits.items():
            cost = vibration_cost(x, w.rate_hz, kind).numpy()
            normed = speed_normalised_cost(cost, w.speed_m_s, fit)
            medians[kind, v] = (np.median(cost), np.nanmedian(normed))
    for kind in norm.fits:
        (raw_slow, n_slow), (raw_fast, n_fast) = medians[kind, 0.3], medians[kind, 0.6]
        assert raw_fast / raw_slow > 1.8, (kind, medians)
        # at least half of the log speed dependence is gone (band power: measured 3.6x -> 2.1x)
        assert abs(np.log(n_fast / n_slow)) < 0.6 * np.log(raw_fast / raw_slow), (kind, medians)
    (_, n_slow), (_, n_fast) = medians[norm.cost, 0.3], medians[norm.cost, 0.6]
    assert 1 / 1.7 < n_fast / n_slow < 1.7, medians  # the configured cost: measured 1.6x
