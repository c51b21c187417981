"""Seed 004's Table 5: classifiers on the six patch statistics, next to the trained model.

scikit-learn is optional (a dev dependency): without it only the torch rows are filled.
Training statistics are subsampled to ``max_train`` patches (seed 004 trained on 5000)
because kernel SVCs scale quadratically; features are standardised for every method.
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


def sklearn_methods(seed: int = 0) -> dict[str, Any]:
    """Seed 004's classifiers (Table 5) as scikit-learn pipelines; {} without scikit-learn."""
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
        return make_pipeline(StandardScaler(), m)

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


def compare_on_statistics(
    X_train: np.ndarray,
    y_train: np.ndarray,
    X_test: np.ndarray,
    y_test: np.ndarray,
    max_train: int = 5000,
    seed: int = 0,
) -> dict[str, dict[str, float]]:
    """AUC and accuracy of every Table 5 method trained on (X_train, y_train) (N, 6).

    Accuracy and balanced accuracy (mean of the per-class recalls) use each method's own
    decision (``predict``); AUC its score (probability or decision function).
    """
    rng = np.random.default_rng(seed)
    if len(y_train) > max_train:
        keep = rng.choice(len(y_train), max_train, replace=False)
        X_train, y_train = X_train[keep], y_train[keep]
    rows: dict[str, dict[str, float]] = {}
    methods: dict[str, Any] = {"LogisticRegression [trav_nets.baselines]": TorchLogReg(l2=1e-4)}
    methods.update(sklearn_methods(seed))
    for name, model in methods.items():
        model.fit(X_train, y_train)
        if isinstance(model, TorchLogReg):
            s = np.asarray(model.predict_proba(X_test))[:, 1]
            pred = np.asarray(model.predict(X_test))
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
        rows[name] = {"auc": auc, "acc": acc, "bacc": bacc}
        log.info("%-40s AUC %.3f  accuracy %.3f", name, auc, acc)
    return rows


def table_markdown(rows: dict[str, dict[str, float]], title: str) -> str:
    """Markdown table METHOD | AUC | ACCURACY (seed 004's Table 5 layout) | balanced accuracy."""
    lines = [
        f"### {title}",
        "",
        "| method | AUC | accuracy | balanced accuracy |",
        "|---|---|---|---|",
    ]
    for name, r in rows.items():
        lines.append(
            f"| {name} | {r['auc']:.3f} | {r['acc']:.3f} | {r.get('bacc', float('nan')):.3f} |"
        )
    return "\n".join(lines) + "\n"
