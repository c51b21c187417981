"""Tiny hand-built proprioceptive recordings: a few seconds of IMU and motors per terrain.

Each recording drives on one terrain (``meta.terrain``, as BorealTC imports have it) at
``RATE_HZ``: the accelerometer reads gravity on z plus white noise and a sine whose frequency
and amplitude are the terrain's (:data:`TERRAINS`), the gyro reads smaller noise, and the
motors stream (at ``MOTOR_RATE_HZ``, currents that differ by terrain) is present. Distinct
spectra make the classes learnable in a few steps; the noise makes windows differ.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trav_nets.recordings import RecordingWriter

RATE_HZ = 100.0
MOTOR_RATE_HZ = 10.0
#: terrain -> (noise std m/s^2, sine frequency Hz, sine amplitude m/s^2, motor current A)
TERRAINS = {
    "asphalt": (0.15, 30.0, 0.1, 2.0),
    "gravel": (0.8, 18.0, 1.0, 5.0),
    "grass": (0.4, 6.0, 0.6, 3.5),
    "sand": (0.3, 12.0, 0.3, 6.0),
}
ROBOT = {"name": "testbot", "wheel_radius_m": 0.1, "track_m": 0.4}


def write_terrain_recording(
    out: Path,
    name: str,
    terrain: str,
    duration_s: float,
    seed: int,
    motors: bool = True,
    overwrite: bool = False,
) -> Path:
    """One recording of ``duration_s`` on ``terrain`` (module docstring)."""
    noise, freq, amp, current = TERRAINS[terrain]
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration_s * RATE_HZ)) / RATE_HZ
    phase = rng.uniform(0, 2 * np.pi)
    acc = noise * rng.standard_normal((t.size, 3))
    acc[:, 2] += 9.81 + amp * np.sin(2 * np.pi * freq * t + phase)
    gyro = 0.1 * noise * rng.standard_normal((t.size, 3))
    with RecordingWriter(
        out, name, robot=ROBOT, source="borealtc", meta={"terrain": terrain},
        created_utc="2026-01-01T00:00:00Z", overwrite=overwrite,
    ) as w:  # fmt: skip
        w.set_calibration(imu={"T_base_imu": np.eye(4), "rate_hz": RATE_HZ}, gravity_m_s2=9.81)
        w.add_stream("imu", t, np.column_stack([acc, gyro]), rate_hz=RATE_HZ)
        if motors:
            tm = np.arange(int(duration_s * MOTOR_RATE_HZ) + 1) / MOTOR_RATE_HZ
            cur = current + 0.3 * rng.standard_normal((tm.size, 2))
            vel = 0.5 + 0.02 * rng.standard_normal((tm.size, 2))
            w.add_stream("motors", tm, np.column_stack([cur, vel]), rate_hz=None)
    return out / name


def write_terrain_recordings(
    out: Path, per_class: dict[str, int], duration_s: float = 8.0, seed: int = 0
) -> list[Path]:
    """``per_class[terrain]`` recordings of each terrain, named ``<terrain>-NN``."""
    paths = []
    for c, (terrain, n) in enumerate(per_class.items()):
        for i in range(n):
            paths.append(write_terrain_recording(out, f"{terrain}-{i:02d}", terrain, duration_s,
                                                 seed=1000 * seed + 100 * c + i))  # fmt: skip
    return paths
