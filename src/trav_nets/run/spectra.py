"""``python -m trav_nets spectra``: simulated against real vertical-acceleration spectra.

:func:`compare_spectra` reads two folders of recordings into windows
(``data_modules.vibration.vibration_windows``, channel ``a_vertical``, both at the real
recordings' IMU rate), averages the PSD per class at matched speed (``eval.spectra``) and
writes ``spectra.png``, a TensorBoard event file (``tensorboard/``, tag
``spectra/sim_vs_real``) and ``spectra.md`` (the band table and the window counts).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt

from trav_nets.data_modules.vibration import vibration_windows
from trav_nets.eval.spectra import (
    DEFAULT_BANDS_HZ,
    ClassSpectra,
    band_table,
    class_spectra,
    matched_speed_band,
    spectra_figure,
)
from trav_nets.labels import VERTICAL_CHANNEL
from trav_nets.recordings import Recording, RecordingError, open_recording
from trav_nets.recordings.reader import list_recordings


def _imu_recordings(folder: Path, what: str) -> list[Recording]:
    """The recordings in ``folder`` that have an ``imu`` stream, opened."""
    if not folder.is_dir():
        raise RecordingError(f"{what} {str(folder)!r} is not a folder")
    paths = list_recordings(folder, [])
    with_imu = [r for r in map(open_recording, paths) if r.has_stream("imu")]
    if not with_imu:
        raise RecordingError(
            f"{what} {str(folder)!r}: no recordings with an 'imu' stream "
            f"({len(paths)} recording(s) found)"
        )
    return with_imu


def compare_spectra(
    sim_dir: Path,
    real_dir: Path,
    out_dir: Path,
    *,
    half_width_m_s: float = 0.1,
    speed_band_m_s: tuple[float, float] | None = None,
    segment_samples: int = 64,
    window_s: float = 1.7,
) -> tuple[list[ClassSpectra], Path]:
    """Sim-vs-real spectra per class at matched speed; returns them and the PNG written."""
    real = vibration_windows(
        _imu_recordings(Path(real_dir), "--real"), window_s=window_s, channels=(VERTICAL_CHANNEL,)
    )
    sim = vibration_windows(
        _imu_recordings(Path(sim_dir), "--sim"),
        window_s=window_s,
        rate_hz=real.rate_hz,
        channels=(VERTICAL_CHANNEL,),
    )
    band = speed_band_m_s or matched_speed_band(real.speed_m_s, half_width_m_s)
    spectra = [
        class_spectra(sim, band, source="sim", segment_samples=segment_samples),
        class_spectra(real, band, source="real", segment_samples=segment_samples),
    ]
    for s in spectra:
        if not s.psd:
            raise RecordingError(
                f"no {s.source} window has a mean speed in {band[0]:.3f}-{band[1]:.3f} m/s "
                f"({s.counts}); give --speed-band"
            )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig = spectra_figure(spectra)
    png = out / "spectra.png"
    fig.savefig(png, dpi=90)
    from torch.utils.tensorboard import SummaryWriter  # deferred: only when figures are made

    writer = SummaryWriter(str(out / "tensorboard"))
    try:
        writer.add_figure("spectra/sim_vs_real", fig, global_step=0)
    finally:
        writer.close()
        plt.close(fig)
    counts = "\n".join(
        f"- {s.source}: speed band {band[0]:.3f}-{band[1]:.3f} m/s, windows {s.counts}"
        for s in spectra
    )
    text = f"{band_table(spectra, DEFAULT_BANDS_HZ)}\n\n{counts}\n"
    (out / "spectra.md").write_text(text)
    print(text)
    return spectra, png
