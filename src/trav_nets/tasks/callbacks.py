"""Callbacks that put pictures in TensorBoard.

- :class:`TraversabilityFigures` (heightmap family): ROC, confusion, example patches, a map.
- :class:`TerrainClassFigures` (proprio family): the K-class confusion matrix in Sarvadevabhatla's
  form and example spectrograms per class.
- :class:`TerrainImageFigures` (terrain_image family): whole frames with the predicted
  classes and cost over them beside the true classes, predicted against measured cost.
"""

from __future__ import annotations

import logging

import lightning as L
import matplotlib.pyplot as plt
import numpy as np
import torch
from lightning.pytorch.loggers import TensorBoardLogger

from trav_nets.eval.figures import (
    class_confusion_figure,
    confusion_figure,
    cost_scatter_figure,
    patch_grid_figure,
    roc_figure,
    spectrogram_grid_figure,
    terrain_frame_figure,
)
from trav_nets.eval.metrics import confusion_counts
from trav_nets.features import spectrogram, spectrogram_frequencies_hz
from trav_nets.maps import oriented_traversability_maps
from trav_nets.maps.render import overlay_figure

log = logging.getLogger(__name__)


def _tensorboard(trainer: L.Trainer):
    for lg in trainer.loggers:
        if isinstance(lg, TensorBoardLogger):
            return lg.experiment
    return None


class TraversabilityFigures(L.Callback):
    """Log figures of the validation (every ``every_n_epochs`` and at the end of fit) and test epochs.

    Args:
        every_n_epochs: validation epochs between ROC/confusion figures.
        n_patches: example patches in the grid.
        map_headings: headings of the oriented traversability map of a validation
            heightmap (0 disables the map).
    """

    def __init__(self, every_n_epochs: int = 1, n_patches: int = 16, map_headings: int = 8) -> None:
        self.every_n_epochs = int(every_n_epochs)
        self.n_patches = int(n_patches)
        self.map_headings = int(map_headings)

    def _curves(self, tb, pl_module, split: str, step: int) -> None:
        p, y = pl_module.predictions(split)
        if len(y) == 0 or y.min() == y.max():
            return
        for tag, fig in (
            (f"{split}/roc", roc_figure({split: (p, y)})),
            (f"{split}/confusion", confusion_figure(p, y)),
        ):
            tb.add_figure(tag, fig, global_step=step)
            plt.close(fig)

    def _examples(self, tb, trainer, pl_module, split: str, step: int) -> None:
        dm = trainer.datamodule
        ds = getattr(dm, "datasets", {}).get(split)
        if ds is None or len(ds) == 0:
            return
        g = torch.Generator().manual_seed(0)
        idx = torch.randperm(len(ds), generator=g)[: self.n_patches].tolist()
        x, y = ds.__getitems__(idx)
        with torch.no_grad():
            p = pl_module.predict_proba(x.to(pl_module.device)).cpu()
        fig = patch_grid_figure(
            x, y, p, resolution_m=float(getattr(pl_module.hparams, "resolution_m", 0.02))
        )
        tb.add_figure(f"{split}/patches", fig, global_step=step)
        plt.close(fig)
        if (
            self.map_headings > 0
            and hasattr(dm, "heightmap")
            and hasattr(pl_module, "build_predictor")
        ):
            try:
                heights, res, origin = dm.heightmap(split)
                predictor = pl_module.build_predictor()
                maps = oriented_traversability_maps(
                    predictor, heights, res, origin, self.map_headings
                )
            except (ValueError, RuntimeError, FileNotFoundError) as e:
                log.warning("no traversability map figure: %s", e)
                return
            fig = overlay_figure(
                heights,
                res,
                origin,
                maps,
                title=f"{split} recording {dm.split_recordings(split)[0]}",
            )
            tb.add_figure(f"{split}/traversability_map", fig, global_step=step)
            plt.close(fig)

    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        tb = _tensorboard(trainer)
        if tb is None or trainer.sanity_checking:
            return
        if (trainer.current_epoch + 1) % self.every_n_epochs == 0:
            self._curves(tb, pl_module, "val", trainer.global_step)

    def on_fit_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        tb = _tensorboard(trainer)
        if tb is not None and not trainer.fast_dev_run:
            self._examples(tb, trainer, pl_module, "val", trainer.global_step)

    def on_test_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        tb = _tensorboard(trainer)
        if tb is not None:
            self._curves(tb, pl_module, "test", trainer.global_step)
            if not trainer.fast_dev_run:
                self._examples(tb, trainer, pl_module, "test", trainer.global_step)


