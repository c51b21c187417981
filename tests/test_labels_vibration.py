"""Vibration windows on hand-built recordings (known class changes under a known pose path,
known turning, a lower-rate stream with irregular timestamps, a second IMU rate), and the
speed normalisation of a vibration cost on synthetic data with a known power law."""

import logging
from pathlib import Path

import numpy as np
import pytest
import scipy.stats
import torch

from _recording_factory import make_recording
from trav_nets.data_modules.vibration import vibration_windows
from trav_nets.features import band_power, vibration_cost
from trav_nets.geometry import yaw_to_quat
from trav_nets.labels import (
    DROP_REASONS,
    RecordingSamples,
    VibrationWindows,
    fit_class_speed_normalisation,
    fit_speed_power_law,
    label_windows,
    speed_normalised_cost,
)
from trav_nets.labels.vibration import majority_class, windows_without_gap
from trav_nets.recordings import RecordingError, RecordingWriter, open_recording

G = 9.81
ROBOT = {"name": "testbot", "wheel_radius_m": 0.1, "track_m": 0.4}
AMPLITUDE = {"grass": 0.5, "gravel": 2.0, "sand": 1.0, "outside": 3.0}
TURN_RAD_S = np.pi / 4  # 6 s -> 8 s: a quarter turn in place


def write(out: Path, name: str, streams: dict, meta=None, truth=None) -> Path:
    """A recording of the given streams {name: (t, values)}; returns its folder."""
    with RecordingWriter(
        out, name, robot=ROBOT, source="sim", meta=meta or {}, created_utc="2026-01-01T00:00:00Z"
    ) as w:
        t_imu = streams["imu"][0] if "imu" in streams else np.arange(2) / 100.0
        rate_hz = (t_imu.size - 1) / (t_imu[-1] - t_imu[0])  # calibration says the imu's rate
        w.set_calibration(imu={"T_base_imu": np.eye(4), "rate_hz": rate_hz}, gravity_m_s2=G)
        for s, (t, v) in streams.items():
            w.add_stream(s, t, v)
        if truth is not None:
            w.set_truth(**truth)
    return out / name


# ---------------------------------------------------------------- the simulated drive
#
# pose at 50 Hz: x = 0.5 t along +x for t <= 6 s; a quarter turn in place at x = 3 m
# (6 -> 8 s, pi/4 rad/s); then 0.5 m/s north from (3, 0) to (3, 1) (8 -> 10 s).
# truth (0.1 m cells): grass (id 0) for x < 1.25 m, gravel (id 5) to x = 2.75 m, sand
# (id 3) beyond; the map ends at y = 0.45 m. IMU at t = (i + 0.5) / 100 s, i < 1000.
# With 1 s windows: w0, w1 grass; w2 half grass half gravel (x = 1.25 at t = 2.5 s);
# w3, w4 gravel; w5 half gravel half sand (t = 5.5 s); w6, w7 sand, turning; w8 sand
# (90 %, the robot leaves the map at t = 8.9 s); w9 off the map.


def pose_path(t):
    x = np.where(t <= 6, 0.5 * t, 3.0)
    y = np.where(t <= 8, 0.0, 0.5 * (t - 8))
    yaw = np.clip(t - 6, 0, 2) * TURN_RAD_S
    return x, y, yaw


def class_of(x, y):
    names = np.where(x < 1.25, "grass", np.where(x < 2.75, "gravel", "sand"))
    return np.where(y >= 0.45, "outside", names)


def drive_streams():
    t_pose = np.arange(0, 501) * 0.02
    x, y, yaw = pose_path(t_pose)
    z = np.zeros_like(t_pose)
    pose = np.column_stack([x, y, z, yaw_to_quat(yaw)])
    t_imu = (np.arange(1000) + 0.5) / 100
    xi, yi, _ = pose_path(t_imu)
    amp = np.vectorize(AMPLITUDE.get)(class_of(xi, yi))
    az = G + amp * np.sin(2 * np.pi * 10 * t_imu)
    wz = np.where((t_imu > 6) & (t_imu < 8), TURN_RAD_S, 0.0)
    zi = np.zeros_like(t_imu)
    imu = np.column_stack([zi + 0.01, zi - 0.02, az, zi, zi, wz])
    return {"pose": (t_pose, pose), "imu": (t_imu, imu)}


