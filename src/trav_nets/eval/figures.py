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


def class_confusion_figure(
    cm: torch.Tensor, class_names: list[str] | tuple[str, ...], title: str = "confusion"
) -> plt.Figure:
    """A K-class confusion matrix in Sarvadevabhatla's form: rows = true class, percent of the row
    (colour and first line), counts on the second line."""
    cm = torch.as_tensor(cm).double()
    rows = cm.sum(1, keepdim=True)
    pct = torch.where(rows > 0, 100 * cm / rows.clamp_min(1), torch.zeros_like(cm)).numpy()
    k = len(class_names)
    side = 1.2 + 0.75 * k
    fig, ax = plt.subplots(figsize=(side + 0.8, side))
    im = ax.imshow(pct, cmap="Blues", vmin=0, vmax=100)
    for i in range(k):
        for j in range(k):
            ax.text(
                j,
                i,
                f"{pct[i, j]:.1f}\n{int(cm[i, j])}",
                ha="center",
                va="center",
                fontsize=7,
                color="white" if pct[i, j] > 50 else "black",
            )
    ax.set_xticks(range(k), class_names, rotation=45, ha="right", fontsize=8)
    ax.set_yticks(range(k), class_names, fontsize=8)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true class")
    acc = float(cm.trace() / cm.sum()) if float(cm.sum()) else float("nan")
    ax.set_title(f"{title} (% of row; accuracy {acc:.1%})", fontsize=9)
    fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
    fig.tight_layout()
    return fig


