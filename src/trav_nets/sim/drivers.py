"""Drivers: the controllers that decide where the simulated rover goes.

A driver is called at the command rate with the rover and the time; it returns the
velocity command ``(v, omega)``. It splits the drive into segments (one per goal or per
straight drive) and records each segment's outcome:

- ``reached``: the goal was reached (straight segments: the segment ended without failing);
- ``stuck``: no progress within the progress window;
- ``capsized``: roll or pitch beyond the configured limit (goal drivers end the recording;
  straight segments place the rover for the next segment);
- ``timeout``: the time limit passed while still making progress;
- ``unknown``: a straight segment cut short by the map edge before ``min_judged_s``.

The outcome names are ``trav_nets.recordings.OUTCOMES``. Every parameter's default lives in
``conf/driver/<type>.yaml`` (one file per driver type); a config passed in overrides it.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from typing import Any

import numpy as np

from trav_nets.configs import find_config, load_group
from trav_nets.geometry import quat_to_yaw
from trav_nets.recordings.format import LEGACY_DRIVER_NAMES
from trav_nets.sim._config import SimulateArgumentError


def _wrap(angle: float) -> float:
    return float((angle + np.pi) % (2 * np.pi) - np.pi)


class ProgressMonitor:
    """Detects a stuck rover: less than ``min_progress_m`` travelled over ``window_s``."""

    def __init__(self, window_s: float, min_progress_m: float) -> None:
        self.window_s = window_s
        self.min_progress_m = min_progress_m
        self._hist: deque[tuple[float, np.ndarray]] = deque()

    def reset(self) -> None:
        self._hist.clear()

    def update(self, t: float, xy: np.ndarray) -> bool:
        """Add a position; True when the rover has been stuck for a whole window."""
        self._hist.append((t, xy.copy()))
        while self._hist and t - self._hist[0][0] > self.window_s:
            self._hist.popleft()
        t0, xy0 = self._hist[0]
        return (
            t - t0 >= self.window_s * 0.999
            and float(np.linalg.norm(xy - xy0)) < self.min_progress_m
        )


class Driver:
    """Base class: segment bookkeeping and the failure checks every driver shares."""

    name = "driver"

    def __init__(self, config: Mapping[str, Any], rng: np.random.Generator) -> None:
        self.cfg = {**driver_defaults(str(config.get("type", self.name))), **dict(config)}
        self.rng = rng
        self.segments: list[dict[str, Any]] = []
        self.done = False
        self.capsize_deg = self._float("capsize_deg")
        self.monitor = ProgressMonitor(
            self._float("stuck_window_s"), self._float("stuck_min_progress_m")
        )
        self.edge_margin_m = self._float("edge_margin_m")
        self._open: dict[str, Any] | None = None

    def _float(self, key: str) -> float:
        """``float(cfg[key])``; a KeyError naming the driver type and key when it is missing."""
        if key not in self.cfg:
            raise KeyError(
                f"driver config ({self.cfg.get('type', self.name)}): missing key '{key}' "
                f"(have: {sorted(self.cfg)})"
            )
        return float(self.cfg[key])

    def start(self, rover: Any) -> None:
        """Place the rover and open the first segment."""
        raise NotImplementedError

    def _start_pose(
        self, rover: Any, clearance_m: float, max_slope_deg: float = 15.0, edge_extra_m: float = 0.0
    ) -> tuple[float, float, float]:
        """``start_pose: [x, y, yaw]`` from the config (used once), else a random free pose at
        least ``edge_extra_m`` inside the edge margin (up to 20 draws)."""
        pose = self.cfg.pop("start_pose", None)
        if pose is not None:
            if len(pose) != 3:
                raise ValueError(f"driver.start_pose must be [x, y, yaw_rad], got {pose}")
            return float(pose[0]), float(pose[1]), float(pose[2])
        for _ in range(20):
            x, y, yaw = rover.world.sample_free_pose(
                self.rng, clearance_m=clearance_m, max_slope_deg=max_slope_deg
            )
            if not self._near_edge(rover, np.array([x, y]), extra_m=edge_extra_m):
                break
        return x, y, yaw

    def command(self, rover: Any) -> tuple[float, float]:
        raise NotImplementedError

    # -- helpers ---------------------------------------------------------------------
    def _open_segment(self, rover: Any, **extra: Any) -> None:
        p, q = rover.pose()
        self._open = {
            "index": len(self.segments),
            "t_start": rover.t,
            "driver": self.name,
            "start_xy": [float(p[0]), float(p[1])],
            "start_yaw": float(quat_to_yaw(q)),
            **extra,
        }
        self.monitor.reset()

    def _close_segment(self, rover: Any, outcome: str) -> None:
        if self._open is None:
            return
        p, _ = rover.pose()
        seg = self._open
        seg["t_end"] = rover.t
        seg["outcome"] = outcome
        seg["end_xy"] = [float(p[0]), float(p[1])]
        self.segments.append(seg)
        self._open = None

    def finish(self, rover: Any) -> None:
        """Close an open segment at the end of the recording's time budget."""
        if self._open is not None:
            self._close_segment(rover, self._end_of_time_outcome(rover))

    def _end_of_time_outcome(self, rover: Any) -> str:
        return "timeout"

    def _failure(self, rover: Any) -> str | None:
        """``capsized`` / ``stuck`` when the rover has failed, else None."""
        if rover.tilt_deg() > self.capsize_deg:
            return "capsized"
        p, _ = rover.pose()
        if self.monitor.update(rover.t, p[:2]):
            return "stuck"
        return None

    def _near_edge(self, rover: Any, xy: np.ndarray, extra_m: float = 0.0) -> bool:
        w = rover.world
        margin = self.edge_margin_m + extra_m
        lo = np.asarray(w.origin_xy) + margin
        hi = (
            np.asarray(w.origin_xy)
            + (np.array(w.heights.shape[::-1]) - 1) * w.resolution_m
            - margin
        )
        return bool(np.any(xy < lo) or np.any(xy > hi))


