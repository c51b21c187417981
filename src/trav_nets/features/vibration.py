"""Vibration features of proprioceptive windows, batched in torch.

A batch of windows is ``windows: (N, C, T)`` float (any floating dtype, any device): N
windows, C channels (the IMU's ax..wz, the gravity-removed vertical acceleration, motor
currents: see ``trav_nets.labels.vibration``), T samples at ``rate_hz``. Every function is
pure, works on all windows and channels at once, and returns a tensor of the input's dtype
and device. NaN in a window propagates to that window's features (the window builder
refuses NaN input, so none should reach here).

How the papers' features are read here:

- **Sarvadevabhatla, Fourier features of the three accelerometer axes** (:func:`fourier_features`).
  The paper says only that the accelerometric features "are based on Fourier-frequency
  analysis of the sensor data", on "the accelerometric readings along the canonical X, Y, Z
  axes", and (section 5) that their dimension is 267 = 3 x 89: 89 coefficients per axis. It
  is silent on the window length, the sample rate, whether magnitudes or complex values are
  used, detrending, tapering and scaling. Our reading: the magnitudes of the one-sided DFT
  of each axis, the first 89 bins (DC included), no taper, no detrending. 89 bins are the
  whole one-sided spectrum of a 176-sample window, so windows shorter than
  ``2 (n_coefficients - 1)`` samples are zero-padded to that length (the bins then span 0 to
  Nyquist); longer windows keep their own resolution (``rate_hz / T``) and the lowest 89
  bins. Magnitudes are scaled as an amplitude spectrum (a sine of amplitude A on a bin
  reads A, a constant c reads |c| at bin 0).
- **TNUD, eq. 10, amplitude distance** (:func:`amplitude_distance`): ``max_k a_k -
  min_k a_k`` over the K samples of the window, exactly as written (the paper applies no
  filtering; neither do we). The paper applies it to the vertical acceleration.
- **RMS, standard deviation, kurtosis, skewness, crest factor** (the motion features seed
  001 cites from its ref. [35]): population (biased) moments over the T samples of each
  channel, as ``scipy.stats`` with ``bias=True``. RMS and crest factor are of the signal as
  given (pass a gravity-removed channel for vibration; the standard deviation is the RMS of
  the mean-removed signal). Kurtosis is Pearson's (``m4 / m2^2``: 3 for a Gaussian, 1.5 for
  a sine), not the excess kurtosis.
- **Band power** (:func:`band_power`, CMU learned_cost_map's IMU cost): the power of a
  channel between 1 and 30 Hz, defined as the integral of the one-sided periodogram of the
  mean-removed window (rectangular window) over the bins with ``f_lo <= f_k <= f_hi``.
  By Parseval, a sine of amplitude A on a bin inside the band gives ``A^2 / 2`` (its
  mean square), one outside gives 0. One periodogram rather than Welch's average keeps the
  ``rate_hz / T`` resolution of a short window (0.59 Hz for 1.7 s).
- **BorealTC-style spectrograms** (:func:`spectrogram`): the STFT magnitude of every
  channel with a periodic Hamming window of ``n_fft`` samples, hop ``hop_length``, no
  padding (``center=False``), divided by the window's sum (a sine of amplitude A on a bin
  reads about A / 2). The defaults (32, 8) are ours, not BorealTC's published settings.
- **Power spectral density** (:func:`welch_psd`): Welch's average of modified periodograms,
  as ``scipy.signal.welch`` with its defaults (periodic Hann segments of ``segment_samples``,
  half overlap, mean removed per segment, one-sided density, segments that fit in the
  window): units of the channel squared per Hz ((m/s^2)^2/Hz for an acceleration). Its
  integral over a band is the signal's mean square there (:func:`psd_band_rms` takes the
  root); a sine of amplitude A integrates to ``A^2 / 2`` over its peak.
"""

from __future__ import annotations

import math

import numpy as np
import torch

#: Sarvadevabhatla's accelerometric feature dimension (267, section 5) over its three axes
SARVADEVABHATLA_COEFFICIENTS_PER_AXIS = 89

#: CMU learned_cost_map's IMU cost band, Hz
CMU_BAND_HZ = (1.0, 30.0)

