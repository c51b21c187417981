"""Hand-made features of the seed papers, as pure functions (arrays in, arrays out).

:data:`FEATURES` names the feature functions a baseline task can be configured with
(``model.features=<name>``): each maps (N, ...) inputs and their resolution to (N, D).

``heightmap``: the Manta thesis's patch statistics; ``vibration``: features of proprioceptive
windows (N, C, T) (Sarvadevabhatla's Fourier features, TNUD's amplitude distance, statistics,
band power, spectrograms) and the scalar vibration cost; ``visual`` (with
``visual_colour``, ``visual_texture``, ``visual_contrast``, ``visual_sfta``): image patches
(N, 3, H, W) uint8 or float RGB in [0, 1] -> Sarvadevabhatla's colour (v1-v4, k-means) and DOOG
features (``sarvadevabhatla_visual_features``), TNUD's multiscale CIELAB contrast distance maps
and TNUD uniform / non-uniform decision, and SFTA fractal texture vectors. The visual
functions take no resolution, so they are not in :data:`FEATURES`.
"""

from trav_nets.features.heightmap import (
    HEIGHTMAP_STAT_NAMES,
    centre_heights,
    heightmap_stats,
    heightmap_stats_dense,
)
from trav_nets.features.vibration import (
    CMU_BAND_HZ,
    SARVADEVABHATLA_COEFFICIENTS_PER_AXIS,
    VIBRATION_COST_KINDS,
    VIBRATION_STAT_NAMES,
    amplitude_distance,
    band_power,
    crest_factor,
    fourier_features,
    fourier_frequencies_hz,
    kurtosis,
    moment_features,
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
from trav_nets.features.visual import (
    SARVADEVABHATLA_VISUAL_FEATURE_NAMES,
    sarvadevabhatla_visual_features,
)
from trav_nets.features.visual_colour import (
    SARVADEVABHATLA_KMEANS_K,
    V1_V4_NAMES,
    batched_kmeans,
    histogram_features,
    kmeans_colour_features,
    normalised_colour,
    rgb_to_hsi,
    rgb_to_hsv,
)
from trav_nets.features.visual_contrast import (
    TNUD_BLOCK_SIZE_PX,
    TNUD_CONTRAST_DISTANCE_THRESHOLD,
    TNUD_SCALES,
    block_contrast,
    contrast_distance_map,
    contrast_distance_maps,
    fused_contrast_distance,
    global_contrast,
    resize_bicubic,
    srgb_to_lightness,
    tnud_decision,
    tnud_is_uniform,
)
from trav_nets.features.visual_sfta import (
    SFTA_MEASURES,
    SFTA_N_THRESHOLDS,
    border_image,
    box_counting_dimension,
    box_counts,
    grey_levels,
    multilevel_otsu_thresholds,
    sfta_binary_images,
    sfta_feature_names,
    sfta_features,
)
from trav_nets.features.visual_texture import (
    DOOG_N_ORIENTATIONS,
    DOOG_SIGMAS_PX,
    doog_bank,
    doog_feature_names,
    doog_features,
    doog_kernel,
    doog_responses,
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
    "SARVADEVABHATLA_COEFFICIENTS_PER_AXIS",
    "VIBRATION_COST_KINDS",
    "VIBRATION_STAT_NAMES",
    "amplitude_distance",
    "band_power",
    "crest_factor",
    "fourier_features",
    "fourier_frequencies_hz",
    "moment_features",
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
    "SARVADEVABHATLA_VISUAL_FEATURE_NAMES",
    "sarvadevabhatla_visual_features",
    "SARVADEVABHATLA_KMEANS_K",
    "V1_V4_NAMES",
    "batched_kmeans",
    "histogram_features",
    "kmeans_colour_features",
    "normalised_colour",
    "rgb_to_hsi",
    "rgb_to_hsv",
    "TNUD_BLOCK_SIZE_PX",
    "TNUD_CONTRAST_DISTANCE_THRESHOLD",
    "TNUD_SCALES",
    "block_contrast",
    "contrast_distance_map",
    "contrast_distance_maps",
    "fused_contrast_distance",
    "global_contrast",
    "resize_bicubic",
    "srgb_to_lightness",
    "tnud_decision",
    "tnud_is_uniform",
    "SFTA_MEASURES",
    "SFTA_N_THRESHOLDS",
    "border_image",
    "box_counting_dimension",
    "box_counts",
    "grey_levels",
    "multilevel_otsu_thresholds",
    "sfta_binary_images",
    "sfta_feature_names",
    "sfta_features",
    "DOOG_N_ORIENTATIONS",
    "DOOG_SIGMAS_PX",
    "doog_bank",
    "doog_feature_names",
    "doog_features",
    "doog_kernel",
    "doog_responses",
]
