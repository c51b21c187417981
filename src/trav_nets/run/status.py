"""A run directory says whether its training completed: ``incomplete.json``.

``train`` writes ``<run>/incomplete.json`` before it fits and removes it once ``metrics.json``
and the predictors are written, so a run directory without it is complete. A training stopped
by SIGTERM (a cluster's pre-emption, ``kill``) rewrites it with ``state: "interrupted"``, the
epoch and step reached and the command that resumes it, and exits with status 143 (128 + 15,
as a shell reports a process ended by SIGTERM); one that fails says ``state: "failed"`` and
the error. A process killed outright (SIGKILL, power loss) leaves ``state: "running"`` with
its pid and host: :func:`run_status` reports such a run as ended while running.
``evaluate.py`` says loudly when the run it evaluates is incomplete
(:func:`incomplete_reason`).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import socket
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import lightning as L
from lightning.pytorch.utilities import rank_zero_only
from lightning.pytorch.utilities.exceptions import SIGTERMException

from trav_nets.atomic import write_json

INCOMPLETE_JSON = "incomplete.json"

#: the exit status of a training stopped by SIGTERM (128 + signal 15, as shells report it)
SIGTERM_EXIT_STATUS = 143


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def _resume_hint(run_dir: Path) -> str | None:
    last = run_dir / "checkpoints" / "last.ckpt"
    return f"ckpt_path={last}" if last.is_file() else None


def _mark(run_dir: Path, state: str, reason: str, trainer: L.Trainer | None) -> None:
    status = {
        **run_status(run_dir),
        "state": state,
        "reason": reason,
        "ended_utc": _now(),
        "resume": _resume_hint(run_dir),
    }
    if trainer is not None:
        status.update(epoch=int(trainer.current_epoch), global_step=int(trainer.global_step))
    write_json(run_dir / INCOMPLETE_JSON, status)


@contextlib.contextmanager
def incomplete_until_done(run_dir: Path, trainers: list[L.Trainer]) -> Iterator[None]:
    """``incomplete.json`` in ``run_dir`` while the block runs; removed when it ends normally.

    Args:
        run_dir: the run directory.
        trainers: filled by the block with its trainer, once there is one (its epoch and
            step go into the status).

    Raises:
        SystemExit: status 143 when SIGTERM stopped the fit or the test (Lightning raises
            ``SIGTERMException``, a ``SystemExit`` with status 0, which a caller cannot tell
            from success).
    """
    if rank_zero_only.rank == 0:
        status = {"state": "running", "started_utc": _now(), "pid": os.getpid()}
        write_json(run_dir / INCOMPLETE_JSON, {**status, "host": socket.gethostname()})
    try:
        yield
    except SIGTERMException:
        if rank_zero_only.rank == 0:
            trainer = trainers[0] if trainers else None
            _mark(run_dir, "interrupted", "SIGTERM: the training was stopped", trainer)
        raise SystemExit(SIGTERM_EXIT_STATUS) from None
    except BaseException as e:
        if rank_zero_only.rank == 0:
            reason = f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}".rstrip()
            _mark(run_dir, "failed", reason, trainers[0] if trainers else None)
        raise
    if rank_zero_only.rank == 0:
        (run_dir / INCOMPLETE_JSON).unlink(missing_ok=True)


def run_status(run_dir: Path) -> dict[str, Any]:
    """The content of ``incomplete.json`` ({} for a complete run); a ``running`` run whose
    process is gone (on this host) gets ``state: "ended while running"``."""
    path = run_dir / INCOMPLETE_JSON
    if not path.is_file():
        return {}
    try:
        status = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        return {"state": "unreadable", "reason": f"{path}: {e}"}
    mine = status.get("state") == "running" and status.get("host") == socket.gethostname()
    if mine and not _alive(int(status.get("pid", -1))):
        status["state"] = "ended while running"
        status["reason"] = f"its process (pid {status.get('pid')}) ended before it completed"
    return status


def _alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def incomplete_reason(run_dir: Path) -> str | None:
    """Why ``run_dir``'s training is not complete, in a sentence; None when it is."""
    status = run_status(run_dir)
    if not status and (run_dir / "metrics.json").is_file():
        return None
    if not status:
        return f"run directory {run_dir} has no metrics.json: its training did not complete"
    where = ""
    if "epoch" in status:
        where = f" at epoch {status['epoch']}, step {status.get('global_step')}"
    text = f"run directory {run_dir} is incomplete ({status.get('state')}{where}"
    text += f": {status['reason']})" if status.get("reason") else ")"
    text += ": no final test metrics, no exported predictor"
    if status.get("resume"):
        text += f"; resume it with train.py {status['resume']}"
    return text
