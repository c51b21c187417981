"""Units, clocks and what a recording names are plausible or refused (issue 31, principles 2,
3 and 6): hand-made cases with the messages' key phrases, and a property test that breaks
each field of a tiny recording and checks that validate names it and changes nothing."""

from __future__ import annotations

import json
import math
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from _recording_factory import TEST_ROBOT, G, drive_arrays, make_recording
from trav_nets.__main__ import main
from trav_nets.recordings import (
    RecordingError,
    RecordingWriter,
    open_recording,
    validate_recording,
)
from trav_nets.recordings.borealtc import import_borealtc
from trav_nets.recordings.format import read_stream_csv, write_stream_csv

REPO = Path(__file__).resolve().parents[1]
EPOCH_S = 1_700_000_000.0


# ---------------------------------------------------------------- editing a recording on disk
def edit_stream(rec: Path, name: str, fn: Callable[[np.ndarray, np.ndarray], None]) -> None:
    """Rewrite stream ``name`` after ``fn(t, values)`` changed its arrays in place."""
    info = json.loads((rec / "recording.json").read_text())["streams"][name]
    header, data = read_stream_csv(rec / info["file"], name)
    t, values = data[:, 0].copy(), data[:, 1:].copy()
    fn(t, values)
    write_stream_csv(rec / info["file"], t, values, header[1:])


def edit_json(rec: Path, rel: str, fn: Callable[[dict], None]) -> None:
    """Rewrite the JSON file ``rel`` of ``rec`` after ``fn`` changed its content."""
    d = json.loads((rec / rel).read_text())
    fn(d)
    (rec / rel).write_text(json.dumps(d))


def edit_frames(rec: Path, fn: Callable[[list[list[str]]], None]) -> None:
    """Rewrite frames.csv after ``fn`` changed its rows (lists of 4 fields)."""
    f = rec / "frames" / "frames.csv"
    lines = f.read_text().splitlines()
    rows = [line.split(",") for line in lines[1:]]
    fn(rows)
    f.write_text("\n".join([lines[0], *(",".join(r) for r in rows)]) + "\n")


def scale_columns(rec: Path, name: str, columns: list[str], factor: float) -> None:
    cols = json.loads((rec / "recording.json").read_text())["streams"][name]["columns"]

    def fn(t, v):
        v[:, [cols.index(c) for c in columns]] *= factor

    edit_stream(rec, name, fn)


def problems_of(rec: Path) -> list[str]:
    return validate_recording(rec, decode_frames=False, raise_on_error=False)


def assert_refused(rec: Path, *phrases: str) -> list[str]:
    """Some problem of ``rec`` holds every phrase; returns the problems."""
    problems = problems_of(rec)
    assert any(all(p in pr for p in phrases) for pr in problems), (phrases, problems)
    return problems


@pytest.fixture
def rec(tmp_path: Path) -> Path:
    r = make_recording(tmp_path / "recs", n_frames=2)
    assert problems_of(r) == []
    return r


# ---------------------------------------------------------------- units (principle 2)
def test_imu_in_g_or_without_gravity_is_refused_naming_the_unit(rec: Path):
    scale_columns(rec, "imu", ["ax", "ay", "az"], 1 / G)
    (p,) = assert_refused(rec, "stream 'imu': columns ax, ay, az: median |a| 1", "in g?")
    assert "expected about 9.81 m/s^2 (calibration.json gravity_m_s2, within a factor 2)" in p
    assert "multiply by 9.81" in p
    scale_columns(rec, "imu", ["ax", "ay", "az"], G)
    edit_stream(rec, "imu", lambda t, v: v.__setitem__((slice(None), 2), v[:, 2] - G))
    assert_refused(rec, "stream 'imu'", "gravity removed?", "reads +g up at rest")