class GoalSeeking(Driver):
    """The Manta thesis's controller: drive to a goal at distance ``goal_distance_m`` ahead,
    correcting the heading (bounded yaw rate), within ``time_limit_s``.

    With ``goals > 1`` (the ``random_goals`` driver) it keeps choosing new goals in free
    space, at ``goal_distance_m`` ranges, for exploratory drives; after getting stuck it
    backs up for ``recovery_s`` before heading to the next goal.
    """

    name = "goal_seeking"

    def __init__(self, config: Mapping[str, Any], rng: np.random.Generator) -> None:
        super().__init__(config, rng)
        self.speed_m_s = self._float("speed_m_s")
        d = self.cfg["goal_distance_m"]
        self.goal_range_m = (float(d), float(d)) if np.isscalar(d) else (float(d[0]), float(d[1]))
        self.goal_radius_m = self._float("goal_radius_m")
        self.time_limit_s = self._float("time_limit_s")
        self.max_goals = int(self._float("goals"))
        self.heading_gain = self._float("heading_gain")
        self.max_yaw_rate_rad_s = self._float("max_yaw_rate_rad_s")
        self.recovery_s = self._float("recovery_s")
        self.settle_s = self._float("settle_s")
        self.goal: np.ndarray | None = None
        self._recover_until = -1.0
        self._settle_until = 0.0

    def start(self, rover: Any) -> None:
        x, y, yaw = self._start_pose(rover, self._float("clearance_m"))
        rover.place(x, y, yaw)
        # The rover lands on its wheels and comes to rest before the first goal.
        self._settle_until = rover.t + self.settle_s

    def _next_goal(self, rover: Any, first: bool = False) -> None:
        if len(self.segments) >= self.max_goals:
            self.done = True
            return
        p, q = rover.pose()
        yaw = float(quat_to_yaw(q))
        for _ in range(50):
            dist = self.rng.uniform(*self.goal_range_m)
            # The first goal (and the Manta thesis's single goal) lies straight ahead.
            ang = (
                yaw
                if (first or self.max_goals == 1)
                else yaw + self.rng.uniform(-np.pi * 0.75, np.pi * 0.75)
            )
            goal = p[:2] + dist * np.array([np.cos(ang), np.sin(ang)])
            if not self._near_edge(rover, goal):
                break
        else:
            goal = (
                np.asarray(rover.world.origin_xy)
                + 0.5 * (np.array(rover.world.heights.shape[::-1]) - 1) * rover.world.resolution_m
            )
        self.goal = goal
        self._open_segment(
            rover, goal_xy=[float(goal[0]), float(goal[1])], speed_m_s=self.speed_m_s
        )

    def command(self, rover: Any) -> tuple[float, float]:
        if self.done:
            return 0.0, 0.0
        t = rover.t
        if self.goal is None:
            if t < self._settle_until - 1e-9:
                return 0.0, 0.0
            self._next_goal(rover, first=True)
        if t < self._recover_until:
            return -0.5 * self.speed_m_s, 0.0
        p, q = rover.pose()
        to_goal = self.goal - p[:2]
        outcome = None
        if float(np.linalg.norm(to_goal)) < self.goal_radius_m:
            outcome = "reached"
        else:
            outcome = self._failure(rover)
            if outcome is None and t - self._open["t_start"] > self.time_limit_s:
                outcome = "timeout"
        if outcome is not None:
            self._close_segment(rover, outcome)
            if outcome == "capsized":
                self.done = True
                return 0.0, 0.0
            if outcome == "stuck":
                self._recover_until = t + self.recovery_s
            self._next_goal(rover)
            return 0.0, 0.0
        err = _wrap(np.arctan2(to_goal[1], to_goal[0]) - float(quat_to_yaw(q)))
        omega = float(
            np.clip(self.heading_gain * err, -self.max_yaw_rate_rad_s, self.max_yaw_rate_rad_s)
        )
        # Slow down for sharp turns so the rover turns nearly in place.
        v = self.speed_m_s * max(0.0, float(np.cos(err))) ** 2
        return v, omega


