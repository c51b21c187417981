"""Hand-made features of the seed papers, as pure functions (arrays in, arrays out).

:data:`FEATURES` names the feature functions a baseline task can be configured with
(``model.features=<name>``): each maps (N, ...) inputs and their resolution to (N, D).

``heightmap``: seed 004's patch statistics; ``vibration``: features of proprioceptive
windows (N, C, T) (seed 000's Fourier features, seed 001's amplitude distance, statistics,
band power, spectrograms) and the scalar vibration cost.
"""

from trav_nets.features.heightmap import (
    HEIGHTMAP_STAT_NAMES,
    centre_heights,
    heightmap_stats,
    heightmap_stats_dense,
)
from trav_nets.features.vibration import (
    CMU_BAND_HZ,
    SEED000_COEFFICIENTS_PER_AXIS,
    VIBRATION_COST_KINDS,
    VIBRATION_STAT_NAMES,
    amplitude_distance,
    band_power,
    crest_factor,
    fourier_features,
    fourier_frequencies_hz,
    kurtosis,
    psd_band_rms,
    rms,
    skewness,
    spectrogram,
    spectrogram_frequencies_hz,
    standard_deviation,
    vibration_cost,
    vibration_stats,
    welch_psd,
)

#: feature name -> function(inputs, resolution_m) -> (N, D) features
FEATURES = {"heightmap_stats": heightmap_stats}

__all__ = [
    "FEATURES",
    "HEIGHTMAP_STAT_NAMES",
    "centre_heights",
    "heightmap_stats",
    "heightmap_stats_dense",
    "CMU_BAND_HZ",
    "SEED000_COEFFICIENTS_PER_AXIS",
    "VIBRATION_COST_KINDS",
    "VIBRATION_STAT_NAMES",
    "amplitude_distance",
    "band_power",
    "crest_factor",
    "fourier_features",
    "fourier_frequencies_hz",
    "kurtosis",
    "psd_band_rms",
    "rms",
    "skewness",
    "spectrogram",
    "spectrogram_frequencies_hz",
    "standard_deviation",
    "vibration_cost",
    "vibration_stats",
    "welch_psd",
]
