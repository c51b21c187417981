"""Figures for TensorBoard and evaluation reports (matplotlib, Agg backend)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from torchmetrics.functional.classification import binary_confusion_matrix, binary_roc  # noqa: E402

from trav_nets.eval.metrics import THRESHOLD, decide


def roc_figure(curves: dict[str, tuple[torch.Tensor, torch.Tensor]]) -> plt.Figure:
    """ROC curves, one per method: ``{name: (probabilities (N,), labels (N,))}``."""
    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    for name, (p, y) in curves.items():
        fpr, tpr, _ = binary_roc(torch.as_tensor(p).float(), torch.as_tensor(y).long())
        auc = float(torch.trapezoid(tpr, fpr))
        ax.plot(fpr.numpy(), tpr.numpy(), label=f"{name} (AUC {auc:.3f})")
    ax.plot([0, 1], [0, 1], "k:", lw=1)
    ax.set_xlabel("false positive rate")
    ax.set_ylabel("true positive rate")
    ax.set_title("ROC")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    return fig


def confusion_figure(p: torch.Tensor, y: torch.Tensor, threshold: float = THRESHOLD) -> plt.Figure:
    """Confusion matrix (counts and row-normalised rates) of the decisions p >= ``threshold``."""
    cm = binary_confusion_matrix(
        decide(torch.as_tensor(p).float(), threshold), torch.as_tensor(y).long()
    ).numpy()
    rates = cm / np.maximum(cm.sum(1, keepdims=True), 1)
    fig, ax = plt.subplots(figsize=(4, 3.6))
    ax.imshow(rates, cmap="Blues", vmin=0, vmax=1)
    names = ["not traversable", "traversable"]
    for i in range(2):
        for j in range(2):
            ax.text(
                j,
                i,
                f"{cm[i, j]}\n{rates[i, j]:.1%}",
                ha="center",
                va="center",
                color="white" if rates[i, j] > 0.5 else "black",
            )
    ax.set_xticks([0, 1], names, fontsize=8)
    ax.set_yticks([0, 1], names, fontsize=8)
    ax.set_xlabel("predicted")
    ax.set_ylabel("label")
    ax.set_title(f"confusion at p >= {threshold:g}")
    fig.tight_layout()
    return fig


def patch_grid_figure(
    patches: torch.Tensor,
    labels: torch.Tensor,
    probs: torch.Tensor,
    cols: int = 8,
    resolution_m: float = 0.02,
) -> plt.Figure:
    """Example patches (heading to the right) titled with label and prediction."""
    n = int(patches.shape[0])
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(1.6 * cols, 1.8 * rows), squeeze=False)
    s = patches.shape[-1] * resolution_m
    for k, ax in enumerate(axes.flat):
        ax.axis("off")
        if k >= n:
            continue
        img = patches[k, 0].float().numpy()
        img = img - img[img.shape[0] // 2, img.shape[1] // 2]
        ax.imshow(img, cmap="terrain", vmin=-0.25, vmax=0.25, extent=(-s / 2, s / 2, -s / 2, s / 2))
        ax.annotate(
            "", xy=(s * 0.3, 0), xytext=(0, 0), arrowprops={"arrowstyle": "->", "color": "k"}
        )
        ok = (float(probs[k]) >= THRESHOLD) == bool(labels[k] > 0.5)
        ax.set_title(
            f"y={int(labels[k] > 0.5)} p={float(probs[k]):.2f}",
            fontsize=8,
            color="green" if ok else "red",
        )
    fig.suptitle("patches (heading ->, colour = height rel. robot, +-0.25 m)", fontsize=9)
    fig.tight_layout()
    return fig
