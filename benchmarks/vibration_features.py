"""Vibration features: batched torch against a per-window numpy/scipy reference, one run.

    PYTHONPATH=src .venv/bin/python benchmarks/vibration_features.py [--windows 2048]
        [--channels 7] [--samples 170] [--rate-hz 100] [--repeats 3] [--threads 0,1]

Windows are random float32 ``(N, C, T)`` (default: 2048 windows of BorealTC's 1.7 s at
100 Hz, the IMU's six channels plus the vertical acceleration). For each feature group,
``trav_nets.features`` computes all windows in one batched call; the reference loops over
the windows and computes the same definitions on each ``(C, T)`` window with numpy / scipy
(vectorised over its channels): ``np.fft.rfft`` for Sarvadevabhatla's Fourier features (the three
accelerometer channels), ``np.std`` / ``scipy.stats.kurtosis`` / ``scipy.stats.skew`` and
friends for the six statistics, ``scipy.signal.periodogram`` for the 1-30 Hz band power
and ``scipy.signal.stft`` (Hamming, 32 / 8) for the spectrogram. Each time is the best of
``--repeats``; the torch side is timed once per ``--threads`` entry (0 = torch's default
thread count, else ``torch.set_num_threads``). The table gives windows per second and the
ratio torch / reference; the last column is the largest relative difference between the
two results (they compute the same thing).
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable

import numpy as np
import scipy.signal
import scipy.stats
import torch

from trav_nets.features import (
    band_power,
    fourier_features,
    spectrogram,
    vibration_stats,
)

N_FFT, HOP = 32, 8


def best_time(fn: Callable[[], object], repeats: int) -> tuple[float, object]:
    """Best wall time of ``repeats`` calls (after one warm-up call), and the last result."""
    out = fn()
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


# ---------------------------------------------------------------- per-window references


def ref_fourier(x: np.ndarray) -> np.ndarray:
    t = x.shape[-1]
    n_fft = max(t, 176)
    a = np.abs(np.fft.rfft(x[:3], n=n_fft, axis=-1))[:, :89] / t
    a[:, 1:] *= 2.0
    if n_fft % 2 == 0 and n_fft // 2 < 89:
        a[:, n_fft // 2] /= 2.0
    return a.reshape(-1)


def ref_stats(x: np.ndarray) -> np.ndarray:
    r = np.sqrt(np.mean(x * x, axis=-1))
    return np.stack(
        [
            r,
            np.std(x, axis=-1),
            scipy.stats.kurtosis(x, axis=-1, fisher=False, bias=True),
            scipy.stats.skew(x, axis=-1, bias=True),
            np.max(np.abs(x), axis=-1) / r,
            np.ptp(x, axis=-1),
        ],
        axis=-1,
    )


def ref_band_power(x: np.ndarray, rate_hz: float) -> np.ndarray:
    f, pxx = scipy.signal.periodogram(x, fs=rate_hz, detrend="constant", axis=-1)
    inside = (f >= 1.0) & (f <= 30.0)
    return pxx[:, inside].sum(axis=-1) * (f[1] - f[0])


def ref_spectrogram(x: np.ndarray, rate_hz: float) -> np.ndarray:
    _, _, z = scipy.signal.stft(
        x,
        fs=rate_hz,
        window="hamming",
        nperseg=N_FFT,
        noverlap=N_FFT - HOP,
        boundary=None,
        padded=False,
        detrend=False,
        axis=-1,
    )
    return np.abs(z)


def groups(rate_hz: float) -> dict[str, tuple[Callable, Callable]]:
    """name -> (batched torch function of (N, C, T), numpy function of one (C, T) window)."""

    def torch_all(w: torch.Tensor) -> list[torch.Tensor]:
        return [
            fourier_features(w[:, :3]),
            vibration_stats(w),
            band_power(w, rate_hz),
            spectrogram(w, N_FFT, HOP),
        ]

    def ref_all(x: np.ndarray) -> list[np.ndarray]:
        return [
            ref_fourier(x),
            ref_stats(x),
            ref_band_power(x, rate_hz),
            ref_spectrogram(x, rate_hz),
        ]

    return {
        "fourier (Sarvadevabhatla, 3 axes)": (lambda w: fourier_features(w[:, :3]), ref_fourier),
        "six statistics": (vibration_stats, ref_stats),
        "band power 1-30 Hz": (
            lambda w: band_power(w, rate_hz),
            lambda x: ref_band_power(x, rate_hz),
        ),
        f"spectrogram {N_FFT}/{HOP}": (
            lambda w: spectrogram(w, N_FFT, HOP),
            lambda x: ref_spectrogram(x, rate_hz),
        ),
        "all four": (torch_all, ref_all),
    }


def _as_list(out: object) -> list[np.ndarray]:
    items = out if isinstance(out, list) else [out]
    return [i.numpy() if isinstance(i, torch.Tensor) else np.asarray(i) for i in items]


def max_rel_diff(batched: object, per_window: list[object]) -> float:
    ours = _as_list(batched)
    ref = [np.stack([_as_list(o)[k] for o in per_window]) for k in range(len(ours))]
    worst = 0.0
    for a, b in zip(ours, ref):
        a = a.reshape(b.shape)
        scale = np.maximum(np.abs(b), 1e-3 * np.abs(b).max())
        worst = max(worst, float(np.max(np.abs(a - b) / scale)))
    return worst


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--windows", type=int, default=2048)
    ap.add_argument("--channels", type=int, default=7)
    ap.add_argument("--samples", type=int, default=170)
    ap.add_argument("--rate-hz", type=float, default=100.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", default="0,1", help="torch thread counts, 0 = default")
    args = ap.parse_args()
    threads = [int(t) for t in args.threads.split(",")]
    default_threads = torch.get_num_threads()

    rng = np.random.default_rng(0)
    x = (9.81 + rng.standard_normal((args.windows, args.channels, args.samples))).astype(np.float32)
    w = torch.from_numpy(x)
    n = args.windows
    print(
        f"{n} windows x {args.channels} channels x {args.samples} samples (float32, "
        f"{args.rate_hz:g} Hz); best of {args.repeats}; torch {torch.__version__}, "
        f"default threads {default_threads}"
    )
    names = [f"torch {t or default_threads} thr" for t in threads]
    header = f"{'feature':28s} {'numpy/scipy':>12s} " + " ".join(f"{h:>14s}" for h in names)
    print(header + " " + " ".join(f"{'ratio ' + h[6:]:>12s}" for h in names) + "  max rel diff")
    summary = []
    for name, (fn_torch, fn_ref) in groups(args.rate_hz).items():
        t_ref, ref_out = best_time(lambda f=fn_ref: [f(xi) for xi in x], args.repeats)
        rates, ratios, diff = [], [], 0.0
        for t in threads:
            torch.set_num_threads(t or default_threads)
            with torch.no_grad():
                t_ours, ours = best_time(lambda f=fn_torch: f(w), args.repeats)
            rates.append(n / t_ours)
            ratios.append(t_ref / t_ours)
            diff = max(diff, max_rel_diff(ours, ref_out))
        torch.set_num_threads(default_threads)
        cells = " ".join(f"{r:14,.0f}" for r in rates)
        print(
            f"{name:28s} {n / t_ref:12,.0f} {cells} "
            + " ".join(f"{q:11.1f}x" for q in ratios)
            + f"  {diff:.1e}"
        )
        summary.append({
            "figure": f"{name}, {names[0]}", "value": rates[0], "unit": "windows/s",
            "reference": "numpy/scipy per window", "ratio": ratios[0],
        })  # fmt: skip
    print("(windows per second; ratio = torch windows/s over numpy/scipy windows/s)")
    for row in summary:  # one line each for benchmarks/run_all.py
        print("SUMMARY " + json.dumps(row))


if __name__ == "__main__":
    main()
