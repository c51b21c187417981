"""A product of experts from patch-CNN runs trained apart: ``python -m trav_nets experts``.

``experiment=terrain_image_class_experts`` trains the experts of a
:class:`trav_nets.nets.PatchCNNExperts` in one run, each on its own loss
(``train_each``), which is training each alone on the same batches. The same model can be
put together from runs that trained the experts one by one (on other machines, or
before the product was thought of): :func:`combine_runs` takes two or more run
directories of ``model=terrain_image_cnn`` (or ``experiment=terrain_image_class``) runs on the same data,
and writes a run directory of the product:

* ``config.yaml``: the first run's, its model a ``patch_cnn_experts`` net whose shared
  arguments are those every run has alike and whose experts are each run's own;
* ``checkpoints/best.ckpt``: a ``TerrainImageTask`` checkpoint holding each run's net as
  one expert (its weights unchanged);
* ``metrics.json``: ``best_checkpoint`` and ``experts_of`` (the runs, in expert order);
* ``predictor.ts`` / ``predictor.pt2``: the exported dense predictor, with parity checks.

``evaluate.py ckpt_path=<out>`` and ``export.py`` then read it like a trained run. The runs
must agree on what their outputs mean: the layout (classes, patch size in pixels and
metres, margin, cost and its unit, whether classes were learned), the cost's
standardisation (the experts' costs are averaged before it is undone), and how a patch's
class is read (``class_pool``, ``class_window``). The output folder must not exist or be
empty: nothing already written is replaced.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from omegaconf import OmegaConf, open_dict

from trav_nets import __version__
from trav_nets.atomic import write_json
from trav_nets.nets import PatchCNN
from trav_nets.nets.patch_experts import SHARED_ONLY
from trav_nets.run.export import export_checkpoint
from trav_nets.run.loading import LoadedRun, load_run
from trav_nets.tasks import CHECKPOINT_FORMAT
from trav_nets.tasks.terrain_image import LAYOUT_KEYS, TerrainImageTask

#: what the runs must share besides the layout: the cost's standardisation
COST_KEYS = ("cost_mean", "cost_std")


def _net_kwargs(run: LoadedRun) -> dict[str, Any]:
    """The run's PatchCNN arguments, or a ValueError naming the run."""
    task = run.task
    if not isinstance(task, TerrainImageTask) or not isinstance(task.net, PatchCNN):
        what = getattr(task.hparams, "net", type(task).__name__)
        raise ValueError(
            f"trav_nets experts: {run.run_dir} is a {what} run; the experts are patch CNN "
            "runs (model=terrain_image_cnn, experiment=terrain_image_class)"
        )
    return dict(task.hparams.net_kwargs or {})


def _comparable(key: str, value: Any) -> Any:
    """A run's layout or cost value in a form that compares across runs."""
    if key == "margin_px":  # runs from before the margin existed have none
        return int(value or 0)
    if key == "classes":
        return [str(c) for c in value]
    return value


def _check_alike(runs: Sequence[LoadedRun]) -> None:
    """A ValueError naming the field and the two runs where their outputs mean different
    things (layout, cost standardisation)."""
    first = runs[0]
    for other in runs[1:]:
        for key in (*LAYOUT_KEYS, *COST_KEYS):
            a, b = (_comparable(key, r.task.hparams.get(key)) for r in (first, other))
            if key in COST_KEYS and a is not None and b is not None:
                same = math.isclose(float(a), float(b), rel_tol=1e-6)
            else:
                same = a == b
            if not same:
                raise ValueError(
                    f"trav_nets experts: {key} differs: {a!r} in {first.run_dir}, {b!r} in "
                    f"{other.run_dir}; the experts must be trained on the same data (the "
                    "same data config and data.split_seed)"
                )