class TerrainClassFigures(L.Callback):
    """Confusion matrices (every ``every_n_epochs`` validation epochs and at test) and, at the
    end of fit and at test, example log spectrograms of each class.

    Args:
        every_n_epochs: validation epochs between confusion figures.
        examples_per_class: windows shown per class.
        channel: the channel whose spectrograms are shown (the first one when absent).
        n_fft, hop_length: spectrogram settings of the figure
            (:func:`trav_nets.features.spectrogram`).
    """

    def __init__(
        self,
        every_n_epochs: int = 1,
        examples_per_class: int = 4,
        channel: str = "imu.az",
        n_fft: int = 32,
        hop_length: int = 8,
    ) -> None:
        self.every_n_epochs = int(every_n_epochs)
        self.examples_per_class = int(examples_per_class)
        self.channel = channel
        self.n_fft = int(n_fft)
        self.hop_length = int(hop_length)

    def _confusion(self, tb, pl_module, split: str, step: int) -> None:
        # the epoch's predictions (callbacks run before the module's own epoch-end hook)
        p, y = pl_module.predictions(split)
        if len(y) == 0:
            return
        k = pl_module.n_classes
        cm = confusion_counts(p.argmax(1), y, k)
        fig = class_confusion_figure(cm, pl_module.class_names, f"{split} confusion")
        tb.add_figure(f"{split}/confusion", fig, global_step=step)
        plt.close(fig)

    def _spectrograms(self, tb, trainer, pl_module, split: str, step: int) -> None:
        dm = trainer.datamodule
        ds = getattr(dm, "datasets", {}).get(split)
        if ds is None or len(ds) == 0 or not hasattr(dm, "layout"):
            return
        layout = dm.layout()
        channels = layout["channels"]
        c = channels.index(self.channel) if self.channel in channels else 0
        t = int(ds.windows.shape[-1])
        n_fft = min(self.n_fft, t)
        g = torch.Generator().manual_seed(0)
        k, e = len(layout["classes"]), self.examples_per_class
        shown = None
        for i in range(k):
            idx = torch.nonzero(ds.labels == i).flatten()
            idx = idx[torch.randperm(idx.numel(), generator=g)[:e]]
            if idx.numel() == 0:
                continue
            s = spectrogram(ds.windows[idx][:, c : c + 1].double(), n_fft, self.hop_length)
            s = torch.log(s[:, 0] + 1e-6).numpy()
            if shown is None:
                shown = np.full((k, e, *s.shape[1:]), np.nan)
            shown[i, : s.shape[0]] = s
        if shown is None:
            return
        fig = spectrogram_grid_figure(
            shown,
            list(layout["classes"]),
            spectrogram_frequencies_hz(n_fft, layout["rate_hz"]),
            self.hop_length / layout["rate_hz"],
            f"{split}: log |STFT| of {channels[c]} ({layout['units'][c]}), Hamming {n_fft}",
        )
        tb.add_figure(f"{split}/spectrograms", fig, global_step=step)
        plt.close(fig)

    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        tb = _tensorboard(trainer)
        if tb is None or trainer.sanity_checking:
            return
        if (trainer.current_epoch + 1) % self.every_n_epochs == 0:
            self._confusion(tb, pl_module, "val", trainer.global_step)

    def on_fit_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        tb = _tensorboard(trainer)
        if tb is not None and not trainer.fast_dev_run:
            self._spectrograms(tb, trainer, pl_module, "train", trainer.global_step)

    def on_test_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        tb = _tensorboard(trainer)
        if tb is not None:
            self._confusion(tb, pl_module, "test", trainer.global_step)
            self._spectrograms(tb, trainer, pl_module, "test", trainer.global_step)


class TerrainImageFigures(L.Callback):
    """Frames of the validation (every ``every_n_epochs``) and test recordings with the
    dense predictor's classes and cost over them and the true classes beside them
    (``<split>/frames/<i>``), predicted against measured cost of the epoch's patches
    (``<split>/cost``), and the confusion matrix when classes are learned.

    Args:
        every_n_epochs: validation epochs between figures.
        n_frames: frames shown per split.
    """

    def __init__(self, every_n_epochs: int = 1, n_frames: int = 3) -> None:
        self.every_n_epochs = int(every_n_epochs)
        self.n_frames = int(n_frames)
        self._frames: dict[str, list] = {}

    def _figures(self, tb, trainer, pl_module, split: str, step: int) -> None:
        pred, cost, _ = pl_module.cost_predictions(split)
        ok = torch.isfinite(cost) & torch.isfinite(pred)
        if bool(ok.any()):
            unit = str(pl_module.hparams.get("cost_unit") or "")
            fig = cost_scatter_figure(pred[ok].numpy(), cost[ok].numpy(), unit, f"{split} patches")
            tb.add_figure(f"{split}/cost", fig, global_step=step)
            plt.close(fig)
        # from the epoch's predictions: callbacks run before the module's own epoch-end hook
        p, y = pl_module.predictions(split)
        known = y >= 0
        k = pl_module.n_classes
        cm = confusion_counts(p[known].argmax(1), y[known], k)
        if pl_module.hparams.get("learn_classes") and int(cm.sum()) > 0:
            fig = class_confusion_figure(cm, pl_module.class_names, f"{split} confusion")
            tb.add_figure(f"{split}/confusion", fig, global_step=step)
            plt.close(fig)
        dm = trainer.datamodule
        if self.n_frames < 1 or not hasattr(dm, "example_frames") or not pl_module.exportable:
            return
        if split not in self._frames:
            self._frames[split] = dm.example_frames(split, self.n_frames)
        predictor = pl_module.build_predictor()
        for i, ex in enumerate(self._frames[split]):
            x = torch.from_numpy(np.ascontiguousarray(ex["rgb"].transpose(2, 0, 1)))[None]
            with torch.no_grad():
                probs, cmap = predictor(x)
            fig = terrain_frame_figure(
                ex["rgb"],
                probs[0].numpy(),
                cmap[0, 0].numpy(),
                list(pl_module.class_names),
                truth_class=ex["truth_class"],
                ground=ex["ground"],
                cost_unit=str(pl_module.hparams.get("cost_unit") or ""),
                title=f"{split}: {ex['recording']} frame {ex['frame']}",
                show_classes=bool(pl_module.hparams.get("learn_classes")),
            )
            tb.add_figure(f"{split}/frames/{i}", fig, global_step=step)
            plt.close(fig)

    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        tb = _tensorboard(trainer)
        if tb is None or trainer.sanity_checking:
            return
        if (trainer.current_epoch + 1) % self.every_n_epochs == 0:
            self._figures(tb, trainer, pl_module, "val", trainer.global_step)

    def on_test_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        tb = _tensorboard(trainer)
        if tb is not None:
            self._figures(tb, trainer, pl_module, "test", trainer.global_step)
