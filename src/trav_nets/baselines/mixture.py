"""Gaussian mixtures by EM and Howard et al. (JPL)'s two-mixture discriminant (section 4.2).

``GaussianMixture`` is a full-covariance mixture fitted by EM (Dempster et al. 1977),
initialised like scikit-learn's default (responsibilities from one k-means run), with
``reg_covar`` added to every covariance diagonal. ``MixtureDiscriminant`` splits training
samples by a traversability proxy into ``T0 = {proxy <= tau0}`` and ``T1 = {proxy > tau1}``,
fits one mixture to each and classifies by the log likelihood ratio
``log p1(v) - log p0(v)`` against a threshold chosen to minimise the training error.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from trav_nets.baselines._threads import n_elements, threads_by_work
from trav_nets.baselines._validation import (
    ArrayLike,
    as_matrix,
    as_sample_weight,
    as_vector,
    check_fitted,
    check_positive,
)
from trav_nets.baselines.io import BaselineModel
from trav_nets.baselines.kmeans import KMeans


def _mixture_work(model: GaussianMixture | MixtureDiscriminant, X: ArrayLike) -> int:
    """(K, N, D): the E-step's triangular solves and the M-step's centred samples."""
    return n_elements(X) * model.k


def _component_log_prob(x: torch.Tensor, means: torch.Tensor, chol: torch.Tensor) -> torch.Tensor:
    """log N(x | mean_k, L_k L_k^T): x (N, D), means (K, D), chol (K, D, D) -> (N, K)."""
    d = x.shape[1]
    diff = (x[None, :, :] - means[:, None, :]).transpose(1, 2)  # (K, D, N)
    z = torch.linalg.solve_triangular(chol, diff, upper=False)
    log_det = 2.0 * torch.log(torch.diagonal(chol, dim1=1, dim2=2)).sum(1)  # (K,)
    return (-0.5 * ((z * z).sum(1) + log_det[:, None] + d * math.log(2 * math.pi))).T


class _MixtureDensity(nn.Module):
    """(N, D) -> (N,) log density of a Gaussian mixture."""

    def __init__(self, log_weights: torch.Tensor, means: torch.Tensor, chol: torch.Tensor) -> None:
        super().__init__()
        self.register_buffer("log_weights", log_weights)
        self.register_buffer("means", means)
        self.register_buffer("chol", chol)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.logsumexp(
            _component_log_prob(x.to(self.means.dtype), self.means, self.chol) + self.log_weights,
            dim=1,
        )


class GaussianMixture(BaselineModel):
    """Full-covariance Gaussian mixture fitted by EM, in float64.

    Args:
        k: components.
        max_iter: EM iterations at most.
        tol: stop when the mean log-likelihood improves by less than this.
        reg_covar: added to the covariance diagonals (keeps them positive definite).
        n_init: EM runs from different k-means seeds; the best is kept.
        seed: random seed of the k-means initialisation.

    Attributes after fit:
        weights_ (k,), means_ (k, D), covariances_ (k, D, D), lower_bound_ (mean
        log-likelihood of the training data), lower_bound_path_ (one value per EM
        iteration of the kept run), n_iter_, converged_.
    """

    _state_attrs = (
        "weights_",
        "means_",
        "covariances_",
        "lower_bound_",
        "n_iter_",
        "converged_",
        "n_features_in_",
    )

    def __init__(
        self,
        k: int = 1,
        max_iter: int = 100,
        tol: float = 1e-3,
        reg_covar: float = 1e-6,
        n_init: int = 1,
        seed: int = 0,
    ) -> None:
        if int(k) < 1:
            raise ValueError(f"k: expected at least one component, got {k}")
        check_positive(tol, "tol", allow_zero=True)
        check_positive(reg_covar, "reg_covar", allow_zero=True)
        self.k = int(k)
        self.max_iter = int(max_iter)
        self.tol = float(tol)
        self.reg_covar = float(reg_covar)
        self.n_init = int(n_init)
        self.seed = int(seed)
        self.weights_: torch.Tensor | None = None
        self.means_: torch.Tensor | None = None
        self.covariances_: torch.Tensor | None = None
        self.lower_bound_: float | None = None
        self.lower_bound_path_: list[float] | None = None
        self.n_iter_: int | None = None
        self.converged_: bool | None = None
        self.n_features_in_: int | None = None

    def _m_step(
        self, x: torch.Tensor, s: torch.Tensor, resp: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        r = resp * s[:, None]  # (N, K)
        nk = r.sum(0) + 10 * torch.finfo(x.dtype).eps
        means = (r.T @ x) / nk[:, None]
        diff = x[None, :, :] - means[:, None, :]  # (K, N, D)
        cov = torch.einsum("kn,knd,kne->kde", r.T, diff, diff) / nk[:, None, None]
        cov = cov + self.reg_covar * torch.eye(x.shape[1], dtype=x.dtype, device=x.device)
        return nk / nk.sum(), means, cov

    def _cholesky(self, cov: torch.Tensor) -> torch.Tensor:
        chol, info = torch.linalg.cholesky_ex(cov)
        if bool((info != 0).any()):
            bad = int(torch.nonzero(info)[0, 0])
            raise ValueError(
                f"GaussianMixture: covariance of component {bad} is singular; "
                "increase reg_covar or reduce k (too few distinct samples?)"
            )
        return chol

    def _e_step(
        self,
        x: torch.Tensor,
        s: torch.Tensor,
        weights: torch.Tensor,
        means: torch.Tensor,
        chol: torch.Tensor,
    ) -> tuple[float, torch.Tensor]:
        logp = _component_log_prob(x, means, chol) + torch.log(weights)
        norm = torch.logsumexp(logp, dim=1)
        return float((s * norm).sum() / s.sum()), torch.exp(logp - norm[:, None])

    @threads_by_work(_mixture_work)
    def fit(
        self, X: ArrayLike, y: ArrayLike | None = None, sample_weight: ArrayLike | None = None
    ) -> GaussianMixture:
        """Fit to (N, D) samples; ``y`` is ignored."""

        x, _ = as_matrix(X, "X", dtype=torch.float64, min_samples=max(2, self.k))
        s = as_sample_weight(sample_weight, x.shape[0], device=x.device)
        best = None
        for run in range(self.n_init):
            km = KMeans(self.k, n_init=1, seed=self.seed + run).fit(x, sample_weight=s)
            resp = torch.nn.functional.one_hot(km.labels_, self.k).to(x.dtype)
            weights, means, cov = self._m_step(x, s, resp)
            path: list[float] = []
            converged = False
            for _ in range(self.max_iter):
                lb, resp = self._e_step(x, s, weights, means, self._cholesky(cov))
                path.append(lb)
                weights, means, cov = self._m_step(x, s, resp)
                if len(path) > 1 and abs(path[-1] - path[-2]) < self.tol:
                    converged = True
                    break
            lb, _ = self._e_step(x, s, weights, means, self._cholesky(cov))
            path.append(lb)
            if best is None or lb > best[0]:
                best = (lb, weights, means, cov, path, converged)
        lb, weights, means, cov, path, converged = best
        self.weights_, self.means_, self.covariances_ = weights, means, cov
        self.lower_bound_, self.lower_bound_path_ = lb, path
        self.n_iter_, self.converged_ = len(path) - 1, converged
        self.n_features_in_ = x.shape[1]
        return self

    def _log_prob(self, X: ArrayLike) -> tuple[torch.Tensor, object]:
        check_fitted(self, "means_")
        x, kind = as_matrix(X, "X", dtype=torch.float64, n_features=self.n_features_in_)
        dev = x.device
        chol = self._cholesky(self.covariances_.to(dev))
        return _component_log_prob(x, self.means_.to(dev), chol) + torch.log(
            self.weights_.to(dev)
        ), kind

    @threads_by_work(_mixture_work)
    def score_samples(self, X: ArrayLike) -> ArrayLike:
        """(N,) log density of each sample."""
        logp, kind = self._log_prob(X)
        return kind.wrap(torch.logsumexp(logp, dim=1))

    @threads_by_work(_mixture_work)
    def score(self, X: ArrayLike, y: ArrayLike | None = None) -> float:
        """Mean log-likelihood per sample."""
        logp, _ = self._log_prob(X)
        return float(torch.logsumexp(logp, dim=1).mean())

    @threads_by_work(_mixture_work)
    def predict_proba(self, X: ArrayLike) -> ArrayLike:
        """(N, k) component responsibilities."""
        logp, kind = self._log_prob(X)
        return kind.wrap(torch.softmax(logp, dim=1))

    @threads_by_work(_mixture_work)
    def predict(self, X: ArrayLike) -> ArrayLike:
        """(N,) most responsible component."""
        logp, kind = self._log_prob(X)
        return kind.wrap(logp.argmax(1))

    def _density(self, dtype: torch.dtype) -> _MixtureDensity:
        chol = self._cholesky(self.covariances_.cpu())
        return _MixtureDensity(
            torch.log(self.weights_.cpu()).to(dtype), self.means_.cpu().to(dtype), chol.to(dtype)
        )

    def to_torchscript(self, dtype: torch.dtype = torch.float64) -> torch.jit.ScriptModule:
        """Scripted log density: (N, D) -> (N,)."""
        check_fitted(self, "means_")
        return self._script(self._density(dtype))


class _LikelihoodRatio(nn.Module):
    """(N, D) -> (N,) P(class 1) = sigmoid(log p1 - log p0 - threshold)."""

    def __init__(self, p0: _MixtureDensity, p1: _MixtureDensity, threshold: float) -> None:
        super().__init__()
        self.p0 = p0
        self.p1 = p1
        self.threshold = threshold

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(self.p1(x) - self.p0(x) - self.threshold)


class MixtureDiscriminant(BaselineModel):
    """Howard et al. (JPL) section 4.2: two Gaussian mixtures and a likelihood-ratio threshold.

    ``fit(X, proxy)`` forms ``T0 = {proxy <= tau0}`` (very likely traversable) and
    ``T1 = {proxy > tau1}`` (very likely not), ignores samples in between, fits a
    ``k``-component full-covariance mixture to each, and picks the threshold on
    ``log p1(v) - log p0(v)`` with the lowest (weighted) training error on T0 and T1.
    Class 1 is the T1 population (non-traversable). The paper's text says "traversable
    if p1/p0 exceeds a threshold"; with its own definition of T1 (obstacles higher than
    tau1) a large ratio means non-traversable, which is what is implemented. A 0/1
    label vector also works as the proxy (0 <= tau0 < tau1 < 1).

    Args:
        k: components per mixture (3 in the paper; "similar for 2 <= K <= 6").
        tau0, tau1: proxy thresholds in the proxy's units (0.1 m and 0.2 m for delta_z).
        reg_covar, max_iter, tol, n_init, seed: passed to :class:`GaussianMixture`.

    Attributes after fit:
        mixture0_, mixture1_: the two :class:`GaussianMixture` models; threshold_.
    """

    _state_attrs = ("state0_", "state1_", "threshold_", "n_features_in_")

    def __init__(
        self,
        k: int = 3,
        tau0: float = 0.1,
        tau1: float = 0.2,
        reg_covar: float = 1e-6,
        max_iter: int = 100,
        tol: float = 1e-3,
        n_init: int = 1,
        seed: int = 0,
    ) -> None:
        if not tau0 <= tau1:
            raise ValueError(f"tau0 ({tau0}) must not exceed tau1 ({tau1})")
        self.k = int(k)
        self.tau0 = float(tau0)
        self.tau1 = float(tau1)
        self.reg_covar = float(reg_covar)
        self.max_iter = int(max_iter)
        self.tol = float(tol)
        self.n_init = int(n_init)
        self.seed = int(seed)
        self.mixture0_: GaussianMixture | None = None
        self.mixture1_: GaussianMixture | None = None
        self.threshold_: float | None = None
        self.n_features_in_: int | None = None

    def _mixture(self) -> GaussianMixture:
        return GaussianMixture(
            self.k, self.max_iter, self.tol, self.reg_covar, self.n_init, self.seed
        )

    @threads_by_work(_mixture_work)
    def fit(
        self, X: ArrayLike, y: ArrayLike, sample_weight: ArrayLike | None = None
    ) -> MixtureDiscriminant:
        """Fit on (N, D) features and the (N,) proxy (e.g. delta_z in metres)."""
        x, _ = as_matrix(X, "X", dtype=torch.float64, min_samples=2)
        proxy = as_vector(y, "y", x.shape[0], dtype=torch.float64, device=x.device)
        s = as_sample_weight(sample_weight, x.shape[0], device=x.device)
        in0, in1 = proxy <= self.tau0, proxy > self.tau1
        for name, mask in (("T0 (proxy <= tau0)", in0), ("T1 (proxy > tau1)", in1)):
            if int(mask.sum()) < max(2, self.k):
                raise ValueError(
                    f"MixtureDiscriminant: set {name} has {int(mask.sum())} samples; "
                    f"needs at least {max(2, self.k)} (check tau0={self.tau0}, tau1={self.tau1})"
                )
        self.mixture0_ = self._mixture().fit(x[in0], sample_weight=s[in0])
        self.mixture1_ = self._mixture().fit(x[in1], sample_weight=s[in1])
        self.n_features_in_ = x.shape[1]
        keep = in0 | in1
        ratio = self._ratio(x[keep])
        self.threshold_ = _min_error_threshold(ratio, in1[keep], s[keep])
        return self

    @property
    def state0_(self) -> dict | None:
        return None if self.mixture0_ is None else _mixture_state(self.mixture0_)

    @state0_.setter
    def state0_(self, value: dict | None) -> None:
        self.mixture0_ = None if value is None else _mixture_from_state(value)

    @property
    def state1_(self) -> dict | None:
        return None if self.mixture1_ is None else _mixture_state(self.mixture1_)

    @state1_.setter
    def state1_(self, value: dict | None) -> None:
        self.mixture1_ = None if value is None else _mixture_from_state(value)

    def _ratio(self, x: torch.Tensor) -> torch.Tensor:
        lp1 = torch.as_tensor(self.mixture1_.score_samples(x))
        lp0 = torch.as_tensor(self.mixture0_.score_samples(x))
        return lp1 - lp0

    @threads_by_work(_mixture_work)
    def decision_function(self, X: ArrayLike) -> ArrayLike:
        """(N,) ``log p1(v) - log p0(v) - threshold_``: positive means class 1."""
        check_fitted(self, "mixture0_")
        x, kind = as_matrix(X, "X", dtype=torch.float64, n_features=self.n_features_in_)
        return kind.wrap(self._ratio(x) - self.threshold_)

    @threads_by_work(_mixture_work)
    def predict_proba(self, X: ArrayLike) -> ArrayLike:
        """(N, 2) ``[1 - p, p]`` with ``p = sigmoid(decision_function)``: the ratio rule as a
        probability (the Bayes posterior when ``threshold_`` is the log prior ratio)."""
        check_fitted(self, "mixture0_")
        x, kind = as_matrix(X, "X", dtype=torch.float64, n_features=self.n_features_in_)
        p = torch.sigmoid(self._ratio(x) - self.threshold_)
        return kind.wrap(torch.stack([1 - p, p], dim=1))

    @threads_by_work(_mixture_work)
    def predict(self, X: ArrayLike) -> ArrayLike:
        """(N,) 1 where the sample looks like T1 (non-traversable), else 0."""
        check_fitted(self, "mixture0_")
        x, kind = as_matrix(X, "X", dtype=torch.float64, n_features=self.n_features_in_)
        return kind.wrap((self._ratio(x) > self.threshold_).long())

    def to_torchscript(self, dtype: torch.dtype = torch.float64) -> torch.jit.ScriptModule:
        """Scripted predictor: (N, D) -> (N,) P(class 1) as in :meth:`predict_proba`."""
        check_fitted(self, "mixture0_")
        module = _LikelihoodRatio(
            self.mixture0_._density(dtype), self.mixture1_._density(dtype), self.threshold_
        )
        return self._script(module)


def _mixture_state(m: GaussianMixture) -> dict:
    return {"params": m.get_params(), **{a: getattr(m, a) for a in m._state_attrs}}


def _mixture_from_state(state: dict) -> GaussianMixture:
    m = GaussianMixture(**state["params"])
    for a in m._state_attrs:
        setattr(m, a, state[a])
    return m


def _min_error_threshold(score: torch.Tensor, positive: torch.Tensor, w: torch.Tensor) -> float:
    """Threshold t minimising the weighted error of ``score > t`` against ``positive``.

    Candidates are midpoints between consecutive distinct scores plus both ends.
    """
    order = torch.argsort(score)
    s, pos, ww = score[order], positive[order], w[order]
    # error when everything up to and including index i is called negative
    fn = torch.cumsum(ww * pos, 0)  # positives called negative
    fp = (ww * ~pos).sum() - torch.cumsum(ww * ~pos, 0)  # negatives above
    err = torch.cat([(ww * ~pos).sum()[None], fn + fp])  # first: all called positive
    valid = torch.ones_like(err, dtype=torch.bool)
    valid[1:-1] = s[1:] > s[:-1]  # cannot split between equal scores
    err = torch.where(valid, err, torch.full_like(err, math.inf))
    i = int(err.argmin())
    if i == 0:
        return float(s[0]) - 1.0
    if i == s.numel():
        return float(s[-1])
    return float(0.5 * (s[i - 1] + s[i]))