#: per-channel statistics of :func:`vibration_stats`, in order
VIBRATION_STAT_NAMES = (
    "rms",
    "std",
    "kurtosis",
    "skewness",
    "crest_factor",
    "amplitude_distance",
)

#: scalar vibration costs of :func:`vibration_cost`
VIBRATION_COST_KINDS = ("amplitude_distance", "band_power")


def _describe(x: object) -> str:
    if isinstance(x, torch.Tensor):
        return f"shape {tuple(x.shape)} dtype {x.dtype}"
    return f"a {type(x).__name__}"


def _check_windows(windows: torch.Tensor, fn: str, min_samples: int = 2) -> None:
    if not isinstance(windows, torch.Tensor) or windows.ndim != 3:
        raise ValueError(f"{fn}: windows must be a (N, C, T) tensor, got {_describe(windows)}")
    if not windows.is_floating_point():
        raise ValueError(f"{fn}: windows must be floating point, got {_describe(windows)}")
    if windows.shape[-1] < min_samples:
        raise ValueError(f"{fn}: windows need T >= {min_samples} samples, got {_describe(windows)}")


def _check_rate(rate_hz: float, fn: str) -> float:
    rate = float(rate_hz)
    if not np.isfinite(rate) or rate <= 0:
        raise ValueError(f"{fn}: rate_hz must be a positive number of Hz, got {rate_hz!r}")
    return rate


