"""The Manta thesis's trials: label, path square and the CSV of Table 1 (thesis sections 2, 3.1, 3.3).

A *trial* (``trav_nets.sim`` driver ``manta_thesis_trials``, one segment each) starts at a random
pose with a goal ``d`` straight ahead; its **label** is whether the rover reached the
goal's area of interest within the time limit (thesis: TRAVERSED).

**The path square.** The thesis calls "the square area given by the path a *patch*"
(section 2) and cuts it from the known terrain map with a 2 x 3 affine matrix and
``warpAffine``, rotated so that "only one direction is taken into account (from west to
east)" (sections 2.4, 3.3), from the CSV record alone (goal, initial position). Read here
as: the square whose side is the path, from the initial position ``R_I`` to the goal, of
side ``L = |goal - R_I|`` (d = 3 m), with the path as its centre line, rotated so that the
path trials along increasing column index (west to east) through the middle of the patch and
the start heading's left is toward row 0 (the predictor contract, docs/predictors.md).
Cell (r, c) of an S x S patch is the cell of size L / S centred at path coordinates

    u = (c + 1/2) L / S   (along the path from R_I),   v = (S/2 - r - 1/2) L / S   (left)

so the square covers u in [0, L], v in [-L/2, L/2]. This equals
``trav_nets.maps.extract_patches`` at the start pose with ``offset_m = L / 2`` and
``patch_resolution_m = L / S``. Not the reading: an axis-aligned crop (the thesis's patch
before its rotation, "not oriented by robot's yaw"), or a square with the path as diagonal.

**Table 1's columns** ("Instance of data saved from the simulations"):
``TRAVERSED, ELAPSED_TIME(s), GOAL(x,y), R_I(x,y), R_F(x,y)``: 1 / 0, seconds, and the goal,
initial and final positions as ``"x, y"`` pairs (one quoted CSV field each). The thesis
writes "screen coordinates" (its goal-start distances of about 0.30 for d = 3 m suggest
metres divided by the 10 m map size); here they are world metres (``trav_nets.geometry.Grid2D``:
x east, y north), so a record locates its patch on ``truth/heights`` directly.

Pure functions, except :func:`write_trials_csv` / :func:`read_trials_csv` (the export).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from trav_nets.atomic import write_text
from trav_nets.geometry.grid import Grid2D, bilinear_at_index

#: Table 1's header, in order
CSV_COLUMNS = ("TRAVERSED", "ELAPSED_TIME(s)", "GOAL(x,y)", "R_I(x,y)", "R_F(x,y)")

#: segment outcomes that are judged (``unknown``: the trial left the map or was cut short)
JUDGED_OUTCOMES = ("reached", "timeout", "stuck", "capsized")


@dataclass(frozen=True)
class MantaThesisTrial:
    """One trial, as a row of Table 1 (positions in world metres)."""

    traversed: bool
    elapsed_s: float
    goal_xy: tuple[float, float]
    start_xy: tuple[float, float]  # R_I
    end_xy: tuple[float, float]  # R_F


def _xy(seg: Mapping[str, Any], key: str, where: str) -> tuple[float, float]:
    v = seg.get(key)
    if v is None or len(v) != 2:
        raise ValueError(f"{where}: field '{key}' must be [x, y], got {v!r}")
    return float(v[0]), float(v[1])


def trial_label(segment: Mapping[str, Any], time_limit_s: float | None = None) -> bool | None:
    """The thesis's label of one trial: reached the area of interest within the time limit.

    Args:
        segment: a ``manta_thesis_trials`` segment (``outcome``, ``t_start``, ``t_end``, optionally
            ``time_limit_s``).
        time_limit_s: the limit; default the segment's own ``time_limit_s``.

    Returns:
        True when ``outcome`` is ``reached`` and ``t_end - t_start <= time_limit_s``; False
        for any other judged outcome (``timeout``, ``stuck``, ``capsized``) or a late
        ``reached``; None for an ``unknown`` trial (not judged: left the map, cut short).
    """
    where = f"segment {segment.get('index', '?')}"
    outcome = segment.get("outcome")
    if outcome == "unknown":
        return None
    if outcome not in JUDGED_OUTCOMES:
        raise ValueError(
            f"{where}: outcome {outcome!r}, expected one of {JUDGED_OUTCOMES + ('unknown',)}"
        )
    limit = segment.get("time_limit_s") if time_limit_s is None else time_limit_s
    if limit is None:
        raise ValueError(f"{where}: no 'time_limit_s' in the segment and none given")
    duration = float(segment["t_end"]) - float(segment["t_start"])
    return bool(outcome == "reached" and duration <= float(limit) + 1e-9)


def trial_from_segment(
    segment: Mapping[str, Any], time_limit_s: float | None = None
) -> MantaThesisTrial | None:
    """The Table 1 row of a ``manta_thesis_trials`` segment; None for an ``unknown`` trial."""
    label = trial_label(segment, time_limit_s)
    if label is None:
        return None
    where = f"segment {segment.get('index', '?')}"
    return MantaThesisTrial(
        traversed=label,
        elapsed_s=float(segment["t_end"]) - float(segment["t_start"]),
        goal_xy=_xy(segment, "goal_xy", where),
        start_xy=_xy(segment, "start_xy", where),
        end_xy=_xy(segment, "end_xy", where),
    )


def path_square_points(
    start_xy: Sequence[float], goal_xy: Sequence[float], patch_size: int
) -> tuple[np.ndarray, np.ndarray]:
    """World (x, y) of the cell centres of the path square (see the module docstring).

    Args:
        start_xy: R_I, metres.
        goal_xy: the goal, metres (not equal to ``start_xy``).
        patch_size: S.

    Returns:
        x, y: (S, S) float64, metres; row 0 on the left of the path, column 0 at R_I.
    """
    s = int(patch_size)
    if s < 2:
        raise ValueError(f"patch_size: expected an integer >= 2, got {patch_size!r}")
    p0 = np.asarray(start_xy, np.float64).reshape(2)
    d = np.asarray(goal_xy, np.float64).reshape(2) - p0
    length = float(np.hypot(d[0], d[1]))
    if not (math.isfinite(length) and length > 0):
        raise ValueError(f"path square: start {tuple(p0)} and goal {tuple(goal_xy)} coincide")
    fwd = d / length
    left = np.array([-fwd[1], fwd[0]])
    k = (np.arange(s, dtype=np.float64) + 0.5) * (length / s)
    u = np.broadcast_to(k[None, :], (s, s))
    v = np.broadcast_to(length / 2 - k[:, None], (s, s))
    return p0[0] + u * fwd[0] + v * left[0], p0[1] + u * fwd[1] + v * left[1]


def path_square_patch(
    heights: np.ndarray,
    resolution_m: float,
    origin_xy: Sequence[float],
    start_xy: Sequence[float],
    goal_xy: Sequence[float],
    patch_size: int,
) -> tuple[np.ndarray, bool]:
    """The path square cut from a world heightmap and resampled to S x S (bilinear).

    Args:
        heights: (H, W) float, metres, world grid (``Grid2D`` convention, e.g. ``truth/heights``).
        resolution_m: cell size of ``heights``.
        origin_xy: world xy of cell [0, 0].
        start_xy, goal_xy: R_I and the goal, metres.
        patch_size: S.

    Returns:
        patch (S, S) float32 absolute heights, metres (cell size ``|goal - R_I| / S``), and
        inside: True when every cell centre lies on the map (outside cells repeat the border).
    """
    h = np.asarray(heights)
    if h.ndim != 2:
        raise ValueError(f"heights: expected a 2-D (H, W) map, got shape {h.shape}")
    grid = Grid2D.of(h, resolution_m, tuple(origin_xy))
    x, y = path_square_points(start_xy, goal_xy, patch_size)
    i, j = grid.to_index(x, y)
    inside = bool(np.all((i >= 0) & (i <= h.shape[0] - 1) & (j >= 0) & (j <= h.shape[1] - 1)))
    return bilinear_at_index(h, i, j).astype(np.float32), inside


# -- Table 1 CSV ------------------------------------------------------------------------


def _num(v: float) -> str:
    return repr(float(v))  # shortest text that reads back to the same float


def _pair(xy: Sequence[float]) -> str:
    return f"{_num(xy[0])}, {_num(xy[1])}"


def trials_csv_text(trials: Iterable[MantaThesisTrial]) -> str:
    """Table 1 as CSV text: header :data:`CSV_COLUMNS`, one row per trial."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for r in trials:
        w.writerow(
            [
                1 if r.traversed else 0,
                _num(r.elapsed_s),
                _pair(r.goal_xy),
                _pair(r.start_xy),
                _pair(r.end_xy),
            ]
        )
    return buf.getvalue()