def drive_truth():
    res, origin = 0.1, (-1.0, -1.0)
    xs = origin[0] + np.arange(51) * res
    ys = origin[1] + np.arange(15) * res  # cell centres up to y = 0.4
    X, _ = np.meshgrid(xs, ys)
    class_map = np.where(X < 1.3 - 1e-9, 0, np.where(X < 2.8 - 1e-9, 5, 3)).astype(np.uint8)
    heights = np.zeros(class_map.shape, np.float32)
    return {
        "heights": heights,
        "heights_macro": heights,
        "class_map": class_map,
        "obstacle_map": np.zeros(class_map.shape, np.uint8),
        "resolution_m": res,
        "origin_xy": origin,
        "classes": {0: "grass", 3: "sand", 5: "gravel"},
    }


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    out = tmp_path_factory.mktemp("vib_drive")
    return open_recording(write(out, "drive", drive_streams(), truth=drive_truth()))


def test_truth_labels_follow_the_class_changes_under_the_pose_path(drive, caplog):
    with caplog.at_level(logging.INFO, logger="trav_nets.labels.vibration"):
        w = vibration_windows([drive], window_s=1.0)
    assert isinstance(w, VibrationWindows) and w.rate_hz == pytest.approx(100.0)
    assert w.window_s == pytest.approx(1.0) and w.windows.shape == (7, 7, 100)
    assert w.windows.dtype == np.float32
    assert w.channels == ("imu.ax", "imu.ay", "imu.az", "imu.wx", "imu.wy", "imu.wz", "a_vertical")
    assert w.units == ("m/s^2",) * 3 + ("rad/s",) * 3 + ("m/s^2",)
    np.testing.assert_allclose(w.t_start, [0.005, 1.005, 3.005, 4.005, 6.005, 7.005, 8.005])
    assert w.class_names == ("grass", "gravel", "sand")
    assert list(w.label_names) == ["grass", "grass", "gravel", "gravel", "sand", "sand", "sand"]
    assert w.dropped == {
        "outside_streams": 0,
        "stream_gap": 0,
        "outside_map": 1,
        "mixed_class": 2,
        "turning": 0,
    }
    assert tuple(w.dropped) == DROP_REASONS
    assert w.recording_names == ("drive",) and (w.recording == 0).all()
    assert w.motion_sources == ("pose",)
    assert "recording 'drive': 7 windows (pose)" in caplog.text and "mixed_class" in caplog.text


def test_windows_hold_the_recorded_samples_and_the_vertical_acceleration(drive):
    w = vibration_windows([drive], window_s=1.0)
    imu = drive.stream("imu").values
    starts = [0, 100, 300, 400, 600, 700, 800]
    for k, s in enumerate(starts):  # 100 Hz as recorded: no resampling, rows as written
        np.testing.assert_array_equal(w.windows[k, :6], imu[s : s + 100].T.astype(np.float32))
    # level robot, yaw only: the world vertical is the IMU z; gravity removed
    np.testing.assert_allclose(w.channel("a_vertical"), w.channel("imu.az") - G, atol=1e-5)
    # TNUD's amplitude distance of a 10 Hz sine sampled at its peaks: 2 A per class;
    # w8 is sand but its last 0.1 s (a whole period) are off the map, where A = 3
    cost = vibration_cost(torch.from_numpy(w.channel("a_vertical")), w.rate_hz).numpy()
    expected = [2 * AMPLITUDE[n] for n in w.label_names[:-1]] + [2 * AMPLITUDE["outside"]]
    np.testing.assert_allclose(cost, expected, rtol=1e-5)


def test_speed_and_yaw_rate_per_window_from_the_pose(drive):
    w = vibration_windows([drive], window_s=1.0)
    # pose finite differences smear the turn's start and end over one pose step (0.02 s)
    np.testing.assert_allclose(w.speed_m_s, [0.5, 0.5, 0.5, 0.5, 0.0, 0.0, 0.5], atol=0.01)
    turn = TURN_RAD_S
    np.testing.assert_allclose(w.yaw_rate_rad_s, [0, 0, 0, 0, turn, turn, 0], atol=0.01)