def test_imu_of_a_robot_on_its_side_with_hard_vibration_passes(rec: Path):
    """|a|, not az: any orientation; the median, not the mean: vibration of +-8 m/s^2."""

    def fn(t, v):
        v[:, 0] = G + 8.0 * np.sin(2 * np.pi * 10 * t)
        v[:, 2] = 0.0

    edit_stream(rec, "imu", fn)
    assert problems_of(rec) == []


@pytest.mark.parametrize(
    ("stream", "column", "value", "phrase"),
    [
        ("imu", "wz", math.degrees(0.5), "column(s) wx, wy, wz: 99th percentile of |value| 28.6"),
        ("odometry", "wz", math.degrees(0.5), "column(s) wx, wy, wz: 99th percentile"),
        ("cmd", "omega", math.degrees(0.5), "column(s) omega: 99th percentile"),
    ],
)
def test_angular_rates_in_degrees_are_refused(rec: Path, stream, column, value, phrase):
    """Turning at 0.5 rad/s written in deg/s (28.6) is above 10 rad/s."""
    cols = json.loads((rec / "recording.json").read_text())["streams"][stream]["columns"]
    edit_stream(rec, stream, lambda t, v: v.__setitem__((slice(None), cols.index(column)), value))
    (p,) = assert_refused(rec, f"stream {stream!r}: {phrase}")
    assert "expected rad/s (at most 10 rad/s for a ground robot)" in p and "in deg/s?" in p


def test_wheel_speeds_in_degrees_and_positions_in_mm_are_refused(rec: Path):
    scale_columns(rec, "wheels", ["vel_fl", "vel_fr", "vel_rl", "vel_rr"], 180 / np.pi)
    assert_refused(
        rec,
        "stream 'wheels': column(s) vel_fl, vel_fr, vel_rl, vel_rr: 99th percentile of |value| 260.4",
        "expected rad/s (at most 181.8 rad/s = 20 m/s at robot.wheel_radius_m 0.11)",
        "in deg/s?",
    )
    scale_columns(rec, "pose", ["x", "y", "z"], 1000.0)
    assert_refused(
        rec, "stream 'pose': columns x, y, z: the positions move at 500 m/s", "positions in mm?"
    )


# ---------------------------------------------------------------- clocks (principle 2)
def test_one_stream_in_milliseconds_is_refused_by_its_rate(rec: Path):
    edit_stream(rec, "imu", lambda t, v: t.__imul__(1000.0))
    problems = problems_of(rec)
    assert any(
        "stream 'imu': recording.json rate_hz 100 Hz, but the timestamps give 0.1 Hz" in p
        and "timestamps in ms? multiply t by 0.001" in p
        for p in problems
    ), problems
    assert any("expected seconds and 10 Hz to 100000 Hz for a 'imu' stream" in p for p in problems)
    assert any("calibration.json imu: rate_hz 100 Hz" in p for p in problems)


def test_a_recording_all_in_milliseconds_is_refused_by_the_imu_rate(tmp_path: Path):
    """The writer's default rate_hz agrees with ms timestamps; a 100 Hz IMU at 0.1 Hz does not."""
    w = RecordingWriter(tmp_path, "ms", robot=TEST_ROBOT)
    w.set_calibration(imu={}, gravity_m_s2=G)
    for name in ("imu", "pose"):
        t, v = drive_arrays()[name]
        w.add_stream(name, 1000.0 * t, v)
    with pytest.raises(RecordingError, match=r"stream 'imu': the timestamps give 0.1 Hz .*ms\?"):
        w.close()
    assert list(tmp_path.iterdir()) == []


def test_a_declared_rate_off_by_more_than_the_tolerance_is_refused_a_pause_is_not(rec: Path):
    edit_json(rec, "recording.json", lambda d: d["streams"]["wheels"].update(rate_hz=50.0))
    assert_refused(
        rec, "stream 'wheels': recording.json rate_hz 50 Hz, but the timestamps give 20 Hz"
    )
    edit_json(rec, "recording.json", lambda d: d["streams"]["wheels"].update(rate_hz=20.0))
    # a pause of half the recording: the mean rate halves, the median step stays
    edit_stream(rec, "wheels", lambda t, v: t.__setitem__(slice(40, None), t[40:] + 4.0))
    assert not [p for p in problems_of(rec) if "'wheels'" in p]


