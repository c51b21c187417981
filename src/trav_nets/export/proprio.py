"""The proprioceptive terrain predictor: the object that leaves a proprio training run.

Contract (docs/predictors.md)::

    windows: (N, C, T) float32, each channel in SI units (meta.json ``channels``: names and
             units in order), T = ``window_samples`` consecutive samples at ``rate_hz``
             (``window_s`` = T / rate_hz seconds), the newest sample last.
    returns: (N, K) float32 class probabilities (rows sum to 1), columns in the order of
             meta.json ``classes``.

The same module is scripted (``.ts``) and exported (``.pt2``). It checks its input and fails
with a message naming the argument and what was expected: wrong rank, channel count, window
length, dtype, NaN/inf values, or a channel outside its plausible range (meta.json
``input_range``: +-a physical bound per unit, :mod:`trav_nets.export.input_range`).

Two scorers sit inside it: :class:`NetScorer` (a net of the family, e.g. the spectrogram CNN,
which computes its spectrogram itself) and :class:`BoostScorer` (Sarvadevabhatla's one-vs-all
AdaBoost on :class:`FourierFeatures`, eq. 8's softmax).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import torch
from torch import nn

from trav_nets.export.input_range import check_entries, range_text, refuse_outside, unit_range
from trav_nets.features.vibration import SARVADEVABHATLA_COEFFICIENTS_PER_AXIS

KIND = "proprio"


class FourierFeatures(nn.Module):
    """Sarvadevabhatla's Fourier features of some channels, as a matrix product (exports everywhere).

    The same numbers as :func:`trav_nets.features.fourier_features` on
    ``windows[:, channel_index]`` (amplitude spectrum, the lowest ``n_coefficients`` bins,
    short windows zero-padded to ``2 (n_coefficients - 1)`` samples), computed in float64 as
    ``|x C - i x S| w / T`` with fixed cosine and sine matrices.

    Args:
        channel_index: the channels used, in order (Sarvadevabhatla: the three accelerometer axes).
        window_samples: T.
        n_coefficients: bins per channel.
    """

    def __init__(
        self,
        channel_index: Sequence[int],
        window_samples: int,
        n_coefficients: int = SARVADEVABHATLA_COEFFICIENTS_PER_AXIS,
    ) -> None:
        super().__init__()
        t = int(window_samples)
        n = int(n_coefficients)
        n_fft = max(t, 2 * (n - 1))
        k = torch.arange(n, dtype=torch.float64)
        angle = 2 * math.pi * torch.arange(t, dtype=torch.float64)[:, None] * k[None, :] / n_fft
        scale = torch.full((n,), 2.0, dtype=torch.float64)
        scale[0] = 1.0
        if n_fft % 2 == 0 and n > n_fft // 2:
            scale[n_fft // 2] = 1.0
        self.register_buffer("index", torch.as_tensor(list(channel_index), dtype=torch.int64))
        self.register_buffer("cos", torch.cos(angle))
        self.register_buffer("sin", torch.sin(angle))
        self.register_buffer("scale", scale / t)
        self.n_coefficients = n

    def forward(self, windows: torch.Tensor) -> torch.Tensor:
        """(N, C, T) -> (N, len(channel_index) n_coefficients) float64, channel-major."""
        x = windows.index_select(1, self.index).double()
        re, im = x @ self.cos, x @ self.sin
        return (torch.sqrt(re * re + im * im) * self.scale).flatten(1)


class BoostScorer(nn.Module):
    """Probabilities ``softmax(logit_scale * l(features(x)))`` of a boosted learner's decision
    values ``l`` (Sarvadevabhatla's eq. 8 with ``logit_scale = k``)."""

    def __init__(self, features: nn.Module, decision: nn.Module, logit_scale: float) -> None:
        super().__init__()
        self.features = features
        self.decision = decision
        self.logit_scale = float(logit_scale)

    def forward(self, windows: torch.Tensor) -> torch.Tensor:
        z = self.decision(self.features(windows))
        return torch.softmax(z * self.logit_scale, dim=1).to(torch.float32)


class NetScorer(nn.Module):
    """Probabilities ``softmax(net(x))`` of a net returning (N, K) logits."""

    def __init__(self, net: nn.Module) -> None:
        super().__init__()
        self.net = net

    def forward(self, windows: torch.Tensor) -> torch.Tensor:
        return torch.softmax(self.net(windows), dim=1)


#: typical level and spread of a channel, by unit (for example windows)
_EXAMPLE_LEVELS = {"m/s^2": (0.0, 0.8), "rad/s": (0.0, 0.1), "A": (3.0, 1.5), "m/s": (0.5, 0.1)}


def example_windows(
    channels: Sequence[str], units: Sequence[str], window_samples: int, n: int = 16, seed: int = 0
) -> torch.Tensor:
    """(n, C, T) float32 plausible windows (for parity checks): a level per unit plus noise and
    a vibration whose frequency and amplitude differ between windows; gravity on ``*.az``."""
    g = torch.Generator().manual_seed(seed)
    t = torch.arange(int(window_samples), dtype=torch.float32) / 100.0
    freq = 2.0 + 20.0 * torch.rand(n, 1, 1, generator=g)
    amp = 0.2 + torch.rand(n, 1, 1, generator=g)
    x = amp * torch.sin(2 * math.pi * freq * t) + torch.randn(
        n, len(channels), int(window_samples), generator=g
    )
    for c, (name, unit) in enumerate(zip(channels, units)):
        level, spread = _EXAMPLE_LEVELS.get(unit, (0.0, 1.0))
        x[:, c] = level + spread * x[:, c] + (9.81 if name.endswith(".az") else 0.0)
    return x.float()


class ProprioWindowPredictor(nn.Module):
    """Input checks + a scorer; see the module docstring for the contract.

    Args:
        scorer: (N, C, T) windows -> (N, K) probabilities.
        classes: K class names, in output order.
        channels: C channel names; units: their C units.
        rate_hz: sample rate of the windows, Hz.
        window_samples: T.
        meta_json: the meta.json text stored in the artifact.
        input_range: C meta.json ``input_range`` entries (``min``, ``max``, ``unit``, ``why``),
            one per channel; None: +-the physical bound of each channel's unit
            (:func:`trav_nets.export.input_range.unit_range`).
    """

    kind = KIND
    family = "proprio"
    input_name = "windows"
    output_name = "probabilities"

    def __init__(
        self,
        scorer: nn.Module,
        classes: Sequence[str],
        channels: Sequence[str],
        units: Sequence[str],
        rate_hz: float,
        window_samples: int,
        meta_json: str = "{}",
        input_range: Sequence[dict[str, Any]] | None = None,
    ) -> None:
        super().__init__()
        if len(channels) != len(units):
            raise ValueError(
                f"ProprioWindowPredictor: {len(channels)} channels but {len(units)} units"
            )
        self._set_range(channels, units, input_range)
        self.scorer = scorer
        self.classes = [str(c) for c in classes]
        self.channels = [str(c) for c in channels]
        self.units = [str(u) for u in units]
        self.rate_hz = float(rate_hz)
        self.window_samples = int(window_samples)
        self.n_channels = len(self.channels)
        self.meta_json = str(meta_json)
        self.channel_text = ", ".join(f"{c} [{u}]" for c, u in zip(self.channels, self.units))
        # TorchScript prints floats as "100."; the message uses this text instead
        self.rate_text = f"{self.rate_hz:g}"
        # a deployed predictor is inference only: outputs carry no autograd graph
        self.requires_grad_(False)

    def _set_range(
        self,
        channels: Sequence[str],
        units: Sequence[str],
        input_range: Sequence[dict[str, Any]] | None,
    ) -> None:
        """The per-channel ranges: meta.json entries, (1, C, 1) bounds and their messages."""
        entries = [unit_range(u) for u in units] if input_range is None else list(input_range)
        if len(entries) != len(channels):
            raise ValueError(
                f"ProprioWindowPredictor: {len(channels)} channels but {len(entries)} "
                "input_range entries"
            )
        check_entries(entries, "ProprioWindowPredictor: input_range")
        self.range_entries = [dict(e) for e in entries]
        low = torch.tensor([float(e["min"]) for e in entries], dtype=torch.float32)
        high = torch.tensor([float(e["max"]) for e in entries], dtype=torch.float32)
        self.register_buffer("range_min", low.reshape(1, -1, 1))
        self.register_buffer("range_max", high.reshape(1, -1, 1))
        self.range_messages = [
            f"windows: channel {c} [{u}] outside its plausible range {range_text(e)} "
            "(meta.json input_range); pass samples in SI units, unscaled"
            for c, u, e in zip(channels, units, entries)
        ]

    def _check(self, windows: torch.Tensor) -> None:
        if windows.dim() != 3:
            raise ValueError(
                "windows: expected a rank-3 tensor (N, C, T) = (N, "
                + str(self.n_channels)
                + ", "
                + str(self.window_samples)
                + "), got rank "
                + str(windows.dim())
            )
        if windows.dtype != torch.float32:
            # TorchScript prints a dtype as its enum number; say how to fix it instead.
            raise ValueError(
                "windows: expected float32 windows in SI units, got another dtype; pass "
                "windows.float()"
            )
        if windows.shape[1] != self.n_channels:
            raise ValueError(
                "windows: expected "
                + str(self.n_channels)
                + " channels ("
                + self.channel_text
                + "), got "
                + str(windows.shape[1])
            )
        if windows.shape[2] != self.window_samples:
            raise ValueError(
                "windows: expected windows of "
                + str(self.window_samples)
                + " samples at "
                + self.rate_text
                + " Hz, got "
                + str(windows.shape[2])
                + " samples; cut or resample the signals to the predictor's rate_hz and "
                "window_samples"
            )
        message = "windows: contains NaN or infinite values; pass finite samples in SI units"
        refuse_outside(windows, torch.isfinite(windows), message, ["window", "channel", "sample"])
        self._check_range(windows)

    def _check_range(self, windows: torch.Tensor) -> None:
        """Refuse a channel's samples outside its plausible range (meta.json input_range),
        channel by channel (in a .pt2, one assertion per channel)."""
        inside = (windows >= self.range_min) & (windows <= self.range_max)
        for c in range(self.n_channels):
            refuse_outside(
                windows[:, c], inside[:, c], self.range_messages[c], ["window", "sample"]
            )

    def forward(self, windows: torch.Tensor) -> torch.Tensor:
        self._check(windows)
        if not torch.jit.is_scripting() and torch.compiler.is_compiling():
            # torch.export drops the dtype test above (decided while tracing); an explicit
            # cast makes the program check the dtype at run time instead
            windows = windows.to(torch.float32, copy=True)
        return self.scorer(windows)

    @torch.jit.export
    def meta(self) -> str:
        return self.meta_json

    # Plain Python below: not reachable from the scripted methods, so not compiled.
    def contract(self) -> dict[str, Any]:
        """The family-specific fields of meta.json (docs/predictors.md)."""
        c, t = self.n_channels, self.window_samples
        return {
            "kind": KIND,
            "classes": list(self.classes),
            "channels": [{"name": n, "unit": u} for n, u in zip(self.channels, self.units)],
            "rate_hz": self.rate_hz,
            "window_samples": t,
            "window_s": t / self.rate_hz,
            "input_range": {n: dict(e) for n, e in zip(self.channels, self.range_entries)},
            "input": {
                "name": self.input_name,
                "shape": ["N", c, t],
                "dtype": "float32",
                "units": "SI, per channel (see channels)",
                "layout": f"{t} consecutive samples at {self.rate_hz:g} Hz per channel, "
                "oldest first, channels in the order of channels",
            },
            "output": {
                "name": self.output_name,
                "shape": ["N", len(self.classes)],
                "dtype": "float32",
                "meaning": "probability of each terrain class (columns in the order of "
                "classes; rows sum to 1)",
            },
        }

    def example_inputs(self, n: int = 16, seed: int = 0) -> torch.Tensor:
        """(n, C, T) plausible windows for the exporter's parity check."""
        return example_windows(self.channels, self.units, self.window_samples, n, seed)

    def parity_inputs(self, examples: torch.Tensor) -> dict[str, torch.Tensor]:
        """Inputs per scripted method that an exported copy must reproduce."""
        return {"forward": examples}
