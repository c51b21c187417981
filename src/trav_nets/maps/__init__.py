"""Grid maps: oriented patch sampling, oriented traversability maps, overlays."""

from trav_nets.maps.grid import RotatedGrid, extract_patches, rotated_grid
from trav_nets.maps.oriented import OrientedMaps, oriented_traversability_maps

__all__ = [
    "OrientedMaps",
    "RotatedGrid",
    "extract_patches",
    "oriented_traversability_maps",
    "rotated_grid",
]
