"""Recording format: round trip, determinism, atomicity, validation of bad input, repair."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from _recording_factory import (
    CLASSES,
    HEIGHT,
    T_BASE_CAM,
    TEST_ROBOT,
    WIDTH,
    K,
    drive_arrays,
    make_recording,
    pattern_depth,
    pattern_rgb,
    truth_arrays,
)
from trav_nets.recordings import (
    RecordingError,
    RecordingWriter,
    diff_recordings,
    list_recordings,
    open_recording,
    repair_recording,
    validate_recording,
)
from trav_nets.recordings.format import read_stream_csv, write_stream_csv


@pytest.fixture
def rec_path(tmp_path: Path) -> Path:
    return make_recording(tmp_path / "recs")


def _files(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()
    }


def _rewrite_stream(rec: Path, name: str, fn) -> None:
    """Apply ``fn(data) -> data`` to the (N, 1 + C) table of a stream file."""
    header, data = read_stream_csv(rec / "streams" / f"{name}.csv", name)
    data = fn(data.copy())
    write_stream_csv(rec / "streams" / f"{name}.csv", data[:, 0], data[:, 1:], header[1:])


# ---------------------------------------------------------------- round trip
def test_round_trip_streams_exact(rec_path: Path):
    rec = open_recording(rec_path)
    assert rec.name == "r0000"
    assert rec.streams() == ["pose", "odometry", "imu", "wheels", "bumper", "cmd"]
    for name, (t, v) in drive_arrays().items():
        s = rec.stream(name)
        assert np.array_equal(s.t, t), name  # exact float64 round trip
        assert np.array_equal(s.values, v), name
    imu = rec.stream("imu")
    assert np.array_equal(imu["az"], drive_arrays()["imu"][1][:, 2])
    assert imu.units[0] == "m/s^2" and imu.frame == "imu"
    assert rec.stream("imu") is imu  # cached
    with pytest.raises(KeyError, match="no column 'bogus'"):
        imu["bogus"]


def test_round_trip_metadata(rec_path: Path):
    rec = open_recording(rec_path)
    assert rec.robot["name"] == TEST_ROBOT["name"] and rec.robot["footprint_m"] == [0.5, 0.45]
    assert rec.source == "sim" and rec.outcome == "stuck"
    assert [s["outcome"] for s in rec.segments] == ["reached", "stuck"]
    assert rec.segments[0]["goal_xy"] == [1.0, 0.0] and rec.segments[1]["speed_m_s"] == 0.5
    assert rec.user_meta["world"] == {"name": "test_world", "seed": 7}
    assert rec.calibration["bumper"]["force_threshold_n"] == 5.0
    assert np.array_equal(rec.camera.K, K) and (rec.camera.width, rec.camera.height) == (
        WIDTH,
        HEIGHT,
    )
    assert np.array_equal(rec.T_base_cam, T_BASE_CAM)


def test_round_trip_frames(rec_path: Path):
    rec = open_recording(rec_path)
    assert len(rec.frames) == 4
    assert np.array_equal(rec.frame_times, [0.25, 0.75, 1.25, 1.75])
    f = rec.frames[2]
    assert f.index == 2 and f.t == 1.25
    assert np.array_equal(f.rgb(), pattern_rgb(2))  # PNG is lossless and RGB order is kept
    d, ref = f.depth(), pattern_depth(2)
    assert d.dtype == np.float32
    assert np.array_equal(np.isnan(d), np.isnan(ref))
    assert np.nanmax(np.abs(d - ref)) <= 0.0005 + 1e-6  # stored in whole millimetres
    assert [fr.index for fr in rec.frames] == [0, 1, 2, 3]
    assert len(rec.frames[1:3]) == 2


def test_jpeg_and_float16_depth(tmp_path: Path):
    rec = open_recording(make_recording(tmp_path, rgb_format="jpg", depth_format="npy_f16"))
    assert rec.frames[0].rgb_path.suffix == ".jpg"
    assert np.abs(rec.frames[1].rgb().astype(int) - pattern_rgb(1)).mean() < 8
    d, ref = rec.frames[1].depth(), pattern_depth(1)
    assert np.array_equal(np.isnan(d), np.isnan(ref))
    assert np.nanmax(np.abs(d - ref) / ref) < 1e-3  # float16 relative precision


def test_proprioception_only(tmp_path: Path):
    rec = open_recording(make_recording(tmp_path, n_frames=0, with_truth=False))
    assert len(rec.frames) == 0 and rec.truth is None and not rec.has_camera
    with pytest.raises(RecordingError, match="no camera"):
        _ = rec.camera


def test_poses(rec_path: Path):
    rec = open_recording(rec_path)
    T = rec.T_world_base(1.01)  # between pose samples at 1.0 and 1.02: x = 0.5 * t
    assert T.shape == (4, 4)
    assert np.allclose(T[:3, 3], [0.505, 0.0, 0.0]) and np.allclose(T[:3, :3], np.eye(3))
    Ts = rec.T_world_cam(np.array([0.0, 2.0]))
    assert Ts.shape == (2, 4, 4)
    assert np.allclose(Ts[1][:3, 3], [1.0 + 0.2, 0.0, 0.3])  # camera offset added in base frame
    with pytest.raises(RecordingError, match="stream 'pose'.*outside"):
        rec.T_world_base(100.0)


def test_truth(rec_path: Path):
    truth = open_recording(rec_path).truth
    ref = truth_arrays()
    assert np.array_equal(truth.heights, ref["heights"]) and truth.heights.dtype == np.float32
    assert np.array_equal(truth.class_map, ref["class_map"]) and truth.class_map.dtype == np.uint8
    assert (
        truth.classes == CLASSES and truth.resolution_m == 0.1 and truth.origin_xy == (-1.0, -1.0)
    )
    assert truth.world["seed"] == 7 and truth.obstacles[0]["kind"] == "rock"
    # class 1 starts at x = 1.0; x = 0.96 rounds to the cell centred at 1.0
    assert truth.class_at(np.array([0.5, 0.94, 0.96, 2.5, 3.5]), np.zeros(5)).tolist() == [
        0,
        0,
        1,
        1,
        -1,
    ]
    # heights = 0.01 x + 0.02 y is linear, so bilinear interpolation is exact
    h = truth.height_at(np.array([0.33, -0.71]), np.array([0.27, 0.5]))
    assert np.allclose(h, [0.01 * 0.33 + 0.02 * 0.27, 0.01 * -0.71 + 0.02 * 0.5], atol=1e-6)
    assert np.isnan(truth.height_at(5.0, 0.0))
    # row index increases with +y: cell [i, j] is at x = -1 + 0.1 j, y = -1 + 0.1 i
    assert truth.heights[20, 0] == pytest.approx(0.01 * -1.0 + 0.02 * 1.0, abs=1e-7)


def test_determinism(tmp_path: Path):
    a = make_recording(tmp_path / "a")
    b = make_recording(tmp_path / "b")
    fa, fb = _files(a), _files(b)
    assert fa.keys() == fb.keys() and len(fa) > 10
    assert all(fa[k] == fb[k] for k in fa)
    assert diff_recordings(a, b) == []
    # without a fixed created_utc only recording.json differs, and diff_recordings ignores that
    c = make_recording(tmp_path / "c", created_utc=None)
    assert diff_recordings(a, c) == [] and diff_recordings(a, c, ignore_created_utc=False) == [
        "recording.json"
    ]
    (c / "frames" / "rgb" / "000001.png").write_bytes(b"x")
    (c / "truth" / "world.json").unlink()
    assert diff_recordings(a, c) == ["frames/rgb/000001.png", "truth/world.json"]


# ---------------------------------------------------------------- atomic writes
def test_exception_leaves_nothing(tmp_path: Path):
    with pytest.raises(RuntimeError), RecordingWriter(tmp_path, "r1", robot=TEST_ROBOT) as w:
        w.set_calibration(imu={})
        w.add_stream("imu", *drive_arrays()["imu"])
        raise RuntimeError("simulation crashed")
    assert list(tmp_path.iterdir()) == []


def test_interrupted_writer_not_accepted(tmp_path: Path):
    w = RecordingWriter(tmp_path, "r1", robot=TEST_ROBOT)
    w.set_calibration(imu={})
    w.add_stream("imu", *drive_arrays()["imu"])
    w.add_frame(0.0, pattern_rgb(0))
    # the process "dies" here: close() never runs
    assert not (tmp_path / "r1").exists()
    tmp = w.tmp_path
    assert tmp.is_dir() and (tmp / "streams" / "imu.csv").is_file()
    assert tmp.name.startswith(".tmp-r1-")
    assert list_recordings(tmp_path) == []
    with pytest.raises(RecordingError, match="temporary, incomplete"):
        open_recording(tmp)
    w.abort()
    assert not tmp.exists()


def test_writer_overwrite_never_replaces_a_folder_that_is_not_a_recording(tmp_path: Path):
    folder = tmp_path / "r1"
    (folder / "chapters").mkdir(parents=True)
    (folder / "thesis.tex").write_text("\\chapter{Terrain}")
    with pytest.raises(RecordingError, match=r"refusing to replace .*thesis\.tex"):
        RecordingWriter(tmp_path, "r1", robot=TEST_ROBOT, overwrite=True)
    assert (folder / "thesis.tex").read_text() == "\\chapter{Terrain}"
    assert (folder / "chapters").is_dir()


def test_refuses_overwrite_then_replaces(tmp_path: Path):
    path = make_recording(tmp_path, n_frames=2)
    with pytest.raises(RecordingError, match="already exists.*overwrite=True"):
        make_recording(tmp_path, n_frames=2)
    make_recording(tmp_path, n_frames=3, overwrite=True)
    assert len(open_recording(path).frames) == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r0000"]  # no .tmp / .old left


def test_invalid_data_is_not_renamed_into_place(tmp_path: Path):
    t, v = drive_arrays()["imu"]
    v = v.copy()
    v[10, 2] = np.nan
    w = RecordingWriter(tmp_path, "r1", robot=TEST_ROBOT)
    w.set_calibration(imu={})
    w.add_stream("imu", t, v)
    with pytest.raises(
        RecordingError,
        match=r"recording 'r1': stream 'imu': 1 sample\(s\) with NaN/inf values \(columns \['az'\]\), first at index 10",
    ):
        w.close()
    assert list(tmp_path.iterdir()) == []


def test_calibration_required_by_writer(tmp_path: Path):
    w = RecordingWriter(tmp_path, "r1", robot=TEST_ROBOT)
    w.add_stream("imu", *drive_arrays()["imu"])
    with pytest.raises(RecordingError, match="calibration missing"):
        w.close()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (
            lambda w: w.add_stream("imu", np.arange(3.0), np.zeros((3, 5))),
            r"stream 'imu'.*5 columns but 6",
        ),
        (
            lambda w: w.add_stream("imu", np.arange(3.0), np.zeros((4, 6))),
            r"stream 'imu': expected t \(N,\)",
        ),
        (
            lambda w: w.add_stream("imu", np.arange(3.0), np.zeros((3, 6)), columns=list("abcdef")),
            r"columns \['a'",
        ),
        (
            lambda w: w.add_stream("mine", np.arange(3.0), np.zeros((3, 1))),
            "columns and units are required",
        ),
        (
            lambda w: w.add_frame(0.0, np.zeros((4, 4, 3), np.float32)),
            r"frame 0: rgb must be \(H, W, 3\) uint8",
        ),
        (lambda w: w.set_outcome("flew"), "outcome 'flew'"),
        (
            lambda w: w.set_segments([{"t_start": 2.0, "t_end": 1.0}]),
            "segment 0: t_start 2.0 after t_end",
        ),
        (
            lambda w: w.set_calibration(
                camera={"width": 4, "height": 4, "K": np.eye(2), "T_base_cam": np.eye(4)}
            ),
            r"camera.K: expected a finite 3x3",
        ),
        (
            lambda w: w.set_calibration(camera={"width": 4, "height": 4, "K": np.eye(3)}),
            "camera field 'T_base_cam' missing",
        ),
    ],
)
def test_writer_rejects_bad_arguments(tmp_path: Path, call, match):
    with (
        pytest.raises(RecordingError, match=match),
        RecordingWriter(tmp_path, "r1", robot=TEST_ROBOT) as w,
    ):
        call(w)
    assert list(tmp_path.iterdir()) == []


def test_writer_rejects_bad_frames_sequence(tmp_path: Path):
    with RecordingWriter(tmp_path, "r1", robot=TEST_ROBOT) as w:
        w.add_frame(1.0, pattern_rgb(0), pattern_depth(0))
        with pytest.raises(RecordingError, match="frame 1: timestamp 1.0 not finite or not after"):
            w.add_frame(1.0, pattern_rgb(1), pattern_depth(1))
        with pytest.raises(RecordingError, match="frame 1: depth given for some frames only"):
            w.add_frame(2.0, pattern_rgb(1))
        with pytest.raises(RecordingError, match=r"frame 1: rgb shape \(4, 4\)"):
            w.add_frame(2.0, np.zeros((4, 4, 3), np.uint8), np.ones((4, 4)))
        w.abort()


def test_bad_names(tmp_path: Path):
    for bad in ("", "../x", ".hidden", "a/b"):
        with pytest.raises(RecordingError, match="recording name"):
            RecordingWriter(tmp_path, bad, robot=TEST_ROBOT)
    with pytest.raises(RecordingError, match="robot must be a dict"):
        RecordingWriter(tmp_path, "ok", robot={})


# ---------------------------------------------------------------- validator
def _expect_invalid(rec: Path, *patterns: str) -> RecordingError:
    with pytest.raises(RecordingError) as info:
        open_recording(rec)
    msg = str(info.value)
    assert msg.startswith(f"recording '{rec.name}' is invalid")
    for p in patterns:
        assert any(__import__("re").search(p, line) for line in info.value.problems), (
            p,
            info.value.problems,
        )
    return info.value


def test_missing_stream_file(rec_path: Path):
    (rec_path / "streams" / "wheels.csv").unlink()
    _expect_invalid(rec_path, r"recording 'r0000': stream 'wheels': file .*wheels.csv is missing")


def test_missing_stream_asked_for(rec_path: Path):
    rec = open_recording(rec_path)
    with pytest.raises(
        RecordingError, match=r"stream 'lidar' missing; the recording has streams \['pose'"
    ):
        rec.stream("lidar")


def test_non_increasing_timestamps(rec_path: Path):
    def swap(d):
        d[[100, 101], 0] = d[[101, 100], 0]
        return d

    _rewrite_stream(rec_path, "imu", swap)
    _expect_invalid(
        rec_path, r"stream 'imu': timestamps not increasing at 1 sample\(s\), first at index 101"
    )


def test_nan_and_inf(rec_path: Path):
    def spoil(d):
        d[5, 1] = np.nan
        d[7, 3] = np.inf
        return d

    _rewrite_stream(rec_path, "odometry", spoil)
    _expect_invalid(
        rec_path,
        r"stream 'odometry': 2 sample\(s\) with NaN/inf values \(columns \['x', 'z'\]\), first at index 5",
    )


def test_wrong_columns(rec_path: Path):
    text = (rec_path / "streams" / "cmd.csv").read_text().replace("t,v,omega", "t,v,yaw_rate", 1)
    (rec_path / "streams" / "cmd.csv").write_text(text)
    _expect_invalid(rec_path, r"stream 'cmd': file streams/cmd.csv header \['t', 'v', 'yaw_rate'\]")


def test_ragged_rows(rec_path: Path):
    lines = (rec_path / "streams" / "bumper.csv").read_text().splitlines()
    lines[4] = lines[4] + ",1.0"
    (rec_path / "streams" / "bumper.csv").write_text("\n".join(lines) + "\n")
    _expect_invalid(rec_path, r"stream 'bumper': file .*bumper.csv is not a table of numbers")


def test_non_unit_quaternion_and_bad_contact(rec_path: Path):
    def scale(d):
        d[3, 4:8] *= 1.1
        return d

    def contact(d):
        d[2, 1] = 0.5
        return d

    _rewrite_stream(rec_path, "pose", scale)
    _rewrite_stream(rec_path, "bumper", contact)
    _expect_invalid(
        rec_path,
        r"stream 'pose': quaternion .* not unit length at index 3",
        r"stream 'bumper': column 'contact' must be 0 or 1",
    )


def test_missing_frame(rec_path: Path):
    (rec_path / "frames" / "rgb" / "000002.png").unlink()
    _expect_invalid(
        rec_path,
        r"1 missing or unreadable frame file\(s\): frame 2: rgb file frames/rgb/000002.png missing",
    )


def test_unreadable_frame(rec_path: Path):
    (rec_path / "frames" / "depth" / "000001.png").write_bytes(b"not an image")
    _expect_invalid(rec_path, r"frame 1: depth file frames/depth/000001.png unreadable")
    # a file with a valid signature but nothing after it is caught by the header check too
    (rec_path / "frames" / "depth" / "000001.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 20)
    for decode in (False, True):
        problems = validate_recording(rec_path, decode_frames=decode, raise_on_error=False)
        assert len(problems) == 1 and "frame 1: depth file" in problems[0], problems
        assert "unreadable (not a complete png16_mm file: no IHDR chunk" in problems[0]
    rec = open_recording(rec_path, validate=False)  # read anyway: the frame names its file
    with pytest.raises(
        RecordingError, match=r"recording 'r0000': frame 1: depth file .*000001.png is unreadable"
    ):
        rec.frames[1].depth()


def test_frame_dtype_and_shape_mismatch(rec_path: Path):
    import cv2

    cv2.imwrite(
        str(rec_path / "frames" / "depth" / "000000.png"), np.zeros((HEIGHT, WIDTH), np.uint8)
    )
    cv2.imwrite(
        str(rec_path / "frames" / "rgb" / "000003.png"), np.zeros((HEIGHT + 1, WIDTH, 3), np.uint8)
    )
    problems = validate_recording(rec_path, raise_on_error=False)
    assert len(problems) == 1
    assert (
        "frame 0: depth file frames/depth/000000.png holds 8-bit grey pixels, recording.json "
        "frames.depth.format 'png16_mm' needs 16-bit grey" in problems[0]
    )
    assert (
        "frame 3: rgb file frames/rgb/000003.png is 32x25, calibration camera is 32x24"
        in problems[0]
    )


def test_first_frame_checked_against_calibration_on_open(tmp_path: Path):
    import cv2

    rec = make_recording(tmp_path)
    cv2.imwrite(
        str(rec / "frames" / "rgb" / "000000.png"), np.zeros((HEIGHT, WIDTH + 2, 3), np.uint8)
    )
    _expect_invalid(
        rec, r"frame 0: rgb file frames/rgb/000000.png is 34x24, calibration camera is 32x24"
    )


def test_frames_csv_count_mismatch(rec_path: Path):
    lines = (rec_path / "frames" / "frames.csv").read_text().splitlines()
    (rec_path / "frames" / "frames.csv").write_text("\n".join(lines[:-1]) + "\n")
    _expect_invalid(rec_path, r"frames/frames.csv has 3 rows, recording.json frames.count is 4")


def test_calibration_missing(rec_path: Path):
    (rec_path / "calibration.json").unlink()
    with pytest.raises(RecordingError, match=r"recording 'r0000': calibration missing"):
        open_recording(rec_path)
    problems = validate_recording(rec_path, raise_on_error=False)
    assert problems == ["recording 'r0000': calibration missing (calibration.json not found)"]


def test_calibration_incomplete(rec_path: Path):
    cal = json.loads((rec_path / "calibration.json").read_text())
    del cal["imu"]
    cal["camera"]["K"] = [[1, 0], [0, 1]]
    (rec_path / "calibration.json").write_text(json.dumps(cal))
    _expect_invalid(rec_path, r"section 'imu' missing", r"camera.K must be a finite 3x3 matrix")


def test_not_a_recording(tmp_path: Path):
    with pytest.raises(RecordingError, match="no recording.json"):
        open_recording(tmp_path)
    (tmp_path / "recording.json").write_text("{broken")
    with pytest.raises(RecordingError, match="not valid JSON"):
        open_recording(tmp_path)


def test_list_recordings_reports_strays(tmp_path: Path):
    make_recording(tmp_path, "b", n_frames=0)
    make_recording(tmp_path, "a", n_frames=0)
    (tmp_path / "notes").mkdir()
    (tmp_path / ".tmp-c-123").mkdir()
    problems: list[str] = []
    assert [p.name for p in list_recordings(tmp_path, problems)] == ["a", "b"]
    assert len(problems) == 1 and "notes: not a recording" in problems[0]
    with pytest.warns(UserWarning, match="notes: not a recording"):
        list_recordings(tmp_path)
    assert list_recordings(tmp_path / "a") == [tmp_path / "a"]


def test_truth_validation(rec_path: Path):
    info = json.loads((rec_path / "truth" / "world.json").read_text())
    info["classes"] = {"0": "grass"}
    (rec_path / "truth" / "world.json").write_text(json.dumps(info))
    _expect_invalid(rec_path, r"truth: class_map holds ids \[1\] not in world.json classes")


# ---------------------------------------------------------------- repair
def test_repair_counts_and_fixes(rec_path: Path):
    def spoil(d):
        d[10, 3] = np.nan  # NaN az
        d[20, 0] = d[19, 0]  # duplicated timestamp
        d[30, 5] = -np.inf
        return d

    _rewrite_stream(rec_path, "imu", spoil)
    n = read_stream_csv(rec_path / "streams" / "imu.csv", "imu")[1].shape[0]
    with pytest.raises(RecordingError):
        open_recording(rec_path)
    assert repair_recording(rec_path, dry_run=True) == {
        "imu": {"nonfinite": 2, "nonincreasing": 1, "kept": n - 3}
    }
    with pytest.raises(RecordingError):
        open_recording(rec_path)  # dry run changed nothing
    report = repair_recording(rec_path)
    assert report == {"imu": {"nonfinite": 2, "nonincreasing": 1, "kept": n - 3}}
    rec = open_recording(rec_path)
    t_ref = drive_arrays()["imu"][0]
    assert np.array_equal(rec.stream("imu").t, np.delete(t_ref, [10, 20, 30]))
    assert rec.user_meta["repairs"][0]["removed"] == report
    assert np.array_equal(rec.stream("pose").t, drive_arrays()["pose"][0])  # others untouched


def test_repair_refuses_too_much(rec_path: Path):
    def spoil(d):
        d[:50, 3] = np.nan
        return d

    _rewrite_stream(rec_path, "imu", spoil)
    before = (rec_path / "streams" / "imu.csv").read_bytes()
    with pytest.raises(
        RecordingError, match=r"stream 'imu': repair would remove 50 of 400 samples"
    ):
        repair_recording(rec_path)
    assert (rec_path / "streams" / "imu.csv").read_bytes() == before
    assert repair_recording(rec_path, max_removed_fraction=0.2)["imu"]["nonfinite"] == 50


def test_copy_is_still_valid(rec_path: Path, tmp_path: Path):
    # a recording is self-contained: relative paths only
    dst = tmp_path / "moved" / "r0000"
    shutil.copytree(rec_path, dst)
    assert np.array_equal(open_recording(dst).frames[0].rgb(), pattern_rgb(0))


def test_concurrent_writer_loses_cleanly(tmp_path: Path):
    """Two writers of one name: the second close() fails with a clear error, the first stays intact."""
    w1 = RecordingWriter(tmp_path, "r1", robot=TEST_ROBOT)
    w2 = RecordingWriter(tmp_path, "r1", robot=TEST_ROBOT)
    w2.tmp_path = tmp_path / ".tmp-r1-other"  # as if from another process
    w2.tmp_path.mkdir()
    (w2.tmp_path / "streams").mkdir()
    for w, scale in ((w1, 1.0), (w2, 1.5)):  # 2x would be an implausible 2 g at rest
        w.set_calibration(imu={})
        t, v = drive_arrays()["imu"]
        w.add_stream("imu", t, scale * v)
    w1.close()
    with pytest.raises(RecordingError, match="already exists"):
        w2.close()
    assert np.array_equal(
        open_recording(tmp_path / "r1").stream("imu").values, drive_arrays()["imu"][1]
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r1"]


def test_legacy_driver_names_are_normalised_when_reading(tmp_path):
    from trav_nets.recordings.format import LEGACY_DRIVER_NAMES

    assert LEGACY_DRIVER_NAMES == {
        "straight_runs": "straight_segments",
        "seed004_runs": "manta_thesis_trials",
    }
    path = make_recording(tmp_path)
    meta = json.loads((path / "recording.json").read_text())
    meta["segments"][0]["driver"] = "straight_runs"  # as written before the rename
    (path / "recording.json").write_text(json.dumps(meta))
    rec = open_recording(path)
    assert [s["driver"] for s in rec.segments] == ["straight_segments", "straight"]
    # the file on disk is not rewritten
    assert json.loads((path / "recording.json").read_text())["segments"][0]["driver"] == (
        "straight_runs"
    )
