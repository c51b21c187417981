"""Metrics, paper-style tables and figures; one evaluation module per model family.

:data:`EVALUATIONS` maps a family to the function ``evaluate.py`` runs for its models
(``heightmap``: Table 5, ROC / confusion / patch figures and oriented maps; ``proprio``:
accuracy, per-class figures, Sarvadevabhatla's confusion matrices and an SVC reference row;
``terrain_image``: the vibration cost and classes of ground patches, frames with the
predictions over them).
"""

from trav_nets.eval.heightmap import evaluate_heightmap
from trav_nets.eval.metrics import (
    THRESHOLD,
    BinaryBalancedAccuracy,
    binary_metric_collection,
    binary_metrics,
    confusion_counts,
    confusion_metrics,
    confusion_percent,
    decide,
    multiclass_metrics,
)
from trav_nets.eval.proprio import evaluate_proprio
from trav_nets.eval.terrain_image import evaluate_terrain_image

#: family -> evaluation(predict, datamodule | None, options, out, name, results, meta) -> results
EVALUATIONS = {
    "heightmap": evaluate_heightmap,
    "proprio": evaluate_proprio,
    "terrain_image": evaluate_terrain_image,
}

__all__ = [
    "EVALUATIONS",
    "THRESHOLD",
    "BinaryBalancedAccuracy",
    "binary_metric_collection",
    "binary_metrics",
    "confusion_counts",
    "confusion_metrics",
    "confusion_percent",
    "decide",
    "evaluate_heightmap",
    "evaluate_proprio",
    "evaluate_terrain_image",
    "multiclass_metrics",
]
