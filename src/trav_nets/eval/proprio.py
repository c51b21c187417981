"""The proprio family's evaluation: accuracy, per-class figures and Sarvadevabhatla's confusion matrix.

:func:`evaluate_proprio` is what ``evaluate.py`` runs for a proprio model (registered in
:data:`trav_nets.eval.EVALUATIONS`). On the test split of the set-up data module it
computes, for the model (an eager or exported predictor: (N, C, T) windows -> (N, K)
probabilities):

- accuracy, balanced accuracy, macro F1, macro one-vs-rest AUC, and per class precision,
  recall, F1 and support (:func:`trav_nets.eval.metrics.multiclass_metrics`);
- the confusion matrix in Sarvadevabhatla's form (Tables 3-4): rows = true class, in percent of the
  row;

and, as a reference row, our scikit-learn ``SVC`` (RBF kernel, ``C=1``, features standardised)
fitted on the training split's Sarvadevabhatla Fourier features of the accelerometer axes. It is
not BorealTC's SVM (a degree-4 polynomial kernel, ``C = 100``, on statistical moments of every
channel: docs/proprioception.md). Without scikit-learn, without those channels or without a
training split the row is left out and the reason is written instead.

Everything goes to ``out``: ``table.md`` / ``table.json`` (per-model figures),
``confusion.md`` (the matrices), ``confusion.png``; the markdown is also printed.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import torch

from trav_nets.atomic import write_json, write_text
from trav_nets.eval.figures import class_confusion_figure
from trav_nets.eval.heightmap import predict_batched
from trav_nets.eval.metrics import confusion_counts, confusion_percent, multiclass_metrics
from trav_nets.features import fourier_features

log = logging.getLogger(__name__)

#: the accelerometer channels whose Fourier features the SVC reference uses (Sarvadevabhatla)
ACCELEROMETER = ("imu.ax", "imu.ay", "imu.az")


def svc_reference(
    train: tuple[torch.Tensor, torch.Tensor],
    test: torch.Tensor,
    channels: Sequence[str],
    max_train: int = 5000,
    seed: int = 0,
) -> tuple[np.ndarray | None, str]:
    """Test predictions of scikit-learn's SVC (RBF, standardised) on Sarvadevabhatla's Fourier
    features of the accelerometer axes, and what was done (or why not).

    Args:
        train: (windows (N, C, T), labels (N,)) of the training split.
        test: (M, C, T) test windows.
        channels: the C channel names.
        max_train: training windows used at most (a stratified-by-chance random subset).
        seed: seed of that subset and of the SVC.

    Returns:
        ((M,) int64 predicted class ids, description) or (None, reason).
    """
    missing = [c for c in ACCELEROMETER if c not in channels]
    if missing:
        return None, f"no SVC reference: the windows lack the accelerometer channels {missing}"
    x, y = train
    if len(y) == 0:
        return None, "no SVC reference: no training split (data.test_all_recordings)"
    if int(torch.as_tensor(y).unique().numel()) < 2:
        return None, "no SVC reference: the training split holds one class"
    try:  # scikit-learn is an optional (dev) dependency
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler
        from sklearn.svm import SVC
    except ImportError:
        return None, "no SVC reference: scikit-learn is not installed"
    idx = [list(channels).index(c) for c in ACCELEROMETER]
    rng = np.random.default_rng(seed)
    keep = np.sort(rng.permutation(len(y))[:max_train]) if len(y) > max_train else slice(None)
    f_train = fourier_features(x[keep][:, idx].double()).numpy()
    f_test = fourier_features(test[:, idx].double()).numpy()
    model = make_pipeline(StandardScaler(), SVC(kernel="rbf", random_state=seed))
    model.fit(f_train, np.asarray(y)[keep])
    n = f_train.shape[0]
    return model.predict(f_test).astype(np.int64), (
        f"SVC (RBF, standardised) on Sarvadevabhatla's Fourier features of {list(ACCELEROMETER)} "
        f"({f_train.shape[1]} features), fitted on {n} training windows"
    )


def _fmt(v: float) -> str:
    return "-" if not np.isfinite(v) else f"{100 * v:.2f}"


def figures_table(rows: Mapping[str, Mapping[str, float]], classes: Sequence[str]) -> str:
    """Markdown: accuracy, balanced accuracy, macro F1 per model, then per-class P/R/F1."""
    lines = ["| model | accuracy % | balanced accuracy % | macro F1 % |", "|---|---|---|---|"]
    for name, m in rows.items():
        lines.append(f"| {name} | {_fmt(m['acc'])} | {_fmt(m['bacc'])} | {_fmt(m['f1'])} |")
    lines += ["", "| model | class | precision % | recall % | F1 % | windows |", "|---|---|---|---|---|---|"]  # fmt: skip
    for name, m in rows.items():
        for c in classes:
            lines.append(
                f"| {name} | {c} | {_fmt(m[f'precision/{c}'])} | {_fmt(m[f'recall/{c}'])} | "
                f"{_fmt(m[f'f1/{c}'])} | {int(m[f'support/{c}'])} |"
            )
    return "\n".join(lines) + "\n"


def confusion_markdown(matrices: Mapping[str, torch.Tensor], classes: Sequence[str]) -> str:
    """Sarvadevabhatla's form (Tables 3-4): a block per model, row = true class, percent of the row."""
    head = "| model | true \\ predicted | " + " | ".join(classes) + " |"
    lines = [head, "|---|---|" + "---|" * len(classes)]
    for name, cm in matrices.items():
        pct = confusion_percent(cm)
        for i, c in enumerate(classes):
            cells = " | ".join("-" if not np.isfinite(v) else f"{v:.2f}" for v in pct[i].tolist())
            lines.append(f"| {name if i == 0 else ''} | {c} | {cells} |")
    return "\n".join(lines) + "\n"


