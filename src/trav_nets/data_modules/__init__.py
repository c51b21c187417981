"""Cached datasets and LightningDataModules built from recordings."""

from trav_nets.data_modules.heightmap import HeightmapTraversalDataModule

__all__ = ["HeightmapTraversalDataModule"]
