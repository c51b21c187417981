"""Drivetrain vibration seen by the IMU: motor and gearbox lines plus broadband, per side.

A skid-steer robot such as the Husky has one motor and gearbox per side. Each side adds to
the IMU's specific force an acceleration ``axis_weights * s(t)`` (imu frame, m/s^2) with

- lines at ``f_k = order_k * f_motor``, ``f_motor = |omega_wheel| * gear_ratio / (2 pi)``, of
  amplitude ``a_k * (|omega_wheel| / omega_ref) ** speed_exponent``; each line's phase is the
  integral of its instantaneous frequency (trapezoid over the sample period), so a change of
  speed changes its pitch without a click;
- broadband noise: white noise at the IMU rate through a Butterworth band-pass
  (``broadband_band_hz``), unit RMS, scaled by
  ``broadband_m_s2 * (|omega_wheel| / omega_ref) ** broadband_speed_exponent``.

Both vanish when the wheels stand still. A real IMU low-passes before sampling; here a line
is dropped above ``anti_alias_fraction * rate_hz`` (with a raised-cosine taper over the 10 %
below it, so a line fades out instead of switching off) and the broadband band ends there,
so nothing folds back below Nyquist. The model only adds to the MuJoCo specific force: the
vibration's effect on the rover's motion is not simulated.

Config: ``sensors.imu.drivetrain`` of a robot config (``drivetrain_config``); without that
section there is no drivetrain vibration and the IMU samples are those of before.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.signal

KEY = "sensors.imu.drivetrain"
TAPER_FRACTION = 0.1  # lines fade out over the top 10 % below the anti-alias cutoff

_KEYS = {
    "gear_ratio",
    "orders",
    "amplitudes_m_s2",
    "reference_wheel_speed_rad_s",
    "speed_exponent",
    "broadband_m_s2",
    "broadband_band_hz",
    "broadband_speed_exponent",
    "axis_weights",
    "anti_alias_fraction",
}


class DrivetrainConfigError(ValueError):
    """A ``sensors.imu.drivetrain`` value of a robot config is missing or unusable."""


@dataclass(frozen=True)
class DrivetrainConfig:
    """Validated parameters of the drivetrain vibration (``drivetrain_config``).

    Attributes:
        gear_ratio: motor turns per wheel turn.
        orders: line frequencies as multiples of the motor shaft frequency, (K,).
        amplitudes_m_s2: line amplitudes (peak, m/s^2) at the reference wheel speed, (K,).
        reference_wheel_speed_rad_s: wheel speed at which the amplitudes hold, rad/s.
        speed_exponent: line amplitude grows as (speed / reference) ** this.
        broadband_m_s2: RMS of one side's broadband noise at the reference speed, m/s^2.
        broadband_band_hz: pass band (low, high) of the broadband noise, Hz.
        broadband_speed_exponent: broadband RMS grows as (speed / reference) ** this.
        axis_weights: weights of the (x, y, z) imu axes, (3,).
        anti_alias_fraction: the IMU's low-pass cutoff as a fraction of its rate.
    """

    gear_ratio: float
    orders: tuple[float, ...]
    amplitudes_m_s2: tuple[float, ...]
    reference_wheel_speed_rad_s: float
    speed_exponent: float
    broadband_m_s2: float = 0.0
    broadband_band_hz: tuple[float, float] = (20.0, 45.0)
    broadband_speed_exponent: float = 0.5
    axis_weights: tuple[float, float, float] = (0.0, 0.0, 1.0)
    anti_alias_fraction: float = 0.45


def _number(cfg: Mapping[str, Any], name: str, lo: float, lo_open: bool = True) -> float:
    value = cfg[name]
    key = f"{KEY}.{name}"
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise DrivetrainConfigError(f"robot config key '{key}': expected a number, got {value!r}")
    if value < lo or (lo_open and value == lo):
        op = ">" if lo_open else ">="
        raise DrivetrainConfigError(f"robot config key '{key}': expected {op} {lo}, got {value}")
    return float(value)


def _numbers(cfg: Mapping[str, Any], name: str, lo: float, n: int | None = None) -> list[float]:
    value = cfg[name]
    key = f"{KEY}.{name}"
    if not isinstance(value, Sequence) or isinstance(value, str) or (n and len(value) != n):
        want = f"a list of {n} numbers" if n else "a list of numbers"
        raise DrivetrainConfigError(f"robot config key '{key}': expected {want}, got {value!r}")
    return [
        _number({f"{name}[{i}]": v}, f"{name}[{i}]", lo, lo_open=False) for i, v in enumerate(value)
    ]


def drivetrain_config(cfg: Mapping[str, Any] | None) -> DrivetrainConfig | None:
    """Validate a robot config's ``sensors.imu.drivetrain`` section.

    Args:
        cfg: the section (keys as ``DrivetrainConfig``'s fields; ``gear_ratio``, ``orders``,
            ``amplitudes_m_s2``, ``reference_wheel_speed_rad_s`` and ``speed_exponent``
            required), or None.

    Returns:
        The parameters, or None when the section is absent (no drivetrain vibration).

    Raises:
        DrivetrainConfigError: a key is unknown, missing or out of range; the message names it.
    """
    if cfg is None:
        return None
    if not isinstance(cfg, Mapping):
        raise DrivetrainConfigError(f"robot config key '{KEY}': expected a mapping, got {cfg!r}")
    unknown = sorted(set(cfg) - _KEYS)
    if unknown:
        raise DrivetrainConfigError(
            f"robot config key '{KEY}': unknown key(s) {unknown}; allowed: {sorted(_KEYS)}"
        )
    required = ["gear_ratio", "orders", "amplitudes_m_s2", "reference_wheel_speed_rad_s"]
    for name in [*required, "speed_exponent"]:
        if name not in cfg:
            raise DrivetrainConfigError(f"robot config key '{KEY}.{name}': missing")
    orders = _numbers(cfg, "orders", 0.0)
    amplitudes = _numbers(cfg, "amplitudes_m_s2", 0.0)
    if len(orders) != len(amplitudes):
        raise DrivetrainConfigError(
            f"robot config key '{KEY}.amplitudes_m_s2': expected one amplitude per order "
            f"({len(orders)}), got {len(amplitudes)}"
        )
    if any(o == 0.0 for o in orders):
        raise DrivetrainConfigError(f"robot config key '{KEY}.orders': expected > 0, got {orders}")
    defaults = DrivetrainConfig(1.0, (), (), 1.0, 1.0)
    band = (
        _numbers(cfg, "broadband_band_hz", 0.0, n=2)
        if "broadband_band_hz" in cfg
        else list(defaults.broadband_band_hz)
    )
    if not 0.0 < band[0] < band[1]:
        raise DrivetrainConfigError(
            f"robot config key '{KEY}.broadband_band_hz': expected 0 < low < high, got {band}"
        )
    fraction = (
        _number(cfg, "anti_alias_fraction", 0.0)
        if "anti_alias_fraction" in cfg
        else defaults.anti_alias_fraction
    )
    if fraction >= 0.5:
        raise DrivetrainConfigError(
            f"robot config key '{KEY}.anti_alias_fraction': expected < 0.5 (Nyquist), "
            f"got {fraction}"
        )
    return DrivetrainConfig(
        gear_ratio=_number(cfg, "gear_ratio", 0.0),
        orders=tuple(orders),
        amplitudes_m_s2=tuple(amplitudes),
        reference_wheel_speed_rad_s=_number(cfg, "reference_wheel_speed_rad_s", 0.0),
        speed_exponent=_number(cfg, "speed_exponent", 0.0),
        broadband_m_s2=(
            _number(cfg, "broadband_m_s2", 0.0, lo_open=False)
            if "broadband_m_s2" in cfg
            else defaults.broadband_m_s2
        ),
        broadband_band_hz=(band[0], band[1]),
        broadband_speed_exponent=(
            _number(cfg, "broadband_speed_exponent", 0.0)
            if "broadband_speed_exponent" in cfg
            else defaults.broadband_speed_exponent
        ),
        axis_weights=(
            tuple(_numbers(cfg, "axis_weights", -math.inf, n=3))
            if "axis_weights" in cfg
            else defaults.axis_weights
        ),
        anti_alias_fraction=fraction,
    )


def anti_alias_gain(f_hz: np.ndarray, rate_hz: float, fraction: float = 0.45) -> np.ndarray:
    """The IMU low-pass applied to a line: 1 up to 90 % of the cutoff, a raised cosine to 0 at
    the cutoff ``fraction * rate_hz``, 0 above.

    Args:
        f_hz: line frequencies, any shape, Hz.
        rate_hz: IMU rate, Hz.
        fraction: cutoff as a fraction of the rate.

    Returns:
        Gains in [0, 1], the shape of ``f_hz``.
    """
    cutoff = fraction * rate_hz
    start = (1.0 - TAPER_FRACTION) * cutoff
    x = np.clip((np.asarray(f_hz, dtype=np.float64) - start) / (cutoff - start), 0.0, 1.0)
    return 0.5 * (1.0 + np.cos(np.pi * x))


class DrivetrainVibration:
    """The drivetrain vibration of both sides, advanced one IMU sample at a time.

    Args:
        config: the parameters (``drivetrain_config``).
        rate_hz: IMU rate, Hz (the broadband filter is designed for it).
        rng: draws the lines' initial phases and the broadband noise.
    """

    def __init__(self, config: DrivetrainConfig, rate_hz: float, rng: np.random.Generator) -> None:
        if rate_hz <= 0:
            raise ValueError(f"rate_hz must be positive, got {rate_hz}")
        self.cfg = config
        self.rate_hz = float(rate_hz)
        self.dt_s = 1.0 / self.rate_hz
        self.rng = rng
        self.orders = np.asarray(config.orders, dtype=np.float64)
        self.amplitudes = np.asarray(config.amplitudes_m_s2, dtype=np.float64)
        self.weights = np.asarray(config.axis_weights, dtype=np.float64)
        self.phase = rng.uniform(0.0, 2.0 * np.pi, (2, len(self.orders)))
        self._last_speed: np.ndarray | None = None
        cutoff = config.anti_alias_fraction * self.rate_hz
        lo, hi = config.broadband_band_hz[0], min(config.broadband_band_hz[1], cutoff)
        self.sos: np.ndarray | None = None
        if config.broadband_m_s2 > 0 and lo < hi:
            sos = scipy.signal.butter(4, [lo, hi], btype="bandpass", fs=self.rate_hz, output="sos")
            impulse = np.zeros(8192)
            impulse[0] = 1.0
            # unit RMS for unit white input: divide by the filter's noise gain
            gain = float(np.sqrt(np.sum(scipy.signal.sosfilt(sos, impulse) ** 2)))
            sos[0, :3] /= gain
            self.sos = sos
            self.zi = np.zeros((2, sos.shape[0], 2))

    def step(self, wheel_speed_rad_s: np.ndarray) -> np.ndarray:
        """The vibration at the next IMU sample.

        Args:
            wheel_speed_rad_s: (2,) left and right wheel speeds over the sample period, rad/s.

        Returns:
            (3,) acceleration to add to the specific force in the imu frame, m/s^2.
        """
        cfg = self.cfg
        speed = np.abs(np.asarray(wheel_speed_rad_s, dtype=np.float64).reshape(2))
        last = speed if self._last_speed is None else self._last_speed
        self._last_speed = speed
        motor_hz = speed * cfg.gear_ratio / (2.0 * np.pi)
        mean_motor_hz = 0.5 * (last + speed) * cfg.gear_ratio / (2.0 * np.pi)
        self.phase = np.mod(
            self.phase + 2.0 * np.pi * self.dt_s * mean_motor_hz[:, None] * self.orders, 2 * np.pi
        )
        scale = speed / cfg.reference_wheel_speed_rad_s
        line_hz = motor_hz[:, None] * self.orders
        amp = (
            self.amplitudes
            * scale[:, None] ** cfg.speed_exponent
            * anti_alias_gain(line_hz, self.rate_hz, cfg.anti_alias_fraction)
        )
        s = float(np.sum(amp * np.sin(self.phase)))
        if self.sos is not None:
            noise = self.rng.standard_normal(2)
            level = cfg.broadband_m_s2 * scale**cfg.broadband_speed_exponent
            s += float(np.dot(level, self._bandpass(noise)))
        return s * self.weights

    def _bandpass(self, x: np.ndarray) -> np.ndarray:
        """One sample (2,) of both sides through the band-pass (``sosfilt``'s transposed
        direct form II, section by section; state ``zi``: (2, sections, 2))."""
        for k, (b0, b1, b2, _, a1, a2) in enumerate(self.sos):
            z = self.zi[:, k]
            y = b0 * x + z[:, 0]
            z[:, 0] = b1 * x - a1 * y + z[:, 1]
            z[:, 1] = b2 * x - a2 * y
            x = y
        return x


def drivetrain_acceleration(
    wheel_speed_rad_s: np.ndarray,
    rate_hz: float,
    config: DrivetrainConfig,
    rng: np.random.Generator,
) -> np.ndarray:
    """The drivetrain vibration for a series of wheel speeds sampled at the IMU rate.

    Args:
        wheel_speed_rad_s: (N, 2) left and right wheel speeds, rad/s, at ``rate_hz``.
        rate_hz: IMU rate, Hz.
        config: the parameters (``drivetrain_config``).
        rng: draws the initial phases and the broadband noise.

    Returns:
        (N, 3) float64 acceleration in the imu frame, m/s^2 (what ``Sensors`` adds).
    """
    speeds = np.asarray(wheel_speed_rad_s, dtype=np.float64)
    if speeds.ndim != 2 or speeds.shape[1] != 2:
        raise ValueError(f"wheel_speed_rad_s: expected shape (N, 2), got {speeds.shape}")
    model = DrivetrainVibration(config, rate_hz, rng)
    return np.array([model.step(w) for w in speeds]).reshape(-1, 3)