def _one_sided_weights(n_bins: int, n_fft: int, dtype: torch.dtype, device) -> torch.Tensor:
    """(n_bins,) 2 for the bins that stand for two conjugate bins, 1 for DC and Nyquist."""
    w = torch.full((n_bins,), 2.0, dtype=dtype, device=device)
    w[0] = 1.0
    if n_fft % 2 == 0 and n_bins > n_fft // 2:
        w[n_fft // 2] = 1.0
    return w


def fourier_features(
    windows: torch.Tensor, n_coefficients: int = SARVADEVABHATLA_COEFFICIENTS_PER_AXIS
) -> torch.Tensor:
    """Sarvadevabhatla's Fourier features: the lowest bins of each channel's amplitude spectrum.

    Coefficient k of a channel x (T samples) is ``w_k |sum_t x_t exp(-2 pi i k t / n_fft)| / T``
    with ``n_fft = max(T, 2 (n_coefficients - 1))`` (zero-padding short windows),
    ``w_0 = 1``, ``w_k = 2`` otherwise (1 at Nyquist): an amplitude spectrum. Bin k is at
    ``k rate_hz / n_fft`` Hz (:func:`fourier_frequencies_hz`). Module docstring: what the
    paper says and what we chose.

    Args:
        windows: (N, C, T) float; Sarvadevabhatla uses the three accelerometer axes (C = 3).
        n_coefficients: bins kept per channel (89: Sarvadevabhatla's 267 features over 3 axes).

    Returns:
        (N, C * n_coefficients), channel-major (all bins of channel 0, then channel 1, ...).
    """
    _check_windows(windows, "fourier_features")
    if isinstance(n_coefficients, bool) or not isinstance(n_coefficients, int):
        raise ValueError(f"fourier_features: n_coefficients must be an int, got {n_coefficients!r}")
    if n_coefficients < 1:
        raise ValueError(f"fourier_features: n_coefficients must be >= 1, got {n_coefficients}")
    t = windows.shape[-1]
    n_fft = max(t, 2 * (n_coefficients - 1))
    spec = torch.fft.rfft(windows, n=n_fft, dim=-1)[..., :n_coefficients].abs()
    w = _one_sided_weights(n_coefficients, n_fft, spec.dtype, spec.device)
    return (spec * (w / t)).flatten(1)


def moment_features(windows: torch.Tensor) -> torch.Tensor:
    """BorealTC's SVM features: four statistical moments of every channel of a window.

    Per channel of T samples: the mean, the standard deviation (of the population, divided by
    T), the skewness with its small-sample correction ``g1 sqrt(T (T - 1)) / (T - 2)`` and
    Pearson's kurtosis ``m4 / m2^2`` (3 for a Gaussian, not the excess); a constant channel's
    skewness and kurtosis are 0, as BorealTC sets them. (scipy.stats' ``skew(bias=False)`` and
    ``kurtosis(fisher=False)``, which BorealTC calls; ``tests/test_features_vibration.py``
    compares with them.)

    Args:
        windows: (N, C, T) float, T >= 3.

    Returns:
        (N, 4 C), moment-major as BorealTC orders them: the C means, then the C standard
        deviations, the C skewnesses, the C kurtoses.
    """
    _check_windows(windows, "moment_features", min_samples=3)
    x = windows.double()
    t = x.shape[-1]
    mean = x.mean(-1)
    d = x - mean[..., None]
    m2, m3, m4 = (d**2).mean(-1), (d**3).mean(-1), (d**4).mean(-1)
    flat = m2 <= 1e-12 * (1.0 + mean**2)  # constant up to rounding
    safe = torch.where(flat, torch.ones_like(m2), m2)
    skew = m3 / safe**1.5 * math.sqrt(t * (t - 1)) / (t - 2)
    kurt = m4 / safe**2
    zero = torch.zeros_like(m2)
    moments = [mean, m2.sqrt(), torch.where(flat, zero, skew), torch.where(flat, zero, kurt)]
    return torch.cat(moments, dim=1).to(windows.dtype)


def fourier_frequencies_hz(
    window_samples: int, rate_hz: float, n_coefficients: int = SARVADEVABHATLA_COEFFICIENTS_PER_AXIS
) -> np.ndarray:
    """(n_coefficients,) float64 frequencies (Hz) of :func:`fourier_features`'s bins for
    windows of ``window_samples`` samples at ``rate_hz``."""
    rate = _check_rate(rate_hz, "fourier_frequencies_hz")
    n_fft = max(int(window_samples), 2 * (int(n_coefficients) - 1))
    return np.arange(int(n_coefficients)) * rate / n_fft


def amplitude_distance(windows: torch.Tensor) -> torch.Tensor:
    """TNUD's amplitude distance (eq. 10): ``max_k a_k - min_k a_k`` per channel.

    Args:
        windows: (N, C, T) float; TNUD uses the vertical acceleration (m/s^2).

    Returns:
        (N, C), the channel's units.
    """
    _check_windows(windows, "amplitude_distance", min_samples=1)
    hi, lo = windows.amax(dim=-1), windows.amin(dim=-1)
    return hi - lo


def rms(windows: torch.Tensor) -> torch.Tensor:
    """Root mean square ``sqrt(mean_t x_t^2)`` per channel (of the signal as given).

    Args:
        windows: (N, C, T) float.

    Returns:
        (N, C), the channel's units.
    """
    _check_windows(windows, "rms", min_samples=1)
    return windows.square().mean(dim=-1).sqrt()


def _central_moments(
    windows: torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(N, C) population central moments m2, m3, m4 (two-pass: mean first)."""
    d = windows - windows.mean(dim=-1, keepdim=True)
    d2 = d * d
    return d2.mean(dim=-1), (d2 * d).mean(dim=-1), (d2 * d2).mean(dim=-1)


def _nan_where_constant(value: torch.Tensor, m2: torch.Tensor, windows: torch.Tensor):
    # a constant channel leaves m2 at rounding level: its shape statistics are 0 / 0
    scale = 16.0 * torch.finfo(windows.dtype).eps * windows.abs().amax(dim=-1)
    return torch.where(m2 <= scale * scale, torch.full_like(value, float("nan")), value)


def standard_deviation(windows: torch.Tensor) -> torch.Tensor:
    """Population standard deviation ``sqrt(m2)`` per channel (``numpy.std``, ddof = 0).

    Args:
        windows: (N, C, T) float.

    Returns:
        (N, C), the channel's units.
    """
    _check_windows(windows, "standard_deviation", min_samples=1)
    return _central_moments(windows)[0].sqrt()


def skewness(windows: torch.Tensor) -> torch.Tensor:
    """Skewness ``m3 / m2^1.5`` per channel (``scipy.stats.skew(bias=True)``).

    Args:
        windows: (N, C, T) float.

    Returns:
        (N, C), dimensionless; NaN for a constant channel.
    """
    _check_windows(windows, "skewness")
    m2, m3, _ = _central_moments(windows)
    return _nan_where_constant(m3 / m2.pow(1.5), m2, windows)


def kurtosis(windows: torch.Tensor) -> torch.Tensor:
    """Pearson kurtosis ``m4 / m2^2`` per channel (``scipy.stats.kurtosis(fisher=False,
    bias=True)``): 3 for a Gaussian, 1.5 for a sine, 1 for a square wave.

    Args:
        windows: (N, C, T) float.

    Returns:
        (N, C), dimensionless; NaN for a constant channel.
    """
    _check_windows(windows, "kurtosis")
    m2, _, m4 = _central_moments(windows)
    return _nan_where_constant(m4 / (m2 * m2), m2, windows)


def crest_factor(windows: torch.Tensor) -> torch.Tensor:
    """Crest factor ``max_t |x_t| / rms(x)`` per channel (sqrt 2 for a sine).

    Args:
        windows: (N, C, T) float.

    Returns:
        (N, C), dimensionless; NaN for an all-zero channel.
    """
    _check_windows(windows, "crest_factor", min_samples=1)
    return windows.abs().amax(dim=-1) / rms(windows)


def vibration_stats(windows: torch.Tensor) -> torch.Tensor:
    """The six statistics of :data:`VIBRATION_STAT_NAMES` per channel, in one pass.

    Args:
        windows: (N, C, T) float.

    Returns:
        (N, C, 6): rms, std, kurtosis, skewness, crest factor, amplitude distance (each as
        its own function defines it); ``.flatten(1)`` gives (N, 6 C) feature vectors.
    """
    _check_windows(windows, "vibration_stats")
    m2, m3, m4 = _central_moments(windows)
    r = windows.square().mean(dim=-1).sqrt()
    peak = windows.abs().amax(dim=-1)
    out = [
        r,
        m2.sqrt(),
        _nan_where_constant(m4 / (m2 * m2), m2, windows),
        _nan_where_constant(m3 / m2.pow(1.5), m2, windows),
        peak / r,
        windows.amax(dim=-1) - windows.amin(dim=-1),
    ]
    return torch.stack(out, dim=-1)


def _band_mask(n_samples: int, rate_hz: float, band_hz: tuple[float, float]) -> np.ndarray:
    lo, hi = (float(b) for b in band_hz)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 <= lo < hi):
        raise ValueError(
            f"band_power: band_hz must be (f_lo, f_hi) with 0 <= f_lo < f_hi, got {band_hz!r}"
        )
    f = np.arange(n_samples // 2 + 1) * rate_hz / n_samples
    tol = 1e-9 * max(hi, rate_hz)  # bin frequencies that equal a band edge count as inside
    mask = (f >= lo - tol) & (f <= hi + tol)
    if not mask.any():
        raise ValueError(
            f"band_power: band_hz {band_hz!r} holds no frequency bin of a {n_samples}-sample "
            f"window at {rate_hz} Hz (bins every {rate_hz / n_samples:.4g} Hz up to "
            f"{f[-1]:.4g} Hz)"
        )
    return mask


def band_power(
    windows: torch.Tensor, rate_hz: float, band_hz: tuple[float, float] = CMU_BAND_HZ
) -> torch.Tensor:
    """Power of each channel in a frequency band (CMU learned_cost_map's IMU cost).

    ``P = sum_{k: f_lo <= f_k <= f_hi} S_k rate_hz / T`` with the one-sided periodogram
    ``S_k = w_k |X_k|^2 / (rate_hz T)`` of the mean-removed window (rectangular window,
    ``f_k = k rate_hz / T``, ``w_k`` = 2 but 1 at DC and Nyquist): equal to
    ``scipy.signal.periodogram(x, rate_hz, window="boxcar", detrend="constant")`` integrated
    over the band. A sine of amplitude A on a bin inside the band gives ``A^2 / 2``; bins
    above Nyquist do not exist, so a band reaching past ``rate_hz / 2`` ends there.

    Args:
        windows: (N, C, T) float, e.g. the vertical acceleration, m/s^2.
        rate_hz: sample rate, Hz.
        band_hz: (f_lo, f_hi), Hz, inclusive; must contain at least one bin.

    Returns:
        (N, C), the channel's units squared ((m/s^2)^2 for an acceleration).
    """
    _check_windows(windows, "band_power")
    rate = _check_rate(rate_hz, "band_power")
    t = windows.shape[-1]
    mask = _band_mask(t, rate, band_hz)
    x = windows - windows.mean(dim=-1, keepdim=True)
    power = torch.fft.rfft(x, dim=-1).abs().square()
    w = _one_sided_weights(mask.size, t, power.dtype, power.device)
    w = w * torch.as_tensor(mask, dtype=power.dtype, device=power.device) / (t * t)
    return power @ w


def spectrogram(windows: torch.Tensor, n_fft: int = 32, hop_length: int = 8) -> torch.Tensor:
    """BorealTC-style multi-channel spectrogram: STFT magnitude with a Hamming window.

    ``S[n, c, f, m] = |sum_j h_j x[n, c, m hop + j] exp(-2 pi i f j / n_fft)| / sum_j h_j``
    with ``h`` the periodic Hamming window of ``n_fft`` samples (``torch.hamming_window``,
    ``scipy.signal.get_window("hamming", n_fft)``); frames start at 0, hop, 2 hop, ... and
    lie inside the window (no padding): ``scipy.signal.stft(x, window="hamming",
    nperseg=n_fft, noverlap=n_fft - hop, boundary=None, padded=False, detrend=False)``.

    Args:
        windows: (N, C, T) float, T >= n_fft.
        n_fft: STFT segment length, samples (frequency bins every ``rate_hz / n_fft`` Hz).
        hop_length: samples between frames.

    Returns:
        (N, C, n_fft // 2 + 1, 1 + (T - n_fft) // hop_length), the channel's units.
    """
    _check_windows(windows, "spectrogram")
    n, c, t = windows.shape
    if isinstance(n_fft, bool) or not isinstance(n_fft, int) or not 2 <= n_fft <= t:
        raise ValueError(f"spectrogram: n_fft must be an int in [2, T = {t}], got {n_fft!r}")
    if isinstance(hop_length, bool) or not isinstance(hop_length, int) or hop_length < 1:
        raise ValueError(f"spectrogram: hop_length must be an int >= 1, got {hop_length!r}")
    bins, frames = n_fft // 2 + 1, 1 + (t - n_fft) // hop_length
    if n * c == 0:
        return windows.new_zeros((n, c, bins, frames))
    h = torch.hamming_window(n_fft, periodic=True, dtype=windows.dtype, device=windows.device)
    z = torch.stft(
        windows.reshape(n * c, t),
        n_fft=n_fft,
        hop_length=hop_length,
        win_length=n_fft,
        window=h,
        center=False,
        return_complex=True,
    )
    return (z.abs() / h.sum()).reshape(n, c, bins, frames)


def spectrogram_frequencies_hz(n_fft: int, rate_hz: float) -> np.ndarray:
    """(n_fft // 2 + 1,) float64 frequencies (Hz) of :func:`spectrogram`'s bins."""
    rate = _check_rate(rate_hz, "spectrogram_frequencies_hz")
    return np.arange(int(n_fft) // 2 + 1) * rate / int(n_fft)


def vibration_cost(
    vertical_acc: torch.Tensor,
    rate_hz: float,
    kind: str = "amplitude_distance",
    band_hz: tuple[float, float] = CMU_BAND_HZ,
) -> torch.Tensor:
    """One scalar vibration cost per window, the target image patches will learn.

    Args:
        vertical_acc: (N, T) float, gravity-removed vertical acceleration, m/s^2 (e.g.
            ``VibrationWindows.channel("a_vertical")``).
        rate_hz: sample rate, Hz.
        kind: ``"amplitude_distance"`` (TNUD's eq. 10, m/s^2) or ``"band_power"``
            (1-30 Hz by default, (m/s^2)^2).
        band_hz: the band of ``"band_power"``.

    Returns:
        (N,) costs (not yet normalised for speed: ``trav_nets.labels.speed_normalised_cost``).
    """
    if not isinstance(vertical_acc, torch.Tensor) or vertical_acc.ndim != 2:
        raise ValueError(
            f"vibration_cost: vertical_acc must be a (N, T) tensor, got {_describe(vertical_acc)}"
        )
    if kind == "amplitude_distance":
        return amplitude_distance(vertical_acc[:, None, :])[:, 0]
    if kind == "band_power":
        return band_power(vertical_acc[:, None, :], rate_hz, band_hz)[:, 0]
    raise ValueError(f"vibration_cost: kind must be one of {VIBRATION_COST_KINDS}, got {kind!r}")


def welch_psd(
    signals: torch.Tensor, rate_hz: float, segment_samples: int = 64
) -> tuple[np.ndarray, torch.Tensor]:
    """One-sided power spectral density of each signal by Welch's method.

    ``scipy.signal.welch(x, rate_hz, nperseg=segment_samples)``: periodic Hann segments,
    ``segment_samples // 2`` overlap, the mean removed per segment, ``S_k = w_k |X_k|^2 /
    (rate_hz sum h^2)`` per segment (``w_k`` = 2 but 1 at DC and Nyquist), averaged over the
    ``1 + (T - segment_samples) // (segment_samples - segment_samples // 2)`` segments that fit.

    Args:
        signals: (N, T) float, T >= segment_samples (e.g. the vertical acceleration, m/s^2).
        rate_hz: sample rate, Hz.
        segment_samples: Welch segment length (frequency bins every ``rate_hz /
            segment_samples`` Hz).

    Returns:
        frequencies (F,) float64 Hz, F = segment_samples // 2 + 1, and the density (N, F) in
        the signal's units squared per Hz.
    """
    if not isinstance(signals, torch.Tensor) or signals.ndim != 2:
        raise ValueError(f"welch_psd: signals must be a (N, T) tensor, got {_describe(signals)}")
    if not signals.is_floating_point():
        raise ValueError(f"welch_psd: signals must be floating point, got {_describe(signals)}")
    rate = _check_rate(rate_hz, "welch_psd")
    n, t = signals.shape
    m = segment_samples
    if isinstance(m, bool) or not isinstance(m, int) or not 2 <= m <= t:
        raise ValueError(f"welch_psd: segment_samples must be an int in [2, T = {t}], got {m!r}")
    step = m - m // 2
    segments = signals.unfold(-1, m, step)  # (N, S, m)
    segments = segments - segments.mean(dim=-1, keepdim=True)
    h = torch.hann_window(m, periodic=True, dtype=signals.dtype, device=signals.device)
    power = torch.fft.rfft(segments * h, dim=-1).abs().square().mean(dim=1)
    w = _one_sided_weights(m // 2 + 1, m, power.dtype, power.device)
    freqs = np.arange(m // 2 + 1) * rate / m
    return freqs, power * w / (rate * h.square().sum())


def psd_band_rms(
    freqs_hz: np.ndarray, psd: torch.Tensor | np.ndarray, band_hz: tuple[float, float]
) -> np.ndarray:
    """RMS of a signal in a band from its density: ``sqrt(sum_{f_lo <= f_k <= f_hi} S_k df)``.

    Args:
        freqs_hz: (F,) uniformly spaced bin frequencies, Hz (:func:`welch_psd`).
        psd: (..., F) one-sided density, units^2 / Hz.
        band_hz: (f_lo, f_hi), Hz, inclusive; must contain at least one bin.

    Returns:
        (...) float64 RMS, the signal's units.
    """
    f = np.asarray(freqs_hz, dtype=np.float64)
    lo, hi = (float(b) for b in band_hz)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 <= lo < hi):
        raise ValueError(
            f"psd_band_rms: band_hz must be (f_lo, f_hi), 0 <= f_lo < f_hi, got {band_hz!r}"
        )
    tol = 1e-9 * max(hi, 1.0)
    mask = (f >= lo - tol) & (f <= hi + tol)
    if f.size < 2 or not mask.any():
        raise ValueError(
            f"psd_band_rms: band_hz {band_hz!r} holds no bin of {f.size} bins up to {f[-1] if f.size else 0:.4g} Hz"
        )
    s = (
        psd.detach().cpu().double().numpy()
        if isinstance(psd, torch.Tensor)
        else np.asarray(psd, np.float64)
    )
    return np.sqrt(s[..., mask].sum(axis=-1) * (f[1] - f[0]))
