"""Boosted decision stumps: Sarvadevabhatla's one-vs-all scheme (eq. 6-8) and SAMME.

The stump search is exact and vectorised: every feature is sorted once at fit, and in
each round the weights are gathered into that order (classes x features x samples) and
cumulatively summed, so that every (feature, threshold) split is scored at once. Only
thresholds between distinct feature values are considered.

``scheme="one_vs_all"`` (Sarvadevabhatla section 4.1): K discrete AdaBoost classifiers, class i
against the rest (eq. 6), each a weighted vote ``l_i(x) = sum_t a_t h_t(x) / sum_t a_t`` in
[-1, 1]; the label is ``argmax_i l_i`` (eq. 7) and ``P(i | x)`` is the softmax of eq. 8.
The stump of each round minimises the weighted error ``(1 - |L| - |S - L|) / 2`` where
``L`` is the signed weight left of the threshold and ``S`` the total signed weight.

``scheme="samme"`` (Zhu et al. 2009, scikit-learn's ``AdaBoostClassifier``): one K-class
stump per round chosen by weighted Gini impurity, vote weight
``log((1 - err) / err) + log(K - 1)``.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from trav_nets.baselines._threads import (
    input_work,
    intra_op_threads,
    n_elements,
    threads_by_work,
)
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

_TINY = 1e-30


class _StumpEnsemble(nn.Module):
    """(N, D) features -> (N, K) decision values of a table of M stumps.

    Stump m sends ``x[:, feature[m]] <= threshold[m]`` to ``left[m]`` and the rest to
    ``right[m]`` (both (K,) rows); the sum over stumps is divided by ``norm`` (K,).
    """

    def __init__(
        self,
        feature: torch.Tensor,
        threshold: torch.Tensor,
        left: torch.Tensor,
        right: torch.Tensor,
        norm: torch.Tensor,
    ) -> None:
        super().__init__()
        self.register_buffer("feature", feature)
        self.register_buffer("threshold", threshold)
        self.register_buffer("left", left)
        self.register_buffer("right", right)
        self.register_buffer("norm", norm)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        go_left = (x.to(self.threshold.dtype)[:, self.feature] <= self.threshold).to(
            self.left.dtype
        )
        return (go_left @ self.left + (1.0 - go_left) @ self.right) / self.norm


class AdaBoost(BaselineModel):
    """AdaBoost with decision stumps.

    Args:
        n_rounds: boosting rounds (stumps per one-vs-all classifier, or in total for SAMME).
        scheme: ``"one_vs_all"`` (Sarvadevabhatla, eq. 6-8) or ``"samme"``.
        softmax_k: shape parameter k of eq. 8 for ``predict_proba`` in the one-vs-all
            scheme. The paper writes ``exp(-k l)``; we use ``exp(k l)`` with k > 0 so that
            the most probable class is the argmax of eq. 7 (the paper's k is negative).
        learning_rate: shrinkage of every vote weight (1 = plain AdaBoost).

    Attributes after fit:
        classes_: (K,) labels. n_rounds_: rounds actually run per classifier.
        feature_, threshold_, left_, right_, norm_: the stump table used by
        :meth:`decision_function` (see ``_StumpEnsemble``).
    """

    _state_attrs = (
        "classes_",
        "n_features_in_",
        "n_rounds_",
        "feature_",
        "threshold_",
        "left_",
        "right_",
        "norm_",
    )

    def __init__(
        self,
        n_rounds: int = 100,
        scheme: str = "one_vs_all",
        softmax_k: float = 5.0,
        learning_rate: float = 1.0,
    ) -> None:
        if scheme not in ("one_vs_all", "samme"):
            raise ValueError(f"scheme: expected 'one_vs_all' or 'samme', got {scheme!r}")
        if int(n_rounds) < 1:
            raise ValueError(f"n_rounds: expected at least 1, got {n_rounds}")
        check_positive(softmax_k, "softmax_k")
        check_positive(learning_rate, "learning_rate")
        self.n_rounds = int(n_rounds)
        self.scheme = scheme
        self.softmax_k = float(softmax_k)
        self.learning_rate = float(learning_rate)
        self.classes_: np.ndarray | None = None
        self.n_features_in_: int | None = None
        self.n_rounds_: int | None = None
        self.feature_: torch.Tensor | None = None
        self.threshold_: torch.Tensor | None = None
        self.left_: torch.Tensor | None = None
        self.right_: torch.Tensor | None = None
        self.norm_: torch.Tensor | None = None

    def _predict_work(self, X: ArrayLike) -> int:
        """(N, n_stumps): the stump table applied to every sample."""
        if self.feature_ is None or not self.n_features_in_:
            return 0
        return n_elements(X) // self.n_features_in_ * self.feature_.numel()

    # ------------------------------------------------------------------ fitting
    @threads_by_work(input_work)
    def fit(self, X: ArrayLike, y: ArrayLike, sample_weight: ArrayLike | None = None) -> AdaBoost:
        """Fit on (N, D) features and (N,) labels (two classes or more).

        ``sample_weight`` (N,) is the initial boosting distribution; Sarvadevabhatla's re-training
        (eq. 15) passes alpha for re-labelled samples and alpha / 100 for old ones.
        """
        x, _ = as_matrix(X, "X", min_samples=2)
        n, d = x.shape
        codes, classes = encode_labels(y, n, device=x.device)
        w = as_sample_weight(sample_weight, n, device=x.device)
        w = w / w.sum()
        order = x.argsort(dim=0).T.contiguous()  # (D, N)
        flat = order.reshape(-1)
        xs = torch.gather(x.T, 1, order)  # (D, N) sorted values
        # split after sorted position i: valid where the next value differs; the last
        # position puts every sample left (a constant stump), always valid
        valid = torch.ones(d, n, dtype=torch.bool, device=x.device)
        valid[:, :-1] = xs[:, 1:] > xs[:, :-1]
        mid = xs.clone()
        mid[:, :-1] = xs[:, :-1] + 0.5 * (xs[:, 1:] - xs[:, :-1])
        mid[:, :-1] = torch.where(mid[:, :-1] >= xs[:, 1:], xs[:, :-1], mid[:, :-1])
        mid[:, -1] = math.inf
        k = classes.shape[0]
        ctx = (x, codes, w, flat, valid.to(torch.float32), mid, k)
        with intra_op_threads(k * d * n):  # every round: a few passes over (K, D, N)
            fit_rounds = self._fit_one_vs_all if self.scheme == "one_vs_all" else self._fit_samme
            table = fit_rounds(*ctx)
        self.feature_, self.threshold_, self.left_, self.right_, self.norm_ = table
        self.classes_ = classes
        self.n_features_in_ = d
        return self

    def _fit_one_vs_all(
        self,
        x: torch.Tensor,
        codes: torch.Tensor,
        w0: torch.Tensor,
        flat: torch.Tensor,
        valid: torch.Tensor,
        mid: torch.Tensor,
        k: int,
    ) -> tuple[torch.Tensor, ...]:
        n, d = x.shape
        dev = x.device
        # eq. 6: targets +1 for class i, -1 for the rest; one weight vector per classifier
        s = torch.where(codes[None, :] == torch.arange(k, device=dev)[:, None], 1.0, -1.0).to(
            torch.float64
        )
        w = w0.expand(k, -1).clone()  # (K, N)
        active = torch.ones(k, dtype=torch.bool, device=dev)
        rows = torch.arange(k, device=dev)
        feats, thrs, lefts, rights, alphas = [], [], [], [], []
        n_done = 0
        # preallocated (K, D, N) buffers: fresh K * D * N allocations every round cost
        # more than the arithmetic on a small machine
        c = torch.empty(k, d * n, dtype=torch.float32, device=dev)
        score = torch.empty(k, d, n, dtype=torch.float32, device=dev)
        for _ in range(self.n_rounds):
            signed = w * s
            torch.index_select(signed.to(torch.float32), 1, flat, out=c)
            cv = c.view(k, d, n).cumsum_(-1)  # signed weight left of each split
            total = cv[:, :1, -1:].clone()  # (K, 1, 1): the same for every feature
            torch.sub(total, cv, out=score)
            score.abs_().add_(cv.abs_()).mul_(valid)  # = 1 - 2 * weighted error
            f = score.amax(-1).argmax(1)  # (K,)
            pos = score[rows, f].argmax(1)  # (K,)
            thr = mid[f, pos]
            go_left = thr[:, None] >= x[:, f].T  # (K, N)
            left_sum = (signed * go_left).sum(1)
            right_sum = signed.sum(1) - left_sum
            h_left = torch.where(left_sum >= 0, 1.0, -1.0).double()
            h_right = torch.where(right_sum >= 0, 1.0, -1.0).double()
            h = torch.where(go_left, h_left[:, None], h_right[:, None])
            err = (w * (h != s)).sum(1) / w.sum(1)
            useless = err >= 0.5 - 1e-12
            err = err.clamp(1e-10, 0.5)
            alpha = self.learning_rate * 0.5 * torch.log((1 - err) / err)
            alpha = torch.where(active & ~useless, alpha, torch.zeros_like(alpha))
            feats.append(f)
            thrs.append(thr)
            lefts.append(alpha * h_left)
            rights.append(alpha * h_right)
            alphas.append(alpha)
            n_done += 1
            w = w * torch.exp(-alpha[:, None] * s * h)
            w = w / w.sum(1, keepdim=True).clamp_min(_TINY)
            # a perfect or useless stump ends that classifier
            active &= ~useless & (err > 1e-10)
            if not bool(active.any()):
                break
        self.n_rounds_ = n_done
        t = len(feats)
        feature = torch.stack(feats, 1).reshape(-1)  # (K * T,), class-major
        threshold = torch.stack(thrs, 1).reshape(-1)
        eye = torch.eye(k, dtype=torch.float64, device=dev)
        onehot = eye.repeat_interleave(t, dim=0)  # (K * T, K)
        left = torch.stack(lefts, 1).reshape(-1, 1) * onehot
        right = torch.stack(rights, 1).reshape(-1, 1) * onehot
        norm = torch.stack(alphas, 1).sum(1)
        norm = torch.where(norm > 0, norm, torch.ones_like(norm))
        return feature, threshold, left, right, norm

    def _fit_samme(
        self,
        x: torch.Tensor,
        codes: torch.Tensor,
        w: torch.Tensor,
        flat: torch.Tensor,
        valid: torch.Tensor,
        mid: torch.Tensor,
        k: int,
    ) -> tuple[torch.Tensor, ...]:
        n, d = x.shape
        dev = x.device
        sorted_codes = codes[flat].view(d, n)
        class_mask = (sorted_codes[None] == torch.arange(k, device=dev)[:, None, None]).to(
            torch.float32
        )
        feats, thrs, lefts, rights, alphas = [], [], [], [], []
        for rnd in range(self.n_rounds):
            ws = w.to(torch.float32)[flat].view(1, d, n)
            left_c = (class_mask * ws).cumsum_(-1)  # (K, D, N) class weight left of split
            total_c = left_c[:, :, -1:]
            right_c = total_c - left_c
            left_w = left_c.sum(0)
            right_w = total_c.sum(0) - left_w
            # weighted Gini: impurity = W - sum_c L_c^2 / W_L - sum_c R_c^2 / W_R
            score = (left_c * left_c).sum(0) / left_w.clamp_min(_TINY)
            score += (right_c * right_c).sum(0) / right_w.clamp_min(_TINY)
            score.mul_(valid)
            f = int(score.amax(-1).argmax())
            pos = int(score[f].argmax())
            lc = int(left_c[:, f, pos].argmax())
            rc = int(right_c[:, f, pos].argmax())
            thr = mid[f, pos]
            h = torch.where(x[:, f] <= thr, lc, rc)
            wrong = (h != codes).to(w.dtype)
            err = float((w * wrong).sum() / w.sum())
            if err <= 0:  # a perfect stump: keep it with unit weight and stop
                alpha = 1.0
            elif err >= 1 - 1 / k:
                if rnd == 0:
                    raise ValueError("AdaBoost: the first stump is no better than chance")
                break
            else:
                alpha = self.learning_rate * (math.log((1 - err) / err) + math.log(k - 1))
            feats.append(f)
            thrs.append(thr)
            lefts.append((alpha, lc))
            rights.append((alpha, rc))
            alphas.append(alpha)
            if err <= 0:
                break
            w = w * torch.exp(alpha * wrong * (w > 0))
            w = w / w.sum()
        self.n_rounds_ = len(feats)

        # votes in scikit-learn's symmetric coding: +a for the chosen class, -a/(K-1) others
        def table(votes: list[tuple[float, int]]) -> torch.Tensor:
            a = torch.tensor([v[0] for v in votes], dtype=torch.float64, device=dev)
            cls = torch.tensor([v[1] for v in votes], dtype=torch.int64, device=dev)
            onehot = torch.nn.functional.one_hot(cls, k).to(torch.float64)
            return a[:, None] * (onehot * (k / (k - 1)) - 1 / (k - 1))

        feature = torch.tensor(feats, dtype=torch.int64, device=dev)
        threshold = torch.stack(thrs)
        norm = torch.full((k,), float(sum(alphas)), dtype=torch.float64, device=dev)
        return feature, threshold, table(lefts), table(rights), norm

    # --------------------------------------------------------------- prediction
    def _ensemble(self, dtype: torch.dtype, device: torch.device | str) -> _StumpEnsemble:
        return _StumpEnsemble(
            self.feature_.to(device),
            self.threshold_.to(device),
            self.left_.to(device=device, dtype=dtype),
            self.right_.to(device=device, dtype=dtype),
            self.norm_.to(device=device, dtype=dtype),
        )

    def _decision(self, X: ArrayLike) -> tuple[torch.Tensor, object]:
        check_fitted(self, "feature_")
        x, kind = as_matrix(X, "X", n_features=self.n_features_in_)
        with torch.no_grad():
            return self._ensemble(torch.float64, x.device)(x), kind

    @threads_by_work(_predict_work)
    def decision_function(self, X: ArrayLike) -> ArrayLike:
        """(N, K) scores: the confidences ``l_i(x)`` in [-1, 1] (one-vs-all) or
        scikit-learn's SAMME decision values (always one column per class)."""
        z, kind = self._decision(X)
        return kind.wrap(z)

    @threads_by_work(_predict_work)
    def predict_proba(self, X: ArrayLike) -> ArrayLike:
        """(N, K) class probabilities: eq. 8 (one-vs-all) or scikit-learn's SAMME rule."""
        z, kind = self._decision(X)
        k = z.shape[1]
        logits = z * self.softmax_k if self.scheme == "one_vs_all" else z / max(k - 1, 1)
        return kind.wrap(torch.softmax(logits, dim=1))

    @threads_by_work(_predict_work)
    def predict(self, X: ArrayLike) -> ArrayLike:
        """(N,) labels by eq. 7 (argmax of the decision values)."""
        z, kind = self._decision(X)
        return decode_labels(z.argmax(1), self.classes_, kind)

    def to_module(self) -> nn.Module:
        """Eager decision function: (N, D) -> (N, K) float64 as :meth:`decision_function`
        (the stump table in float64, so features compare with the fitted thresholds
        exactly); scripts with TorchScript and exports with ``torch.export``."""
        check_fitted(self, "feature_")
        return self._ensemble(torch.float64, "cpu")

    def to_torchscript(self, dtype: torch.dtype = torch.float32) -> torch.jit.ScriptModule:
        """Scripted decision function: (N, D) -> (N, K) as :meth:`decision_function`."""
        check_fitted(self, "feature_")
        ens = self._ensemble(dtype, "cpu")
        ens.threshold = ens.threshold.to(dtype)
        return self._script(ens)
