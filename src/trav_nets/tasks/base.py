"""What every task shares, whatever it predicts: checkpoint bookkeeping, meta.json fields,
the learning-rate schedule.

:class:`TaskBase` is the root of the binary traversability tasks
(:class:`trav_nets.tasks.binary.BinaryTraversabilityTask`) and of the multi-class terrain
tasks (:class:`trav_nets.tasks.classification.TerrainClassificationTask`).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import lightning as L
import torch
from lightning.pytorch.trainer.states import TrainerFn

from trav_nets import __version__

#: layout of the task checkpoints (hparams names, state); 1 = trav_nets 0.2
CHECKPOINT_FORMAT = 1


class TaskBase(L.LightningModule):
    """Checkpoint format and RNG state, meta.json fields, the family and how it is fitted.

    Subclasses set :attr:`family` (the data they train on) and provide ``model_name``,
    ``predict_proba`` and ``build_predictor``; tasks whose model is not fitted by gradient
    steps set :attr:`fitted_by_trainer` to False and provide ``fit_baseline`` instead.
    """

    #: the model family: data modules of the same family feed this task
    family: ClassVar[str] = ""
    #: True: ``trainer.fit`` trains it; False: ``fit_baseline(batches, datamodule)`` fits it
    fitted_by_trainer: ClassVar[bool] = True

    def __init__(self) -> None:
        super().__init__()
        # predictions of the last val/test epoch, read by callbacks and evaluate.py
        self.outputs: dict[str, list[tuple[torch.Tensor, torch.Tensor]]] = {"val": [], "test": []}

    def _eval_step(self, batch: Any, split: str) -> None:
        """Loss, metrics and ``outputs`` of one val/test batch (the subclass's)."""
        raise NotImplementedError

    def _eval_epoch_end(self, split: str) -> None:
        """Log the val/test metrics of the epoch (the subclass's)."""
        raise NotImplementedError

    def _no_predictions(self) -> tuple[torch.Tensor, torch.Tensor]:
        """:meth:`predictions` of a split without batches (the subclass's shapes)."""
        raise NotImplementedError

    def on_validation_epoch_start(self) -> None:
        self.outputs["val"] = []

    def on_test_epoch_start(self) -> None:
        self.outputs["test"] = []

    def validation_step(self, batch: Any, batch_idx: int) -> None:
        self._eval_step(batch, "val")

    def test_step(self, batch: Any, batch_idx: int) -> None:
        self._eval_step(batch, "test")

    def on_validation_epoch_end(self) -> None:
        self._eval_epoch_end("val")

    def on_test_epoch_end(self) -> None:
        self._eval_epoch_end("test")

    def predictions(self, split: str) -> tuple[torch.Tensor, torch.Tensor]:
        """(probabilities, labels) of the last epoch of ``split``, concatenated."""
        if not self.outputs[split]:
            return self._no_predictions()
        p, y = zip(*self.outputs[split])
        return torch.cat(p), torch.cat(y)

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        # which code wrote it: trav_nets.run.load_run refuses newer formats by this
        checkpoint["trav_nets"] = {"version": __version__, "checkpoint_format": CHECKPOINT_FORMAT}
        # torch's random state at the end of the epoch (it drives the shuffling, dropout and
        # augmentation): a run resumed from this checkpoint goes on as the uninterrupted one
        checkpoint["rng_states"] = {"torch": torch.get_rng_state()}

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        states = checkpoint.get("rng_states")
        trainer = getattr(self, "_trainer", None)
        # only when resuming a fit (testing a checkpoint must not reset the caller's RNG)
        if states is not None and trainer is not None and trainer.state.fn == TrainerFn.FITTING:
            torch.set_rng_state(states["torch"])

    def _datamodule(self) -> Any:
        """The data module of the trainer the task is attached to, or None."""
        trainer = getattr(self, "_trainer", None)
        return getattr(trainer, "datamodule", None) if trainer is not None else None

    def has_layout(self) -> bool:
        """Whether the layers that depend on the data (classes, channels) exist: always,
        unless the family builds them from its data module's layout (``adopt_layout``)."""
        return True

    def configure_model(self) -> None:
        """Lightning's hook for creating layers, called before a fit or test begins, and
        what the weight-averaging callbacks (``lightning.pytorch.callbacks.WeightAveraging``,
        ``EMAWeightAveraging``) call before they copy the module.

        A family whose layers depend on the data (terrain_image, proprio) builds them here
        from the trainer's data module (``adopt_layout``). Built only in ``setup``, which
        Lightning calls after the callbacks' ``setup``, the averaging callbacks would copy a
        module without a net, and the checkpoints they write would hold no weights.
        ``setup`` still takes (or checks) the layout, and raises when there is none.
        """
        dm = self._datamodule()
        if not self.has_layout() and dm is not None and hasattr(dm, "layout"):
            self.adopt_layout(dm)

    @property
    def model_name(self) -> str:
        """Name of the net or baseline (tables, meta.json)."""
        raise NotImplementedError

    def predictor_meta(self) -> dict[str, Any]:
        """Fields of meta.json that the task knows (the exporter adds the rest)."""
        return {
            "model": self.model_name,
            "hparams": {
                k: v
                for k, v in self.hparams.items()
                if isinstance(v, (int, float, str, bool, type(None)))
            },
        }


class GradientTrained:
    """The train-epoch metrics and the optimiser of tasks whose net ``trainer.fit`` trains:
    AdamW (``hparams.lr``, ``hparams.weight_decay``) with :func:`warmup_cosine_schedule`
    stepped every batch; ``train_metrics`` are logged and reset after each epoch."""

    def on_train_epoch_end(self) -> None:
        self.log_dict(self.train_metrics.compute())
        self.train_metrics.reset()

    def configure_optimizers(self) -> Any:
        opt = torch.optim.AdamW(
            self.parameters(), lr=self.hparams.lr, weight_decay=self.hparams.weight_decay
        )
        sched = warmup_cosine_schedule(self.trainer, opt)
        return {"optimizer": opt, "lr_scheduler": {"scheduler": sched, "interval": "step"}}


def warmup_cosine_schedule(
    trainer: L.Trainer, optimizer: torch.optim.Optimizer
) -> torch.optim.lr_scheduler.LambdaLR:
    """Linear warm-up over the first 10 % of the steps, then a cosine down to 2 % of the rate.

    The schedule spans the run's planned steps, fixed by the trainer's settings:
    ``max_epochs`` times the batches per epoch, or ``max_steps`` where that is fewer
    (Lightning's ``estimated_stepping_batches``: the batches per epoch are not known yet
    when the optimiser is configured). So a run killed and resumed from last.ckpt with the
    same settings follows exactly the schedule of an uninterrupted one, while a run given
    another ``max_steps`` has another schedule.
    """
    t = trainer
    if t.max_epochs is not None and t.max_epochs > 0 and math.isfinite(t.num_training_batches):
        total = t.max_epochs * max(int(t.num_training_batches) // t.accumulate_grad_batches, 1)
    else:
        total = int(t.estimated_stepping_batches)
    total = max(total, 1)
    warmup = max(1, int(0.1 * total))

    def lr_factor(step: int) -> float:
        if step < warmup:
            return (step + 1) / warmup
        progress = min(1.0, (step - warmup) / max(total - warmup, 1))
        return 0.02 + 0.98 * 0.5 * (1 + math.cos(math.pi * progress))

    return torch.optim.lr_scheduler.LambdaLR(optimizer, lr_factor)
