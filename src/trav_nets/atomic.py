"""Writing files so that a reader never sees half of one.

Everything trav_nets writes for later use (recordings, metrics, tables, maps, predictors,
saved learners) goes through a temporary file in the same folder and an atomic rename: an
interrupted process leaves the old file or none, never a truncated one.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

TMP_PREFIX = ".tmp-"


def write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and an atomic rename."""
    write_bytes(path, text.encode("utf-8"))


def write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and an atomic rename."""
    path = Path(path)
    tmp = path.with_name(f"{TMP_PREFIX}{path.name}-{os.getpid()}")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """A compressed ``.npz`` archive of ``arrays`` with fixed zip timestamps (byte-reproducible).

    ``np.savez_compressed`` stamps the current time into the zip entries, which would make two
    identical simulations write different files.
    """
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for key in arrays:
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            arr_buf = io.BytesIO()
            np.lib.format.write_array(
                arr_buf, np.ascontiguousarray(arrays[key]), allow_pickle=False
            )
            zf.writestr(info, arr_buf.getvalue())
    return buf.getvalue()


def write_json(path: Path, obj: Any) -> None:
    """``obj`` as indented JSON (non-JSON values via ``str``), atomically."""
    write_text(path, json.dumps(obj, indent=2, default=str))


def create_unique_dir(path: str | Path, attempts: int = 1000) -> Path:
    """Create and return a new folder ``path``, or ``path_2``, ``path_3``... when one exists.

    ``os.mkdir`` either creates the folder or fails, atomically, so two processes asking for
    the same name (two trainings started in the same second) get two different folders and
    neither writes into the other's.

    Raises:
        FileExistsError naming ``path`` when ``attempts`` names are all taken.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    for k in range(1, attempts + 1):
        candidate = path if k == 1 else path.with_name(f"{path.name}_{k}")
        try:
            candidate.mkdir()
        except FileExistsError:
            continue
        return candidate
    raise FileExistsError(f"{path}: {attempts} folders of this name exist already")
