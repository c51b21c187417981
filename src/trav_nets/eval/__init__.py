"""Metrics, paper-style tables and figures."""

from trav_nets.eval.metrics import BinaryBalancedAccuracy, binary_metrics

__all__ = ["BinaryBalancedAccuracy", "binary_metrics"]
