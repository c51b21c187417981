"""LightningModules (tasks) and callbacks; nothing here orchestrates a run (that is ``run``).

A task owns loss, metrics and optimiser, takes primitives (so ``load_from_checkpoint``
needs no Hydra) and builds its family's exported predictor. Each task class names its
``family``; :data:`NET_TASKS` says which task trains the nets of a family (the registry
the per-net tests iterate over).
"""

from trav_nets.tasks.base import TaskBase
from trav_nets.tasks.baseline import BaselineTask
from trav_nets.tasks.binary import CHECKPOINT_FORMAT, BinaryTraversabilityTask
from trav_nets.tasks.checkpoint_io import AtomicCheckpointIO
from trav_nets.tasks.classification import TerrainClassificationTask
from trav_nets.tasks.heightmap import HeightmapTraversabilityTask
from trav_nets.tasks.proprio import ProprioBaselineTask, ProprioClassificationTask
from trav_nets.tasks.terrain_image import TerrainImageBaselineTask, TerrainImageTask

#: family -> the task that trains that family's nets (trav_nets.nets.NETS)
NET_TASKS = {
    "heightmap": HeightmapTraversabilityTask,
    "proprio": ProprioClassificationTask,
    "terrain_image": TerrainImageTask,
}
#: family -> the task that fits that family's baselines (trav_nets.baselines)
BASELINE_TASKS = {
    "heightmap": BaselineTask,
    "proprio": ProprioBaselineTask,
    "terrain_image": TerrainImageBaselineTask,
}

__all__ = [
    "BASELINE_TASKS",
    "CHECKPOINT_FORMAT",
    "NET_TASKS",
    "AtomicCheckpointIO",
    "BaselineTask",
    "BinaryTraversabilityTask",
    "HeightmapTraversabilityTask",
    "ProprioBaselineTask",
    "ProprioClassificationTask",
    "TaskBase",
    "TerrainClassificationTask",
    "TerrainImageBaselineTask",
    "TerrainImageTask",
]
