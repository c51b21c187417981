"""Spectrogram CNN for proprioceptive terrain classification (BorealTC's design, LaRocque et
al. 2024, as the starting point).

The net takes raw windows ``(N, C, T)`` float32 in SI units (IMU accelerations in m/s^2,
angular rates in rad/s, motor currents in A, wheel speeds in m/s: whatever channels the data
module cut) and returns class logits ``(N, K)``. Everything between is inside the module, so
an exported copy takes the same raw windows:

1. **Hamming spectrogram** of every channel (:class:`HammingSpectrogram`): the STFT
   magnitude with a periodic Hamming window of ``n_fft`` samples every ``hop_length``
   samples, no padding, divided by the window's sum; the same definition as
   :func:`trav_nets.features.spectrogram` (tested against it and against scipy), computed
   as a strided 1-D convolution with a fixed cosine/sine basis, which TorchScript,
   ``torch.export`` and ONNX all take.
2. **Log and per-channel normalisation**: ``(log(S + floor) - mean_c) / std_c`` with
   ``mean_c`` and ``std_c`` (buffers) measured on the training windows by
   :meth:`ProprioSpectrogramCNN.fit_normalisation` before training (the task does it) and
   saved in the checkpoint; channels of different units then enter on one scale.
3. **A small 2-D CNN** over (frequency, time): blocks of 3x3 convolution, batch norm, ReLU
   and 2x2 max pooling (the last block without pooling), a mean over the remaining cells,
   dropout and a linear layer to K logits. BorealTC's own CNN is one 3x3 convolution of 32
   filters and a linear layer on 0.4 s Hamming frames; the extra blocks and the global mean
   keep the classifier small (about 60 k weights) and independent of the window length.
"""

from __future__ import annotations

import math
from typing import ClassVar

import torch
from torch import nn


class HammingSpectrogram(nn.Module):
    """``(N, C, T)`` -> ``(N, C, n_fft // 2 + 1, 1 + (T - n_fft) // hop_length)`` STFT
    magnitudes with a periodic Hamming window, divided by the window's sum.

    ``S[n, c, f, m] = |sum_j h_j x[n, c, m hop + j] exp(-2 pi i f j / n_fft)| / sum_j h_j``
    with ``h_j = 0.54 - 0.46 cos(2 pi j / n_fft)``.
    """

    def __init__(self, n_fft: int = 32, hop_length: int = 8) -> None:
        super().__init__()
        if int(n_fft) < 2 or int(hop_length) < 1:
            raise ValueError(
                f"HammingSpectrogram: n_fft must be >= 2 and hop_length >= 1, got n_fft={n_fft}, "
                f"hop_length={hop_length}"
            )
        self.n_fft = int(n_fft)
        self.hop_length = int(hop_length)
        self.n_bins = self.n_fft // 2 + 1
        j = torch.arange(self.n_fft, dtype=torch.float64)
        h = 0.54 - 0.46 * torch.cos(2 * math.pi * j / self.n_fft)
        f = torch.arange(self.n_bins, dtype=torch.float64)
        angle = 2 * math.pi * f[:, None] * j[None, :] / self.n_fft
        basis = torch.cat([h * torch.cos(angle), -h * torch.sin(angle)]) / h.sum()
        self.register_buffer("basis", basis[:, None, :].to(torch.float32))  # (2F, 1, n_fft)

    def frames(self, window_samples: int) -> int:
        """Frames of a window of ``window_samples`` samples."""
        return 1 + (int(window_samples) - self.n_fft) // self.hop_length

    def forward(self, windows: torch.Tensor) -> torch.Tensor:
        n, c, t = windows.shape[0], windows.shape[1], windows.shape[2]
        z = nn.functional.conv1d(windows.reshape(-1, 1, t), self.basis, stride=self.hop_length)
        re, im = z[:, : self.n_bins], z[:, self.n_bins :]
        mag = torch.sqrt(re * re + im * im)
        return mag.reshape(n, c, self.n_bins, mag.shape[-1])


def _block(c_in: int, c_out: int, pool: bool) -> nn.Sequential:
    layers: list[nn.Module] = [
        nn.Conv2d(c_in, c_out, kernel_size=3, padding=1, bias=False),
        nn.BatchNorm2d(c_out),
        nn.ReLU(inplace=True),
    ]
    if pool:
        layers.append(nn.MaxPool2d(2, ceil_mode=True))
    return nn.Sequential(*layers)


