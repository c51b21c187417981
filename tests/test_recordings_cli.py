"""``python -m trav_nets``: bad paths give one line ``trav_nets <command>: <message>`` and exit
2; ``validate`` of an empty folder is an error; ``repair`` says what it leaves wrong."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from _recording_factory import TEST_ROBOT, make_recording
from trav_nets.__main__ import main
from trav_nets.recordings import export_bag, validate_recording
from trav_nets.recordings.format import read_stream_csv, write_stream_csv


def _files(root: Path) -> dict[str, bytes]:
    """Every file under ``root`` (relative path -> bytes): what must survive a refusal."""
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in root.rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def place(tmp_path_factory) -> Path:
    """A folder with a recording, a bag of it, a robot config, a BorealTC run, a file, an empty
    folder and a folder of someone's work."""
    p = tmp_path_factory.mktemp("place")
    rec = make_recording(p / "recs")
    export_bag(rec, p / "d.mcap")
    (p / "conf" / "robot").mkdir(parents=True)
    (p / "conf" / "robot" / "testbot.yaml").write_text(json.dumps(TEST_ROBOT))  # JSON is YAML
    (p / "src" / "ICE").mkdir(parents=True)
    rows = ["time,wx,wy,wz,ax,ay,az"] + [f"{i / 100!r},0,0,0,0,0,9.8" for i in range(50)]
    (p / "src" / "ICE" / "imu_00.csv").write_text("\n".join(rows) + "\n")
    (p / "afile").write_text("a file\n")
    (p / "empty").mkdir()
    (p / "thesis" / "chapters").mkdir(parents=True)
    (p / "thesis" / "thesis.tex").write_text("...\n")
    return p


BAG_EXPECTED = "expected a ROS 1 .bag file, a ROS 2 bag folder, or a .mcap / .db3 file"
IMPORT = ["bag", "import", "{p}/d.mcap", "{p}/out", "robot=testbot", "--conf-dir", "{p}/conf"]
# (argv, the message after "trav_nets <command>: "; a trailing "..." means "starts with")
BAD_INPUTS = [
    (["bag", "export", "{p}/nope", "{p}/o.mcap"], "RECORDING '{p}/nope' does not exist"),
    (["bag", "export", "{p}/afile", "{p}/o.mcap"], "RECORDING '{p}/afile' is a file, expected a folder"),
    (["bag", "export", "{p}/empty", "{p}/o.mcap"], "RECORDING '{p}/empty' is a folder without recording.json, not a recording"),
    (["bag", "export", "{p}/recs/r0000", "{p}/afile/o.mcap"], "output folder '{p}/afile' is a file, expected a folder"),
    (["bag", "export", "{p}/recs/r0000", "{p}/afile/x/o.mcap"], "output folder '{p}/afile/x' cannot be created: '{p}/afile' is a file"),
    (["bag", "export", "{p}/recs/r0000", "{p}/thesis", "--overwrite"], "refusing to replace {p}/thesis: it is not a ROS bag folder (metadata.yaml and .mcap/.db3 files only; not ours: chapters/, thesis.tex)"),
    (["bag", "export", "{p}/recs/r0000", "{p}/d.mcap"], "{p}/d.mcap already exists; pass overwrite=True (--overwrite) to replace it"),
    (["bag", "import", "{p}/nope", *IMPORT[3:]], "bag '{p}/nope': not found"),
    (["bag", "import", "{p}/empty", *IMPORT[3:]], f"bag '{{p}}/empty': a folder without metadata.yaml, not a ROS 2 bag folder ({BAG_EXPECTED})"),
    (["bag", "import", "{p}/recs/r0000", *IMPORT[3:]], f"bag '{{p}}/recs/r0000': a folder without metadata.yaml, not a ROS 2 bag folder ({BAG_EXPECTED})"),
    (["bag", "import", "{p}/afile", *IMPORT[3:]], f"bag '{{p}}/afile': cannot be read as a ROS 1/ROS 2 bag ({BAG_EXPECTED}): ..."),
    ([*IMPORT[:3], "{p}/afile", *IMPORT[4:]], "OUT_DIR '{p}/afile' is a file, expected a folder"),
    ([*IMPORT[:4], "robot=nobot", *IMPORT[5:]], "robot='nobot': no robot config named 'nobot' in {p}/conf/robot; available: ['testbot']"),
    ([*IMPORT[:3], "{p}", *IMPORT[4:], "--name", "thesis", "--overwrite"], "bag '{p}/d.mcap': recording 'thesis': refusing to replace {p}/thesis: it is not a recording written by trav_nets (not ours: no recording.json with format 'trav_nets.recording', chapters/, thesis.tex); move it away or choose another output folder"),
    (["import", "borealtc", "{p}/nope", "{p}/out"], "SRC_DIR '{p}/nope' does not exist"),
    (["import", "borealtc", "{p}/afile", "{p}/out"], "SRC_DIR '{p}/afile' is a file, expected a folder"),
    (["import", "borealtc", "{p}/empty", "{p}/out"], "BorealTC source {p}/empty: no imu_NN.csv / pro_NN.csv files in it or its sub-folders"),
    (["import", "borealtc", "{p}/src", "{p}/afile"], "OUT_DIR '{p}/afile' is a file, expected a folder"),
    (["inspect", "{p}/nope"], "PATH '{p}/nope' does not exist"),
    (["inspect", "{p}/afile"], "PATH '{p}/afile' is a file, expected a folder"),
    (["inspect", "{p}/empty"], "{p}/empty: no recordings found"),
    (["validate", "{p}/nope"], "PATH '{p}/nope' does not exist"),
    (["validate", "{p}/afile"], "PATH '{p}/afile' is a file, expected a folder"),
    (["validate", "{p}/empty"], "{p}/empty: no recordings found"),
    (["validate", "{p}/recs/r0000/streams"], "{p}/recs/r0000/streams: no recordings found"),
    (["repair", "{p}/nope"], "RECORDING '{p}/nope' does not exist"),
    (["repair", "{p}/afile"], "RECORDING '{p}/afile' is a file, expected a folder"),
    (["repair", "{p}/empty"], "RECORDING '{p}/empty' is a folder without recording.json, not a recording"),
]  # fmt: skip


