"""Hand-made features of the seed papers, as pure functions (arrays in, arrays out)."""

from trav_nets.features.heightmap import (
    HEIGHTMAP_STAT_NAMES,
    centre_heights,
    heightmap_stats,
    heightmap_stats_dense,
)

__all__ = ["HEIGHTMAP_STAT_NAMES", "centre_heights", "heightmap_stats", "heightmap_stats_dense"]