def test_streams_and_frames_on_clocks_that_do_not_overlap(rec: Path):
    edit_stream(rec, "imu", lambda t, v: t.__iadd__(EPOCH_S))
    assert_refused(
        rec,
        "stream 'imu': timestamps 1700000000.005 s (a Unix time in s) to 1700000003.995 s do "
        "not overlap the other streams' 0 s to 4 s (margin 1 s)",
    )
    edit_stream(rec, "imu", lambda t, v: t.__isub__(EPOCH_S))
    edit_frames(rec, lambda rows: [r.__setitem__(1, repr(1000 * float(r[1]))) for r in rows])
    assert_refused(
        rec,
        "frames/frames.csv: frame times 250 s to 750 s lie outside the streams' 0 s to 4 s",
        "frame times in ms? multiply by 0.001",
    )


# ---------------------------------------------------------------- what a recording names (3)
def test_calibration_that_cannot_project_or_is_not_rigid(rec: Path):
    def fn(cal):
        cal["camera"]["K"] = np.array(cal["camera"]["K"]).T.tolist()  # transposed
        cal["camera"]["T_base_cam"][0][2] = 2.0  # was 1
        cal["imu"]["T_base_imu"][0][3] = 300.0  # mm
        cal["gravity_m_s2"] = 9810.0

    edit_json(rec, "calibration.json", fn)
    problems = problems_of(rec)
    for phrase in (
        "camera.K: rows [0.0, 20.0, 0.0], [15.5, 11.5, 1.0]: expected [0, fy, cy], [0, 0, 1] (transposed?)",
        "camera.T_base_cam: rotation part not orthonormal",
        "imu.T_base_imu: translation 300 from the base, expected m (at most 20 m); in mm?",
        "gravity_m_s2 9810.0: expected m/s^2, 0.1 to 30 (Earth: 9.81)",
    ):
        assert any(phrase in p for p in problems), (phrase, problems)


def test_a_reflection_and_a_principal_point_outside_the_image(rec: Path):
    def fn(cal):
        T = np.array(cal["camera"]["T_base_cam"])
        T[:3, 0] *= -1
        cal["camera"]["T_base_cam"] = T.tolist()
        cal["camera"]["K"][0][2] = 500.0

    edit_json(rec, "calibration.json", fn)
    assert_refused(rec, "camera.T_base_cam: rotation part has det -1, expected +1 (a reflection?)")
    assert_refused(rec, "camera.K: cx 500 outside the 32x24 image")


def test_segments_outside_the_recording_or_not_finite(rec: Path):
    edit_json(rec, "recording.json", lambda d: d["segments"][1].update(t_end=4000.0))
    assert_refused(
        rec,
        "recording.json segments[1]: t_start to t_end 2 s to 4000 s lie outside the recording's 0 s to 4 s",
        "in ms? multiply by 0.001",
    )
    edit_json(rec, "recording.json", lambda d: d["segments"][0].update(t_start=float("nan")))
    assert_refused(rec, "segments[0]: t_start nan, t_end 2.0: expected finite seconds")


@pytest.mark.parametrize("kind", ["dotdot", "absolute", "symlink"])
def test_paths_that_leave_the_recording_are_refused(rec: Path, kind: str):
    outside = rec.parent / "outside.csv"
    shutil.copy(rec / "streams" / "cmd.csv", outside)
    if kind == "symlink":
        (rec / "streams" / "cmd.csv").unlink()
        (rec / "streams" / "cmd.csv").symlink_to(outside)
        rel, phrase = "streams/cmd.csv", "outside the recording (a symlink?)"
    else:
        rel = "../outside.csv" if kind == "dotdot" else str(outside)
        phrase = "points outside the recording (absolute or with '..')"
    edit_json(rec, "recording.json", lambda d: d["streams"]["cmd"].update(file=rel))
    assert_refused(rec, f"stream 'cmd': recording.json file: path {rel!r}", phrase)
    edit_frames(rec, lambda rows: rows[1].__setitem__(2, "../../outside.csv"))
    assert_refused(rec, "frame 1: rgb file: path '../../outside.csv' points outside the recording")