class ProprioSpectrogramCNN(nn.Module):
    """Raw windows ``(N, C, T)`` float32, SI units -> logits ``(N, K)`` (module docstring).

    Args:
        n_channels: C, channels of a window.
        n_classes: K.
        window_samples: T, samples of a window (at least ``n_fft``).
        n_fft: spectrogram segment length, samples (bins every ``rate_hz / n_fft`` Hz).
        hop_length: samples between spectrogram frames.
        channels: output channels of the convolution blocks (every block but the last pools).
        dropout: before the linear layer (training only).
        log_floor: added to magnitudes before the log (channel units; keeps silent channels
            finite).
    """

    family: ClassVar[str] = "proprio"

    def __init__(
        self,
        n_channels: int,
        n_classes: int,
        window_samples: int,
        n_fft: int = 32,
        hop_length: int = 8,
        channels: tuple[int, ...] = (32, 64, 64),
        dropout: float = 0.2,
        log_floor: float = 1e-6,
    ) -> None:
        super().__init__()
        self.n_channels = int(n_channels)
        self.n_classes = int(n_classes)
        self.window_samples = int(window_samples)
        if self.n_channels < 1 or self.n_classes < 2:
            raise ValueError(
                f"ProprioSpectrogramCNN: needs n_channels >= 1 and n_classes >= 2, got "
                f"n_channels={n_channels}, n_classes={n_classes}"
            )
        if self.window_samples < int(n_fft):
            raise ValueError(
                f"ProprioSpectrogramCNN: window_samples={window_samples} is shorter than "
                f"n_fft={n_fft}; use longer windows (data.window_s) or a smaller n_fft"
            )
        if not channels:
            raise ValueError("ProprioSpectrogramCNN: channels must name at least one block")
        self.log_floor = float(log_floor)
        self.spectrogram = HammingSpectrogram(n_fft, hop_length)
        self.register_buffer("norm_mean", torch.zeros(self.n_channels))
        self.register_buffer("norm_std", torch.ones(self.n_channels))
        widths = [self.n_channels, *(int(c) for c in channels)]
        self.features = nn.Sequential(
            *(
                _block(widths[i], widths[i + 1], pool=i < len(widths) - 2)
                for i in range(len(widths) - 1)
            )
        )
        self.dropout = nn.Dropout(float(dropout))
        self.classifier = nn.Linear(widths[-1], self.n_classes)

    def log_spectrogram(self, windows: torch.Tensor) -> torch.Tensor:
        """(N, C, F, M) log magnitudes (before normalisation)."""
        return torch.log(self.spectrogram(windows) + self.log_floor)

    @torch.no_grad()
    def fit_normalisation(self, windows: torch.Tensor, batch_size: int = 1024) -> None:
        """Set the per-channel mean and standard deviation of the log spectrogram.

        Args:
            windows: (N, C, T) training windows (N >= 1), SI units.
            batch_size: windows per pass (memory).
        """
        if windows.ndim != 3 or windows.shape[1] != self.n_channels or windows.shape[0] < 1:
            raise ValueError(
                f"fit_normalisation: expected (N >= 1, {self.n_channels}, T) windows, got shape "
                f"{tuple(windows.shape)}"
            )
        total = torch.zeros(self.n_channels, dtype=torch.float64)
        square = torch.zeros(self.n_channels, dtype=torch.float64)
        count = 0
        for a in range(0, windows.shape[0], batch_size):
            s = self.log_spectrogram(windows[a : a + batch_size].float().to(self.norm_mean.device))
            s = s.double().transpose(0, 1).reshape(self.n_channels, -1).cpu()
            total += s.sum(1)
            square += (s * s).sum(1)
            count += s.shape[1]
        mean = total / count
        std = (square / count - mean * mean).clamp_min(0).sqrt()
        self.norm_mean.copy_(mean.float())
        self.norm_std.copy_(torch.where(std > 1e-6, std, torch.ones_like(std)).float())

    def forward(self, windows: torch.Tensor) -> torch.Tensor:
        """Logits (N, K) of windows (N, C, T) float32, SI units."""
        s = self.log_spectrogram(windows)
        s = (s - self.norm_mean[None, :, None, None]) / self.norm_std[None, :, None, None]
        h = self.features(s).mean(dim=(2, 3))
        return self.classifier(self.dropout(h))
