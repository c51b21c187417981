"""Sarvadevabhatla's classifiers (eq. 6-8: one-vs-all AdaBoost over all K classes) and their fusion
(eq. 9-14: product and prior fusion; eq. 15: the re-training weights).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from trav_nets.baselines.adaboost import AdaBoost

# ---------------------------------------------------------------------- fusion (eq. 9-15)


def product_fusion(p_vis: torch.Tensor, p_acc: torch.Tensor) -> torch.Tensor:
    """Eq. 9: ``P(w_i | x) ∝ P_vis(w_i | x) P_acc(w_i | x)``, normalised over the classes.

    Args:
        p_vis, p_acc: (N, K) class probabilities of the two classifiers.

    Returns:
        (N, K) float64 probabilities (a row whose product is 0 everywhere is uniform).
    """
    p_vis, p_acc = _check_probs(p_vis, "p_vis"), _check_probs(p_acc, "p_acc")
    if p_vis.shape != p_acc.shape:
        raise ValueError(
            f"product_fusion: p_vis {tuple(p_vis.shape)} and p_acc {tuple(p_acc.shape)} differ"
        )
    return _normalise_rows(p_vis * p_acc)


def prior_matrix(cm: torch.Tensor) -> torch.Tensor:
    """Eq. 13-14: ``A[i, j] = P(true_i | est_j) = m_ij / sum_k m_kj`` of (K, K) confusion
    counts (rows = true class, columns = estimate); a never-predicted class's column is
    the identity (the estimate is taken at its word)."""
    cm = torch.as_tensor(cm, dtype=torch.float64)
    if cm.ndim != 2 or cm.shape[0] != cm.shape[1]:
        raise ValueError(f"prior_matrix: cm must be (K, K) counts, got shape {tuple(cm.shape)}")
    col = cm.sum(0, keepdim=True)
    eye = torch.eye(cm.shape[0], dtype=torch.float64)
    return torch.where(col > 0, cm / col.clamp_min(1e-300), eye)


def prior_fusion(
    p_vis: torch.Tensor,
    p_acc: torch.Tensor,
    cm_vis: torch.Tensor,
    cm_acc: torch.Tensor,
    weights: tuple[float, float] = (0.5, 0.5),
) -> torch.Tensor:
    """Eq. 10-14: ``P(true_i | x) ∝ sum_m P(m) sum_j P(true_i | est_j, m) P(est_j | m, x)``.

    Args:
        p_vis, p_acc: (N, K) probabilities of the two classifiers (term B of eq. 12).
        cm_vis, cm_acc: (K, K) confusion counts of each (rows = true class).
        weights: ``P(m | x)`` of the visual and accelerometric modality (the paper: 1/2).

    Returns:
        (N, K) float64 posterior, normalised over the classes.
    """
    p_vis, p_acc = _check_probs(p_vis, "p_vis"), _check_probs(p_acc, "p_acc")
    post = weights[0] * p_vis @ prior_matrix(cm_vis).T + weights[1] * p_acc @ prior_matrix(cm_acc).T
    return _normalise_rows(post)


def retrain_weights(
    n_old: int, n_retrain: int, alpha: float = 1.0, old_factor: float = 0.01
) -> torch.Tensor:
    """Eq. 15: (n_old + n_retrain,) float64 sample weights, ``old_factor * alpha`` for
    D^old (first) and ``alpha`` for D^re-train (after it); the paper: old_factor = 1/100."""
    if not alpha > 0 or not old_factor >= 0:
        raise ValueError(
            f"retrain_weights: alpha={alpha} must be > 0 and old_factor={old_factor} >= 0"
        )
    return torch.cat(
        [
            torch.full((int(n_old),), alpha * old_factor, dtype=torch.float64),
            torch.full((int(n_retrain),), float(alpha), dtype=torch.float64),
        ]
    )


def _check_probs(p: torch.Tensor, name: str) -> torch.Tensor:
    p = torch.as_tensor(p, dtype=torch.float64)
    if p.ndim != 2:
        raise ValueError(f"{name}: expected (N, K) probabilities, got shape {tuple(p.shape)}")
    return p


def _normalise_rows(p: torch.Tensor) -> torch.Tensor:
    s = p.sum(1, keepdim=True)
    uniform = torch.full_like(p, 1.0 / max(p.shape[1], 1))
    return torch.where(s > 0, p / s.clamp_min(1e-300), uniform)


# ---------------------------------------------------------------------- classifiers


@dataclass
class Classifier:
    """A fitted one-vs-all AdaBoost whose probabilities cover all K classes."""

    model: AdaBoost | None
    k: int
    only: int | None = None  # the single class of a one-class training set

    def proba(self, x: torch.Tensor) -> torch.Tensor:
        """(N, K) float64 probabilities (classes absent from training get 0)."""
        out = torch.zeros(x.shape[0], self.k, dtype=torch.float64)
        if self.model is None:
            out[:, self.only] = 1.0
            return out
        if x.shape[0]:
            cls = torch.as_tensor(np.asarray(self.model.classes_), dtype=torch.int64)
            out[:, cls] = torch.as_tensor(self.model.predict_proba(x), dtype=torch.float64)
        return out


def fit_classifier(
    x: torch.Tensor,
    y: torch.Tensor,
    k: int,
    n_rounds: int = 100,
    softmax_k: float = 5.0,
    sample_weight: torch.Tensor | None = None,
) -> Classifier:
    """Sarvadevabhatla's one-vs-all AdaBoost (eq. 6-8) on (N, D) features and (N,) class ids in
    [0, K); a one-class training set gives a classifier that always says that class."""
    y = torch.as_tensor(y, dtype=torch.int64)
    if y.numel() == 0:
        raise ValueError("fit_classifier: no training samples")
    present = torch.unique(y)
    if present.numel() < 2:
        return Classifier(None, k, int(present[0]))
    model = AdaBoost(n_rounds=n_rounds, scheme="one_vs_all", softmax_k=softmax_k)
    model.fit(x, y, sample_weight=sample_weight)
    return Classifier(model, k)