def write_trials_csv(path: str | Path, trials: Iterable[MantaThesisTrial]) -> Path:
    """Write ``trials`` as Table 1's CSV (atomically: ``trav_nets.atomic``); returns the path."""
    path = Path(path)
    write_text(path, trials_csv_text(trials))
    return path


def _parse_pair(text: str, where: str) -> tuple[float, float]:
    parts = text.split(",")
    if len(parts) != 2:
        raise ValueError(f"{where}: expected 'x, y', got {text!r}")
    try:
        x, y = float(parts[0]), float(parts[1])
    except ValueError:
        raise ValueError(f"{where}: expected two numbers 'x, y', got {text!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"{where}: expected finite numbers, got {text!r}")
    return x, y


def read_trials_csv(path: str | Path) -> list[MantaThesisTrial]:
    """Read a CSV written by :func:`write_trials_csv` (Table 1's columns).

    Raises:
        ValueError: naming the file, line and column, for a wrong header or a bad value.
    """
    path = Path(path)
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    if not rows or tuple(c.strip() for c in rows[0]) != CSV_COLUMNS:
        got = rows[0] if rows else "an empty file"
        raise ValueError(f"{path}: line 1: expected the header {list(CSV_COLUMNS)}, got {got}")
    trials = []
    for n, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        if len(row) != len(CSV_COLUMNS):
            raise ValueError(
                f"{path}: line {n}: expected {len(CSV_COLUMNS)} fields, got {len(row)}"
            )
        at = {c: f"{path}: line {n}, column {c}" for c in CSV_COLUMNS}
        if row[0].strip() not in ("0", "1"):
            raise ValueError(f"{at['TRAVERSED']}: expected 0 or 1, got {row[0]!r}")
        try:
            elapsed = float(row[1])
        except ValueError:
            raise ValueError(f"{at['ELAPSED_TIME(s)']}: expected seconds, got {row[1]!r}") from None
        if not (math.isfinite(elapsed) and elapsed >= 0):
            raise ValueError(f"{at['ELAPSED_TIME(s)']}: expected seconds >= 0, got {row[1]!r}")
        trials.append(
            MantaThesisTrial(
                traversed=row[0].strip() == "1",
                elapsed_s=elapsed,
                goal_xy=_parse_pair(row[2], at["GOAL(x,y)"]),
                start_xy=_parse_pair(row[3], at["R_I(x,y)"]),
                end_xy=_parse_pair(row[4], at["R_F(x,y)"]),
            )
        )
    return trials