def test_truth_metadata_and_heights_in_millimetres(rec: Path):
    edit_json(rec, "truth/world.json", lambda d: d.update(resolution_m=float("nan")))
    assert_refused(rec, "truth/world.json: resolution_m nan: expected a finite number of m > 0")
    edit_json(rec, "truth/world.json", lambda d: d.update(resolution_m=0.1, origin_xy=[0, None]))
    assert_refused(rec, "truth/world.json: origin_xy [0, None]: expected [x, y], finite metres")
    edit_json(rec, "truth/world.json", lambda d: d.update(origin_xy=[-1.0, -1.0]))
    with np.load(rec / "truth" / "world.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays["heights"] = arrays["heights"] * np.float32(1000)
    np.savez(rec / "truth" / "world.npz", **arrays)
    assert_refused(rec, "truth/world.npz heights: relief 80 over a map 4.1 m across", "in mm?")


# ---------------------------------------------------------------- bytes that are not text (6)
@pytest.mark.parametrize(
    ("rel", "line", "label"),
    [
        ("streams/imu.csv", 5, "stream 'imu'"),
        ("frames/frames.csv", 2, "recording 'r0000'"),
        ("calibration.json", 3, "recording 'r0000'"),
        ("recording.json", 4, "recording 'r0000'"),
    ],
)
def test_a_byte_that_is_not_text_names_the_file_and_line(rec: Path, rel: str, line: int, label):
    f = rec / rel
    lines = f.read_bytes().split(b"\n")
    offset = sum(len(x) + 1 for x in lines[: line - 1]) + 1
    lines[line - 1] = lines[line - 1][:1] + b"\xff" + lines[line - 1][1:]
    f.write_bytes(b"\n".join(lines))
    assert_refused(
        rec, label, f"file {f} line {line}: not UTF-8 text (byte 0xff at offset {offset}"
    )


def test_validate_folder_reports_each_recording_and_goes_on(tmp_path: Path, capsys):
    recs = tmp_path / "recs"
    for name in ("a", "b", "c"):
        make_recording(recs, name=name, n_frames=1, with_truth=False)
    (recs / "b" / "streams" / "imu.csv").write_bytes(b"t,ax\n\xff\n")
    scale_columns(recs / "c", "imu", ["ax", "ay", "az"], 1 / G)
    assert main(["validate", str(recs)]) == 1
    out = capsys.readouterr().out
    assert f"ok      {recs / 'a'}" in out and "1 valid, 2 invalid" in out
    assert f"INVALID {recs / 'b'}" in out and "imu.csv line 2: not UTF-8 text" in out
    assert f"INVALID {recs / 'c'}" in out and "in g?" in out


# ---------------------------------------------------------------- importers
def write_borealtc(folder: Path, accel: float = 9.8, gyro: float = 0.3, t_scale: float = 1.0):
    """One run ``00``: 200 IMU samples at 100 Hz and 13 motor samples at 6.5 Hz."""
    folder.mkdir(parents=True, exist_ok=True)
    t = np.arange(200) / 100 * t_scale
    rows = ["time,wx,wy,wz,ax,ay,az"] + [
        f"{ti!r},0.0,0.0,{gyro!r},0.0,0.0,{accel!r}" for ti in t.tolist()
    ]
    (folder / "imu_00.csv").write_text("\n".join(rows) + "\n")
    rows = ["time,curL,curR,velL,velR"] + [
        f"{i / 6.5 * t_scale!r},1.0,1.0,0.5,0.5" for i in range(13)
    ]
    (folder / "pro_00.csv").write_text("\n".join(rows) + "\n")


@pytest.mark.parametrize(
    ("kwargs", "option", "phrase", "value"),
    [
        ({"accel": 1.0}, {"accel_unit": "g"}, "median |a| 1, expected about 9.81 m/s^2", ("az", 9.80665)),
        ({"gyro": 30.0}, {"gyro_unit": "deg/s"}, "99th percentile of |value| 30, expected rad/s", ("wz", math.radians(30))),
    ],
    ids=["g", "deg/s"],
)  # fmt: skip
def test_borealtc_in_other_units_is_refused_before_writing_and_imports_with_the_option(
    tmp_path: Path, kwargs, option, phrase, value
):
    write_borealtc(tmp_path / "SNOW", **kwargs)
    out = tmp_path / "recs"
    with pytest.raises(RecordingError) as e:
        import_borealtc(tmp_path, out, robot={"name": "husky"})
    assert f"BorealTC import: file {tmp_path / 'SNOW' / 'imu_00.csv'}: stream 'imu'" in str(e.value)
    assert (
        phrase in str(e.value) and "--accel-unit" in str(e.value) and "--gyro-unit" in str(e.value)
    )
    assert not out.exists() or list(out.iterdir()) == []
    result = import_borealtc(tmp_path, out, robot={"name": "husky"}, **option)
    imu = open_recording(result.paths[0]).stream("imu")
    assert imu[value[0]] == pytest.approx(np.full(200, value[1]))


def test_borealtc_time_unit_option(tmp_path: Path, capsys):
    write_borealtc(tmp_path / "ICE", t_scale=1000.0)  # ms
    out = tmp_path / "recs"
    with pytest.raises(RecordingError, match=r"imu_00.csv: column 'time': in s \(time_unit='s', --time-unit s\) the median step 10 is 0.1 Hz"):  # fmt: skip
        import_borealtc(tmp_path, out, robot={"name": "husky"}, time_unit="s")
    result = import_borealtc(tmp_path, out, robot={"name": "husky"}, time_unit="ms")
    rec = open_recording(result.paths[0])
    assert rec.stream("imu").t[-1] == pytest.approx(1.99) and rec.user_meta["time_units"] == {
        "imu_00.csv": "ms",
        "pro_00.csv": "ms",
    }
    with pytest.raises(SystemExit) as e:
        main(["import", "borealtc", str(tmp_path), str(out), "--time-unit", "minutes"])
    assert e.value.code == 2 and "--time-unit: invalid choice: 'minutes'" in capsys.readouterr().err
    assert main(["import", "borealtc", str(tmp_path), str(out), "--overwrite", "--time-unit", "ms", "--accel-unit", "m/s^2"]) == 0  # fmt: skip


def test_borealtc_rate_is_measured_not_assumed(tmp_path: Path):
    """The imu rate in recording.json and calibration.json is the file's (1 kHz), not 100 Hz."""
    folder = tmp_path / "ICE"
    write_borealtc(folder, t_scale=0.1)
    rec = open_recording(import_borealtc(tmp_path, tmp_path / "recs", robot={"name": "h"}).paths[0])
    assert rec.meta["streams"]["imu"]["rate_hz"] == pytest.approx(1000.0)
    assert rec.calibration["imu"]["rate_hz"] == pytest.approx(1000.0)


# ---------------------------------------------------------------- property: every field
# Each field: a strategy of bad values, the edit that writes one into a recording, and the
# phrases that the problem must hold (the field, or the stream, and the unit). Bad values keep
# clear of the bounds (``plausible``) so that every one is refusable; the factory recording's
# numbers are in its docstring (0.5 m/s, level, 4 s, frames at 0.25 s and 0.75 s).
STREAMS = ["pose", "odometry", "imu", "wheels", "bumper", "cmd"]
ANGULAR = [("imu", "wx"), ("imu", "wz"), ("odometry", "wz"), ("cmd", "omega")]
SPEEDS = [("odometry", "vx"), ("cmd", "v"), ("wheels", "vel_fl")]
TEXT = st.text(alphabet="abc", min_size=1, max_size=3)
NOT_FINITE = st.sampled_from([float("nan"), float("inf"), -float("inf")])
FAR = st.floats(10.0, 1e10) | st.floats(-1e10, -10.0)  # seconds: no overlap with 0..4 s
OFF_FACTOR = st.floats(1.6, 1e9) | st.floats(1e-9, 1 / 1.6)  # outside RATE_TOLERANCE


def _set_column(rec: Path, name: str, column: str, value: float) -> None:
    cols = json.loads((rec / "recording.json").read_text())["streams"][name]["columns"]
    edit_stream(rec, name, lambda t, v: v.__setitem__((slice(None), cols.index(column)), value))


def _edit_matrix(rec: Path, section: str, key: str, edit: tuple[str, int, float]) -> None:
    """``edit``: ("entry", flat index, value), ("scale", row, s) of the rotation, ("flip", col)."""
    kind, i, x = edit

    def fn(cal):
        m = np.array(cal[section][key], dtype=float)
        if kind == "entry":
            m.flat[i] = x
        elif kind == "scale":
            m[i, :3] *= x
        else:
            m[:3, i] *= -1
        cal[section][key] = m.tolist()

    edit_json(rec, "calibration.json", fn)


BAD_K = st.one_of(
    st.tuples(st.sampled_from([0, 4]), st.floats(-1e4, 0.0)),  # fx, fy <= 0
    st.tuples(st.sampled_from([3, 6, 7]), st.floats(0.01, 1e4) | st.floats(-1e4, -0.01)),
    st.tuples(st.just(8), st.floats(1.01, 1e4) | st.floats(-1e4, 0.99)),  # K[2, 2] != 1
    st.tuples(st.just(2), st.floats(41.0, 1e5) | st.floats(-1e5, -9.0)),  # cx outside 32 px
    st.tuples(st.sampled_from([0, 2, 4, 5, 8]), NOT_FINITE),
).map(lambda e: ("entry", *e))
BAD_T = st.one_of(
    st.tuples(st.just("scale"), st.integers(0, 2), st.floats(1.01, 100) | st.floats(0.0, 0.99)),
    st.tuples(st.just("flip"), st.integers(0, 2), st.just(0.0)),  # a reflection
    st.tuples(st.just("entry"), st.integers(12, 14), st.floats(0.01, 10) | st.floats(-10, -0.01)),
    st.tuples(st.just("entry"), st.just(15), st.floats(1.01, 10) | st.floats(-10, 0.99)),
    st.tuples(st.just("entry"), st.sampled_from([3, 7, 11]), st.floats(25.0, 1e6)),  # mm
    st.tuples(st.just("entry"), st.integers(0, 15), NOT_FINITE),
)


def _retime(rec: Path, name: str, fn: Callable[[np.ndarray], None], phrase: str) -> list[str]:
    """Change stream ``name``'s timestamps in place with ``fn``; the phrases its problem holds."""
    edit_stream(rec, name, lambda t, v: fn(t))
    return [f"stream {name!r}", phrase]


def _heights_times(rec: Path, k: float) -> None:
    with np.load(rec / "truth" / "world.npz") as z:
        arrays = {key: z[key] for key in z.files}
    arrays["heights"] = (arrays["heights"] * k).astype(np.float32)
    np.savez(rec / "truth" / "world.npz", **arrays)


def _stream_file(rec: Path, name: str, kind: str) -> str:
    """Point stream ``name`` outside the recording; returns the path recording.json names."""
    outside = rec.parent / f"outside-{name}.csv"
    shutil.copy(rec / "streams" / f"{name}.csv", outside)
    if kind == "symlink":
        (rec / "streams" / f"{name}.csv").unlink()
        (rec / "streams" / f"{name}.csv").symlink_to(outside)
        return f"streams/{name}.csv"
    rel = {"dotdot": f"../outside-{name}.csv", "deep": f"streams/../../outside-{name}.csv"}
    rel = rel.get(kind, str(outside))
    edit_json(rec, "recording.json", lambda d: d["streams"][name].update(file=rel))
    return rel


FIELDS: dict[str, tuple[st.SearchStrategy, Callable[[Path, object], list[str]]]] = {
    "imu accel unit": (
        st.floats(1e-4, 0.45) | st.floats(2.1, 1e4),
        lambda r, k: (scale_columns(r, "imu", ["ax", "ay", "az"], k), ["stream 'imu'", "m/s^2"])[1],
    ),
    "angular rate unit": (
        st.tuples(st.sampled_from(ANGULAR), st.floats(10.5, 1e5) | st.floats(-1e5, -10.5)),
        lambda r, e: (_set_column(r, *e[0], e[1]), [f"stream {e[0][0]!r}", "rad/s"])[1],
    ),
    "speed unit": (
        st.tuples(st.sampled_from(SPEEDS), st.floats(200.0, 1e6)),
        lambda r, e: (_set_column(r, *e[0], e[1]), [f"stream {e[0][0]!r}", "m/s"])[1],
    ),
    "pose position unit": (
        st.tuples(st.sampled_from(["pose", "odometry"]), st.floats(50.0, 1e6)),
        lambda r, e: (scale_columns(r, e[0], ["x", "y", "z"], e[1]), [f"stream {e[0]!r}", "m"])[1],
    ),
    "stream time unit": (
        st.tuples(st.sampled_from(STREAMS), OFF_FACTOR),
        lambda r, e: _retime(r, e[0], lambda t: t.__imul__(e[1]), "Hz"),
    ),
    "stream clock offset": (
        st.tuples(st.sampled_from(STREAMS), FAR),
        lambda r, e: _retime(r, e[0], lambda t: t.__iadd__(e[1]), "overlap"),
    ),
    "frame times": (
        st.tuples(st.sampled_from(["scale", "offset"]), st.floats(10.0, 1e9)),
        lambda r, e: (
            edit_frames(
                r,
                lambda rows: [
                    row.__setitem__(
                        1, repr(float(row[1]) * e[1] if e[0] == "scale" else float(row[1]) + e[1])
                    )
                    for row in rows
                ],
            ),
            ["frames/frames.csv", "frame times"],
        )[1],
    ),  # fmt: skip
    "stream rate_hz": (
        st.tuples(
            st.sampled_from(STREAMS), OFF_FACTOR | NOT_FINITE | st.floats(-1e3, -0.01) | TEXT
        ),
        lambda r, e: (
            edit_json(
                r,
                "recording.json",
                lambda d: d["streams"][e[0]].update(
                    rate_hz=e[1] * d["streams"][e[0]]["rate_hz"]
                    if isinstance(e[1], float) and math.isfinite(e[1]) and e[1] > 0
                    else e[1]
                ),
            ),
            [f"stream {e[0]!r}", "rate_hz"],
        )[1],
    ),  # fmt: skip
    "calibration imu rate_hz": (
        OFF_FACTOR | NOT_FINITE | TEXT,
        lambda r, k: (
            edit_json(
                r,
                "calibration.json",
                lambda c: c["imu"].update(
                    rate_hz=k * 100.0 if isinstance(k, float) and math.isfinite(k) else k
                ),
            ),
            ["calibration.json imu", "rate_hz"],
        )[1],
    ),  # fmt: skip
    "gravity_m_s2": (
        st.floats(30.5, 1e5) | st.floats(-1e3, 0.09) | NOT_FINITE | TEXT | st.booleans(),
        lambda r, g: (
            edit_json(r, "calibration.json", lambda c: c.update(gravity_m_s2=g)),
            ["gravity_m_s2"],
        )[1],
    ),
    "camera.K": (
        BAD_K,
        lambda r, e: (_edit_matrix(r, "camera", "K", e), ["camera.K"])[1],
    ),
    "camera.T_base_cam": (
        BAD_T,
        lambda r, e: (_edit_matrix(r, "camera", "T_base_cam", e), ["camera.T_base_cam"])[1],
    ),
    "imu.T_base_imu": (
        BAD_T,
        lambda r, e: (_edit_matrix(r, "imu", "T_base_imu", e), ["imu.T_base_imu"])[1],
    ),
    "segment times": (
        st.tuples(
            st.integers(0, 1),
            st.sampled_from(["t_start", "t_end"]),
            st.floats(5.5, 1e10) | st.floats(-1e10, -1.5) | NOT_FINITE | TEXT,
        ),
        lambda r, e: (
            edit_json(r, "recording.json", lambda d: d["segments"][e[0]].update({e[1]: e[2]})),
            [f"segments[{e[0]}]"],
        )[1],
    ),
    "stream file path": (
        st.tuples(
            st.sampled_from(STREAMS), st.sampled_from(["dotdot", "deep", "absolute", "symlink"])
        ),
        lambda r, e: [f"stream {e[0]!r}", repr(_stream_file(r, *e)), "outside the recording"],
    ),  # fmt: skip
    "frame file path": (
        st.tuples(
            st.integers(0, 1),
            st.sampled_from(["../../x.png", "/etc/hostname", "rgb/../../../x.png"]),
        ),
        lambda r, e: (
            edit_frames(r, lambda rows: rows[e[0]].__setitem__(2, e[1])),
            [f"frame {e[0]}: rgb file", "outside the recording"],
        )[1],
    ),  # fmt: skip
    "truth resolution_m": (
        st.floats(-1e3, 0.0) | NOT_FINITE | TEXT | st.none(),
        lambda r, x: (
            edit_json(r, "truth/world.json", lambda d: d.update(resolution_m=x)),
            ["truth/world.json", "resolution_m"],
        )[1],
    ),
    "truth origin_xy": (
        st.lists(st.floats(-10, 10), min_size=0, max_size=3).filter(lambda v: len(v) != 2)
        | st.tuples(st.floats(-10, 10), NOT_FINITE | TEXT).map(list),
        lambda r, x: (
            edit_json(r, "truth/world.json", lambda d: d.update(origin_xy=x)),
            ["truth/world.json", "origin_xy"],
        )[1],
    ),
    "truth heights unit": (
        st.floats(600.0, 1e6),
        lambda r, k: (_heights_times(r, k), ["truth/world.npz heights", "m"])[1],
    ),
}


def _snapshot(*roots: Path) -> dict[str, tuple[int, int]]:
    """(mtime_ns, size) of every file under ``roots`` (symlinks not followed; Python's
    own ``__pycache__`` left out)."""
    return {
        str(f): (f.lstat().st_mtime_ns, f.lstat().st_size)
        for root in roots
        for f in sorted(root.rglob("*"))
        if (f.is_file() or f.is_symlink()) and "__pycache__" not in f.parts
    }


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    r = make_recording(tmp_path_factory.mktemp("base") / "recs", n_frames=2)
    assert problems_of(r) == []
    return r


@pytest.mark.parametrize("field", sorted(FIELDS))
def test_every_bad_field_is_refused_naming_it_and_nothing_else_changes(base: Path, field: str):
    strategy, write_bad = FIELDS[field]
    source = _snapshot(REPO / "src", REPO / "conf", base.parent)
    examples = Path(tempfile.mkdtemp(dir=base.parent.parent))

    @settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(bad=strategy)
    def check(bad):
        out = Path(tempfile.mkdtemp(dir=examples))
        rec = Path(shutil.copytree(base, out / base.name, symlinks=True))
        phrases = write_bad(rec, bad)
        before = _snapshot(out)
        problems = problems_of(rec)
        assert any(all(p in pr for p in phrases) for pr in problems), (bad, phrases, problems)
        assert _snapshot(out) == before  # validate writes nothing, not even in the recording
        shutil.rmtree(out)

    check()
    assert _snapshot(REPO / "src", REPO / "conf", base.parent) == source
    shutil.rmtree(examples)
