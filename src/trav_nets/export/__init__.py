"""Exporters with parity checks, and the predictor wrappers they export."""

from trav_nets.export.exporter import (
    ExportParityError,
    export_predictor,
    load_predictor,
    predictor_meta,
    quiet_jit,
    read_meta,
    script_quietly,
)
from trav_nets.export.predictor import HeightmapPatchPredictor

__all__ = [
    "ExportParityError",
    "HeightmapPatchPredictor",
    "export_predictor",
    "load_predictor",
    "quiet_jit",
    "predictor_meta",
    "read_meta",
    "script_quietly",
]