class StraightSegments(Driver):
    """Constant-velocity straight segments from random poses and headings (the heightmap
    labels of the Manta thesis's successor). Before each segment the rover is placed and allowed to
    settle for ``settle_s``; the segment starts when the command starts and lasts
    ``segment_duration_s`` unless the rover capsizes, leaves the map or stays stuck for
    ``stuck_window_s``.
    """

    name = "straight_segments"

    def __init__(self, config: Mapping[str, Any], rng: np.random.Generator) -> None:
        super().__init__(config, rng)
        self.speed_m_s = self._float("speed_m_s")
        self.segment_duration_s = self._float("segment_duration_s")
        self.settle_s = self._float("settle_s")
        self.segments_per_recording = int(self._float("segments_per_recording"))
        self.clearance_m = self._float("clearance_m")
        self.max_slope_deg = self._float("max_start_slope_deg")
        self.min_judged_s = self._float("min_judged_s")
        self._segment_start = 0.0
        self._started = 0

    def start(self, rover: Any) -> None:
        self._place(rover)

    def _place(self, rover: Any) -> None:
        if self._started >= self.segments_per_recording:
            self.done = True
            return
        x, y, yaw = self._start_pose(rover, self.clearance_m, self.max_slope_deg, edge_extra_m=1.0)
        rover.place(x, y, yaw)
        self._segment_start = rover.t + self.settle_s
        self._started += 1

    def command(self, rover: Any) -> tuple[float, float]:
        if self.done:
            return 0.0, 0.0
        t = rover.t
        if t < self._segment_start - 1e-9:
            return 0.0, 0.0
        if self._open is None:
            self._open_segment(rover, speed_m_s=self.speed_m_s)
        p, _ = rover.pose()
        outcome = None
        if rover.tilt_deg() > self.capsize_deg:
            outcome = "capsized"
        elif self.monitor.update(t, p[:2]):
            outcome = "stuck"
        elif t - self._open["t_start"] >= self.segment_duration_s - 1e-9:
            outcome = self._segment_outcome(rover)
        elif self._near_edge(rover, p[:2]):
            outcome = self._segment_outcome(rover, cut_short=True)
        if outcome is not None:
            self._close_segment(rover, outcome)
            self._place(rover)
            return 0.0, 0.0
        return self.speed_m_s, 0.0

    def _segment_outcome(self, rover: Any, cut_short: bool = False) -> str:
        seg = self._open
        p, _ = rover.pose()
        heading = np.array([np.cos(seg["start_yaw"]), np.sin(seg["start_yaw"])])
        advance = float((p[:2] - np.asarray(seg["start_xy"])) @ heading)
        elapsed = rover.t - seg["t_start"]
        if cut_short and elapsed < self.min_judged_s:
            return "unknown"  # ended (at the map edge) too early to tell
        return "reached" if advance >= 0.5 * self.speed_m_s * elapsed else "stuck"

    def _end_of_time_outcome(self, rover: Any) -> str:
        return self._segment_outcome(rover)


