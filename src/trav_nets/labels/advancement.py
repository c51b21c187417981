"""Traversal labels from advancement (Chavez-Garcia et al. 2018, the Manta thesis's successor).

For a straight, constant-velocity run, the *advancement* at time t is the robot's
displacement over a fixed window, projected on its heading at t:

    a(t) = (p(t + window_s) - p(t)) . (cos yaw(t), sin yaw(t))

and a time step is *traversable* when a(t) >= threshold_m. The paper used 0.10 m for a
Pioneer 3-AT at 0.15 m/s over 0.75 s, i.e. 89 % of the commanded progress
(0.15 * 0.75 = 0.1125 m); :func:`progress_threshold_m` derives the threshold the same way
for any configured speed and window. The first and last seconds of a run (acceleration,
end of command) and the steps where the robot has flipped are dropped.

**Failures are negatives.** The Manta thesis counts a robot that capsizes or gets stuck as not
getting across. A segment whose outcome is ``capsized`` fails at the first pose tilted
past ``max_tilt_deg`` (or at the segment's end, if no pose is); one whose outcome is
``stuck`` fails at its end (when the driver declared it stuck). Every window that ends
less than ``failure_horizon_s`` before the failure, or after it, is labelled not
traversable whatever its advancement, and the end of such a segment is not skipped; after
a capsize, windows start up to the tip (not after it: the robot is on its side, with no
heading to cut a patch along), after getting stuck up to ``t_end - window_s``. So the patches that led into a capsize, up to
``failure_horizon_s + window_s`` before it, teach the model that the terrain there flips
the robot.

Only the pose stream is used: the labeller runs the same on simulated and real drives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PAPER_PROGRESS_RATIO = 0.10 / (0.15 * 0.75)

#: segment outcomes whose last windows are labelled not traversable
FAILURE_OUTCOMES = ("capsized", "stuck")


def progress_threshold_m(speed_m_s: float, window_s: float, ratio: float) -> float:
    """Advancement threshold: ``ratio`` of the progress a run at ``speed_m_s`` makes in ``window_s``."""
    return float(ratio) * float(speed_m_s) * float(window_s)


@dataclass(frozen=True)
class AdvancementLabels:
    """Labelled time steps of one run (all arrays (M,))."""

    t: np.ndarray  # float64 s, start of each window
    x: np.ndarray  # float64 m, world position at t
    y: np.ndarray
    yaw: np.ndarray  # float64 rad, heading at t
    advancement_m: np.ndarray  # float64 m
    label: np.ndarray  # bool, advancement_m >= threshold_m

    def __len__(self) -> int:
        return int(self.t.shape[0])


def _empty() -> AdvancementLabels:
    z = np.zeros(0, dtype=np.float64)
    return AdvancementLabels(z, z, z, z, z, np.zeros(0, dtype=bool))


def advancement_labels(
    t: np.ndarray,
    xy: np.ndarray,
    yaw: np.ndarray,
    up_z: np.ndarray,
    *,
    t_start: float,
    t_end: float,
    window_s: float,
    threshold_m: float,
    skip_start_s: float = 1.0,
    skip_end_s: float = 1.0,
    stride_s: float = 0.25,
    max_tilt_deg: float = 70.0,
    outcome: str | None = None,
    failure_horizon_s: float = 1.0,
) -> AdvancementLabels:
    """Label the time steps of one straight run by advancement (and its failure, if any).

    Args:
        t: (N,) float64 seconds, increasing: pose timestamps (may extend beyond the run).
        xy: (N, 2) world positions, metres.
        yaw: (N,) headings, radians (any wrapping).
        up_z: (N,) z of the body's up axis (1 upright, < 0 upside down).
        t_start, t_end: the run's command interval, seconds.
        window_s: advancement window, seconds.
        threshold_m: minimum advancement of a traversable step, metres.
        skip_start_s, skip_end_s: dropped at the start and end of the run.
        stride_s: time between labelled steps.
        max_tilt_deg: steps where the robot is tilted more than this (at t or t + window)
            count as flipped and are dropped (unless they lead into a capsize).
        outcome: the segment's outcome; "capsized" and "stuck" make the windows leading
            into the failure negatives (module docstring).
        failure_horizon_s: how long before a failure a window may end and still count as
            leading into it, seconds.

    Returns:
        The labelled steps; empty when the run is too short.
    """
    t = np.asarray(t, dtype=np.float64)
    xy = np.asarray(xy, dtype=np.float64)
    if t.ndim != 1 or xy.shape != (t.shape[0], 2):
        raise ValueError(
            f"advancement_labels: expected t (N,) and xy (N, 2), got {t.shape}, {xy.shape}"
        )
    if t.shape[0] < 2:
        return _empty()
    if np.any(np.diff(t) <= 0):
        raise ValueError("advancement_labels: pose timestamps are not strictly increasing")
    if window_s <= 0 or stride_s <= 0:
        raise ValueError("advancement_labels: window_s and stride_s must be positive")
    up_z = np.asarray(up_z, dtype=np.float64)
    cos_max = np.cos(np.deg2rad(max_tilt_deg))
    t_fail = _failure_time(t, up_z, t_start, t_end, outcome, cos_max)
    first, last = _labelled_span(
        t, t_start, t_end, skip_start_s, skip_end_s, window_s, t_fail, outcome
    )
    if last < first:
        return _empty()
    ts = first + stride_s * np.arange(int(np.floor((last - first) / stride_s + 1e-9)) + 1)
    x0, y0, h, adv = _advancement(t, xy, yaw, ts, window_s)
    label = adv >= threshold_m
    upright = _upright(t, up_z, ts, window_s, cos_max)
    keep = upright
    if t_fail is not None:
        leads_in = ts + window_s >= t_fail - failure_horizon_s
        label &= ~leads_in
        # the windows running into the failure are kept, tilted or not
        keep = (upright | leads_in) & (ts <= t_fail)
    wrapped = np.arctan2(np.sin(h), np.cos(h))
    return AdvancementLabels(
        t=ts[keep],
        x=x0[keep],
        y=y0[keep],
        yaw=wrapped[keep],
        advancement_m=adv[keep],
        label=label[keep],
    )


def _labelled_span(
    t: np.ndarray,
    t_start: float,
    t_end: float,
    skip_start_s: float,
    skip_end_s: float,
    window_s: float,
    t_fail: float | None,
    outcome: str | None,
) -> tuple[float, float]:
    """First and last start time of a labelled window, seconds (last < first: none)."""
    first = max(t_start + skip_start_s, t[0])
    if t_fail is None:
        last = min(t_end - skip_end_s, t[-1]) - window_s
    elif outcome == "capsized":  # windows up to the tip, also those that run into it
        last = min(t_fail, t[-1] - window_s)
    else:  # stuck: up to the end, which is not skipped
        last = min(t_end, t[-1]) - window_s
    return first, last


def _advancement(
    t: np.ndarray, xy: np.ndarray, yaw: np.ndarray, ts: np.ndarray, window_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Start x, y, heading (unwrapped) and the advancement along that heading over
    ``window_s`` of the windows starting at ``ts`` (S,); all (S,), metres and radians."""
    yaw_u = np.unwrap(np.asarray(yaw, dtype=np.float64))
    x0 = np.interp(ts, t, xy[:, 0])
    y0 = np.interp(ts, t, xy[:, 1])
    x1 = np.interp(ts + window_s, t, xy[:, 0])
    y1 = np.interp(ts + window_s, t, xy[:, 1])
    h = np.interp(ts, t, yaw_u)
    adv = (x1 - x0) * np.cos(h) + (y1 - y0) * np.sin(h)
    return x0, y0, h, adv


def _upright(
    t: np.ndarray, up_z: np.ndarray, ts: np.ndarray, window_s: float, cos_max: float
) -> np.ndarray:
    """(S,) bool: the robot is upright (up axis z >= ``cos_max``) at the start and end of
    each window and at every pose inside it."""
    upright = (np.interp(ts, t, up_z) >= cos_max) & (np.interp(ts + window_s, t, up_z) >= cos_max)
    # a flip anywhere inside the window also disqualifies the step
    inside = np.searchsorted(t, ts), np.searchsorted(t, ts + window_s, side="right")
    upright &= np.array([up_z[a:b].min() if b > a else 1.0 for a, b in zip(*inside)]) >= cos_max
    return upright


def _failure_time(
    t: np.ndarray,
    up_z: np.ndarray,
    t_start: float,
    t_end: float,
    outcome: str | None,
    cos_max: float,
) -> float | None:
    """When a failed segment failed (None: it did not fail)."""
    if outcome not in FAILURE_OUTCOMES:
        return None
    if outcome == "capsized":
        during = (t >= t_start) & (t <= t_end) & (up_z < cos_max)
        if during.any():
            return float(t[np.argmax(during)])
    return float(t_end)
