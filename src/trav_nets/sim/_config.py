"""Validation helpers for world configs and simulation arguments: every error names the key
it is about."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any


class WorldConfigError(ValueError):
    """A world config value is missing, of the wrong type or out of range."""


class SimulateArgumentError(ValueError):
    """An argument of the simulation (count, seed, duration, physics option, output folder)
    is unusable; the message names it."""


def to_plain(value: Any) -> Any:
    """Recursively turn mappings into dicts and non-string sequences into lists.

    Accepts OmegaConf containers too (they are Mappings / Sequences), so a Hydra
    ``cfg.world`` can be passed as is.
    """
    if isinstance(value, Mapping):
        return {str(k): to_plain(v) for k, v in value.items()}
    if isinstance(value, Sequence) and not isinstance(value, (str, bytes)):
        return [to_plain(v) for v in value]
    return value


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def number(
    value: Any,
    key: str,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
) -> float:
    """Check that ``value`` is a finite number in [lo, hi] (or (lo, hi] with ``lo_open``)."""
    if not _is_number(value):
        raise WorldConfigError(f"world config key '{key}': expected a number, got {value!r}")
    value = float(value)
    if lo is not None and (value < lo or (lo_open and value == lo)):
        op = ">" if lo_open else ">="
        raise WorldConfigError(f"world config key '{key}': expected {op} {lo}, got {value}")
    if hi is not None and value > hi:
        raise WorldConfigError(f"world config key '{key}': expected <= {hi}, got {value}")
    return value


def integer(value: Any, key: str, lo: int | None = None, hi: int | None = None) -> int:
    """Check that ``value`` is an integer in [lo, hi]."""
    if isinstance(value, bool) or not isinstance(value, int):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise WorldConfigError(f"world config key '{key}': expected an integer, got {value!r}")
    if lo is not None and value < lo:
        raise WorldConfigError(f"world config key '{key}': expected >= {lo}, got {value}")
    if hi is not None and value > hi:
        raise WorldConfigError(f"world config key '{key}': expected <= {hi}, got {value}")
    return int(value)


def value_range(
    value: Any,
    key: str,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
) -> tuple[float, float]:
    """A scalar ``v`` (meaning [v, v]) or a pair ``[lo, hi]`` with lo <= hi, each in bounds."""
    if _is_number(value):
        v = number(value, key, lo, hi, lo_open)
        return v, v
    if isinstance(value, Sequence) and not isinstance(value, str) and len(value) == 2:
        a = number(value[0], f"{key}[0]", lo, hi, lo_open)
        b = number(value[1], f"{key}[1]", lo, hi, lo_open)
        if a > b:
            raise WorldConfigError(f"world config key '{key}': range [{a}, {b}] has min > max")
        return a, b
    raise WorldConfigError(
        f"world config key '{key}': expected a number or [min, max], got {value!r}"
    )


def int_range(value: Any, key: str, lo: int = 0, hi: int | None = None) -> tuple[int, int]:
    """An integer ``n`` or an inclusive pair ``[lo, hi]`` of integers."""
    if isinstance(value, Sequence) and not isinstance(value, str):
        if len(value) != 2:
            raise WorldConfigError(f"world config key '{key}': expected an integer or [min, max]")
        a = integer(value[0], f"{key}[0]", lo, hi)
        b = integer(value[1], f"{key}[1]", lo, hi)
        if a > b:
            raise WorldConfigError(f"world config key '{key}': range [{a}, {b}] has min > max")
        return a, b
    n = integer(value, key, lo, hi)
    return n, n


def vector(value: Any, key: str, n: int, lo: float | None = None) -> list[float]:
    """A list of ``n`` numbers."""
    if not (isinstance(value, Sequence) and not isinstance(value, str) and len(value) == n):
        raise WorldConfigError(
            f"world config key '{key}': expected a list of {n} numbers, got {value!r}"
        )
    return [number(v, f"{key}[{i}]", lo) for i, v in enumerate(value)]


def mapping(value: Any, key: str) -> dict:
    if not isinstance(value, Mapping):
        raise WorldConfigError(f"world config key '{key}': expected a mapping, got {value!r}")
    return dict(value)


def sequence(value: Any, key: str) -> list:
    if not (isinstance(value, Sequence) and not isinstance(value, str)):
        raise WorldConfigError(f"world config key '{key}': expected a list, got {value!r}")
    return list(value)


def check_keys(cfg: Mapping, allowed: set[str] | Sequence[str], key: str) -> None:
    """Reject unknown keys (typos would otherwise be silently ignored)."""
    unknown = sorted(set(cfg) - set(allowed))
    if unknown:
        raise WorldConfigError(
            f"world config key '{key}': unknown key(s) {unknown}; allowed: {sorted(allowed)}"
        )
