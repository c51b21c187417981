"""Predictors (the modules that leave a training run) and the exporter that checks them.

One module per model family holds its predictor (``heightmap``: heightmap patches);
:data:`PREDICTORS` maps each meta.json ``kind`` to its class, so that loading a file can
say what it holds. :mod:`trav_nets.export.exporter` writes any of them as TorchScript and
``torch.export`` programs with parity checks.
"""

from trav_nets.export.exporter import (
    META_FORMAT_VERSION,
    PREDICTORS,
    ExportParityError,
    PredictorFormatError,
    export_predictor,
    load_predictor,
    predictor_meta,
    quiet_jit,
    read_meta,
    script_quietly,
)
from trav_nets.export.heightmap import HeightmapPatchPredictor, example_patches

__all__ = [
    "META_FORMAT_VERSION",
    "PREDICTORS",
    "ExportParityError",
    "HeightmapPatchPredictor",
    "PredictorFormatError",
    "example_patches",
    "export_predictor",
    "load_predictor",
    "predictor_meta",
    "quiet_jit",
    "read_meta",
    "script_quietly",
]
