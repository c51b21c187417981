"""Metrics, paper-style tables and figures; one evaluation module per model family.

:data:`EVALUATIONS` maps a family to the function ``evaluate.py`` runs for its models
(``heightmap``: Table 5, ROC / confusion / patch figures and oriented maps).
"""

from trav_nets.eval.heightmap import evaluate_heightmap
from trav_nets.eval.metrics import (
    THRESHOLD,
    BinaryBalancedAccuracy,
    binary_metric_collection,
    binary_metrics,
    decide,
)

#: family -> evaluation(predict, datamodule | None, options, out, name, results, meta) -> results
EVALUATIONS = {"heightmap": evaluate_heightmap}

__all__ = [
    "EVALUATIONS",
    "THRESHOLD",
    "BinaryBalancedAccuracy",
    "binary_metric_collection",
    "binary_metrics",
    "decide",
    "evaluate_heightmap",
]
