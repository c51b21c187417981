"""Statistics of recordings: gravity-removed vertical acceleration, per terrain class.

The array functions are pure (arrays in, arrays out) so that physics tests can call them on
hand-made signals; ``accel_z_by_class`` wires them to a recording.
"""

from __future__ import annotations

import numpy as np

from trav_nets.geometry import interpolate_poses, quat_to_matrix
from trav_nets.recordings.reader import Recording


def _inside(t: np.ndarray, t_ref: np.ndarray) -> np.ndarray:
    return (t >= t_ref[0]) & (t <= t_ref[-1]) if t_ref.size else np.zeros(t.shape, bool)


def vertical_acceleration(
    imu_t: np.ndarray,
    imu_acc: np.ndarray,
    pose_t: np.ndarray,
    pose_xyz: np.ndarray,
    pose_quat: np.ndarray,
    R_base_imu: np.ndarray,
    gravity: float,
) -> np.ndarray:
    """Gravity-removed vertical (world z) acceleration at the IMU samples.

    a_z = (R_world_base(t) @ R_base_imu @ f)_z - g, where f is the specific force (which reads
    +g up at rest), so a robot at rest reads 0 whatever its tilt.

    Args:
        imu_t: (N,) IMU timestamps, seconds.
        imu_acc: (N, 3) specific force in the imu frame, m/s^2.
        pose_t: (M,) increasing pose timestamps, seconds.
        pose_xyz: (M, 3) base positions in the world, metres.
        pose_quat: (M, 4) base orientations T_world_base, (w, x, y, z).
        R_base_imu: (3, 3) imu -> base rotation.
        gravity: g, m/s^2.

    Returns:
        (N,) float64 m/s^2; NaN for samples outside the pose stream's time span.
    """
    imu_t = np.asarray(imu_t, dtype=np.float64)
    acc = np.asarray(imu_acc, dtype=np.float64).reshape(-1, 3)
    pose_t = np.asarray(pose_t, dtype=np.float64)
    out = np.full(imu_t.shape[0], np.nan)
    inside = _inside(imu_t, pose_t)
    if not inside.any():
        return out
    _, q = interpolate_poses(
        pose_t, np.asarray(pose_xyz, np.float64), np.asarray(pose_quat, np.float64), imu_t[inside]
    )
    # only the third row of R_world_imu is needed
    R_world_imu = quat_to_matrix(q) @ np.asarray(R_base_imu, dtype=np.float64)
    out[inside] = np.einsum("nj,nj->n", R_world_imu[:, 2, :], acc[inside]) - float(gravity)
    return out


def base_speed(pose_t: np.ndarray, pose_xyz: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(len(t),) horizontal base speed (m/s, norm of the finite-difference x-y velocity of the
    pose stream) interpolated at ``t``; NaN outside the pose stream's span.

    Horizontal, so that a robot settling or bouncing in place does not count as driving.
    """
    pose_t = np.asarray(pose_t, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    if pose_t.size < 2:
        return np.full(t.shape, np.nan)
    xy = np.asarray(pose_xyz, np.float64)[:, :2]
    v = np.linalg.norm(np.gradient(xy, pose_t, axis=0), axis=1)
    return np.where(_inside(t, pose_t), np.interp(t, pose_t, v), np.nan)


def group_stats(
    values: np.ndarray, labels: np.ndarray, names: dict[int, str], sample_period_s: float
) -> dict[str, dict[str, float]]:
    """Mean, standard deviation (population) and duration of ``values`` per label.

    Args:
        values: (N,) values; NaN entries are ignored.
        labels: (N,) int labels; negative labels are ignored.
        names: label -> name; labels missing here are named ``str(label)``.
        sample_period_s: duration one sample stands for.

    Returns:
        {name: {"mean", "std", "seconds", "samples"}} for each label that has samples, in label order.
    """
    values = np.asarray(values, dtype=np.float64)
    labels = np.asarray(labels)
    keep = np.isfinite(values) & (labels >= 0)
    out: dict[str, dict[str, float]] = {}
    for label in np.unique(labels[keep]):
        v = values[keep & (labels == label)]
        out[names.get(int(label), str(int(label)))] = {
            "mean": float(v.mean()),
            "std": float(v.std()),
            "seconds": float(v.size * sample_period_s),
            "samples": int(v.size),
        }
    return out


def accel_z_by_class(rec: Recording, min_speed_m_s: float = 0.05) -> dict[str, dict[str, float]]:
    """Vertical-acceleration statistics per terrain class while the robot drives.

    Each IMU sample gets the truth class of the cell under the base position at its time; only
    samples with horizontal base speed > ``min_speed_m_s`` count. Needs truth, pose and imu; returns {}
    for a recording without them (e.g. real data).

    Returns:
        {class name: {"mean", "std", "seconds", "samples"}}, m/s^2 and seconds.
    """
    truth = rec.truth
    if truth is None or not rec.has_stream("imu") or not rec.has_stream("pose"):
        return {}
    imu, pose = rec.stream("imu"), rec.stream("pose")
    xyz, quat = pose["x", "y", "z"], pose["qw", "qx", "qy", "qz"]
    az = vertical_acceleration(
        imu.t, imu["ax", "ay", "az"], pose.t, xyz, quat, rec.T_base_imu[:3, :3], rec.gravity_m_s2
    )
    speed = base_speed(pose.t, xyz, imu.t)
    labels = np.full(imu.t.shape, -1, dtype=np.int64)
    inside = _inside(imu.t, pose.t)
    if inside.any():
        p, _ = interpolate_poses(pose.t, xyz, quat, imu.t[inside])
        labels[inside] = truth.class_at(p[:, 0], p[:, 1])
    labels[~(speed > min_speed_m_s)] = -1
    period = float(np.median(np.diff(imu.t))) if len(imu) > 1 else 0.0
    return group_stats(az, labels, truth.classes, period)