def spectrogram_grid_figure(
    spectrograms: np.ndarray,
    rows: list[str],
    freqs_hz: np.ndarray,
    frame_s: float,
    title: str,
) -> plt.Figure:
    """Example log spectrograms, one row per class.

    Args:
        spectrograms: (R, E, F, M) log magnitudes: E examples of each of R classes (NaN:
            no example).
        rows: R row labels (class names).
        freqs_hz: (F,) bin frequencies.
        frame_s: time between frames, seconds.
        title: the figure's title (e.g. the channel shown).
    """
    r, e = spectrograms.shape[:2]
    fig, axes = plt.subplots(r, e, figsize=(1.6 * e + 0.6, 1.3 * r + 0.6), squeeze=False)
    finite = spectrograms[np.isfinite(spectrograms)]
    lo, hi = np.percentile(finite, [2, 98]) if finite.size else (0.0, 1.0)
    extent = (0.0, frame_s * spectrograms.shape[3], float(freqs_hz[0]), float(freqs_hz[-1]))
    for i in range(r):
        for j in range(e):
            ax = axes[i, j]
            ax.set_xticks([])
            ax.set_yticks([])
            if np.isfinite(spectrograms[i, j]).any():
                ax.imshow(spectrograms[i, j], origin="lower", aspect="auto", extent=extent,
                          vmin=lo, vmax=hi, cmap="magma")  # fmt: skip
            if j == 0:
                ax.set_ylabel(rows[i], fontsize=7)
    axes[-1, 0].set_xlabel(f"{extent[1]:.2g} s, 0-{extent[3]:.0f} Hz", fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


#: colours of terrain classes in overlays (RGB in [0, 1]); classes beyond wrap around
CLASS_COLOURS = np.array(
    [
        [0.20, 0.70, 0.20],
        [0.85, 0.60, 0.20],
        [0.45, 0.45, 0.50],
        [0.80, 0.80, 0.75],
        [0.60, 0.35, 0.15],
        [0.90, 0.85, 0.40],
        [0.30, 0.50, 0.90],
        [0.80, 0.30, 0.60],
    ]
)


def class_overlay(rgb: np.ndarray, classes: np.ndarray, alpha: float = 0.5) -> np.ndarray:
    """(H, W, 3) float image: ``rgb`` (uint8) blended with the colour of each pixel's class
    ((H, W) int; -1 leaves the pixel as it is)."""
    img = np.asarray(rgb, dtype=np.float64) / 255.0
    c = np.asarray(classes)
    known = c >= 0
    colours = CLASS_COLOURS[np.where(known, c, 0) % len(CLASS_COLOURS)]
    out = img.copy()
    out[known] = (1 - alpha) * img[known] + alpha * colours[known]
    return out


def terrain_frame_figure(
    rgb: np.ndarray,
    probs: np.ndarray,
    cost: np.ndarray,
    classes: list[str] | tuple[str, ...],
    truth_class: np.ndarray | None = None,
    ground: np.ndarray | None = None,
    cost_range: tuple[float, float] | None = None,
    cost_unit: str = "",
    title: str = "",
    show_classes: bool = True,
) -> plt.Figure:
    """A frame, the predicted classes and cost over it, and the truth classes beside them.

    Args:
        rgb: (H, W, 3) uint8 frame.
        probs: (K, H, W) class probabilities; cost: (H, W) predicted cost.
        classes: K class names (the legend).
        truth_class: (H, W) int class ids of the ground under each pixel (-1: unknown), or None.
        ground: (H, W) bool, the pixels that see ground (others are not drawn over); None: all.
        cost_range: colour scale of the cost; None: its 2nd-98th percentiles over ground.
        cost_unit: the cost's unit (colour bar label).
        title: figure title.
        show_classes: draw the predicted-class panel (False for a model without class labels).
    """
    ground = np.ones(cost.shape, bool) if ground is None else np.asarray(ground, bool)
    pred = np.where(ground, np.asarray(probs).argmax(0), -1)
    panels = [("frame", np.asarray(rgb))]
    if show_classes:
        panels.append(("predicted class", class_overlay(rgb, pred)))
    if truth_class is not None:
        panels.append(("true class", class_overlay(rgb, np.where(ground, truth_class, -1))))
    n = len(panels) + 1
    fig, axes = plt.subplots(1, n, figsize=(3.2 * n, 2.9))
    for ax, (name, img) in zip(axes, panels):
        ax.imshow(img)
        ax.set_title(name, fontsize=9)
    values = np.where(ground, cost, np.nan)
    if cost_range is None:
        finite = values[np.isfinite(values)]
        cost_range = (
            (float(np.percentile(finite, 2)), float(np.percentile(finite, 98)))
            if finite.size
            else (0.0, 1.0)
        )
    ax = axes[-1]
    ax.imshow(np.asarray(rgb))
    im = ax.imshow(values, cmap="inferno", vmin=cost_range[0], vmax=cost_range[1], alpha=0.65)
    ax.set_title("predicted cost", fontsize=9)
    fig.colorbar(im, ax=ax, fraction=0.035, pad=0.02, label=cost_unit)
    for ax in axes:
        ax.set_xticks([])
        ax.set_yticks([])
    if show_classes or truth_class is not None:
        handles = [
            plt.Rectangle((0, 0), 1, 1, color=CLASS_COLOURS[i % len(CLASS_COLOURS)])
            for i in range(len(classes))
        ]
        fig.legend(handles, list(classes), loc="lower center", ncol=len(classes), fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    return fig


def cost_scatter_figure(
    pred: np.ndarray, target: np.ndarray, unit: str = "", title: str = ""
) -> plt.Figure:
    """Predicted against measured cost of (N,) patches, with the identity line and RMSE."""
    pred, target = np.asarray(pred, float), np.asarray(target, float)
    fig, ax = plt.subplots(figsize=(4.2, 4.0))
    ax.scatter(target, pred, s=4, alpha=0.4)
    hi = float(np.nanpercentile(np.concatenate([pred, target]), 99.5)) if pred.size else 1.0
    ax.plot([0, hi], [0, hi], "k:", lw=1)
    rmse = float(np.sqrt(np.mean((pred - target) ** 2))) if pred.size else float("nan")
    ax.set_xlim(0, hi)
    ax.set_ylim(0, hi)
    ax.set_xlabel(f"measured cost ({unit})" if unit else "measured cost")
    ax.set_ylabel("predicted cost")
    ax.set_title(f"{title}: RMSE {rmse:.3g}" if title else f"RMSE {rmse:.3g}", fontsize=9)
    fig.tight_layout()
    return fig
