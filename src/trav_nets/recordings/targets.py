"""What an export or import may replace, and replacing it without a moment of loss.

``overwrite`` replaces only what the command itself would have written:

- a recording folder: ``recording.json`` with ``format: "trav_nets.recording"`` and nothing
  but the files of the recording layout (docs/recordings.md), for ``bag import`` and
  ``import borealtc``;
- a ROS bag: a ``.mcap``, ``.db3`` or ROS 1 ``.bag`` file (recognised by its first bytes), or a
  ROS 2 bag folder holding ``metadata.yaml`` and ``.mcap`` / ``.db3`` files only, for
  ``bag export``;
- an empty folder (nothing is lost).

Anything else is refused with a message naming the path and what in it is not ours.
``replace_path`` moves the old one aside, renames the new one in and only then deletes the old
one, so that a failure on the way leaves the old data in place.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
from pathlib import Path

from trav_nets.recordings.format import (
    FORMAT_NAME,
    OLD_PREFIX,
    RECORDING_JSON,
    TMP_PREFIX,
    RecordingError,
)

BAG_MAGIC = {
    b"\x89MCAP": "MCAP file",
    b"SQLite format 3\x00": "sqlite3 (.db3) file",
    b"#ROSBAG V2.0": "ROS 1 bag",
}
# Files of a recording folder (relative POSIX paths); writers' temporary files are ours too.
_RECORDING_FILES = re.compile(
    r"^(recording\.json|calibration\.json|streams/[^/]+\.csv|frames/frames\.csv"
    r"|frames/rgb/[^/]+\.(png|jpg)|frames/depth/[^/]+\.(png|npy)|truth/world\.(npz|json))$"
)
_RECORDING_FOLDERS = {"streams", "frames", "frames/rgb", "frames/depth", "truth"}
_SHOWN = 5  # foreign entries named in a message


def check_output_folder(path: str | Path, what: str) -> Path:
    """``path`` if it is a folder or can be created as one, else RecordingError naming ``what``.

    A file at ``path`` or at one of its parents makes the folder impossible.
    """
    path = Path(path)
    for p in (path, *path.parents):
        if p.exists():
            if p == path and not p.is_dir():
                raise RecordingError(f"{what} {str(path)!r} is a file, expected a folder")
            if not p.is_dir():
                raise RecordingError(
                    f"{what} {str(path)!r} cannot be created: {str(p)!r} is a file"
                )
            break
    return path


def _listing(entries: list[str]) -> str:
    shown = ", ".join(entries[:_SHOWN])
    return shown + (f" and {len(entries) - _SHOWN} more" if len(entries) > _SHOWN else "")


def foreign_in_recording(path: Path) -> list[str]:
    """Entries of folder ``path`` that a trav_nets recording does not have (relative paths,
    folders with a trailing ``/``); [] for a recording folder written by trav_nets or an empty
    folder, ``["(no recording.json ...)", ...]`` when it is not a recording at all."""
    entries = sorted(path.iterdir())
    if not entries:
        return []
    problems: list[str] = []
    try:
        info = json.loads((path / RECORDING_JSON).read_text(encoding="utf-8"))
        ok = isinstance(info, dict) and info.get("format") == FORMAT_NAME
    except (OSError, ValueError):
        ok = False
    if not ok:
        problems.append(f"no {RECORDING_JSON} with format {FORMAT_NAME!r}")
    for root, dirs, files in os.walk(path):
        rel_root = Path(root).relative_to(path).as_posix()
        rel = "" if rel_root == "." else rel_root + "/"
        for d in sorted(dirs):
            if f"{rel}{d}" not in _RECORDING_FOLDERS:
                problems.append(f"{rel}{d}/")
        dirs[:] = [d for d in dirs if f"{rel}{d}" in _RECORDING_FOLDERS]
        for f in sorted(files):
            if not _RECORDING_FILES.match(f"{rel}{f}") and not f.startswith(TMP_PREFIX):
                problems.append(f"{rel}{f}")
    return problems


def bag_kind(path: Path) -> str | None:
    """What bag ``path`` is ("MCAP file", "ROS 2 bag folder", ...), or None when it is not one
    (an empty folder is "empty folder")."""
    if path.is_file():
        with open(path, "rb") as f:
            head = f.read(16)
        return next((kind for magic, kind in BAG_MAGIC.items() if head.startswith(magic)), None)
    if path.is_dir():
        entries = list(path.iterdir())
        if not entries:
            return "empty folder"
        if (path / "metadata.yaml").is_file() and not foreign_in_bag_folder(path):
            return "ROS 2 bag folder"
    return None


def foreign_in_bag_folder(path: Path) -> list[str]:
    """Entries of folder ``path`` that are not part of a ROS 2 bag folder."""
    out = []
    for p in sorted(path.iterdir()):
        if p.name == "metadata.yaml" and p.is_file():
            continue
        if p.is_file() and p.suffix in (".mcap", ".db3") and bag_kind(p) is not None:
            continue
        out.append(p.name + ("/" if p.is_dir() else ""))
    return out


def check_recording_target(path: str | Path, label: str, overwrite: bool) -> None:
    """Raise RecordingError unless ``path`` is absent, or ``overwrite`` and ``path`` is a
    recording folder written by trav_nets (or an empty folder).

    Args:
        path: where the recording will be written.
        label: what is written, for messages (e.g. "recording 'r0001'").
        overwrite: whether an existing recording may be replaced.
    """
    path = Path(path)
    if not path.exists() and not path.is_symlink():
        return
    if path.is_symlink() or not path.is_dir():
        raise RecordingError(
            f"{label}: {path} exists and is a file, not a recording; refusing to replace it"
        )
    foreign = foreign_in_recording(path)
    if not overwrite:
        what = "a recording" if not foreign else "a folder that is not a recording"
        raise RecordingError(
            f"{label}: {path} already exists ({what}); pass overwrite=True (--overwrite) to "
            "replace a recording"
        )
    if foreign:
        raise RecordingError(
            f"{label}: refusing to replace {path}: it is not a recording written by trav_nets "
            f"(not ours: {_listing(foreign)}); move it away or choose another output folder"
        )


def check_bag_target(path: str | Path, label: str, overwrite: bool) -> None:
    """Raise RecordingError unless ``path`` is absent, or ``overwrite`` and ``path`` is a ROS
    bag (file or ROS 2 bag folder) or an empty folder."""
    path = Path(path)
    if not path.exists() and not path.is_symlink():
        return
    if not overwrite:
        raise RecordingError(
            f"{label}: {path} already exists; pass overwrite=True (--overwrite) to replace it"
        )
    if path.is_symlink():
        raise RecordingError(f"{label}: refusing to replace {path}: it is a symbolic link")
    if bag_kind(path) is not None:
        return
    if path.is_dir():
        foreign = foreign_in_bag_folder(path)
        raise RecordingError(
            f"{label}: refusing to replace {path}: it is not a ROS bag folder (metadata.yaml and "
            f".mcap/.db3 files only; not ours: {_listing(foreign)})"
        )
    raise RecordingError(
        f"{label}: refusing to replace {path}: it is a file that is not a ROS bag "
        f"(no MCAP, sqlite3 or ROS 1 bag header)"
    )


def replace_path(new: Path, target: Path) -> None:
    """Put ``new`` (file or folder) at ``target``, replacing what is there.

    The old ``target`` is first renamed into a private ``.old-*`` folder beside it, then
    ``new`` is renamed in; if that fails the old one is put back. Only then is it deleted.
    """
    new, target = Path(new), Path(target)
    if not target.exists() and not target.is_symlink():
        os.replace(new, target)
        return
    aside_dir = Path(tempfile.mkdtemp(prefix=f"{OLD_PREFIX}{target.name}-", dir=target.parent))
    aside = aside_dir / target.name
    os.replace(target, aside)
    try:
        os.replace(new, target)
    except BaseException:
        os.replace(aside, target)
        shutil.rmtree(aside_dir, ignore_errors=True)
        raise
    shutil.rmtree(aside_dir)
