"""Plain ``nn.Module`` networks (no Lightning, no Hydra).

Each net is registered in :data:`NETS` under the name a task's ``net`` argument uses, and
says which model family it belongs to (its ``family`` class attribute, e.g. "heightmap"):
the family's task in :data:`trav_nets.tasks.NET_TASKS` trains it, and the registry tests
check every entry (export parity, overfitting a tiny batch).
"""

from torch import nn

from trav_nets.nets.heightmap_cnn import HeightmapCNN
from trav_nets.nets.patch_cnn import PatchCNN, normalise_rgb
from trav_nets.nets.patch_experts import PatchCNNExperts
from trav_nets.nets.proprio_cnn import HammingSpectrogram, ProprioSpectrogramCNN

#: net name -> class (constructor arguments are primitives)
NETS: dict[str, type[nn.Module]] = {
    "heightmap_cnn": HeightmapCNN,
    "patch_cnn": PatchCNN,
    "patch_cnn_experts": PatchCNNExperts,
    "proprio_cnn": ProprioSpectrogramCNN,
}

__all__ = [
    "NETS",
    "HammingSpectrogram",
    "HeightmapCNN",
    "PatchCNN",
    "PatchCNNExperts",
    "ProprioSpectrogramCNN",
    "normalise_rgb",
]
