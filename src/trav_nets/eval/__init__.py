"""Metrics, paper-style tables and figures; one evaluation module per model family.

:data:`EVALUATIONS` maps a family to the function ``evaluate.py`` runs for its models
(``heightmap``: Table 5, ROC / confusion / patch figures and oriented maps; ``proprio``:
accuracy, per-class figures, seed 000's confusion matrices and an SVC reference row).
"""

from trav_nets.eval.heightmap import evaluate_heightmap
from trav_nets.eval.metrics import (
    THRESHOLD,
    BinaryBalancedAccuracy,
    binary_metric_collection,
    binary_metrics,
    confusion_metrics,
    confusion_percent,
    decide,
    multiclass_metrics,
)
from trav_nets.eval.proprio import evaluate_proprio

#: family -> evaluation(predict, datamodule | None, options, out, name, results, meta) -> results
EVALUATIONS = {"heightmap": evaluate_heightmap, "proprio": evaluate_proprio}

__all__ = [
    "EVALUATIONS",
    "THRESHOLD",
    "BinaryBalancedAccuracy",
    "binary_metric_collection",
    "binary_metrics",
    "confusion_metrics",
    "confusion_percent",
    "decide",
    "evaluate_heightmap",
    "evaluate_proprio",
    "multiclass_metrics",
]
