"""BorealTC's own protocol on the real data, where ../shared holds it (skipped otherwise):
the split the docs report and BorealTC's SVM against the paper's figure."""

from __future__ import annotations

import pytest
import torch

from helpers import SHARED
from trav_nets.data_modules import ProprioDataModule
from trav_nets.eval.proprio import borealtc_svm_reference
from trav_nets.recordings.borealtc import import_borealtc

REAL = SHARED / "data" / "borealtc"

#: BorealTC's SVM, its five folds pooled, as the BorealTC paper reports it
PAPER_SVM_ACCURACY = 0.7804
#: the floor: the paper's figure less 3 points (docs/proprioception.md: 78.38-79.74 % over
#: three seeds on fold 0 with every training window)
FLOOR = PAPER_SVM_ACCURACY - 0.03


@pytest.mark.skipif(not REAL.is_dir(), reason=f"BorealTC data not available ({REAL})")
def test_fold_0_of_split_partitions_and_borealtc_svm_reach_the_papers_figure(tmp_path):
    import_borealtc(REAL, tmp_path / "recs")
    dm = ProprioDataModule(
        recordings_dir=str(tmp_path / "recs"),
        default_recordings_dir=str(tmp_path / "none"),
        cache_dir=str(tmp_path / "cache"),
        generate=False,
        split="partitions",
        fold=0,
        split_seed=0,
    )
    dm.prepare_data()
    dm.setup("fit")
    dm.setup("test")
    train, test = dm.datasets["train"], dm.datasets["test"]
    # the split docs/proprioception.md reports
    assert (len(train), len(dm.datasets["val"]), len(test)) == (11947, 2113, 3534)
    pred, note = borealtc_svm_reference((train.windows, train.labels), test.windows, 10**9, 0)
    accuracy = float((torch.from_numpy(pred) == test.labels).float().mean())
    assert accuracy >= FLOOR, (accuracy, note)
