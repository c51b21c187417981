"""Cached datasets and LightningDataModules built from recordings.

One module per model family, each a subclass of
:class:`trav_nets.data_modules.base.RecordingDataModule` (what they share: finding or
simulating recordings, the cached build, the split by world, ``setup()``); each data
module class names its ``family`` and is listed in :data:`DATA_MODULES` (what the registry tests and ``train.py``'s compatibility check read).
A data module provides, besides Lightning's hooks: ``summary()`` (samples per split),
``predictor_meta()`` (what its labels mean, for meta.json) and ``example_inputs()``
(inputs for the exporter's parity check). ``heightmap``/``manta_thesis``: oriented heightmap
patches labelled by traversal; ``proprio``: windows of the IMU (and motors) labelled by
terrain class; ``patches``: rectified ground patches of camera frames labelled by the
vibration the wheels felt there (and the terrain class).
"""

from trav_nets.data_modules.heightmap import HeightmapTraversalDataModule
from trav_nets.data_modules.manta_thesis import MantaThesisDataModule
from trav_nets.data_modules.patches import PatchDataModule
from trav_nets.data_modules.proprio import ProprioDataModule

#: data module name -> class
DATA_MODULES = {
    "heightmap": HeightmapTraversalDataModule,
    "heightmap_manta_thesis": MantaThesisDataModule,
    "proprio": ProprioDataModule,
    "terrain_image": PatchDataModule,
}

__all__ = [
    "DATA_MODULES",
    "HeightmapTraversalDataModule",
    "PatchDataModule",
    "ProprioDataModule",
    "MantaThesisDataModule",
]
