"""Every registered part of every model family: nets overfit and export, pairs run a step.

The registries (``trav_nets.nets.NETS``, ``tasks.NET_TASKS``, ``export.PREDICTORS``,
``eval.EVALUATIONS``, ``data_modules.DATA_MODULES``) are what a new model family extends;
these tests then run on it without being edited (besides its entry in
``helpers.FAMILY_TARGETS``).
"""

import inspect
import json
from pathlib import Path

import lightning as L
import pytest
import torch
from hydra.utils import get_class
from torch.utils.data import DataLoader, TensorDataset

from helpers import (
    DATA_CONFIGS,
    FAMILY_TARGETS,
    FAMILY_TASK_KWARGS,
    FAMILY_TEST_METRIC,
    MODEL_CONFIGS,
    PREDICTOR_VIEWS,
    compose_config,
)
from trav_nets.data_modules import DATA_MODULES
from trav_nets.eval import EVALUATIONS
from trav_nets.export import PREDICTORS, export_predictor, load_predictor, predictor_meta
from trav_nets.nets import NETS
from trav_nets.run import train
from trav_nets.tasks import BASELINE_TASKS, NET_TASKS


def test_every_family_has_its_parts():
    families = {cls.family for cls in DATA_MODULES.values()}
    assert families, "no data module registered"
    for family in families:
        assert family in NET_TASKS or family in BASELINE_TASKS, family
        assert family in EVALUATIONS, family
        assert family in FAMILY_TARGETS, f"add an example-target maker for {family!r} to helpers"
        assert any(p.family == family for p in PREDICTORS.values()), family
    for name, net in NETS.items():
        assert net.family in NET_TASKS, f"net {name!r}: no task trains {net.family!r} nets"
    for kind, cls in PREDICTORS.items():
        assert cls.kind == kind and cls.family in EVALUATIONS


def _net_task(name: str, **kwargs):
    """The family's task for net ``name``; keyword arguments it does not take are left out."""
    family = NETS[name].family
    task_cls = NET_TASKS[family]
    accepted = inspect.signature(task_cls).parameters
    given = {**FAMILY_TASK_KWARGS.get(family, {}), **kwargs}
    return task_cls(net=name, **{k: v for k, v in given.items() if k in accepted})


def _decide(p: torch.Tensor) -> torch.Tensor:
    """Decisions of binary (N,) or class (N, K) probabilities."""
    return p.argmax(1) if p.ndim == 2 else (p >= 0.5).float()


def _loss(p: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    p = p.clamp(1e-6, 1 - 1e-6)
    if p.ndim == 2:
        return torch.nn.functional.nll_loss(torch.log(p), y)
    return torch.nn.functional.binary_cross_entropy(p, y)


@pytest.mark.parametrize("name", sorted(NETS))
def test_every_net_exports_with_parity(name, tmp_path):
    torch.manual_seed(0)
    task = _net_task(name)
    predictor = task.build_predictor()
    x = predictor.example_inputs(16, seed=1)
    # non-trivial batch-norm statistics, so that eval mode matters
    task.train()
    with torch.no_grad():
        task(x)
    task.eval()
    predictor = task.build_predictor(json.dumps(predictor_meta(task.build_predictor())))
    report = export_predictor(predictor, tmp_path, examples=x)
    assert set(report["paths"]) == {"ts", "pt2"}
    reference, view = PREDICTOR_VIEWS.get(
        NETS[name].family, (lambda t, v: (t.predict_proba(v),), lambda out: (out,))
    )
    with torch.no_grad():
        ref = reference(task, x)
    for fmt, path in report["paths"].items():
        module, meta = load_predictor(path)
        assert meta["kind"] == type(predictor).kind
        with torch.no_grad():
            got = view(module(x))
        for g, r in zip(got, ref, strict=True):
            assert g.shape == r.shape and (g - r).abs().max() <= 1e-4, fmt


@pytest.mark.parametrize("name", sorted(NETS))
def test_every_net_overfits_a_tiny_batch(name):
    torch.manual_seed(0)
    g = torch.Generator().manual_seed(0)
    task = _net_task(name, lr=1e-2, flip_augment=False, noise_augment_m=0.0)
    x = task.build_predictor().example_inputs(32, seed=3)
    targets = FAMILY_TARGETS[NETS[name].family](x, g)
    targets = targets if isinstance(targets, tuple) else (targets,)
    y = targets[-1]  # the class labels (or traversability) the probabilities are scored on
    loader = DataLoader(TensorDataset(x, *targets), batch_size=len(y))
    trainer = L.Trainer(
        max_epochs=80,
        accelerator="cpu",
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
    )
    with torch.no_grad():
        before = _loss(task.eval().predict_proba(x), y)
    # train mode: Lightning fits modules in the mode it finds them (batch norm stays frozen)
    trainer.fit(task.train(), train_dataloaders=loader)
    task.eval()
    with torch.no_grad():
        p = task.predict_proba(x)
    # random labels: only memorising the batch gets them right
    assert (_decide(p) == y).float().mean() >= 0.95
    after = _loss(p, y)
    assert after < 0.25 < before


PAIRS = [(m, d) for m in MODEL_CONFIGS for d in DATA_CONFIGS]


@pytest.mark.parametrize("model,data", PAIRS)
def test_every_compatible_pair_runs_a_fast_dev_run_step(tiny_overrides_for, tmp_path, model, data):
    cfg = compose_config("train", [f"model={model}", f"data={data}"], tmp_path)
    if get_class(cfg.model._target_).family != get_class(cfg.data._target_).family:
        pytest.skip("incompatible pair: test_configs checks its error")
    cfg = compose_config(
        "train",
        [f"model={model}", f"data={data}", "debug=fdr", *tiny_overrides_for(cfg.data._target_)],
        tmp_path,
    )
    results = train(cfg)
    run = Path(cfg.paths.output_dir)
    family = get_class(cfg.model._target_).family
    written = json.loads((run / "metrics.json").read_text())
    assert any(m in written for m in FAMILY_TEST_METRIC[family]), sorted(written)
    if not getattr(get_class(cfg.model._target_), "exportable", True):
        assert "skipped" in results["export"] and not (run / "predictor.ts").exists()
        return
    assert (run / "metrics.json").is_file() and (run / "predictor.ts").is_file()
    assert results["export"]["max_abs_diff"]["ts"] <= 1e-4
