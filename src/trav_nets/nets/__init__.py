"""Plain ``nn.Module`` networks (no Lightning, no Hydra).

Each net is registered in :data:`NETS` under the name a task's ``net`` argument uses.
"""

from trav_nets.nets.heightmap_cnn import HeightmapCNN

NETS = {"heightmap_cnn": HeightmapCNN}

__all__ = ["NETS", "HeightmapCNN"]