def test_turning_and_class_share_thresholds_drop_and_count(drive):
    w = vibration_windows([drive], window_s=1.0, max_yaw_rate=0.5)
    assert list(w.label_names) == ["grass", "grass", "gravel", "gravel", "sand"]
    assert w.dropped["turning"] == 2 and w.dropped["mixed_class"] == 2
    strict = vibration_windows([drive], window_s=1.0, min_class_share=0.95)
    assert strict.dropped["mixed_class"] == 3  # w8 is only 90 % sand
    assert len(strict) == 6
    loose = vibration_windows([drive], window_s=1.0, min_class_share=0.5)
    assert len(loose) == 9 and loose.dropped["mixed_class"] == 0  # the halves are kept
    overlap = vibration_windows([drive], window_s=1.0, hop_s=0.5)
    assert len(overlap) + sum(overlap.dropped.values()) == 19  # starts every 50 samples


def test_the_shared_synthetic_recording(tmp_path):
    # tests/_recording_factory.py: grass until t = 1.9 s, gravel after; az = g + A sin
    rec = open_recording(make_recording(tmp_path, n_frames=0))
    w = vibration_windows([rec], window_s=1.0)
    assert list(w.label_names) == ["grass", "grass", "gravel", "gravel"]  # w1: 90 % grass
    std = w.channel("a_vertical").std(axis=1)
    np.testing.assert_allclose(std[[0, 2, 3]], np.array([0.5, 2.0, 2.0]) / np.sqrt(2), rtol=1e-5)
    np.testing.assert_allclose(w.speed_m_s, 0.5, atol=1e-9)


def test_majority_class_and_gap_helpers_by_hand():
    ids, share = majority_class(np.array([[1, 1, 2, 2, 2], [-1, -1, -1, 0, 0], [4, 4, 3, 3, 0]]))
    np.testing.assert_array_equal(ids, [2, -1, 3])  # ties: the smallest id
    np.testing.assert_allclose(share, [0.6, 0.6, 0.4])
    t = np.array([0.0, 0.1, 0.2, 0.3, 1.0, 1.1, 1.2])  # a 0.7 s hole after 0.3 s
    ok = windows_without_gap(t, np.array([0.0, 0.25, 0.5, 1.0]), np.array([0.2, 0.45, 0.9, 1.2]))
    np.testing.assert_array_equal(ok, [True, False, False, True])


# ---------------------------------------------------------------- a BorealTC-like recording


def borealtc_like(out: Path, name: str, rate=100.0, duration=10.0, extra_hz=None):
    """100 Hz IMU (10 Hz sine on az, wz = 0.1 rad/s), motors at irregular times (steps 0.1-0.2
    s, a hole from 3.6 to 4.6 s, ending before 8.5 s) with vel = 0.2 + 0.05 t, terrain."""
    t_imu = (np.arange(int(round(duration * rate))) + 0.5) / rate
    az = G + 0.7 * np.sin(2 * np.pi * 10 * t_imu)
    if extra_hz is not None:
        az += 0.4 * np.sin(2 * np.pi * extra_hz * t_imu)
    zi = np.zeros_like(t_imu)
    imu = np.column_stack([zi + 0.3, zi, az, zi, zi, zi + 0.1])
    rng = np.random.default_rng(1)
    t_m = np.concatenate([[0.0], np.cumsum(rng.uniform(0.1, 0.2, 60))])
    t_m = t_m[(t_m < 3.6) | (t_m > 4.6)]
    t_m = t_m[t_m < 8.2]
    vel = 0.2 + 0.05 * t_m
    motors = np.column_stack([1.0 + 0.1 * t_m, 1.5 + 0.1 * t_m, vel, vel])
    streams = {"imu": (t_imu, imu), "motors": (t_m, motors)}
    return open_recording(write(out, name, streams, meta={"terrain": "ASPHALT"}))


