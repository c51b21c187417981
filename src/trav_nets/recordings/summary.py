"""Summaries of recordings for people (text) and scripts (JSON)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from trav_nets.recordings.format import RecordingError
from trav_nets.recordings.reader import Recording, list_recordings
from trav_nets.recordings.stats import accel_z_by_class
from trav_nets.recordings.validate import validate_recording


def _rate(t: np.ndarray) -> float:
    t = t[np.isfinite(t)]
    return float((t.size - 1) / (t[-1] - t[0])) if t.size > 1 and t[-1] > t[0] else 0.0


def summarize_recording(path: str | Path, min_speed_m_s: float = 0.05) -> dict[str, Any]:
    """One recording's summary; problems are listed under "problems", never raised.

    Returns:
        {"name", "path", "source", "robot", "valid", "problems", "duration_s", "t_start", "t_end",
        "streams": {name: {"count", "rate_hz" (measured), "nominal_rate_hz"}}, "frames",
        "frame_rate_hz", "outcome", "segments": {outcome: count}, "truth", "terrain",
        "accel_z_by_class": {class: {"mean", "std", "seconds", "samples"}}}
    """
    path = Path(path)
    out: dict[str, Any] = {"name": path.name, "path": str(path)}
    try:
        rec = Recording(path)
    except RecordingError as e:
        out.update(valid=False, problems=[str(e)])
        return out
    problems = validate_recording(rec, decode_frames=False, raise_on_error=False)
    out.update(
        name=rec.name,
        source=rec.source,
        robot=rec.robot.get("name"),
        valid=not problems,
        problems=problems,
        duration_s=0.0,
        streams={},
        frames=0,
        outcome=rec.outcome,
        segments={},
        truth=(rec.path / "truth").is_dir(),
        terrain=rec.user_meta.get("terrain"),
        accel_z_by_class={},
    )
    for seg in rec.segments:
        o = seg.get("outcome", "unknown")
        out["segments"][o] = out["segments"].get(o, 0) + 1
    lo, hi = _summarize_streams(rec, out)
    try:
        ft = rec.frame_times
        out["frames"] = int(ft.size)
        out["frame_rate_hz"] = _rate(ft)
        if ft.size:
            lo, hi = min(lo, ft.min()), max(hi, ft.max())
    except RecordingError as e:
        if str(e) not in problems:
            problems.append(str(e))
    if np.isfinite(lo):
        out.update(t_start=float(lo), t_end=float(hi), duration_s=float(hi - lo))
    if out["truth"]:
        try:
            out["accel_z_by_class"] = accel_z_by_class(rec, min_speed_m_s=min_speed_m_s)
        except (RecordingError, ValueError) as e:
            problems.append(f"recording {rec.name!r}: accel_z_by_class: {e}")
    out["valid"] = not problems
    return out


def _summarize_streams(rec: Recording, out: dict[str, Any]) -> tuple[float, float]:
    """Fill ``out["streams"]``; return the (first, last) finite timestamp over the streams."""
    lo, hi = np.inf, -np.inf
    for name in rec.streams():
        try:
            s = rec.stream(name)
        except RecordingError:
            continue  # already among the problems
        t = s.t[np.isfinite(s.t)]
        if t.size:
            lo, hi = min(lo, t.min()), max(hi, t.max())
        out["streams"][name] = {
            "count": len(s),
            "rate_hz": _rate(s.t),
            "nominal_rate_hz": rec.meta["streams"][name].get("rate_hz"),
        }
    return lo, hi


def inspect_path(
    path: str | Path, min_speed_m_s: float = 0.05
) -> tuple[list[dict[str, Any]], list[str]]:
    """Summaries of one recording or of every recording in a folder.

    Returns:
        (summaries, stray): ``stray`` names sub-folders that are not recordings.
    """
    stray: list[str] = []
    paths = list_recordings(path, stray)
    if not paths and not stray:
        raise RecordingError(f"{path}: no recordings found")
    return [summarize_recording(p, min_speed_m_s) for p in paths], stray


def format_summary(s: dict[str, Any]) -> str:
    """Human-readable lines for one summary."""
    head = f"{s['name']}"
    if "source" in s:
        segs = ", ".join(f"{k} {v}" for k, v in s["segments"].items()) or "none"
        head += (
            f"  ({s['source']}, robot {s.get('robot')})  {s['duration_s']:.2f} s  outcome {s['outcome']}"
            f"  segments: {segs}"
        )
        if s.get("terrain"):
            head += f"  terrain {s['terrain']}"
    lines = [head]
    if s.get("streams"):
        lines.append(
            "  streams: "
            + ", ".join(
                f"{n} {v['count']} @ {v['rate_hz']:.1f} Hz" for n, v in s["streams"].items()
            )
        )
    if "frames" in s:
        lines.append(
            f"  frames: {s['frames']}" + (f" @ {s['frame_rate_hz']:.1f} Hz" if s["frames"] else "")
        )
    if s.get("accel_z_by_class"):
        lines.append("  vertical acceleration (gravity removed, while driving), m/s^2:")
        for name, v in s["accel_z_by_class"].items():
            lines.append(
                f"    {name:<16} mean {v['mean']:+.3f}  std {v['std']:.3f}  over {v['seconds']:.2f} s"
            )
    for p in s.get("problems", []):
        lines.append(f"  PROBLEM: {p}")
    return "\n".join(lines)
