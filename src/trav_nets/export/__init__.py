"""Predictors (the modules that leave a training run) and the exporter that checks them.

One module per model family holds its predictor (``heightmap``: heightmap patches;
``proprio``: proprioceptive windows -> terrain-class probabilities; ``terrain_image``: RGB
frames -> per-pixel terrain-class probabilities and vibration cost, read distance-matched
to a camera with :mod:`trav_nets.export.frame_scales`);
:data:`PREDICTORS` maps each meta.json ``kind`` to its class, so that loading a file can
say what it holds. :mod:`trav_nets.export.exporter` writes any of them as TorchScript and
``torch.export`` programs with parity checks. Every predictor declares the plausible range
of its input (meta.json ``input_range``) and refuses what lies outside, with the checks of
:mod:`trav_nets.export.input_range`; :mod:`trav_nets.export.program` wraps a loaded
``.pt2`` so that a numpy array or a wrong dtype or shape is named in words.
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
from trav_nets.export.frame_scales import FrameBand, FrameScales, frame_plan, read_camera
from trav_nets.export.heightmap import HeightmapPatchPredictor, example_patches
from trav_nets.export.proprio import ProprioWindowPredictor, example_windows
from trav_nets.export.terrain_image import TerrainImagePredictor, example_frames, fold_batch_norm

__all__ = [
    "META_FORMAT_VERSION",
    "PREDICTORS",
    "ExportParityError",
    "FrameBand",
    "FrameScales",
    "HeightmapPatchPredictor",
    "PredictorFormatError",
    "ProprioWindowPredictor",
    "TerrainImagePredictor",
    "example_frames",
    "example_patches",
    "example_windows",
    "export_predictor",
    "fold_batch_norm",
    "frame_plan",
    "load_predictor",
    "predictor_meta",
    "quiet_jit",
    "read_camera",
    "read_meta",
    "script_quietly",
]
