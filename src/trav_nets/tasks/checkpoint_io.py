"""Checkpoints that are either complete or absent: written beside their name, then renamed.

Lightning's default writer streams ``torch.save`` straight into the final path (through a
temporary file only on some filesystems), so a full disk or a killed process can leave a
truncated ``best_epoch001.ckpt`` under a valid name. :class:`AtomicCheckpointIO` writes to
``.tmp-<pid>-<name>`` in the same folder (a rename within one filesystem is atomic), flushes
it to disk, then renames it over the final name; on any error the temporary file is removed
and an older checkpoint of that name stays as it was.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch
from lightning.pytorch.plugins.io import TorchCheckpointIO


class AtomicCheckpointIO(TorchCheckpointIO):
    """``TorchCheckpointIO`` whose saves are atomic (set as ``trainer.plugins``)."""

    def save_checkpoint(
        self, checkpoint: dict[str, Any], path: str | os.PathLike, storage_options: Any = None
    ) -> None:
        if storage_options is not None:
            raise TypeError(
                f"AtomicCheckpointIO.save_checkpoint: storage_options={storage_options!r} is not "
                "supported (local files only)"
            )
        final = Path(path)
        final.parent.mkdir(parents=True, exist_ok=True)
        tmp = final.with_name(f".tmp-{os.getpid()}-{final.name}")
        try:
            with open(tmp, "wb") as f:
                torch.save(checkpoint, f)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, final)
        except Exception as e:
            tmp.unlink(missing_ok=True)
            # torch reports a full disk as a RuntimeError of its zip writer: name the file
            raise OSError(
                f"{final}: checkpoint not written ({type(e).__name__}: {str(e)[:200]}); "
                "an earlier checkpoint of that name is unchanged"
            ) from e
        except BaseException:  # interrupted: no half-written file either
            tmp.unlink(missing_ok=True)
            raise