def test_lower_rate_stream_resampled_by_time_with_gaps_and_span_counted(tmp_path):
    rec = borealtc_like(tmp_path, "asphalt")
    w = vibration_windows([rec], channels=("imu", "motors", "a_vertical"))
    # 1.7 s windows at 100 Hz from t = 0.005 s: 0-1.7, 1.7-3.4 kept; 3.4-5.1 spans the hole;
    # 5.1-6.8 kept; 6.8-8.5 runs past the motors' last sample
    np.testing.assert_allclose(w.t_start, [0.005, 1.705, 5.105])
    assert w.dropped["stream_gap"] == 1 and w.dropped["outside_streams"] == 1
    assert w.windows.shape == (3, 11, 170) and list(w.label_names) == ["ASPHALT"] * 3
    assert w.channels[6:10] == ("motors.cur_l", "motors.cur_r", "motors.vel_l", "motors.vel_r")
    assert w.units[6:10] == ("A", "A", "m/s", "m/s")
    t = w.t_start[:, None] + np.arange(170) / 100.0
    # linear in time, so interpolation by time is exact; by row index it would not be
    np.testing.assert_allclose(w.channel("motors.vel_l"), 0.2 + 0.05 * t, rtol=1e-6)
    np.testing.assert_allclose(w.channel("motors.cur_r"), 1.5 + 0.1 * t, rtol=1e-6)
    # no pose: speed from the motors, yaw rate from the IMU, vertical in the base frame
    assert w.motion_sources == ("imu+motors",)
    np.testing.assert_allclose(w.speed_m_s, (0.2 + 0.05 * t).mean(axis=1), rtol=1e-6)
    np.testing.assert_allclose(w.yaw_rate_rad_s, 0.1, rtol=1e-6)
    np.testing.assert_allclose(w.channel("a_vertical"), w.channel("imu.az") - G, atol=1e-5)


def test_odometry_gives_speed_and_yaw_rate_without_pose(tmp_path):
    t_imu = (np.arange(400) + 0.5) / 100
    zi = np.zeros_like(t_imu)
    imu = np.column_stack([zi, zi, zi + G, zi, zi, zi - 0.7])  # the IMU is not used here
    t_o = np.arange(0, 4.01, 0.05)
    zo = np.zeros_like(t_o)
    odo = np.column_stack(
        [zo, zo, zo, zo + 1, zo, zo, zo, zo + 0.3, zo + 0.4, zo, zo, zo, zo + 0.2]
    )
    path = write(tmp_path, "odo", {"imu": (t_imu, imu), "odometry": (t_o, odo)}, {"terrain": "X"})
    w = vibration_windows([open_recording(path)], window_s=1.0, channels=("imu.az",))
    assert w.motion_sources == ("odometry",) and w.channels == ("imu.az",)
    np.testing.assert_allclose(w.speed_m_s, 0.5)
    np.testing.assert_allclose(w.yaw_rate_rad_s, 0.2)


# ---------------------------------------------------------------- IMU rates


def test_recordings_at_different_rates_need_rate_hz(tmp_path):
    a = borealtc_like(tmp_path, "a100", rate=100.0)
    b = borealtc_like(tmp_path, "b200", rate=200.0)
    with pytest.raises(ValueError, match=r"'a100' 100 Hz, 'b200' 200 Hz.*set rate_hz"):
        vibration_windows([a, b])
    w = vibration_windows([a, b], rate_hz=100.0, channels=("imu.az",))
    assert w.windows.shape[1:] == (1, 170) and w.rate_hz == 100.0
    np.testing.assert_array_equal(np.unique(w.recording), [0, 1])
    # the 200 Hz recording on a 100 Hz grid from its first sample: the same 10 Hz sine
    mine = w.recording == 1
    t = w.t_start[mine, None] + np.arange(170) / 100.0
    np.testing.assert_allclose(w.t_start[mine], [0.0025, 1.7025, 5.1025])
    expected = G + 0.7 * np.sin(2 * np.pi * 10 * t)
    np.testing.assert_allclose(w.channel("imu.az")[mine], expected, atol=5e-3)


def test_downsampling_removes_what_would_alias(tmp_path):
    # 70 Hz at 200 Hz would fold onto 30 Hz at 100 Hz; the low-pass removes it first
    rec = borealtc_like(tmp_path, "b200", rate=200.0, extra_hz=70.0)
    w = vibration_windows([rec], rate_hz=100.0, channels=("a_vertical",))
    x = torch.from_numpy(w.windows.astype(np.float64))
    folded = band_power(x, 100.0, (25.0, 35.0))[:, 0]
    aliased = 0.4**2 / 2  # what the fold would put there, (m/s^2)^2
    assert folded[0].item() < 0.01 * aliased  # the filter's edge transient, first window
    assert folded[1:].max().item() < 1e-9 * aliased
    np.testing.assert_allclose(band_power(x, 100.0, (5.0, 15.0)), 0.7**2 / 2, rtol=0.05)


# ---------------------------------------------------------------- bad input


