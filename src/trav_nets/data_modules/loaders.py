"""The DataLoaders every data module of trav_nets gives: whole batches from a dataset's
``__getitems__`` (no per-sample collation), shuffled for training only."""

from __future__ import annotations

from typing import Any

from torch.utils.data import DataLoader


def batch_collate(batch: Any) -> Any:
    """The batch as ``__getitems__`` built it."""
    return batch


class SplitLoaders:
    """``train/val/test_dataloader`` over ``self.datasets[split]``, with the module's
    ``hparams`` batch_size, num_workers and pin_memory."""

    def _loader(self, split: str, shuffle: bool) -> DataLoader:
        workers = int(self.hparams.num_workers)
        return DataLoader(
            self.datasets[split],
            batch_size=int(self.hparams.batch_size),
            shuffle=shuffle,
            drop_last=False,
            num_workers=workers,
            pin_memory=bool(self.hparams.pin_memory),
            collate_fn=batch_collate,
            persistent_workers=workers > 0,
        )

    def train_dataloader(self) -> DataLoader:
        return self._loader("train", shuffle=True)

    def val_dataloader(self) -> DataLoader:
        return self._loader("val", shuffle=False)

    def test_dataloader(self) -> DataLoader:
        return self._loader("test", shuffle=False)
