"""Orchestration: what train.py, evaluate.py and export.py do, and reopening run directories.

The only package that imports tasks, data modules, exporters and evaluations together;
nothing imports it but the entry points (docs/architecture.md).

- :func:`train`: fit, test, export, metrics.json (``train.py``).
- :func:`evaluate`: a checkpoint or predictor on its family's tables and figures.
- :func:`export_checkpoint`: a checkpoint as predictor files (``export.py``).
- :func:`load_run`: a checkpoint or run directory -> its config and restored task.
- :func:`check_compatible`: ``model=`` and ``data=`` of the same family, or a clear error.
- :func:`build_meta`: the meta.json of a predictor.
"""

from trav_nets.run.evaluate import evaluate
from trav_nets.run.export import export_checkpoint
from trav_nets.run.families import IncompatibleConfigError, check_compatible, family_of
from trav_nets.run.loading import LoadedRun, RunLoadError, load_run, upgrade_run_config
from trav_nets.run.meta import build_meta
from trav_nets.run.train import check_resume, print_summary, resumed_run_dir, train

__all__ = [
    "IncompatibleConfigError",
    "LoadedRun",
    "RunLoadError",
    "build_meta",
    "check_compatible",
    "check_resume",
    "evaluate",
    "export_checkpoint",
    "family_of",
    "load_run",
    "print_summary",
    "resumed_run_dir",
    "train",
    "upgrade_run_config",
]
