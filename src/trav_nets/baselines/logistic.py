"""L2-penalised logistic regression fitted with L-BFGS (binary and multinomial).

Used by the heightmap six-statistics baseline (the Manta thesis, Table 5) and as a generic
linear probe. Objective (weights ``s_i``, ``S = sum_i s_i``)::

    J(w, b) = (1/S) sum_i s_i * logloss(y_i, x_i w + b) + (l2/2) ||w||^2

The intercept is not penalised. This is scikit-learn's ``LogisticRegression(C=...)`` with
``C = 1 / (l2 * S)``; with ``standardize=True`` the penalty acts on standardised inputs,
so compare with scikit-learn on ``standardize=False`` or on pre-standardised data.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.optimize
import torch
from torch import nn

from trav_nets.baselines._threads import input_work, threads_by_work
from trav_nets.baselines._validation import (
    ArrayLike,
    as_matrix,
    as_sample_weight,
    check_fitted,
    check_positive,
    decode_labels,
    encode_labels,
)
from trav_nets.baselines.io import BaselineModel


class _LinearProbability(nn.Module):
    """(N, D) features -> (N,) P(class 1) (binary) or (N, K) class probabilities."""

    def __init__(self, coef: torch.Tensor, intercept: torch.Tensor, binary: bool) -> None:
        super().__init__()
        self.register_buffer("coef", coef)  # (K', D)
        self.register_buffer("intercept", intercept)  # (K',)
        self.binary = binary

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        z = x.to(self.coef.dtype) @ self.coef.T + self.intercept
        if self.binary:
            return torch.sigmoid(z[:, 0])
        return torch.softmax(z, dim=1)


class LogisticRegression(BaselineModel):
    """Logistic regression with an L2 penalty, solved by L-BFGS in float64.

    Args:
        l2: penalty strength on the (standardised, if ``standardize``) coefficients.
        standardize: standardise inputs (mean 0, std 1 per feature) before fitting; the
            statistics are stored inside the model and ``coef_`` is reported in the
            original input units.
        max_iter: L-BFGS iterations at most.
        tol: L-BFGS gradient tolerance (infinity norm).

    Attributes after fit:
        coef_: (1, D) for two classes, (K, D) otherwise; original input units.
        intercept_: (1,) or (K,).
        classes_: (K,) sorted class labels.
        n_iter_: L-BFGS iterations used.
    """

    _state_attrs = (
        "coef_",
        "intercept_",
        "classes_",
        "mean_",
        "scale_",
        "n_features_in_",
        "n_iter_",
    )

    def __init__(
        self, l2: float = 1e-3, standardize: bool = True, max_iter: int = 1000, tol: float = 1e-8
    ) -> None:
        check_positive(l2, "l2", allow_zero=True)
        self.l2 = float(l2)
        self.standardize = bool(standardize)
        self.max_iter = int(max_iter)
        self.tol = float(tol)
        self.coef_: torch.Tensor | None = None
        self.intercept_: torch.Tensor | None = None
        self.classes_: np.ndarray | None = None
        self.mean_: torch.Tensor | None = None
        self.scale_: torch.Tensor | None = None
        self.n_features_in_: int | None = None
        self.n_iter_: int | None = None

    @threads_by_work(input_work)  # (N, D) products per L-BFGS evaluation
    def fit(
        self, X: ArrayLike, y: ArrayLike, sample_weight: ArrayLike | None = None
    ) -> LogisticRegression:
        """Fit on (N, D) features ``X`` and (N,) labels ``y`` (at least two classes)."""
        x, _ = as_matrix(X, "X", dtype=torch.float64, min_samples=2)
        n, d = x.shape
        codes, classes = encode_labels(y, n, device=x.device)
        s = as_sample_weight(sample_weight, n, device=x.device)
        s = s / s.sum()
        if self.standardize:
            mean = (s[:, None] * x).sum(0)
            std = ((s[:, None] * (x - mean) ** 2).sum(0)).sqrt()
            std = torch.where(std > 0, std, torch.ones_like(std))
        else:
            mean = torch.zeros(d, dtype=x.dtype, device=x.device)
            std = torch.ones(d, dtype=x.dtype, device=x.device)
        xs = (x - mean) / std
        k = classes.shape[0]
        binary = k == 2
        kk = 1 if binary else k
        onehot = torch.nn.functional.one_hot(codes, k).to(x.dtype)
        target = codes.to(x.dtype)[:, None] if binary else onehot
        l2 = self.l2

        def fun(theta: np.ndarray) -> tuple[float, np.ndarray]:
            th = torch.from_numpy(theta).to(x.device).view(kk, d + 1)
            w, b = th[:, :d], th[:, d]
            z = xs @ w.T + b  # (N, K')
            if binary:
                loss = (s * (torch.nn.functional.softplus(z[:, 0]) - target[:, 0] * z[:, 0])).sum()
                resid = torch.sigmoid(z) - target
            else:
                lse = torch.logsumexp(z, dim=1)
                loss = (s * (lse - (z * onehot).sum(1))).sum()
                resid = torch.softmax(z, dim=1) - onehot
            loss = loss + 0.5 * l2 * (w * w).sum()
            gw = (s[:, None] * resid).T @ xs + l2 * w
            gb = (s[:, None] * resid).sum(0)
            grad = torch.cat([gw, gb[:, None]], dim=1)
            return float(loss), grad.reshape(-1).cpu().numpy()

        res = scipy.optimize.minimize(
            fun,
            np.zeros(kk * (d + 1)),
            jac=True,
            method="L-BFGS-B",
            options={"maxiter": self.max_iter, "gtol": self.tol, "ftol": 1e-15},
        )
        th = torch.from_numpy(res.x).to(x.device).view(kk, d + 1)
        w_s, b_s = th[:, :d], th[:, d]
        self.coef_ = w_s / std
        self.intercept_ = b_s - (w_s * mean / std).sum(1)
        self.mean_, self.scale_ = mean, std
        self.classes_ = classes
        self.n_features_in_ = d
        self.n_iter_ = int(res.nit)
        return self

    def _decision(self, X: ArrayLike) -> tuple[torch.Tensor, Any]:
        check_fitted(self, "coef_")
        x, kind = as_matrix(X, "X", dtype=torch.float64, n_features=self.n_features_in_)
        coef = self.coef_.to(x.device)
        return x @ coef.T + self.intercept_.to(x.device), kind

    @threads_by_work(input_work)
    def decision_function(self, X: ArrayLike) -> ArrayLike:
        """(N,) logit of the second class (binary) or (N, K) class scores."""
        z, kind = self._decision(X)
        return kind.wrap(z[:, 0] if z.shape[1] == 1 else z)

    @threads_by_work(input_work)
    def predict_proba(self, X: ArrayLike) -> ArrayLike:
        """(N, K) class probabilities, columns in ``classes_`` order."""
        z, kind = self._decision(X)
        if z.shape[1] == 1:
            p1 = torch.sigmoid(z[:, 0])
            return kind.wrap(torch.stack([1 - p1, p1], dim=1))
        return kind.wrap(torch.softmax(z, dim=1))

    @threads_by_work(input_work)
    def predict(self, X: ArrayLike) -> ArrayLike:
        """(N,) predicted labels."""
        z, kind = self._decision(X)
        codes = (z[:, 0] > 0).long() if z.shape[1] == 1 else z.argmax(1)
        return decode_labels(codes, self.classes_, kind)

    def to_torchscript(self, dtype: torch.dtype = torch.float32) -> torch.jit.ScriptModule:
        """Scripted predictor: (N, D) features -> (N,) P(classes_[1]) for two classes,
        (N, K) class probabilities otherwise."""
        check_fitted(self, "coef_")
        module = _LinearProbability(
            self.coef_.detach().cpu().to(dtype),
            self.intercept_.detach().cpu().to(dtype),
            binary=self.coef_.shape[0] == 1,
        )
        return self._script(module)
