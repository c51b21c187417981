"""The meta.json of an exported predictor: what it is, what its labels mean, how it scored."""

from __future__ import annotations

from typing import Any

import lightning as L

from trav_nets.export import predictor_meta


def build_meta(
    task: L.LightningModule,
    data_meta: dict[str, Any],
    metrics: dict[str, Any],
    predictor: Any = None,
) -> dict[str, Any]:
    """meta.json fields: the predictor's contract, the data's label meaning, the task's
    model and hyper-parameters, and the run's test metrics (docs/predictors.md).

    Args:
        task: the trained task (its ``build_predictor`` gives the contract).
        data_meta: the data module's ``predictor_meta()``.
        metrics: the run's metrics; the ``test/*`` ones are stored.
        predictor: the predictor whose contract it is (None: ``task.build_predictor()``).
    """
    extra = dict(data_meta)
    extra.update(task.predictor_meta())
    extra["test_metrics"] = {k: v for k, v in metrics.items() if k.startswith("test/")}
    return predictor_meta(task.build_predictor() if predictor is None else predictor, extra)
