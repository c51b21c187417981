"""Advancement labels (Chavez-Garcia et al. 2018) on hand-computed runs."""

import numpy as np
import pytest

from trav_nets.geometry import quat_up_z, yaw_to_quat
from trav_nets.labels import advancement_labels
from trav_nets.labels.advancement import PAPER_PROGRESS_RATIO, progress_threshold_m


def straight(v=0.15, yaw=0.3, duration=10.0, stop_at=None, rate=50.0):
    t = np.arange(0, duration + 1e-9, 1 / rate)
    s = v * (np.minimum(t, stop_at) if stop_at is not None else t)
    xy = np.column_stack([1 + s * np.cos(yaw), 2 + s * np.sin(yaw)])
    return t, xy, np.full_like(t, yaw), np.ones_like(t)


def test_paper_threshold():
    assert progress_threshold_m(0.15, 0.75, PAPER_PROGRESS_RATIO) == pytest.approx(0.10)
    assert progress_threshold_m(0.3, 0.5, PAPER_PROGRESS_RATIO) == pytest.approx(
        0.3 * 0.5 * 0.10 / 0.1125
    )


def test_free_run_all_traversable_with_closed_form_count():
    t, xy, yaw, up = straight()
    lab = advancement_labels(
        t, xy, yaw, up, t_start=0.0, t_end=10.0, window_s=0.75, threshold_m=0.10, stride_s=0.25
    )
    # windows start in [1, 10 - 1 - 0.75] every 0.25 s
    assert len(lab) == int(np.floor((9.0 - 0.75 - 1.0) / 0.25)) + 1
    np.testing.assert_allclose(lab.advancement_m, 0.15 * 0.75, atol=1e-9)
    assert lab.label.all()
    assert lab.t[0] == pytest.approx(1.0) and lab.t[-1] + 0.75 <= 9.0 + 1e-9


def test_stop_makes_later_windows_negative():
    t, xy, yaw, up = straight(stop_at=5.0)
    lab = advancement_labels(
        t, xy, yaw, up, t_start=0.0, t_end=10.0, window_s=0.75, threshold_m=0.10, stride_s=0.25
    )
    # advancement = 0.15 * clip(5 - t, 0, 0.75) -> >= 0.10 iff t <= 5 - 0.10 / 0.15
    expected = lab.t <= 5.0 - 0.10 / 0.15 + 1e-9
    np.testing.assert_array_equal(lab.label, expected)
    assert lab.label.any() and (~lab.label).any()


def test_backward_and_sideways_motion_is_not_advancement():
    t, xy, yaw, up = straight(yaw=0.0)
    lab = advancement_labels(
        t, xy, np.full_like(t, np.pi / 2), up, t_start=0, t_end=10, window_s=0.75, threshold_m=0.1
    )
    np.testing.assert_allclose(lab.advancement_m, 0.0, atol=1e-9)
    assert not lab.label.any()


def test_flipped_steps_dropped():
    t, xy, yaw, up = straight()
    q = np.tile([1.0, 0, 0, 0], (len(t), 1))
    q[(t > 4) & (t < 6)] = [0.0, 1.0, 0, 0]  # upside down
    up = quat_up_z(q)
    assert up.min() == pytest.approx(-1.0)
    lab = advancement_labels(
        t, xy, yaw, up, t_start=0, t_end=10, window_s=0.75, threshold_m=0.1, stride_s=0.25
    )
    assert not np.any((lab.t + 0.75 > 4) & (lab.t < 6))
    assert len(lab) > 0


def test_yaw_of_quaternion_is_used_consistently():
    q = yaw_to_quat(np.array([0.0, np.pi]))
    np.testing.assert_allclose(quat_up_z(q), 1.0)


def test_bad_input_names_problem():
    with pytest.raises(ValueError, match="strictly increasing"):
        advancement_labels(
            np.array([0.0, 0.0, 1.0]),
            np.zeros((3, 2)),
            np.zeros(3),
            np.ones(3),
            t_start=0,
            t_end=1,
            window_s=0.5,
            threshold_m=0.1,
        )


def _tipping_run(outcome):
    """0.15 m/s along x; rolls over between 4 s and 5 s (up_z = cos(pi (t - 4)))."""
    t, xy, yaw, _ = straight(yaw=0.0)
    up = np.where(t < 4, 1.0, np.where(t > 5, -1.0, np.cos(np.pi * (t - 4))))
    lab = advancement_labels(
        t,
        xy,
        yaw,
        up,
        t_start=0.0,
        t_end=5.2,
        window_s=0.75,
        threshold_m=0.10,
        stride_s=0.25,
        outcome=outcome,
        failure_horizon_s=1.0,
    )
    return lab


def test_windows_leading_into_a_capsize_are_not_traversable():
    lab = _tipping_run("capsized")
    # failure: first pose tilted past 70 degrees, cos(pi (t - 4)) < cos(70 deg)
    t_fail = 4 + np.arccos(np.cos(np.deg2rad(70.0))) / np.pi
    starts = 1.0 + 0.25 * np.arange(20)
    starts = starts[starts <= t_fail]  # no window starts once the robot is on its side
    np.testing.assert_allclose(lab.t, starts)
    # negative when the window ends within 1 s of the failure or after it
    np.testing.assert_array_equal(lab.label, starts + 0.75 < t_fail - 1.0)
    assert lab.label.sum() == 7 and (~lab.label).sum() == 7
    # the motion itself was a free run: only the failure makes them negative
    np.testing.assert_allclose(lab.advancement_m[lab.t + 0.75 <= 4.0], 0.15 * 0.75)


def test_the_same_run_without_a_failure_outcome_is_all_traversable():
    lab = _tipping_run("reached")
    assert lab.label.all() and lab.t[-1] + 0.75 <= 5.2 - 1.0 + 1e-9


def test_stuck_segment_windows_before_its_end_are_negative():
    t, xy, yaw, up = straight(stop_at=6.0)
    lab = advancement_labels(
        t,
        xy,
        yaw,
        up,
        t_start=0.0,
        t_end=9.0,
        window_s=0.75,
        threshold_m=0.05,
        stride_s=0.25,
        outcome="stuck",
        failure_horizon_s=1.0,
    )
    # the end is not skipped: windows start up to t_end - window
    assert lab.t[-1] == pytest.approx(9.0 - 0.75)
    expected = (lab.t + 0.75 < 9.0 - 1.0) & (lab.advancement_m >= 0.05)
    np.testing.assert_array_equal(lab.label, expected)
