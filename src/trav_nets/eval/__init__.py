"""Metrics, paper-style tables and figures."""

from trav_nets.eval.metrics import binary_metrics

__all__ = ["binary_metrics"]