def evaluate_proprio(
    predict: Callable[[torch.Tensor], torch.Tensor],
    datamodule: Any,
    options: Mapping[str, Any],
    out: Path,
    name: str,
    results: dict[str, Any],
    meta: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Figures of ``predict`` on the test split, the SVC reference, tables and figures in
    ``out`` (module docstring). Returns ``results`` with ``test/*`` and ``reference/svc/*``
    figures added.

    Args:
        predict: (N, C, T) float32 windows -> (N, K) probabilities.
        datamodule: the set-up proprio data module (its test split is evaluated).
        options: the evaluate config (``compare``: add the SVC row; ``compare_max_train``;
            ``seed``).
        out: the output folder.
        name: the model's name in the tables.
        results: metrics so far (a checkpoint's own test metrics).
        meta: the predictor's meta.json (None for a checkpoint).
    """
    if datamodule is None:
        raise ValueError(
            "evaluate.py: a proprio model is evaluated on recordings: give recordings_dir= or "
            "the training run's data config"
        )
    classes = list(meta["classes"]) if meta else list(getattr(predict, "classes", []))
    if not classes:
        raise ValueError(f"evaluate.py: {name} names no classes (meta.json 'classes')")
    datamodule.align_classes(classes)
    layout = datamodule.layout()
    test = datamodule.datasets["test"]
    if len(test) == 0:
        raise ValueError(
            f"data.recordings_dir={datamodule.recordings_dir}: the test split is empty"
        )
    p = predict_batched(predict, test.windows)
    k = len(classes)
    figures = {name: multiclass_metrics(p, test.labels, classes)}
    matrices = {name: confusion_counts(p.argmax(1), test.labels, k)}
    results.update({f"test/{key}": v for key, v in figures[name].items()})
    note = "no SVC reference: compare=false"
    if options.get("compare", True):
        train = datamodule.datasets["train"]
        pred, note = svc_reference(
            (train.windows, train.labels),
            test.windows,
            layout["channels"],
            int(options.get("compare_max_train", 5000)),
            int(options.get("seed", 0)),
        )
        if pred is not None:
            onehot = torch.nn.functional.one_hot(torch.from_numpy(pred), k).float()
            figures["SVC (RBF) reference"] = multiclass_metrics(onehot, test.labels, classes)
            matrices["SVC (RBF) reference"] = confusion_counts(
                torch.from_numpy(pred), test.labels, k
            )
            ref = figures["SVC (RBF) reference"]
            results.update({f"reference/svc/{key}": v for key, v in ref.items() if key != "auc"})
    results["reference/svc/note"] = note
    protocol = datamodule.summary().get("protocol")
    text = (
        f"# {name}: terrain classes on the test split ({len(test)} windows, protocol "
        f"{protocol}, {layout['window_samples']} samples at {layout['rate_hz']:g} Hz)\n\n"
        + figures_table(figures, classes)
        + f"\n{note}\n\n## Confusion matrices (rows = true class, % of the row)\n\n"
        + confusion_markdown(matrices, classes)
    )
    print(text)
    write_text(out / "table.md", text)
    write_json(out / "table.json", {"figures": figures, "confusion_counts": {
        n: cm.tolist() for n, cm in matrices.items()}, "classes": classes, "note": note})  # fmt: skip
    write_text(out / "confusion.md", confusion_markdown(matrices, classes))
    fig = class_confusion_figure(matrices[name], classes, f"{name}, test")
    fig.savefig(out / "confusion.png", dpi=120)
    plt.close(fig)
    return results