class MantaThesisTrials(Driver):
    """The Manta thesis's trials (thesis section 3.1): ``trials_per_recording`` independent trials, each
    from a random start pose and heading, toward a goal ``goal_distance_m`` straight ahead
    along the start heading, at constant ``speed_m_s``, steering toward the goal within the
    robot's steering limit, for at most ``time_limit_s``.

    One segment per trial. A trial is ``reached`` when the rover enters the area of interest
    (within ``goal_radius_m`` of the goal) before the limit, ``timeout`` when the limit
    passes first, ``stuck`` / ``capsized`` as for every driver (ended early: the thesis
    would have counted them as not reached at the limit), ``unknown`` when the rover leaves
    the map (the edge margin) before any of these. After each trial the rover is placed for
    the next one and settles for ``settle_s``; the trial's clock starts when the command
    starts, and the goal is set from the pose the rover settled in.

    The start constraints are keys (``clearance_m``, ``max_start_slope_deg``,
    ``start_draws``): a start must lie ``clearance_m`` inside the map and from rigid
    obstacles, on ground no steeper than ``max_start_slope_deg`` within that distance, and
    its goal ``edge_margin_m`` inside the map (a trial that comes within half the margin of
    the map's border ends ``unknown``); ``start_draws`` random poses are tried
    before the driver gives up with an error naming the world and the keys.
    """

    name = "manta_thesis_trials"

    def __init__(self, config: Mapping[str, Any], rng: np.random.Generator) -> None:
        super().__init__(config, rng)
        self.trials_per_recording = int(self._float("trials_per_recording"))
        self.goal_distance_m = self._float("goal_distance_m")
        self.goal_radius_m = self._float("goal_radius_m")
        self.time_limit_s = self._float("time_limit_s")
        self.speed_m_s = self._float("speed_m_s")
        self.heading_gain = self._float("heading_gain")
        self.settle_s = self._float("settle_s")
        self.clearance_m = self._float("clearance_m")
        self.max_slope_deg = self._float("max_start_slope_deg")
        self.start_draws = int(self._float("start_draws"))
        self.goal: np.ndarray | None = None
        self._run_start = 0.0
        self._started = 0

    def start(self, rover: Any) -> None:
        self._place(rover)

    def _goal_from(self, xy: np.ndarray, yaw: float) -> np.ndarray:
        return np.asarray(xy[:2], np.float64) + self.goal_distance_m * np.array(
            [np.cos(yaw), np.sin(yaw)]
        )

    def _draw_start(self, rover: Any) -> tuple[float, float, float]:
        pose = self.cfg.pop("start_pose", None)
        if pose is not None:
            if len(pose) != 3:
                raise ValueError(f"driver.start_pose must be [x, y, yaw_rad], got {pose}")
            return float(pose[0]), float(pose[1]), float(pose[2])
        w = rover.world
        for _ in range(self.start_draws):
            try:
                x, y, yaw = w.sample_free_pose(
                    self.rng, clearance_m=self.clearance_m, max_slope_deg=self.max_slope_deg
                )
            except RuntimeError as e:
                raise RuntimeError(
                    f"driver manta_thesis_trials: {e} (driver keys clearance_m, max_start_slope_deg)"
                ) from None
            xy = np.array([x, y])
            if not (self._near_edge(rover, xy) or self._near_edge(rover, self._goal_from(xy, yaw))):
                return x, y, yaw
        raise RuntimeError(
            f"driver manta_thesis_trials: no start pose in world '{w.name}' after {self.start_draws} "
            f"draws (start_draws) with its goal {self.goal_distance_m} m ahead (goal_distance_m) "
            f"at least {self.edge_margin_m} m inside the map (edge_margin_m), clearance_m "
            f"{self.clearance_m}, max_start_slope_deg {self.max_slope_deg}"
        )

    def _place(self, rover: Any) -> None:
        if self._started >= self.trials_per_recording:
            self.done = True
            return
        x, y, yaw = self._draw_start(rover)
        rover.place(x, y, yaw)
        self.goal = None
        self._run_start = rover.t + self.settle_s
        self._started += 1

    def command(self, rover: Any) -> tuple[float, float]:
        if self.done:
            return 0.0, 0.0
        t = rover.t
        if t < self._run_start - 1e-9:
            return 0.0, 0.0
        p, q = rover.pose()
        yaw = float(quat_to_yaw(q))
        if self._open is None:
            self.goal = self._goal_from(p, yaw)
            self._open_segment(
                rover,
                goal_xy=[float(self.goal[0]), float(self.goal[1])],
                goal_radius_m=self.goal_radius_m,
                time_limit_s=self.time_limit_s,
                speed_m_s=self.speed_m_s,
            )
        to_goal = self.goal - p[:2]
        outcome = None
        if float(np.linalg.norm(to_goal)) < self.goal_radius_m:
            outcome = "reached"
        else:
            outcome = self._failure(rover)
            if outcome is None and t - self._open["t_start"] >= self.time_limit_s - 1e-9:
                outcome = "timeout"
            elif outcome is None and self._near_edge(rover, p[:2], -0.5 * self.edge_margin_m):
                outcome = "unknown"  # left the map: neither reached nor failed on the terrain
        if outcome is not None:
            self._close_segment(rover, outcome)
            self._place(rover)
            return 0.0, 0.0
        err = _wrap(np.arctan2(to_goal[1], to_goal[0]) - yaw)
        # A car cannot turn faster than |v| tan(max_steer) / wheelbase; capping here keeps
        # the recorded command the applied one (Rover.command caps it the same way).
        cap = np.inf
        if getattr(rover, "max_curvature_per_m", None) is not None:
            cap = abs(self.speed_m_s) * float(rover.max_curvature_per_m)
        omega = float(np.clip(self.heading_gain * err, -cap, cap))
        return self.speed_m_s, omega

    def _end_of_time_outcome(self, rover: Any) -> str:
        # The recording's duration_s ended the trial before its own limit: not judged.
        if self._open is not None and rover.t - self._open["t_start"] < self.time_limit_s - 1e-9:
            return "unknown"
        return "timeout"


DRIVERS: dict[str, type[Driver]] = {
    "goal_seeking": GoalSeeking,
    "random_goals": GoalSeeking,
    "straight_segments": StraightSegments,
    "manta_thesis_trials": MantaThesisTrials,
}


def driver_defaults(kind: str) -> dict[str, Any]:
    """The defaults of driver type ``kind``: ``driver/<kind>.yaml`` in the config search path
    ({} without a file)."""
    if find_config("driver", kind) is None:
        return {}
    return load_group("driver", kind)


def make_driver(config: Mapping[str, Any], rng: np.random.Generator) -> Driver:
    """Instantiate the driver named by ``config['type']``.

    Keys missing from ``config`` take their values from ``conf/driver/<type>.yaml``, so the
    documented defaults hold for every caller (simulate.py, data modules, library users).
    """
    kind = config.get("type")
    if kind not in DRIVERS:
        hint = f" (renamed to '{LEGACY_DRIVER_NAMES[kind]}')" if kind in LEGACY_DRIVER_NAMES else ""
        raise SimulateArgumentError(
            f"driver.type '{kind}' unknown{hint}; expected one of {sorted(DRIVERS)}"
        )
    driver = DRIVERS[kind](config, rng)
    driver.name = kind
    return driver
