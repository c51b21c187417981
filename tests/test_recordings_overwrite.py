"""``overwrite`` replaces only what trav_nets itself wrote (a recording folder, a ROS bag), and
replaces it so that a failure on the way loses nothing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from _recording_factory import TEST_ROBOT, make_recording
from trav_nets.recordings import RecordingError, export_bag, import_bag, open_recording
from trav_nets.recordings import targets as targets_module
from trav_nets.recordings.borealtc import import_borealtc


def _files(root: Path) -> dict[str, bytes]:
    """Every file under ``root`` (relative path -> bytes): what must survive a refusal."""
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in root.rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def source(tmp_path_factory) -> Path:
    return make_recording(tmp_path_factory.mktemp("src"))


def _thesis_folder(path: Path) -> Path:
    (path / "chapters").mkdir(parents=True)
    (path / "thesis.tex").write_text("\\chapter{Results}\n")
    (path / "chapters" / "one.tex").write_text("...\n")
    return path


def test_export_overwrite_refuses_what_is_not_a_bag(source: Path, tmp_path: Path):
    out = _thesis_folder(tmp_path / "somefolder")
    before = _files(out)
    with pytest.raises(
        RecordingError,
        match=r"^bag export: refusing to replace .*somefolder: it is not a ROS bag folder \(metadata.yaml "
        r"and .mcap/.db3 files only; not ours: chapters/, thesis.tex\)$",
    ):
        export_bag(source, out, overwrite=True)
    assert _files(out) == before
    thesis = tmp_path / "thesis.mcap"
    thesis.write_text("not a bag")
    with pytest.raises(
        RecordingError,
        match=r"refusing to replace .*thesis.mcap: it is a file that is not a ROS bag",
    ):
        export_bag(source, thesis, overwrite=True)  # fmt: skip
    assert thesis.read_text() == "not a bag"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["somefolder", "thesis.mcap"]


@pytest.mark.parametrize(
    ("first", "second", "name"), [("sqlite3", "mcap", "drive"), ("mcap", "ros1", "drive.bag")]
)
def test_export_overwrite_replaces_a_bag(
    source: Path, tmp_path: Path, first: str, second: str, name: str
):
    """A ROS 2 bag folder replaced by another one, and by a ROS 1 bag file."""
    out = tmp_path / name
    export_bag(source, out, storage=first)
    export_bag(source, out, storage=second, overwrite=True)
    kind = targets_module.bag_kind(out)
    assert kind == ("ROS 2 bag folder" if second == "mcap" else "ROS 1 bag")
    back = import_bag(out, tmp_path / "back", TEST_ROBOT).path
    assert np.array_equal(open_recording(back).stream("imu").values, open_recording(source).stream("imu").values)  # fmt: skip
    assert sorted(p.name for p in tmp_path.iterdir()) == ["back", name]


def test_failed_export_keeps_the_old_bag(source: Path, tmp_path: Path, monkeypatch):
    out = tmp_path / "d.mcap"
    export_bag(source, out)
    before = out.read_bytes()
    import trav_nets.recordings.bag.export as export_module

    def fail(*args, **kwargs):
        raise RecordingError("disk full (simulated)")

    monkeypatch.setattr(export_module, "_write_messages", fail)
    with pytest.raises(RecordingError, match="simulated"):
        export_bag(source, out, overwrite=True)
    assert out.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["d.mcap"]


def test_replace_path_puts_the_old_back_when_the_swap_fails(tmp_path: Path, monkeypatch):
    target = _thesis_folder(tmp_path / "bag")
    new = tmp_path / "new"
    new.mkdir()
    (new / "metadata.yaml").write_text("new\n")
    before = _files(target)
    real_replace, calls = targets_module.os.replace, []

    def replace(a, b):
        calls.append((Path(a).name, Path(b).name))
        if len(calls) == 2:  # old moved aside; now the new one cannot be renamed in
            raise OSError(28, "No space left on device (simulated)")
        real_replace(a, b)

    monkeypatch.setattr(targets_module.os, "replace", replace)
    with pytest.raises(OSError, match="simulated"):
        targets_module.replace_path(new, target)
    assert _files(target) == before and (new / "metadata.yaml").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag", "new"]
    monkeypatch.setattr(targets_module.os, "replace", real_replace)
    targets_module.replace_path(new, target)
    assert _files(target) == {"metadata.yaml": b"new\n"} and not new.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag"]


def test_bag_import_overwrite_replaces_only_recordings(source: Path, tmp_path: Path):
    bag = export_bag(source, tmp_path / "d.mcap")
    recs = tmp_path / "recs"
    _thesis_folder(recs / "r0000")
    before = _files(recs)
    with pytest.raises(
        RecordingError,
        match=r"refusing to replace .*r0000: it is not a recording written by trav_nets \(not ours: no recording.json with format 'trav_nets.recording', chapters/, thesis.tex\)",
    ):
        import_bag(bag, recs, TEST_ROBOT, overwrite=True)  # fmt: skip
    assert _files(recs) == before
    other = make_recording(tmp_path / "other", n_frames=2)  # a recording of ours, older
    (recs / "r0000" / "thesis.tex").unlink()
    (recs / "r0000" / "chapters" / "one.tex").unlink()
    (recs / "r0000" / "chapters").rmdir()
    (recs / "r0000").rmdir()
    other.rename(recs / "r0000")
    assert len(open_recording(recs / "r0000").frames) == 2
    import_bag(bag, recs, TEST_ROBOT, overwrite=True)
    assert len(open_recording(recs / "r0000").frames) == 4  # replaced
    (recs / "r0000" / "my_notes.txt").write_text("keep me\n")  # a user's file in a recording
    with pytest.raises(RecordingError, match=r"not ours: my_notes.txt\)"):
        import_bag(bag, recs, TEST_ROBOT, overwrite=True)
    assert (recs / "r0000" / "my_notes.txt").read_text() == "keep me\n"
    assert sorted(p.name for p in recs.iterdir()) == ["r0000"]


def _boreal_run(folder: Path, run: str, nan_at: int | None = None) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    rows = ["time,wx,wy,wz,ax,ay,az"]
    rows += [
        f"{i / 100!r},0.1,0.2,0.3,-1.5,2.5,{'nan' if i == nan_at else 9.8}" for i in range(200)
    ]
    (folder / f"imu_{run}.csv").write_text("\n".join(rows) + "\n")


def test_borealtc_overwrite_refuses_before_writing_anything(tmp_path: Path):
    src = tmp_path / "src"
    _boreal_run(src / "ASPHALT", "00")
    _boreal_run(src / "SNOW", "01")
    out = tmp_path / "out"
    _thesis_folder(out / "borealtc-snow-01")
    before = _files(out)
    with pytest.raises(
        RecordingError,
        match=r"^BorealTC run SNOW/01: refusing to replace .*borealtc-snow-01: it is not a recording",
    ):
        import_borealtc(src, out, robot={"name": "husky"}, overwrite=True)
    # ASPHALT/00 comes first and had nowhere to be in the way: it was not written either
    assert _files(out) == before and sorted(p.name for p in out.iterdir()) == ["borealtc-snow-01"]


def test_failed_import_keeps_the_old_recording(tmp_path: Path):
    src = tmp_path / "src"
    _boreal_run(src / "ASPHALT", "00")
    out = tmp_path / "out"
    (old,) = import_borealtc(src, out, robot={"name": "husky"}).paths
    before = _files(old)
    _boreal_run(src / "ASPHALT", "00", nan_at=3)
    with pytest.raises(RecordingError, match=r"1 sample\(s\) with NaN"):
        import_borealtc(src, out, robot={"name": "husky"}, overwrite=True)
    assert _files(old) == before and sorted(p.name for p in out.iterdir()) == [old.name]
    import_borealtc(src, out, robot={"name": "husky"}, overwrite=True, repair=True)
    assert len(open_recording(old).stream("imu")) == 199
