"""Simulated against real vibration spectra, per terrain class, at matched speed.

:func:`class_spectra` averages, per class, the power spectral density
(``trav_nets.features.welch_psd``, (m/s^2)^2/Hz) of the gravity-removed vertical
acceleration of the windows whose mean speed lies in a speed band; windows without a speed
(NaN) and windows outside the band are left out and counted. :func:`matched_speed_band` is
the band around the real windows' median speed (of those moving faster than
``min_speed_m_s``). :func:`spectra_figure` draws one figure: the PSD of every class, one
source solid and the other dashed, log scale, with the RMS per band of each class
(:func:`trav_nets.features.psd_band_rms`) in the legend.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from trav_nets.features import psd_band_rms, welch_psd  # noqa: E402
from trav_nets.labels import VERTICAL_CHANNEL, VibrationWindows  # noqa: E402

#: bands of the sim-vs-real table, Hz
DEFAULT_BANDS_HZ = ((1.0, 10.0), (10.0, 30.0), (30.0, 50.0))


@dataclass(frozen=True)
class ClassSpectra:
    """Mean vertical-acceleration PSD per class of one source.

    Attributes:
        source: a name (``"sim"``, ``"real"``).
        freqs_hz: (F,) bin frequencies, Hz.
        psd: class name -> (F,) mean density, (m/s^2)^2/Hz (classes with windows in the band).
        windows: class name -> windows averaged.
        speed_band_m_s: (lo, hi), the band the windows' mean speed had to lie in.
        counts: ``in_band``, ``outside_band``, ``no_speed``: windows of all classes.
        mean_speed_m_s: class name -> mean speed of the averaged windows.
    """

    source: str
    freqs_hz: np.ndarray
    psd: dict[str, np.ndarray]
    windows: dict[str, int]
    speed_band_m_s: tuple[float, float]
    counts: dict[str, int]
    mean_speed_m_s: dict[str, float]

    def band_rms(self, band_hz: tuple[float, float]) -> dict[str, float]:
        """Class name -> RMS of the vertical acceleration in ``band_hz``, m/s^2."""
        return {c: float(psd_band_rms(self.freqs_hz, p, band_hz)) for c, p in self.psd.items()}


def matched_speed_band(
    speed_m_s: np.ndarray, half_width_m_s: float = 0.1, min_speed_m_s: float = 0.05
) -> tuple[float, float]:
    """(median - half_width, median + half_width) of the speeds at least ``min_speed_m_s``.

    Raises:
        ValueError when no speed is finite and at least ``min_speed_m_s``.
    """
    s = np.asarray(speed_m_s, dtype=np.float64)
    moving = s[np.isfinite(s) & (s >= min_speed_m_s)]
    if moving.size == 0:
        raise ValueError(
            f"matched_speed_band: none of {s.size} windows has a speed >= {min_speed_m_s} m/s "
            "(no speed source, or standing still)"
        )
    median = float(np.median(moving))
    return max(0.0, median - half_width_m_s), median + half_width_m_s


def class_spectra(
    windows: VibrationWindows,
    speed_band_m_s: tuple[float, float],
    *,
    source: str,
    segment_samples: int = 64,
) -> ClassSpectra:
    """Mean PSD of ``a_vertical`` per class over the windows with speed in the band.

    Args:
        windows: windows with an ``"a_vertical"`` channel (m/s^2).
        speed_band_m_s: (lo, hi) inclusive, m/s.
        source: the source's name.
        segment_samples: Welch segment length (``welch_psd``).

    Raises:
        ValueError when the windows have no ``a_vertical`` channel.
    """
    if VERTICAL_CHANNEL not in windows.channels:
        raise ValueError(
            f"class_spectra ({source}): the windows have no {VERTICAL_CHANNEL!r} channel; "
            f"channels: {list(windows.channels)}"
        )
    lo, hi = (float(b) for b in speed_band_m_s)
    speed = windows.speed_m_s
    known = np.isfinite(speed)
    in_band = known & (speed >= lo) & (speed <= hi)
    counts = {
        "in_band": int(in_band.sum()),
        "outside_band": int((known & ~in_band).sum()),
        "no_speed": int((~known).sum()),
    }
    x = torch.from_numpy(windows.channel(VERTICAL_CHANNEL).astype(np.float64))
    if x.shape[-1] < segment_samples:
        raise ValueError(
            f"class_spectra ({source}): windows of {x.shape[-1]} samples are shorter than "
            f"the Welch segment ({segment_samples} samples)"
        )
    freqs, psd = welch_psd(x, windows.rate_hz, segment_samples)
    psd = psd.numpy()
    out, n, v = {}, {}, {}
    for k, name in enumerate(windows.class_names):
        sel = in_band & (windows.labels == k)
        if sel.any():
            out[name], n[name] = psd[sel].mean(axis=0), int(sel.sum())
            v[name] = float(speed[sel].mean())
    return ClassSpectra(source, freqs, out, n, (lo, hi), counts, v)


def band_table(
    spectra: Sequence[ClassSpectra], bands_hz: Sequence[tuple[float, float]] = DEFAULT_BANDS_HZ
) -> str:
    """A Markdown table: per source and class, the windows, their mean speed and the RMS
    (m/s^2) of the vertical acceleration in each band."""
    head = " | ".join(f"RMS {lo:g}-{hi:g} Hz" for lo, hi in bands_hz)
    rows = [f"| source | class | windows | mean speed, m/s | {head} |"]
    rows.append("|---|---|---|---|" + "---|" * len(bands_hz))
    for s in spectra:
        rms = [s.band_rms(b) for b in bands_hz]
        for c in s.psd:
            cells = " | ".join(f"{r[c]:.3f}" for r in rms)
            rows.append(
                f"| {s.source} | {c} | {s.windows[c]} | {s.mean_speed_m_s[c]:.2f} | {cells} |"
            )
    return "\n".join(rows)


def spectra_figure(
    spectra: Sequence[ClassSpectra],
    bands_hz: Sequence[tuple[float, float]] = DEFAULT_BANDS_HZ,
    styles: Sequence[str] = ("-", "--", ":"),
) -> plt.Figure:
    """Mean PSD per class of each source (first solid, second dashed), log scale; the
    legend gives each class's windows and RMS per band (m/s^2)."""
    fig, ax = plt.subplots(figsize=(8.0, 5.0))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    k = 0
    bands = "/".join(f"{lo:g}-{hi:g}" for lo, hi in bands_hz)
    for s, style in zip(spectra, styles):
        rms = [s.band_rms(b) for b in bands_hz]
        for c, p in s.psd.items():
            label = f"{s.source} {c} (n={s.windows[c]}): " + "/".join(f"{r[c]:.2f}" for r in rms)
            f = s.freqs_hz
            keep = f > 0
            ax.semilogy(f[keep], p[keep], style, color=colours[k % len(colours)], label=label)
            k += 1
    lo, hi = spectra[0].speed_band_m_s
    ax.set_xlabel("frequency, Hz")
    ax.set_ylabel("PSD of vertical acceleration, (m/s$^2$)$^2$/Hz")
    names = " (solid) vs ".join(s.source for s in spectra[:2])
    ax.set_title(
        f"{names} (dashed), windows at {lo:.2f}-{hi:.2f} m/s; legend: RMS in {bands} Hz, m/s$^2$",
        fontsize=9,
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper right", ncol=2)
    fig.tight_layout()
    return fig