def test_bad_recordings_name_the_recording_and_field(tmp_path, drive):
    t = np.arange(0, 2.0, 0.02)
    pose = np.column_stack([t, 0 * t, 0 * t, yaw_to_quat(0 * t)])
    no_imu = open_recording(write(tmp_path, "no_imu", {"pose": (t, pose)}, {"terrain": "X"}))
    with pytest.raises(RecordingError, match=r"recording 'no_imu': stream 'imu' missing"):
        vibration_windows([no_imu])
    short = borealtc_like(tmp_path, "short", duration=1.0)
    with pytest.raises(ValueError, match=r"'short': stream 'imu' spans 0.99 s .* shorter than one"):
        vibration_windows([short])
    with pytest.raises(RecordingError, match=r"'drive': channel 'motors' needs stream 'motors'"):
        vibration_windows([drive], channels=("imu", "motors"))
    with pytest.raises(RecordingError, match=r"channel 'imu.speed'.*no column 'speed'"):
        vibration_windows([drive], channels=("imu.speed",))
    t_imu = (np.arange(300) + 0.5) / 100
    imu = np.column_stack([0 * t_imu] * 2 + [0 * t_imu + G] + [0 * t_imu] * 3)
    unlabelled = open_recording(write(tmp_path, "unlabelled", {"imu": (t_imu, imu)}))
    with pytest.raises(RecordingError, match=r"'unlabelled': no label source: needs meta.terrain"):
        vibration_windows([unlabelled])


def test_nan_in_a_stream_names_recording_stream_column_and_row(tmp_path):
    borealtc_like(tmp_path, "nan")
    csv = tmp_path / "nan" / "streams" / "imu.csv"
    lines = csv.read_text().splitlines()
    fields = lines[6].split(",")  # data row 5
    fields[3] = "nan"  # az
    lines[6] = ",".join(fields)
    csv.write_text("\n".join(lines) + "\n")
    rec = open_recording(tmp_path / "nan", validate=False)
    with pytest.raises(
        RecordingError, match=r"'nan': stream 'imu' column 'az' is not finite at row 5"
    ):
        vibration_windows([rec])


def test_bad_arguments_are_named(drive):
    for kwargs, name in [
        ({"window_s": 0.0}, "window_s"),
        ({"hop_s": -1.0}, "hop_s"),
        ({"min_class_share": 1.5}, "min_class_share"),
        ({"max_yaw_rate": -0.1}, "max_yaw_rate"),
        ({"channels": "imu"}, "channels"),
        ({"channels": ("imu", "imu")}, "distinct"),
        ({"rate_hz": 0.0}, "rate_hz"),
    ]:
        with pytest.raises(ValueError, match=name):
            vibration_windows([drive], **kwargs)
    with pytest.raises(ValueError, match="no recordings"):
        vibration_windows([])


def samples(name="r", n=300, channels=("c",), values=None, **kw):
    """RecordingSamples by hand: n samples at 100 Hz, one class, no motion."""
    fields = {
        "name": name,
        "times": np.arange(n) / 100.0,
        "values": np.zeros((len(channels), n)) if values is None else values,
        "channels": channels,
        "units": ("1",) * len(channels),
        "sample_classes": np.zeros(n, np.int64),
        "class_names": {0: "a"},
        "speed_m_s": np.zeros(n),
        "yaw_rate_rad_s": np.zeros(n),
        "stream_times": {"imu": np.arange(n) / 100.0},
        "motion_source": "imu",
    }
    fields.update(kw)
    return RecordingSamples(**fields)


def test_label_windows_on_arrays_refuses_nan_and_mismatched_channels():
    w = label_windows([samples()], rate_hz=100.0, window_s=1.0)
    assert len(w) == 3 and w.class_names == ("a",) and w.motion_sources == ("imu",)
    bad = np.zeros((1, 300))
    bad[0, 150] = np.nan
    with pytest.raises(ValueError, match=r"'r': channel 'c' is not finite in the window starting"):
        label_windows([samples(values=bad)], rate_hz=100.0, window_s=1.0)
    # NaN in a dropped window (outside a stream's span) is no error: the window is counted
    spans = {"imu": np.arange(300) / 100.0, "pose": np.arange(120, 300) / 100.0}
    w = label_windows([samples(values=bad, stream_times=spans)], rate_hz=100.0, window_s=1.0)
    assert len(w) == 1 and w.dropped["outside_streams"] == 2
    with pytest.raises(ValueError, match=r"'s2': channels \[\('d', '1'\)\] differ from"):
        label_windows([samples(), samples("s2", channels=("d",))], rate_hz=100.0, window_s=1.0)
    with pytest.raises(ValueError, match=r"'r': class ids \[7\] have no name"):
        label_windows([samples(sample_classes=np.full(300, 7))], rate_hz=100.0, window_s=1.0)
    with pytest.raises(ValueError, match=r"'r': speed_m_s has shape \(5,\), expected \(300,\)"):
        label_windows([samples(speed_m_s=np.zeros(5))], rate_hz=100.0, window_s=1.0)


