"""Checkpoints are complete or absent, also when the disk fills up mid-write."""

import subprocess
from pathlib import Path

import pytest
import torch

from trav_nets.tasks import AtomicCheckpointIO


def _big_checkpoint(mb: float) -> dict:
    return {"state_dict": {"w": torch.zeros(int(mb * 2**20 / 4))}, "epoch": 1}


def test_atomic_save_replaces_only_when_complete(tmp_path, monkeypatch):
    io = AtomicCheckpointIO()
    path = tmp_path / "checkpoints" / "best_epoch001.ckpt"
    io.save_checkpoint({"epoch": 0, "state_dict": {}}, path)
    good = path.read_bytes()

    def fail_midway(obj, f, *args, **kwargs):
        f.write(b"PK\x03\x04 half a checkpoint")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(torch, "save", fail_midway)
    with pytest.raises(OSError, match=rf"{path}: checkpoint not written .*No space left"):
        io.save_checkpoint(_big_checkpoint(1), path)
    assert path.read_bytes() == good  # the previous checkpoint is intact
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # no temporary file left
    monkeypatch.undo()
    assert torch.load(path, weights_only=True)["epoch"] == 0


@pytest.fixture
def tiny_filesystem(tmp_path):
    """A 1 MiB tmpfs at tmp_path/fs (skips where this process may not mount one)."""
    mnt = tmp_path / "fs"
    mnt.mkdir()
    res = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mnt)],
        capture_output=True,
        text=True,
        check=False,
    )
    if res.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {res.stderr.strip()[:200]}")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", str(mnt)], check=False)


def test_full_disk_leaves_no_truncated_checkpoint(tiny_filesystem: Path):
    io = AtomicCheckpointIO()
    path = tiny_filesystem / "best_epoch001.ckpt"
    io.save_checkpoint(_big_checkpoint(0.1), path)  # fits
    before = path.read_bytes()
    with pytest.raises(OSError, match=rf"{path}: checkpoint not written"):
        io.save_checkpoint(_big_checkpoint(2.0), path)  # does not fit in 1 MiB
    assert path.read_bytes() == before
    assert sorted(p.name for p in tiny_filesystem.iterdir()) == [path.name]
    assert torch.load(path, weights_only=True)["epoch"] == 1
