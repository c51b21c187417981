"""BorealTC CSV import: a tiny synthetic folder, and the real data when /work/shared has it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from trav_nets.__main__ import main
from trav_nets.recordings import RecordingError, open_recording
from trav_nets.recordings.borealtc import detect_time_unit, import_borealtc

REAL = Path("/work/shared/data/borealtc")


def _write_run(
    folder: Path,
    run: str,
    n_imu: int = 50,
    n_pro: int = 4,
    imu: bool = True,
    nan_at: int | None = None,
):
    folder.mkdir(parents=True, exist_ok=True)
    if imu:
        t = np.arange(n_imu) / 100
        rows = ["time,wx,wy,wz,ax,ay,az"]
        for i, ti in enumerate(t.tolist()):
            az = "nan" if i == nan_at else repr(9.8 + 0.01 * i)
            rows.append(f"{ti!r},{0.01 * i!r},0.2,0.3,-1.5,2.5,{az}")
        (folder / f"imu_{run}.csv").write_text("\n".join(rows) + "\n")
    rows = ["time,curL,curR,velL,velR"] + [
        f"{i / 6.5!r},{1.0 + i},2.0,0.5,{0.25 * i!r}" for i in range(n_pro)
    ]
    (folder / f"pro_{run}.csv").write_text("\n".join(rows) + "\n")


def test_synthetic_folder(tmp_path: Path):
    src = tmp_path / "borealtc"
    _write_run(src / "ASPHALT", "00")
    _write_run(src / "SNOW", "03")
    _write_run(src / "SNOW", "04", imu=False)
    result = import_borealtc(src, tmp_path / "recs", robot={"name": "husky"})
    assert [p.name for p in result.paths] == ["borealtc-asphalt-00", "borealtc-snow-03"]
    assert result.skipped == ["SNOW/pro_04.csv: no imu_04.csv, run skipped"]
    rec = open_recording(result.paths[1])
    assert (
        rec.source == "borealtc"
        and rec.user_meta["terrain"] == "SNOW"
        and rec.user_meta["run"] == "03"
    )
    assert rec.streams() == ["imu", "motors"] and not rec.has_camera
    imu = rec.stream("imu")
    # columns reordered from time,wx,wy,wz,ax,ay,az to ax,ay,az,wx,wy,wz
    assert imu.values[7].tolist() == [-1.5, 2.5, 9.8 + 0.07, 0.01 * 7, 0.2, 0.3]
    assert np.array_equal(imu.t, np.arange(50) / 100)
    motors = rec.stream("motors")
    assert motors.columns == ("cur_l", "cur_r", "vel_l", "vel_r") and motors.units == (
        "A",
        "A",
        "m/s",
        "m/s",
    )
    assert motors.values[3].tolist() == [4.0, 2.0, 0.5, 0.75]
    assert rec.meta["streams"]["motors"]["rate_hz"] == pytest.approx(6.5)


def test_single_terrain_folder_and_cli(tmp_path: Path, capsys):
    _write_run(tmp_path / "ICE", "01")
    _write_run(tmp_path / "ICE", "02", imu=False)
    assert main(["import", "borealtc", str(tmp_path / "ICE"), str(tmp_path / "recs")]) == 0
    captured = capsys.readouterr()
    assert "wrote 1 recording(s)" in captured.out and "skipped 1 run(s)" in captured.out
    assert "skipped: ICE/pro_02.csv: no imu_02.csv, run skipped" in captured.err
    assert open_recording(tmp_path / "recs" / "borealtc-ice-01").user_meta["terrain"] == "ICE"


def test_bad_header(tmp_path: Path):
    _write_run(tmp_path / "ASPHALT", "00")
    f = tmp_path / "ASPHALT" / "imu_00.csv"
    f.write_text(f.read_text().replace("time,wx", "t,wx", 1))
    with pytest.raises(
        RecordingError,
        match=r"BorealTC import: file .*imu_00.csv: header \['t', 'wx'.*expected \['time', 'wx'",
    ):
        import_borealtc(tmp_path, tmp_path / "recs", robot={"name": "husky"})


def test_nan_needs_repair(tmp_path: Path):
    _write_run(tmp_path / "ASPHALT", "00", n_imu=200, nan_at=17)
    with pytest.raises(
        RecordingError,
        match=r"(?s)BorealTC run ASPHALT/00: .*stream 'imu': 1 sample\(s\) with NaN.*--repair",
    ):
        import_borealtc(tmp_path, tmp_path / "recs", robot={"name": "husky"})
    assert not (tmp_path / "recs").exists() or list((tmp_path / "recs").iterdir()) == []
    result = import_borealtc(tmp_path, tmp_path / "recs", robot={"name": "husky"}, repair=True)
    assert result.notes == [
        "borealtc-asphalt-00: repair removed 1 NaN/inf and 0 non-increasing sample(s) from 'imu', kept 199"
    ]
    rec = open_recording(result.paths[0])
    assert (
        len(rec.stream("imu")) == 199
        and rec.user_meta["repairs"][0]["removed"]["imu"]["nonfinite"] == 1
    )


def test_empty_source(tmp_path: Path):
    with pytest.raises(RecordingError, match="no imu_NN.csv / pro_NN.csv files"):
        import_borealtc(tmp_path, tmp_path / "recs")


@pytest.mark.skipif(
    not REAL.is_dir(), reason="BorealTC data not available (/work/shared/data/borealtc)"
)
def test_real_borealtc_flooring(tmp_path: Path):
    result = import_borealtc(REAL / "FLOORING", tmp_path / "recs")
    # FLOORING: 8 runs with IMU, imu_04 and imu_06 were not copied (only pro_*.csv)
    assert len(result.paths) == 8
    assert sorted(result.skipped) == [
        "FLOORING/pro_04.csv: no imu_04.csv, run skipped",
        "FLOORING/pro_06.csv: no imu_06.csv, run skipped",
    ]
    rec = open_recording(result.paths[0])
    assert rec.robot["name"] == "husky" and rec.user_meta["terrain"] == "FLOORING"
    # the published CSVs are in seconds: detected so, nothing converted
    assert set(rec.user_meta["time_units"].values()) == {"s"}
    assert not [n for n in result.notes if "converted to seconds" in n]
    imu = rec.stream("imu")
    rate = (len(imu) - 1) / imu.duration_s
    assert rate == pytest.approx(100.0, rel=0.02)
    # the vertical specific force of a robot on a floor averages to about g
    assert np.mean(imu["az"]) == pytest.approx(9.81, abs=0.3)
    assert rec.meta["streams"]["motors"]["rate_hz"] == pytest.approx(6.5, rel=0.1)


# ------------------------------------------------------------------ time units
EPOCH_S = 1_700_000_000.0  # 2023-11-14, a wall-clock start


def _write_run_in_unit(folder: Path, run: str, scale: float, t0_s: float = 0.0, imu_hz=100.0):
    """imu_NN.csv (200 samples at ``imu_hz``) and pro_NN.csv (13 at 6.5 Hz) with the time
    column written as ``(t0_s + t) / scale`` (scale 1e-9: nanoseconds, as integers when whole)."""
    folder.mkdir(parents=True, exist_ok=True)
    t_imu = t0_s + np.arange(200) / imu_hz
    t_pro = t0_s + np.arange(13) / 6.5

    def stamp(t: float) -> str:
        v = t / scale
        return str(round(v)) if scale < 1 and abs(v - round(v)) < 1e-3 else repr(v)

    rows = ["time,wx,wy,wz,ax,ay,az"] + [
        f"{stamp(t)},0.1,0.2,0.3,-1.5,2.5,9.8" for t in t_imu.tolist()
    ]
    (folder / f"imu_{run}.csv").write_text("\n".join(rows) + "\n")
    rows = ["time,curL,curR,velL,velR"] + [f"{stamp(t)},1.0,2.0,0.5,0.25" for t in t_pro.tolist()]
    (folder / f"pro_{run}.csv").write_text("\n".join(rows) + "\n")
    return t_imu, t_pro


@pytest.mark.parametrize("t0_s", [0.0, EPOCH_S], ids=["from-zero", "epoch"])
@pytest.mark.parametrize(("unit", "scale"), [("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("ns", 1e-9)])
def test_time_unit_detected_and_converted(tmp_path: Path, unit: str, scale: float, t0_s: float):
    t_imu, t_pro = _write_run_in_unit(tmp_path / "ASPHALT", "00", scale, t0_s)
    result = import_borealtc(tmp_path, tmp_path / "recs", robot={"name": "husky"})
    rec = open_recording(result.paths[0])
    imu, motors = rec.stream("imu"), rec.stream("motors")
    tol = 1e-6 if t0_s else 1e-12  # float64 resolution of an epoch time in seconds
    assert np.allclose(imu.t, t_imu, rtol=0, atol=tol) and np.allclose(motors.t, t_pro, atol=tol)
    assert rec.duration_s == pytest.approx(199 / 100, abs=1e-5)
    assert rec.meta["streams"]["motors"]["rate_hz"] == pytest.approx(6.5, rel=1e-5)
    assert rec.user_meta["time_units"] == {"imu_00.csv": unit, "pro_00.csv": unit}
    converted = [n for n in result.notes if "converted to seconds" in n]
    if unit == "s":
        assert converted == []
    else:
        assert converted == [
            f"ASPHALT/imu_00.csv: column 'time' is in {unit}, converted to seconds",
            f"ASPHALT/pro_00.csv: column 'time' is in {unit}, converted to seconds",
        ]


def test_fast_imu_in_milliseconds_is_not_taken_for_seconds(tmp_path: Path):
    """1 kHz in ms has a step of 1: also a plausible 1 Hz in seconds; 1 kHz is nearer 100 Hz."""
    t_imu, _ = _write_run_in_unit(tmp_path / "ICE", "00", 1e-3, imu_hz=1000.0)
    rec = open_recording(import_borealtc(tmp_path, tmp_path / "recs", robot={"name": "h"}).paths[0])
    assert np.allclose(rec.stream("imu").t, t_imu, atol=1e-12)
    assert rec.user_meta["time_units"]["imu_00.csv"] == "ms"


def test_detect_time_unit_prefers_a_wall_clock_reading():
    # a 0.2 step is 5 Hz in s (nearer the 6.5 Hz nominal) or 5 kHz in ms; the start only makes
    # sense as a Unix time in ms
    t = EPOCH_S * 1e3 + 0.2 * np.arange(20)
    assert detect_time_unit(t, 6.5, "f") == ("ms", pytest.approx(5000.0, rel=1e-3))
    assert detect_time_unit(0.2 * np.arange(20), 6.5, "f") == ("s", pytest.approx(5.0))


@pytest.mark.parametrize(
    ("times", "message"),
    [
        (np.arange(200) * 1e-5, r"median time step 1e-05 gives no plausible sample rate \(1e\+05 Hz in s, 1e\+08 Hz in ms"),
        (np.zeros(200), r"median time step 0.0 is not positive"),
        (np.array([3.0]), r"1 finite timestamp\(s\), need 2 to detect the time unit"),
    ],
    ids=["100 kHz", "constant", "one sample"],
)  # fmt: skip
def test_implausible_times_are_refused_naming_file_and_column(tmp_path: Path, times, message):
    folder = tmp_path / "SNOW"
    _write_run(folder, "00")
    rows = ["time,wx,wy,wz,ax,ay,az"] + [f"{t!r},0.1,0.2,0.3,-1.5,2.5,9.8" for t in times.tolist()]
    (folder / "imu_00.csv").write_text("\n".join(rows) + "\n")
    with pytest.raises(
        RecordingError, match=rf"BorealTC import: file .*SNOW/imu_00.csv: column 'time': {message}"
    ):
        import_borealtc(tmp_path, tmp_path / "recs", robot={"name": "husky"})  # fmt: skip
    assert not (tmp_path / "recs").exists() or list((tmp_path / "recs").iterdir()) == []


# ------------------------------------------------------------------ columns by name, bad files
def _write_columns(path: Path, columns: list[str], table: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = [",".join(columns)] + [",".join(repr(float(v)) for v in row) for row in table]
    path.write_text("\n".join(rows) + "\n")


def _run_tables(n_imu: int = 60, n_pro: int = 5) -> tuple[dict, dict]:
    """Column name -> values of an imu and a pro file, every column distinct."""
    t = np.arange(n_imu) / 100
    imu = {"time": t, "wx": 0.1 + t, "wy": 0.2 + t, "wz": 0.3 + t}
    imu |= {"ax": -1.0 - t, "ay": 2.0 + 2 * t, "az": 9.8 + 0.5 * t}
    tp = np.arange(n_pro) / 6.5
    pro = {"time": tp, "curL": 1.0 + tp, "curR": 2.0 + tp, "velL": 0.4 + tp, "velR": 0.5 + tp}
    return imu, pro


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_columns_are_read_by_name_in_any_order(tmp_path: Path, seed: int):
    imu, pro = _run_tables()
    rng = np.random.default_rng(seed)
    imu_cols = [str(c) for c in rng.permutation(list(imu))] + ["temperature"]
    pro_cols = [str(c) for c in rng.permutation(list(pro))]
    imu_extra = {**imu, "temperature": np.full_like(imu["time"], 21.5)}
    pro_cols_upper = [c.upper() if i % 2 else f" {c} " for i, c in enumerate(pro_cols)]
    _write_columns(tmp_path / "Gravel Road" / "imu_03.csv", imu_cols,
                   np.column_stack([imu_extra[c] for c in imu_cols]))  # fmt: skip
    _write_columns(tmp_path / "Gravel Road" / "pro_03.csv", pro_cols_upper,
                   np.column_stack([pro[c] for c in pro_cols]))  # fmt: skip
    result = import_borealtc(tmp_path, tmp_path / "recs", robot={"name": "husky"})
    assert [p.name for p in result.paths] == ["borealtc-gravel-road-03"]
    assert result.notes == ["Gravel Road/imu_03.csv: column(s) ['temperature'] not used"]
    rec = open_recording(result.paths[0])
    assert rec.user_meta["terrain"] == "Gravel Road"
    s = rec.stream("imu")
    for k, col in enumerate(("ax", "ay", "az", "wx", "wy", "wz")):
        assert np.allclose(s.values[:, k], imu[col], rtol=0, atol=1e-12), col
    m = rec.stream("motors")
    for k, col in enumerate(("curL", "curR", "velL", "velR")):
        assert np.allclose(m.values[:, k], pro[col], rtol=0, atol=1e-12), col


def test_missing_column_names_the_file_and_the_column(tmp_path: Path):
    imu, pro = _run_tables()
    cols = ["time", "wx", "wy", "ax", "ay", "az"]  # no wz
    _write_columns(tmp_path / "ICE" / "imu_00.csv", cols, np.column_stack([imu[c] for c in cols]))
    with pytest.raises(
        RecordingError, match=r"file .*ICE/imu_00.csv: header .* lacks column\(s\) \['wz'\]"
    ):
        import_borealtc(tmp_path, tmp_path / "recs", robot={"name": "husky"})  # fmt: skip


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"time,curL,curR,velL,velR\n0.0,1,2,3,4\n0.15,1,2\n", "not a table of numbers"),
        (b"time,curL,curR,velL,velR\n0.0,1,2,3,4\n0.15,1,x,3,4\n", "not a table of numbers"),
        (
            b"time\n0.0\n\xff\xfe\x00binary\x00garbage\n",
            r"line 3: not UTF-8 text \(byte 0xff at offset 9",
        ),
        (b"", "is empty"),
    ],
    ids=["short row", "text value", "binary", "empty"],
)
def test_corrupt_file_names_it_and_writes_nothing(tmp_path: Path, content: bytes, message: str):
    _write_run(tmp_path / "SNOW", "00")
    _write_run(tmp_path / "SNOW", "01")
    (tmp_path / "SNOW" / "pro_01.csv").write_bytes(content)
    with pytest.raises(RecordingError, match=rf"file .*SNOW/pro_01.csv.*{message}"):
        import_borealtc(tmp_path, tmp_path / "recs", robot={"name": "husky"})
    # run 00 is fine and comes first, but every file is checked before anything is written
    assert not (tmp_path / "recs").exists() or list((tmp_path / "recs").iterdir()) == []


def test_missing_file_names_it_and_writes_nothing(tmp_path: Path, monkeypatch):
    _write_run(tmp_path / "SNOW", "00")
    _write_run(tmp_path / "SNOW", "01")
    from trav_nets.recordings import borealtc

    found = borealtc.find_runs(tmp_path)
    gone = found["SNOW"]["01"]["imu"]
    gone.unlink()  # listed, then gone before it is read (a file removed meanwhile)
    monkeypatch.setattr(borealtc, "find_runs", lambda src, ignored=None: found)
    with pytest.raises(RecordingError, match=rf"file {gone} is missing"):
        import_borealtc(tmp_path, tmp_path / "recs", robot={"name": "husky"})
    assert not (tmp_path / "recs").exists() or list((tmp_path / "recs").iterdir()) == []


def test_nan_in_a_later_run_writes_nothing(tmp_path: Path):
    _write_run(tmp_path / "ASPHALT", "00", n_imu=200)
    _write_run(tmp_path / "ASPHALT", "01", n_imu=200, nan_at=40)
    with pytest.raises(
        RecordingError, match=r"ASPHALT/01: file .*imu_01.csv: stream 'imu': 1 sample"
    ):
        import_borealtc(tmp_path, tmp_path / "recs", robot={"name": "husky"})  # fmt: skip
    assert not (tmp_path / "recs").exists() or list((tmp_path / "recs").iterdir()) == []


def test_every_file_not_imported_is_reported_with_a_reason(tmp_path: Path, capsys):
    src = tmp_path / "src"
    _write_run(src / "ASPHALT", "00")
    _write_run(src / "ASPHALT", "01", imu=False)
    (src / "ASPHALT" / "notes.txt").write_text("driven at noon\n")
    (src / "ASPHALT" / "old").mkdir()
    (src / "EMPTY").mkdir()
    (src / "LICENSE").write_text("CC0\n")
    assert main(["import", "borealtc", str(src), str(tmp_path / "recs")]) == 0
    err = capsys.readouterr().err.splitlines()
    assert "skipped: ASPHALT/pro_01.csv: no imu_01.csv, run skipped" in err
    assert sorted(line for line in err if line.startswith("ignored: ")) == [
        "ignored: ASPHALT/notes.txt: not an imu_NN.csv or pro_NN.csv file, ignored",
        "ignored: ASPHALT/old/: a folder inside a terrain folder, ignored",
        "ignored: EMPTY/: no imu_NN.csv / pro_NN.csv files, ignored",
        "ignored: LICENSE: not a terrain folder, ignored",
    ]


def test_terrain_folders_that_collide_in_name_are_refused(tmp_path: Path):
    _write_run(tmp_path / "SANDY_LOAM", "00")
    _write_run(tmp_path / "sandy-loam", "00")
    with pytest.raises(
        RecordingError, match="would both become recording 'borealtc-sandy-loam-00'"
    ):
        import_borealtc(tmp_path, tmp_path / "recs", robot={"name": "husky"})
