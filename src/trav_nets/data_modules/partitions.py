"""BorealTC's evaluation protocol: recordings cut into partitions, partitions dealt to folds.

LaRocque et al. (BorealTC, 2024) evaluate their terrain classifiers this way (their training
script ``cnn_train.py`` and ``utils/preprocessing.py``, functions ``partition_data`` and
``augment_data``):

1. Every recording is cut into consecutive **partitions** of ``partition_s`` (5 s) from its
   first sample; the incomplete tail is dropped.
2. The partitions of all recordings, labelled by terrain, are dealt to 5 folds stratified by
   class (scikit-learn's ``StratifiedKFold``, shuffled): partitions of one recording go to
   different folds; a partition is in exactly one.
3. Windows of ``window_s`` (1.7 s) are cut *inside* each partition, never across its border,
   the same way in training and test partitions: the class with the fewest partitions gets
   ``m = (P - W) // H`` windows per partition every ``H`` samples (0.1 s), every other class
   ``floor(m n_min / n_c)`` windows evenly spaced, so that every class has about as many
   windows (their "homogeneous" augmentation). Test windows therefore overlap each other,
   but no window shares a sample with a window of another fold.

Here the partitions are built as the windows of a cut with ``window_s = hop_s =
partition_s`` (``trav_nets.data_modules.vibration``: starts at multiples of ``P`` samples,
incomplete tail dropped, the class of a partition its majority class), the folds by
:func:`trav_nets.data_modules.proprio.stratified_folds` (the same counts per class and fold
as ``StratifiedKFold``), and the windows by :func:`partition_cut` and
:func:`partition_windows`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch


def partition_cut(
    partitions_per_class: np.ndarray,
    partition_samples: int,
    window_samples: int,
    hop_samples: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Windows per partition and the samples between their starts, per class: BorealTC's
    balanced cut (module docstring). The class with the fewest partitions gets
    ``m = (P - W) // H`` windows every ``H`` samples; class ``c`` gets ``n_c = floor(m n_min / count_c)`` (at least one) spaced
    ``(P - W) // n_c`` samples apart.

    Args:
        partitions_per_class: (K,) partitions of each class (0: a class without any).
        partition_samples: P, samples per partition.
        window_samples: W, samples per window (at most P).
        hop_samples: H, samples between window starts of the rarest class (at least 1).

    Returns:
        ((K,) int64 windows per partition, (K,) int64 samples between window starts).
    """
    counts = np.asarray(partitions_per_class, dtype=np.int64)
    span = int(partition_samples) - int(window_samples)
    if span < 0 or hop_samples < 1:
        raise ValueError(
            f"partition_cut: {window_samples}-sample windows every {hop_samples} samples do "
            f"not fit in {partition_samples}-sample partitions"
        )
    if not (counts > 0).any():
        n = np.full(counts.shape, span // hop_samples + 1, dtype=np.int64)
        return n, np.full(counts.shape, hop_samples, dtype=np.int64)
    m = span // hop_samples
    n_min = counts[counts > 0].min()
    n = np.maximum(1, (m * n_min) // np.maximum(counts, 1))
    stride = np.maximum(1, span // n)
    return n.astype(np.int64), stride.astype(np.int64)


def partition_windows(
    parts: dict[str, Any],
    part_split: np.ndarray,
    window_samples: int,
    hop_samples: int,
) -> tuple[dict[str, Any], np.ndarray]:
    """The windows cut inside partitions (:func:`partition_cut`), with their split.

    Args:
        parts: built partitions (``build_proprio_dataset`` with ``window_s = hop_s =
            partition_s``): windows (Np, C, P), labels, recording, t_start_s, speed_m_s,
            yaw_rate_rad_s (Np,), and the shared fields (channels, units, class_names,
            recordings, motion_sources, rate_hz, dropped).
        part_split: (Np,) split of each partition (0 train, 1 val, 2 test).
        window_samples, hop_samples: as :func:`partition_cut`.

    Returns:
        (data, split): ``data`` has the keys of a built dataset for the (N, C, W) windows,
        plus ``partition`` (N,) int64 (index into ``parts``) and ``offset_samples`` (N,) int64
        (first sample of the window in its partition); ``split`` (N,) int64 is the window's
        partition's.
    """
    labels = parts["labels"].numpy()
    k = len(parts["class_names"])
    n, stride = partition_cut(
        np.bincount(labels, minlength=k),
        int(parts["windows"].shape[-1]),
        window_samples,
        hop_samples,
    )
    part = np.repeat(np.arange(labels.size), n[labels])
    offset = np.concatenate(
        [stride[c] * np.arange(n[c]) for c in labels] or [np.zeros(0, np.int64)]
    ).astype(np.int64)
    p, off = torch.from_numpy(part), torch.from_numpy(offset)
    view = parts["windows"].unfold(-1, window_samples, 1)  # (Np, C, P - W + 1, W), no copy
    rate = float(parts["rate_hz"])
    data = {key: v for key, v in parts.items() if not isinstance(v, torch.Tensor)}
    data.update(
        windows=view[p, :, off].contiguous() if part.size else view[:0, :, 0],
        labels=parts["labels"][p],
        recording=parts["recording"][p],
        t_start_s=parts["t_start_s"][p] + off.double() / rate,
        speed_m_s=parts["speed_m_s"][p],
        yaw_rate_rad_s=parts["yaw_rate_rad_s"][p],
        partition=p,
        offset_samples=off,
        window_s=window_samples / rate,
        partition_s=float(parts["window_s"]),
        windows_per_partition=dict(zip(parts["class_names"], n.tolist())),
        hop_samples_per_class=dict(zip(parts["class_names"], stride.tolist())),
    )
    return data, np.asarray(part_split, dtype=np.int64)[part]
