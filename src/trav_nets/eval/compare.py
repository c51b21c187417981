"""The Manta thesis's Table 5: classifiers on the six patch statistics, next to the trained model.

scikit-learn is optional (a dev dependency): without it only the torch rows are filled.
Training statistics are subsampled to ``max_train`` patches (the Manta thesis trained on 5000)
because kernel SVCs scale quadratically. The methods keep the thesis's settings (section 4:
3 neighbours, C = 0.01 / 1 / 100, the library defaults otherwise); ``scaling="standard"``
standardises the statistics for every method, ``scaling="none"`` feeds them raw, as the
thesis's script did. :func:`cross_validate_statistics` is the thesis's other protocol:
random folds of one data set (here: over runs, ignoring worlds).
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
import scipy.stats
import torch

from trav_nets.baselines import LogisticRegression as TorchLogReg
from trav_nets.eval.metrics import binary_metrics

log = logging.getLogger(__name__)


SCALINGS = ("standard", "none")


def sklearn_methods(seed: int = 0, scaling: str = "standard") -> dict[str, Any]:
    """The Manta thesis's classifiers (Table 5) as scikit-learn pipelines; {} without scikit-learn.

    Args:
        seed: random_state of the methods that have one.
        scaling: "standard" (a StandardScaler first) or "none" (the raw statistics).
    """
    if scaling not in SCALINGS:
        raise ValueError(f"compare_scaling={scaling!r}: expected one of {list(SCALINGS)}")
    try:  # deferred: scikit-learn is an optional (dev) dependency
        from sklearn.dummy import DummyClassifier
        from sklearn.linear_model import LogisticRegression
        from sklearn.naive_bayes import GaussianNB
        from sklearn.neighbors import KNeighborsClassifier
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler
        from sklearn.svm import SVC, LinearSVC
    except ImportError:
        return {}

    def pipe(m: Any) -> Any:
        return make_pipeline(StandardScaler(), m) if scaling == "standard" else m

    return {
        "KNeighborsClassifier(n_neighbors=3)": pipe(KNeighborsClassifier(n_neighbors=3)),
        "SVC(C=0.01)": pipe(SVC(C=0.01, random_state=seed)),
        "SVC(C=1)": pipe(SVC(C=1.0, random_state=seed)),
        "SVC(C=100)": pipe(SVC(C=100.0, random_state=seed)),
        "LinearSVC(C=1.0)": pipe(LinearSVC(C=1.0, random_state=seed)),
        "LogisticRegression(C=1.0) [sklearn]": pipe(LogisticRegression(C=1.0, max_iter=1000)),
        "GaussianNB()": pipe(GaussianNB()),
        "DummyClassifier(most_frequent)": DummyClassifier(strategy="most_frequent"),
        "DummyClassifier(stratified)": DummyClassifier(strategy="stratified", random_state=seed),
    }


def _scores(model: Any, X: np.ndarray) -> np.ndarray:
    if hasattr(model, "predict_proba"):
        try:
            return model.predict_proba(X)[:, -1]
        except AttributeError:
            pass
    return model.decision_function(X)


def _fit_score(model: Any, X_train, y_train, X_test, y_test) -> dict[str, float]:
    """AUC, accuracy and balanced accuracy of ``model`` fitted on the training part."""
    model.fit(X_train, y_train)
    if isinstance(model, TorchLogReg):
        s = np.asarray(model.predict_proba(X_test))[:, 1]
    else:
        s = np.asarray(_scores(model, X_test), dtype=np.float64)
    pred = np.asarray(model.predict(X_test))
    y = torch.as_tensor(y_test).long()
    # ranks keep the AUC of any score (decision functions too) without float32 saturation
    ranks = torch.as_tensor(scipy.stats.rankdata(s) / len(s), dtype=torch.float64)
    auc = binary_metrics(ranks, y)["auc"]
    yt, yp = y_test.astype(int), pred.astype(int)
    acc = float((yp == yt).mean())
    bacc = float(np.mean([(yp[yt == c] == c).mean() for c in (0, 1) if (yt == c).any()]))
    return {"auc": auc, "acc": acc, "bacc": bacc}


def _methods(seed: int, scaling: str) -> dict[str, Any]:
    methods: dict[str, Any] = {"LogisticRegression [trav_nets.baselines]": TorchLogReg(l2=1e-4)}
    methods.update(sklearn_methods(seed, scaling))
    return methods


def _subsample(X: np.ndarray, y: np.ndarray, n: int, rng: np.random.Generator):
    if len(y) <= n:
        return X, y
    keep = rng.choice(len(y), n, replace=False)
    return X[keep], y[keep]


def compare_on_statistics(
    X_train: np.ndarray,
    y_train: np.ndarray,
    X_test: np.ndarray,
    y_test: np.ndarray,
    max_train: int = 5000,
    seed: int = 0,
    scaling: str = "standard",
) -> dict[str, dict[str, float]]:
    """AUC and accuracy of every Table 5 method trained on (X_train, y_train) (N, 6).

    Accuracy and balanced accuracy (mean of the per-class recalls) use each method's own
    decision (``predict``); AUC its score (probability or decision function).
    """
    rng = np.random.default_rng(seed)
    X_train, y_train = _subsample(X_train, y_train, max_train, rng)
    rows: dict[str, dict[str, float]] = {}
    for name, model in _methods(seed, scaling).items():
        rows[name] = _fit_score(model, X_train, y_train, X_test, y_test)
        log.info("%-40s AUC %.3f  accuracy %.3f", name, rows[name]["auc"], rows[name]["acc"])
    return rows


def stratified_folds(y: np.ndarray, folds: int, seed: int) -> np.ndarray:
    """(N,) fold index per sample: each class shuffled and dealt round the folds."""
    if folds < 2:
        raise ValueError(f"compare_cv_folds={folds}: cross-validation needs at least 2 folds")
    y = np.asarray(y).astype(int)
    rng = np.random.default_rng(seed)
    fold = np.empty(len(y), dtype=np.int64)
    for c in np.unique(y):
        idx = np.flatnonzero(y == c)
        if len(idx) < folds:
            raise ValueError(f"compare_cv_folds={folds}: class {c} has only {len(idx)} samples")
        fold[rng.permutation(idx)] = np.arange(len(idx)) % folds
    return fold


def cross_validate_statistics(
    X: np.ndarray,
    y: np.ndarray,
    folds: int = 5,
    max_train: int = 5000,
    seed: int = 0,
    scaling: str = "standard",
) -> dict[str, dict[str, float]]:
    """The thesis's cross-validation: every Table 5 method on ``folds`` random stratified
    folds of one data set (samples, not worlds), trained on the other folds (subsampled to
    ``max_train``). Rows hold the mean over folds and ``<metric>_std`` (population std)."""
    fold = stratified_folds(y, folds, seed)
    rng = np.random.default_rng(seed)
    per: dict[str, list[dict[str, float]]] = {}
    for k in range(folds):
        test = fold == k
        X_tr, y_tr = _subsample(X[~test], y[~test], max_train, rng)
        for name, model in _methods(seed, scaling).items():
            per.setdefault(name, []).append(_fit_score(model, X_tr, y_tr, X[test], y[test]))
    rows = {}
    for name, scores in per.items():
        rows[name] = {}
        for m in ("auc", "acc", "bacc"):
            v = np.array([s[m] for s in scores])
            rows[name][m] = float(v.mean())
            rows[name][f"{m}_std"] = float(v.std())
    return rows


def table_markdown(rows: dict[str, dict[str, float]], title: str) -> str:
    """Markdown table METHOD | AUC | ACCURACY (the Manta thesis's Table 5 layout) | balanced accuracy."""
    lines = [
        f"### {title}",
        "",
        "| method | AUC | accuracy | balanced accuracy |",
        "|---|---|---|---|",
    ]
    for name, r in rows.items():
        cells = [
            f"{r.get(m, float('nan')):.3f}" + (f" ± {r[m + '_std']:.3f}" if m + "_std" in r else "")
            for m in ("auc", "acc", "bacc")
        ]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
