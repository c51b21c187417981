"""Hand-made features of the seed papers, as pure functions (arrays in, arrays out).

:data:`FEATURES` names the feature functions a baseline task can be configured with
(``model.features=<name>``): each maps (N, ...) inputs and their resolution to (N, D).
"""

from trav_nets.features.heightmap import (
    HEIGHTMAP_STAT_NAMES,
    centre_heights,
    heightmap_stats,
    heightmap_stats_dense,
)

#: feature name -> function(inputs, resolution_m) -> (N, D) features
FEATURES = {"heightmap_stats": heightmap_stats}

__all__ = [
    "FEATURES",
    "HEIGHTMAP_STAT_NAMES",
    "centre_heights",
    "heightmap_stats",
    "heightmap_stats_dense",
]