# ---------------------------------------------------------------- speed normalisation


def test_power_law_fit_recovers_a_and_b_exactly_without_noise():
    speed = np.linspace(0.2, 1.5, 40)
    cost = 0.8 * speed**1.3
    fit = fit_speed_power_law(cost, speed)
    assert fit.a == pytest.approx(0.8, rel=1e-10) and fit.b == pytest.approx(1.3, rel=1e-10)
    assert fit.rms_log_residual < 1e-10 and fit.n_used == 40 and fit.n_excluded == 0
    assert fit.reference_speed_m_s == pytest.approx(np.median(speed))
    np.testing.assert_allclose(fit.predict(speed), cost, rtol=1e-10)
    # every window becomes the class's cost at the reference speed
    norm = speed_normalised_cost(cost, speed, fit)
    np.testing.assert_allclose(norm, 0.8 * fit.reference_speed_m_s**1.3, rtol=1e-10)


def test_power_law_fit_with_noise_matches_scipy_linregress_in_log_space():
    rng = np.random.default_rng(0)
    speed = rng.uniform(0.1, 1.2, 2000)
    cost = 2.5 * speed**0.7 * np.exp(rng.normal(0, 0.1, speed.size))
    speed = np.concatenate([speed, [0.01, 0.02, 0.5]])  # too slow, too slow, zero cost
    cost = np.concatenate([cost, [1.0, 1.0, 0.0]])
    fit = fit_speed_power_law(cost, speed, min_speed_m_s=0.05, reference_speed_m_s=1.0)
    use = (speed >= 0.05) & (cost > 0)
    ref = scipy.stats.linregress(np.log(speed[use]), np.log(cost[use]))
    assert fit.b == pytest.approx(ref.slope, rel=1e-10)
    assert fit.a == pytest.approx(np.exp(ref.intercept), rel=1e-10)
    assert fit.a == pytest.approx(2.5, rel=0.02) and fit.b == pytest.approx(0.7, abs=0.02)
    assert fit.n_used == 2000 and fit.n_excluded == 3
    norm = speed_normalised_cost(np.array([1.0, 1.0]), np.array([0.5, 0.01]), fit)
    assert norm[0] == pytest.approx(2.0**fit.b) and np.isnan(norm[1])  # below min speed


def test_fit_from_the_windows_of_one_class():
    rng = np.random.default_rng(2)
    n = 200
    labels = np.repeat([0, 1], n // 2)
    speed = rng.uniform(0.2, 1.0, n)
    cost = np.where(labels == 0, 0.5 * speed**1.0, 3.0 * speed**2.0)
    w = VibrationWindows(
        windows=np.zeros((n, 1, 4), np.float32),
        channels=("a_vertical",),
        units=("m/s^2",),
        rate_hz=100.0,
        window_s=0.04,
        class_names=("grass", "gravel"),
        labels=labels,
        recording=np.zeros(n, np.int64),
        recording_names=("r",),
        motion_sources=("pose",),
        t_start=np.arange(n) * 0.04,
        speed_m_s=speed,
        yaw_rate_rad_s=np.zeros(n),
        dropped=dict.fromkeys(DROP_REASONS, 0),
    )
    fit = fit_class_speed_normalisation(w, cost, "gravel")
    assert fit.a == pytest.approx(3.0) and fit.b == pytest.approx(2.0) and fit.n_used == n // 2
    with pytest.raises(ValueError, match=r"class_name 'ice' not among.*\['grass', 'gravel'\]"):
        fit_class_speed_normalisation(w, cost, "ice")
    with pytest.raises(ValueError, match="one per window"):
        fit_class_speed_normalisation(w, cost[:5], "grass")
    with pytest.raises(ValueError, match=r"needs >= 2 windows at different speeds"):
        fit_speed_power_law(np.ones(3), np.full(3, 0.5))