def split_kwargs(
    kwargs: Sequence[dict[str, Any]], names: Sequence[str]
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The arguments every expert has alike (``shared``), and each one's own.

    An argument is shared when every expert gives it the same value (a PatchCNN default
    given by some and not others is each one's own). ``class_pool`` and ``class_window``
    must be shared: a ValueError names them and ``names`` (the runs) otherwise.
    """
    keys = set().union(*kwargs)
    shared = {
        k: kwargs[0][k]
        for k in sorted(keys)
        if all(k in kw and kw[k] == kwargs[0][k] for kw in kwargs)
    }
    for k in SHARED_ONLY:
        if k in keys and k not in shared:
            values = {str(n): kw.get(k, "default") for n, kw in zip(names, kwargs, strict=True)}
            raise ValueError(
                f"trav_nets experts: the runs read a patch's class differently, {k}: {values}; "
                "every expert must read it the same way"
            )
    own = [{k: v for k, v in kw.items() if k not in shared} for kw in kwargs]
    return shared, own


def combine_runs(
    runs: Sequence[str | Path], out_dir: str | Path, formats: Sequence[str] = ("ts", "pt2")
) -> dict[str, Any]:
    """Write the run directory of the product of the runs' patch CNNs (module docstring).

    Args:
        runs: two or more run directories (or checkpoints) of patch CNN runs on the same data.
        out_dir: the new run directory; must not exist, or be empty.
        formats: the predictor formats to export.

    Returns:
        ``export_predictor``'s report of the exported predictor, with ``run_dir``.
    """
    if len(runs) < 2:
        raise ValueError(f"trav_nets experts: give two runs at least, got {len(runs)}")
    out = Path(out_dir)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ValueError(
            f"trav_nets experts: --out {out} exists and is not an empty folder; give a new one "
            "(nothing is overwritten)"
        )
    loaded = [load_run(r) for r in runs]
    kwargs = [_net_kwargs(r) for r in loaded]
    _check_alike(loaded)
    shared, own = split_kwargs(kwargs, [r.run_dir for r in loaded])
    first = loaded[0]
    hp = dict(first.task.hparams)
    hp["net"] = "patch_cnn_experts"
    hp["net_kwargs"] = {**shared, "experts": own, "train_each": True}
    task = TerrainImageTask(**hp)
    for member, run in zip(task.net.members, loaded, strict=True):
        member.load_state_dict(run.task.net.state_dict())
    cfg = OmegaConf.create(OmegaConf.to_container(first.config, resolve=False))
    with open_dict(cfg):
        cfg.model.net = "patch_cnn_experts"
        cfg.model.net_kwargs = hp["net_kwargs"]
        cfg.task_name = "patch_cnn_experts"
    checkpoint = {
        "state_dict": task.state_dict(),
        "hyper_parameters": hp,
        "trav_nets": {"version": __version__, "checkpoint_format": CHECKPOINT_FORMAT},
    }
    # the run is written in a temporary folder beside the output and renamed, then exported
    # into it; on any error the output is removed again: all of it or nothing
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{out.name}-", dir=out.parent))
    created = False
    try:
        (tmp / "checkpoints").mkdir()
        (tmp / "config.yaml").write_text(OmegaConf.to_yaml(cfg))
        torch.save(checkpoint, tmp / "checkpoints" / "best.ckpt")
        write_json(
            tmp / "metrics.json",
            {"best_checkpoint": "best.ckpt", "experts_of": [str(r.checkpoint) for r in loaded]},
        )
        if out.exists():
            out.rmdir()  # empty (checked above)
        os.replace(tmp, out)
        created = True
        export_cfg = {"ckpt_path": str(out), "out_dir": str(out), "name": None,
                      "formats": list(formats), "tolerance": 1e-4, "frame_factors": None,
                      "frame_calibration": None}  # fmt: skip
        report = export_checkpoint(OmegaConf.create(export_cfg))
    except BaseException:
        shutil.rmtree(out if created else tmp, ignore_errors=True)
        raise
    report["run_dir"] = str(out)
    return report


def experts_report(report: dict[str, Any]) -> str:
    """The lines ``python -m trav_nets experts`` prints: the run directory, the predictors."""
    lines = [f"run directory: {report['run_dir']}"]
    for fmt, path in report["paths"].items():
        d = report.get("max_abs_diff", {}).get(fmt)
        lines.append(
            f"{fmt}: {path}" + (f" (max abs diff to eager {d:.2g})" if d is not None else "")
        )
    return "\n".join(lines)
