"""The proprio family's evaluation: accuracy, per-class figures and Sarvadevabhatla's confusion matrix.

:func:`evaluate_proprio` is what ``evaluate.py`` runs for a proprio model (registered in
:data:`trav_nets.eval.EVALUATIONS`). On the test split of the set-up data module it
computes, for the model (an eager or exported predictor: (N, C, T) windows -> (N, K)
probabilities):

- accuracy, balanced accuracy, macro F1, macro one-vs-rest AUC, and per class precision,
  recall, F1 and support (:func:`trav_nets.eval.metrics.multiclass_metrics`);
- the confusion matrix in Sarvadevabhatla's form (Tables 3-4): rows = true class, in percent of the
  row;

and two reference rows fitted on the training split: our scikit-learn ``SVC`` (RBF kernel,
``C=1``, features standardised) on Sarvadevabhatla's Fourier features of the accelerometer axes
(:func:`svc_reference`), and BorealTC's SVM (a degree-4 polynomial kernel, ``C = 100``, on four
statistical moments of every channel, in an error-correcting output code:
:func:`borealtc_svm_reference`). Without scikit-learn, without the accelerometer channels (the
SVC) or without a training split a row is left out and the reason is written instead.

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
from trav_nets.features import fourier_features, moment_features

log = logging.getLogger(__name__)

#: the accelerometer channels whose Fourier features the SVC reference uses (Sarvadevabhatla)
ACCELEROMETER = ("imu.ax", "imu.ay", "imu.az")


def _reference_inputs(
    train: tuple[torch.Tensor, torch.Tensor], max_train: int, seed: int, what: str
) -> tuple[Any, np.ndarray | None, str]:
    """(subset of the training windows, their labels, "") for a reference row, or
    (None, None, why not); ``max_train`` windows at most (a random subset)."""
    x, y = train
    if len(y) == 0:
        return None, None, f"no {what} reference: no training split (data.test_all_recordings)"
    if int(torch.as_tensor(y).unique().numel()) < 2:
        return None, None, f"no {what} reference: the training split holds one class"
    rng = np.random.default_rng(seed)
    keep = np.sort(rng.permutation(len(y))[:max_train]) if len(y) > max_train else slice(None)
    return keep, np.asarray(y)[keep], ""


def _standardised(model: Any) -> Any:
    """``model`` after a ``StandardScaler`` (scikit-learn, imported by the caller's check)."""
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    return make_pipeline(StandardScaler(), model)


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
    keep, y, why = _reference_inputs(train, max_train, seed, "SVC")
    if keep is None:
        return None, why
    try:  # scikit-learn is an optional (dev) dependency
        from sklearn.svm import SVC
    except ImportError:
        return None, "no SVC reference: scikit-learn is not installed"
    idx = [list(channels).index(c) for c in ACCELEROMETER]
    f_train = fourier_features(train[0][keep][:, idx].double()).numpy()
    f_test = fourier_features(test[:, idx].double()).numpy()
    model = _standardised(SVC(kernel="rbf", random_state=seed))
    model.fit(f_train, y)
    return model.predict(f_test).astype(np.int64), (
        f"SVC (RBF, standardised) on Sarvadevabhatla's Fourier features of {list(ACCELEROMETER)} "
        f"({f_train.shape[1]} features), fitted on {len(y)} training windows"
    )


def borealtc_svm_reference(
    train: tuple[torch.Tensor, torch.Tensor],
    test: torch.Tensor,
    max_train: int = 5000,
    seed: int = 0,
) -> tuple[np.ndarray | None, str]:
    """Test predictions of BorealTC's SVM, and what was done (or why not).

    As BorealTC's ``support_vector_machine`` (``utils/models.py``, with ``cnn_train.py``'s
    settings): the four statistical moments of every channel (:func:`moment_features`),
    standardised, into an error-correcting output code (scikit-learn's
    ``OutputCodeClassifier``, code size 1.5) of SVCs with a polynomial kernel of degree 4,
    ``gamma="auto"`` and ``C = 100``. Ours differs in two ways: the moments are taken on our
    common resampled rate (BorealTC takes the motors' at their own, lower rate), and the code
    book is drawn with ``seed`` (BorealTC's is unseeded).

    Args:
        train: (windows (N, C, T), labels (N,)) of the training split.
        test: (M, C, T) test windows.
        max_train: training windows used at most (a random subset).
        seed: seed of that subset, of the code book and of the SVCs.

    Returns:
        ((M,) int64 predicted class ids, description) or (None, reason).
    """
    keep, y, why = _reference_inputs(train, max_train, seed, "BorealTC SVM")
    if keep is None:
        return None, why
    try:  # scikit-learn is an optional (dev) dependency
        from sklearn.multiclass import OutputCodeClassifier
        from sklearn.svm import SVC
    except ImportError:
        return None, "no BorealTC SVM reference: scikit-learn is not installed"
    f_train = moment_features(train[0][keep].double()).numpy()
    f_test = moment_features(test.double()).numpy()
    svm = SVC(kernel="poly", degree=4, gamma="auto", C=100.0, random_state=seed)
    model = _standardised(OutputCodeClassifier(svm, random_state=seed))
    model.fit(f_train, y)
    return model.predict(f_test).astype(np.int64), (
        f"BorealTC's SVM (4 moments of each of the {test.shape[1]} channels, standardised; "
        f"error-correcting output code of polynomial-kernel SVCs, degree 4, C = 100), fitted on "
        f"{len(y)} training windows"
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


def _references(
    datamodule: Any, test: Any, layout: Mapping[str, Any], options: Mapping[str, Any]
) -> list[tuple[str, str, tuple[np.ndarray | None, str]]]:
    """(row name, results key, (predictions or None, note)) of each reference row: our SVC and
    BorealTC's SVM, fitted on the training split (``compare=false``: none, with that note)."""
    rows = (("SVC (RBF) reference", "svc"), ("BorealTC SVM reference", "borealtc_svm"))
    if not options.get("compare", True):
        off = ("no SVC reference: compare=false", "no BorealTC SVM reference: compare=false")
        return [(*row, (None, why)) for row, why in zip(rows, off, strict=True)]
    train = (datamodule.datasets["train"].windows, datamodule.datasets["train"].labels)
    n, seed = int(options.get("compare_max_train", 5000)), int(options.get("seed", 0))
    return [
        (*rows[0], svc_reference(train, test.windows, layout["channels"], n, seed)),
        (*rows[1], borealtc_svm_reference(train, test.windows, n, seed)),
    ]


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
    notes = []
    for row, key, (pred, note) in _references(datamodule, test, layout, options):
        if pred is not None:
            onehot = torch.nn.functional.one_hot(torch.from_numpy(pred), k).float()
            figures[row] = multiclass_metrics(onehot, test.labels, classes)
            matrices[row] = confusion_counts(torch.from_numpy(pred), test.labels, k)
            results.update(
                {f"reference/{key}/{m}": v for m, v in figures[row].items() if m != "auc"}
            )
        results[f"reference/{key}/note"] = note
        notes.append(note)
    note = "\n".join(notes)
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
