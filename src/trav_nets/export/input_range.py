"""The plausible range of a predictor's input, and the checks that refuse what lies outside.

Every predictor kind states in meta.json ``input_range`` what values its input may hold,
one entry per input or per channel: ``{"min": ..., "max": ..., "unit": ..., "why": ...}``
(docs/predictors.md). A value outside (NaN and infinity included) is refused with a message
naming the input, the channel, the range and the first value found outside: a predictor
given windows scaled by 1e3 returned confident classes, and NaN from 1e19 on.

The proprio ranges are physical bounds per unit (:data:`UNIT_BOUNDS_SI`), wide enough for
any real sensor reading of a ground robot, so that they never refuse training or test data
and refuse values in the wrong unit or scale.

:func:`refuse_outside` and :func:`found_text` are TorchScript functions: they run inside the
exported modules, so a C++ loader gets the same check. Inside a ``torch.export`` trace the
check becomes an assertion of the program (``torch._assert_async``), whose message is
fixed when exporting: it names the input, the channel and the range, not the value found.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, List  # noqa: UP035 (TorchScript's argument types)

import torch

#: unit -> (largest plausible absolute value, why): the range of a proprio channel
UNIT_BOUNDS_SI: dict[str, tuple[float, str]] = {
    "m/s^2": (
        4000.0,
        "about 400 g, the widest full scale of MEMS accelerometers (16 g is usual; gravity "
        "reads 9.81)",
    ),
    "rad/s": (
        1000.0,
        "gyros saturate below 70 rad/s (4000 deg/s) and a ground robot's wheels turn slower "
        "than 1000 rad/s (50 m/s on a 0.05 m wheel)",
    ),
    "A": (
        1000.0,
        "a ground robot's drive motor draws tens of amperes; a current in mA reads 1000 "
        "times too large",
    ),
    "m/s": (100.0, "360 km/h, faster than any ground robot drives"),
}

#: the bound of a unit without a physical one in :data:`UNIT_BOUNDS_SI`
FALLBACK_BOUND = 1.0e6
FALLBACK_WHY = (
    "no physical bound is known for this unit; 1e6 keeps the predictor's float32 arithmetic "
    "far from overflow (windows of 1e19 gave NaN)"
)


def range_entry(low: float, high: float, unit: str, why: str) -> dict[str, Any]:
    """One meta.json ``input_range`` entry."""
    return {"min": float(low), "max": float(high), "unit": str(unit), "why": str(why)}


def unit_range(unit: str) -> dict[str, Any]:
    """The ``input_range`` entry of a channel in ``unit``: +-its physical bound."""
    bound, why = UNIT_BOUNDS_SI.get(unit, (FALLBACK_BOUND, FALLBACK_WHY))
    return range_entry(-bound, bound, unit, why)


def range_text(entry: dict[str, Any]) -> str:
    """``[-4000, 4000] m/s^2``: an entry's range as a message shows it."""
    return f"[{entry['min']:g}, {entry['max']:g}] {entry['unit']}".rstrip()


def check_entries(entries: Sequence[dict[str, Any]], what: str) -> None:
    """Refuse entries whose range is not finite with min < max, naming ``what``."""
    for i, e in enumerate(entries):
        low, high = float(e["min"]), float(e["max"])
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            raise ValueError(f"{what}[{i}]: expected a finite range min < max, got {e}")


def found_text(x: torch.Tensor, inside: torch.Tensor, dims: List[str]) -> str:  # noqa: UP006
    """``found 9810.5 at window 0, channel 2, sample 7``: the first element of ``x`` (row
    major) where ``inside`` is False, its index named by ``dims`` (one name per dimension)."""
    k = int((~inside).flatten().nonzero()[0, 0])
    value = float(x.flatten()[k])
    where: List[str] = []  # noqa: UP006
    for d in range(x.dim() - 1, -1, -1):
        where.insert(0, dims[d] + " " + str(k % x.shape[d]))
        k = k // x.shape[d]
    return "found " + str(value) + " at " + ", ".join(where)


def refuse_outside(
    x: torch.Tensor,
    inside: torch.Tensor,
    message: str,
    dims: List[str],  # noqa: UP006
) -> None:
    """Raise ``ValueError(message; found ...)`` unless ``inside`` holds everywhere; in a
    ``torch.export`` trace, an assertion of the program with ``message`` alone."""
    ok = inside.all()
    if torch.jit.is_scripting():
        if not bool(ok):
            raise ValueError(message + "; " + found_text(x, inside, dims))
    elif torch.compiler.is_compiling():
        torch._assert_async(ok, message)
    elif not bool(ok):
        raise ValueError(message + "; " + found_text(x, inside, dims))