@pytest.mark.parametrize(("argv", "expected"), BAD_INPUTS, ids=[" ".join(a) for a, _ in BAD_INPUTS])
def test_bad_inputs_give_one_line_naming_them(place: Path, capsys, argv, expected):
    argv = [a.format(p=place) for a in argv]
    before = _files(place), sorted(place.rglob("*"))
    assert main(argv) == 2
    captured = capsys.readouterr()
    command = " ".join(argv[:2] if argv[0] in ("bag", "import") else argv[:1])
    head = f"trav_nets {command}: " + expected.format(p=place).removesuffix("...")
    assert captured.err.count("\n") == 1 and captured.err.endswith("\n"), captured.err
    if expected.endswith("..."):
        assert captured.err.startswith(head), captured.err
    else:
        assert captured.err == head + "\n"
    # nothing written, nothing removed
    assert captured.out == "" and (_files(place), sorted(place.rglob("*"))) == before


def test_bad_input_from_the_shell(place: Path):
    run = subprocess.run(
        [sys.executable, "-m", "trav_nets", "repair", str(place / "nope")],
        capture_output=True,
        text=True,
    )
    assert (run.returncode, run.stdout) == (2, "")
    assert run.stderr == f"trav_nets repair: RECORDING '{place / 'nope'}' does not exist\n"


def test_validate_empty_folder_is_an_error(tmp_path: Path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["validate", str(tmp_path / "empty")]) == 2
    captured = capsys.readouterr()
    assert captured.err == f"trav_nets validate: {tmp_path / 'empty'}: no recordings found\n"
    assert "0 valid" not in captured.out


# ------------------------------------------------------------------- repair
def _nan_in_imu(rec: Path) -> None:
    header, data = read_stream_csv(rec / "streams" / "imu.csv", "imu")
    data[5, 2] = np.nan
    write_stream_csv(rec / "streams" / "imu.csv", data[:, 0], data[:, 1:], header[1:])


def test_repair_says_what_remains_wrong(tmp_path: Path, capsys):
    rec = make_recording(tmp_path)
    _nan_in_imu(rec)
    (rec / "frames" / "rgb" / "000001.png").unlink()
    missing = "frame 1: rgb file frames/rgb/000001.png missing"
    before = _files(rec)
    assert main(["repair", str(rec), "--dry-run"]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "imu: would remove 1 NaN/inf and 0 non-increasing sample(s), kept 399"
    assert out[1] == "1 problem(s) would remain that repair does not fix:"
    assert len(out) == 3 and missing in out[2]  # the NaN is not among them: repair fixes it
    assert _files(rec) == before
    assert main(["repair", str(rec)]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "imu: removed 1 NaN/inf and 0 non-increasing sample(s), kept 399"
    assert out[1] == "1 problem(s) remain that repair does not fix:" and missing in out[2]
    assert main(["repair", str(rec)]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "nothing to repair" and missing in out[2]
    (problem,) = validate_recording(rec, raise_on_error=False)
    assert missing in problem


@pytest.mark.parametrize("value", ["5", "nan", "-0.1", "abc"])
def test_repair_refuses_a_fraction_outside_0_1_naming_the_option(tmp_path, capsys, value):
    """A fraction of 5 or NaN once let repair remove 599 of 600 samples with exit 0."""
    rec = make_recording(tmp_path)
    _nan_in_imu(rec)
    before = _files(rec)
    with pytest.raises(SystemExit) as exit_info:
        main(["repair", str(rec), "--max-removed-fraction", value])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "--max-removed-fraction" in err and "expected a finite number in [0, 1]" in err
    assert _files(rec) == before


def test_repair_library_refuses_nan_and_says_a_reversed_stream_wants_sorting(tmp_path):
    from trav_nets.recordings import repair_recording
    from trav_nets.recordings.format import RecordingError

    rec = make_recording(tmp_path)
    with pytest.raises(RecordingError, match=r"max_removed_fraction=nan: expected a fraction"):
        repair_recording(rec, max_removed_fraction=float("nan"))
    imu = rec / "streams" / "imu.csv"
    header, data = read_stream_csv(imu, "imu")
    reversed_t = data[::-1, 0].copy()  # time-reversed: every step after the first goes back
    write_stream_csv(imu, reversed_t, data[:, 1:], header[1:])
    before = _files(rec)
    n = data.shape[0]
    with pytest.raises(RecordingError) as err:
        repair_recording(rec, streams=["imu"])
    message = str(err.value)
    assert f"would remove {n - 1} of {n} samples" in message
    assert f"{n - 1} of its {n - 1} time steps go backwards" in message and "sort it" in message
    assert "nothing changed" in message and _files(rec) == before


def test_bag_import_refuses_a_depth_tolerance_that_is_not_positive(place, capsys):
    """``--depth-tolerance-s -1`` once dropped every frame with exit 0."""
    for value in ("-1", "0", "inf", "nan"):
        with pytest.raises(SystemExit) as exit_info:
            main([a.format(p=place) for a in IMPORT] + ["--depth-tolerance-s", value])
        assert exit_info.value.code == 2
        err = capsys.readouterr().err
        assert "--depth-tolerance-s" in err and "expected a finite number > 0" in err
    assert not (place / "out").exists()
