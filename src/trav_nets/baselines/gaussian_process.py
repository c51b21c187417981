"""Gaussian-process regression with a squared-exponential kernel (TNUD, eq. 15-23).

Model (eq. 15-17)::

    y = f(x) + eps,   eps ~ N(0, noise_var),   f ~ GP(0, k),
    k(x, x') = signal_var * exp(-sum_d (x_d - x'_d)^2 / (2 lengthscale_d^2))

with one lengthscale (``kernel="rbf"``, eq. 17) or one per feature (``kernel="ard"``).
Prediction is eq. 22-23 computed through the Cholesky factor ``L`` of
``K + noise_var I`` (jitter is escalated if the factorisation fails)::

    mean_* = K_* alpha,  alpha = L^-T L^-1 y
    var_*  = k(x_*, x_*) - |L^-1 K_*^T|^2      (latent f; + noise_var with include_noise)

Hyperparameters maximise the log marginal likelihood
``-1/2 y^T alpha - sum log diag L - n/2 log 2 pi`` with L-BFGS-B on their logarithms,
using the analytic gradient ``1/2 tr((alpha alpha^T - K^-1) dK/dtheta)``, from several
starting points. Beyond ``max_exact`` samples the model switches to the sparse
variational predictor of Titsias (2009, "SGPR") on ``n_inducing`` k-means inducing points,
with hyperparameters fitted by the exact GP on a random subset of ``hyper_subset`` samples.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.optimize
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
    as_vector,
    check_fitted,
    check_positive,
)
from trav_nets.baselines.io import BaselineModel
from trav_nets.baselines.kmeans import KMeans

_LOG_BOUNDS = (math.log(1e-5), math.log(1e5))  # scikit-learn's default hyperparameter bounds


def se_kernel(
    a: torch.Tensor, b: torch.Tensor, lengthscale: torch.Tensor, signal_var: torch.Tensor
) -> torch.Tensor:
    """Squared-exponential kernel matrix (eq. 17): (N, D), (M, D) -> (N, M)."""
    a, b = a / lengthscale, b / lengthscale
    d2 = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * a @ b.T
    return signal_var * torch.exp(-0.5 * d2.clamp_min_(0.0))


def cholesky_jitter(k: torch.Tensor, what: str = "kernel matrix") -> tuple[torch.Tensor, float]:
    """Cholesky factor of ``k``, adding escalating jitter to the diagonal if needed.

    Returns:
        (L, jitter) with ``L L^T = k + jitter I``.
    """
    scale = float(k.diagonal().mean())
    jitter = 0.0
    for attempt in range(8):
        kk = (
            k
            if jitter == 0.0
            else k + jitter * torch.eye(k.shape[0], dtype=k.dtype, device=k.device)
        )
        chol, info = torch.linalg.cholesky_ex(kk)
        if int(info) == 0:
            return chol, jitter
        jitter = scale * 10.0 ** (-10 + attempt)
    raise ValueError(
        f"{what} is not positive definite even with jitter {jitter:.3g}; "
        "check for duplicated inputs with zero noise or extreme hyperparameters"
    )


class _GPPredictor(nn.Module):
    """(N, D) -> ((N,) mean, (N,) variance) of an exact or sparse GP."""

    def __init__(
        self,
        basis: torch.Tensor,
        weights: torch.Tensor,
        chol_a: torch.Tensor,
        chol_b: torch.Tensor,
        lengthscale: torch.Tensor,
        signal_var: float,
        noise_var: float,
        y_mean: float,
        y_scale: float,
        sparse: bool,
        include_noise: bool,
    ) -> None:
        super().__init__()
        self.register_buffer("basis", basis)  # training inputs or inducing points
        self.register_buffer("weights", weights)
        self.register_buffer("chol_a", chol_a)
        self.register_buffer("chol_b", chol_b)
        self.register_buffer("lengthscale", lengthscale)
        self.signal_var = signal_var
        self.noise_var = noise_var
        self.y_mean = y_mean
        self.y_scale = y_scale
        self.sparse = sparse
        self.include_noise = include_noise

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        x = x.to(self.basis.dtype) / self.lengthscale
        b = self.basis / self.lengthscale
        d2 = (x * x).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * x @ b.T
        ks = self.signal_var * torch.exp(-0.5 * d2.clamp_min(0.0))  # (N, M)
        mean = ks @ self.weights
        v = torch.linalg.solve_triangular(self.chol_a, ks.T, upper=False)
        var = self.signal_var - (v * v).sum(0)
        if self.sparse:
            u = torch.linalg.solve_triangular(self.chol_b, v, upper=False)
            var = var + (u * u).sum(0)
        var = var.clamp_min(0.0)
        if self.include_noise:
            var = var + self.noise_var
        return mean * self.y_scale + self.y_mean, var * self.y_scale**2


class GaussianProcess(BaselineModel):
    """Exact GP regression with an isotropic or ARD squared-exponential kernel plus noise.

    Args:
        kernel: ``"rbf"`` (one lengthscale, eq. 17) or ``"ard"`` (one per feature).
        optimize: fit the hyperparameters by maximising the log marginal likelihood;
            otherwise ``lengthscale``, ``signal_var`` and ``noise_var`` are used as given.
        restarts: number of L-BFGS-B starts (the first from the given or heuristic values,
            the others drawn log-uniformly around it); the best optimum is kept.
        screen_size: with more samples than this and several starts, every start is first
            optimised on a random subset of this size and only the best is then optimised
            on all samples (0 optimises every start on all samples).
        lengthscale: float, or (D,) for ``"ard"``; initial or fixed value.
        signal_var: sigma^2 of eq. 17; initial or fixed value.
        noise_var: sigma_noise^2 of eq. 15; initial or fixed value.
        normalize_y: centre and scale the targets by their mean and standard deviation
            before fitting (as scikit-learn's ``normalize_y``); the variances above are then
            in units of the standardised target.
        max_exact: above this many samples, use the sparse (SGPR) predictor.
        n_inducing: inducing points of the sparse predictor.
        hyper_subset: in sparse mode, the hyperparameters are fitted by the exact GP on a
            random subset of this many samples (each evaluation costs O(subset^3)).
        batch_size: test points per prediction batch.
        max_iter: L-BFGS-B iterations per start.
        dtype: compute dtype (float64 by default; float32 loses accuracy quickly).
        seed: random seed for the restarts, the subset and the inducing points.

    Attributes after fit:
        lengthscale_ ((D,) tensor, all equal for "rbf"), signal_var_, noise_var_,
        log_marginal_likelihood_ (of the standardised targets when ``normalize_y``),
        sparse_ (whether the SGPR predictor is in use).
    """

    _state_attrs = (
        "lengthscale_",
        "signal_var_",
        "noise_var_",
        "log_marginal_likelihood_",
        "sparse_",
        "basis_",
        "weights_",
        "chol_a_",
        "chol_b_",
        "y_mean_",
        "y_scale_",
        "n_features_in_",
    )

    def __init__(
        self,
        kernel: str = "rbf",
        optimize: bool = True,
        restarts: int = 3,
        screen_size: int = 1000,
        lengthscale: float | list[float] | None = None,
        signal_var: float | None = None,
        noise_var: float | None = None,
        normalize_y: bool = True,
        max_exact: int = 5000,
        n_inducing: int = 512,
        hyper_subset: int = 2000,
        batch_size: int = 2048,
        max_iter: int = 200,
        dtype: str = "float64",
        seed: int = 0,
    ) -> None:
        if kernel not in ("rbf", "ard"):
            raise ValueError(f"kernel: expected 'rbf' or 'ard', got {kernel!r}")
        if int(restarts) < 1:
            raise ValueError(f"restarts: expected at least 1, got {restarts}")
        if dtype not in ("float32", "float64"):
            raise ValueError(f"dtype: expected 'float32' or 'float64', got {dtype!r}")
        if not optimize and (lengthscale is None or signal_var is None or noise_var is None):
            raise ValueError("optimize=False needs lengthscale, signal_var and noise_var")
        for name, value in (("signal_var", signal_var), ("noise_var", noise_var)):
            if value is not None:
                check_positive(float(value), name)
        if lengthscale is not None:
            ls = np.atleast_1d(np.asarray(lengthscale, dtype=np.float64))
            if not (np.isfinite(ls).all() and (ls > 0).all()):
                raise ValueError(f"lengthscale: expected positive values, got {lengthscale}")
            lengthscale = float(ls[0]) if ls.size == 1 else ls.tolist()
        self.kernel = kernel
        self.optimize = bool(optimize)
        self.restarts = int(restarts)
        self.screen_size = int(screen_size)
        self.lengthscale = lengthscale
        self.signal_var = None if signal_var is None else float(signal_var)
        self.noise_var = None if noise_var is None else float(noise_var)
        self.normalize_y = bool(normalize_y)
        self.max_exact = int(max_exact)
        self.n_inducing = int(n_inducing)
        self.hyper_subset = int(hyper_subset)
        self.batch_size = int(batch_size)
        self.max_iter = int(max_iter)
        self.dtype = dtype
        self.seed = int(seed)
        self.lengthscale_: torch.Tensor | None = None
        self.signal_var_: float | None = None
        self.noise_var_: float | None = None
        self.log_marginal_likelihood_: float | None = None
        self.sparse_: bool | None = None
        self.basis_: torch.Tensor | None = None
        self.weights_: torch.Tensor | None = None
        self.chol_a_: torch.Tensor | None = None
        self.chol_b_: torch.Tensor | None = None
        self.y_mean_: float | None = None
        self.y_scale_: float | None = None
        self.n_features_in_: int | None = None

    # ------------------------------------------------------------------ fitting
    @property
    def _torch_dtype(self) -> torch.dtype:
        return torch.float64 if self.dtype == "float64" else torch.float32

    def _unpack(
        self, theta: torch.Tensor, d: int
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        n_ls = d if self.kernel == "ard" else 1
        ls = theta[:n_ls].exp().expand(d)
        return ls, theta[n_ls].exp(), theta[n_ls + 1].exp()

    def _neg_lml(
        self, theta: torch.Tensor, x: torch.Tensor, y: torch.Tensor, grad: bool = True
    ) -> tuple[float, np.ndarray | None]:
        """Negative log marginal likelihood and its gradient in log-hyperparameters."""
        n, d = x.shape
        ls, sf, sn = self._unpack(theta, d)
        kf = se_kernel(x, x, ls, sf)
        k = kf.clone()
        k.diagonal().add_(sn)
        chol, info = torch.linalg.cholesky_ex(k)
        if int(info) != 0:
            return 1e25, np.zeros(theta.numel()) if grad else None
        alpha = torch.cholesky_solve(y[:, None], chol)[:, 0]
        nlml = (
            0.5 * float(y @ alpha)
            + float(chol.diagonal().log().sum())
            + 0.5 * n * math.log(2 * math.pi)
        )
        if not grad:
            return nlml, None
        # W = K^-1 - alpha alpha^T; d(nlml)/dtheta = 1/2 tr(W dK/dtheta)
        w = torch.cholesky_inverse(chol)
        w.addr_(alpha, alpha, alpha=-1.0)
        m = w * kf
        g_sf = 0.5 * float(m.sum())
        g_sn = 0.5 * float(sn * w.diagonal().sum())
        xs = x / ls
        if self.kernel == "ard":
            # sum_ij M_ij (x_id - x_jd)^2 / l_d^2 = 2 (sum_i xs_id^2 m_i - xs_d^T M xs_d)
            rows = m.sum(1)
            g_ls = ((xs * xs) * rows[:, None]).sum(0) - (xs * (m @ xs)).sum(0)
        else:
            sq = (xs * xs).sum(1)
            d2 = (sq[:, None] + sq[None, :] - 2.0 * xs @ xs.T).clamp_min_(0.0)
            g_ls = 0.5 * (m * d2).sum().reshape(1)
        g = torch.cat([g_ls, torch.tensor([g_sf, g_sn], dtype=x.dtype, device=x.device)])
        return nlml, g.cpu().numpy().astype(np.float64)

    def _initial_theta(self, x: torch.Tensor) -> np.ndarray:
        d = x.shape[1]
        if self.lengthscale is not None:
            ls = np.broadcast_to(np.asarray(self.lengthscale, dtype=np.float64), (d,)).copy()
        else:
            # median pairwise distance of a subset, a scale-aware starting lengthscale
            sub = x[
                torch.randperm(x.shape[0], generator=torch.Generator().manual_seed(self.seed))[:500]
            ]
            dist = torch.pdist(sub.to(torch.float64).cpu())
            med = float(dist.median()) if dist.numel() else 1.0
            ls = np.full(d, med if med > 0 else 1.0)
        if self.kernel == "rbf":
            ls = ls[:1]
        sf = self.signal_var if self.signal_var is not None else 1.0
        sn = self.noise_var if self.noise_var is not None else 0.1
        return np.log(np.concatenate([ls, [sf, sn]]))

    def _lbfgs(
        self, x: torch.Tensor, y: torch.Tensor, init: np.ndarray
    ) -> tuple[np.ndarray, float]:
        def fun(t: np.ndarray) -> tuple[float, np.ndarray]:
            return self._neg_lml(torch.from_numpy(t).to(x), x, y)  # type: ignore[return-value]

        res = scipy.optimize.minimize(
            fun,
            np.clip(init, *_LOG_BOUNDS),
            jac=True,
            method="L-BFGS-B",
            bounds=[_LOG_BOUNDS] * init.size,
            options={"maxiter": self.max_iter},
        )
        return res.x, float(res.fun)

    def _optimize(self, x: torch.Tensor, y: torch.Tensor) -> np.ndarray:
        theta0 = self._initial_theta(x)
        rng = np.random.default_rng(self.seed)
        inits = [theta0] + [
            theta0 + rng.uniform(-1.5, 1.5, theta0.size) for _ in range(self.restarts - 1)
        ]
        n = x.shape[0]
        if len(inits) > 1 and 0 < self.screen_size < n:
            # screen the starts on a random subset (O(subset^3) per step), then polish the
            # best of them on all samples: the restarts keep their role of escaping poor
            # local optima at a fraction of the cost
            gen = torch.Generator().manual_seed(self.seed + 1)
            sub = torch.randperm(n, generator=gen)[: self.screen_size].to(x.device)
            screened = [self._lbfgs(x[sub], y[sub], init) for init in inits]
            inits = [min(screened, key=lambda r: r[1])[0]]
        results = [self._lbfgs(x, y, init) for init in inits]
        best_theta, best_val = min(results, key=lambda r: r[1])
        if not math.isfinite(best_val) or best_val >= 1e25:
            raise ValueError("GaussianProcess: no start gave a positive-definite kernel matrix")
        return best_theta

    @threads_by_work(input_work)  # the checks; the kernel work picks its own below
    def fit(
        self, X: ArrayLike, y: ArrayLike, sample_weight: ArrayLike | None = None
    ) -> GaussianProcess:
        """Fit on (N, D) inputs and (N,) targets.

        ``sample_weight`` is not supported (a GP weights samples through its noise model)
        and must be ``None``.
        """
        if sample_weight is not None:
            raise ValueError("GaussianProcess: sample_weight is not supported; pass None")
        x, _ = as_matrix(X, "X", dtype=self._torch_dtype, min_samples=2)
        t = as_vector(y, "y", x.shape[0], dtype=x.dtype, device=x.device)
        n, d = x.shape
        if self.normalize_y:
            mean, scale = float(t.mean()), float(t.std(unbiased=False))
            scale = scale if scale > 0 else 1.0
        else:
            mean, scale = 0.0, 1.0
        t = (t - mean) / scale
        self.y_mean_, self.y_scale_ = mean, scale
        self.n_features_in_ = d
        gen = torch.Generator().manual_seed(self.seed)
        sparse = n > self.max_exact
        if sparse:
            subset = torch.randperm(n, generator=gen)[: min(self.hyper_subset, self.max_exact)]
            subset = subset.to(x.device)
            x_hp, t_hp = x[subset], t[subset]
        else:
            x_hp, t_hp = x, t
        with intra_op_threads(x_hp.shape[0] ** 2):  # (N, N) kernel, Cholesky, inverse
            self._fit_kernel(x, t, x_hp, t_hp, sparse, gen)
        return self

    def _fit_kernel(
        self,
        x: torch.Tensor,
        t: torch.Tensor,
        x_hp: torch.Tensor,
        t_hp: torch.Tensor,
        sparse: bool,
        gen: torch.Generator,
    ) -> None:
        """Hyperparameters on (x_hp, t_hp), then the exact or sparse predictor on (x, t)."""
        d = x.shape[1]
        theta = self._optimize(x_hp, t_hp) if self.optimize else self._initial_theta(x_hp)
        theta_t = torch.from_numpy(theta).to(x)
        ls, sf, sn = self._unpack(theta_t, d)
        self.lengthscale_ = ls.clone()
        self.signal_var_, self.noise_var_ = float(sf), float(sn)
        self.log_marginal_likelihood_ = -self._neg_lml(theta_t, x_hp, t_hp, grad=False)[0]
        self.sparse_ = sparse
        if sparse:
            self._fit_sparse(x, t, gen)
        else:
            self._fit_exact(x, t)

    def _fit_exact(self, x: torch.Tensor, t: torch.Tensor) -> None:
        k = se_kernel(x, x, self.lengthscale_, torch.tensor(self.signal_var_, dtype=x.dtype))
        k.diagonal().add_(self.noise_var_)
        chol, _ = cholesky_jitter(k)
        self.basis_ = x
        self.weights_ = torch.cholesky_solve(t[:, None], chol)[:, 0]
        self.chol_a_ = chol
        self.chol_b_ = torch.zeros(0, 0, dtype=x.dtype, device=x.device)

    def _fit_sparse(self, x: torch.Tensor, t: torch.Tensor, gen: torch.Generator) -> None:

        m = min(self.n_inducing, x.shape[0])
        z = (
            KMeans(m, n_init=1, max_iter=20, seed=self.seed)
            .fit(x / self.lengthscale_)
            .cluster_centers_
        )
        z = z * self.lengthscale_
        sf = torch.tensor(self.signal_var_, dtype=x.dtype)
        kmm = se_kernel(z, z, self.lengthscale_, sf)
        chol_m, _ = cholesky_jitter(kmm, "inducing-point kernel matrix")
        sigma = math.sqrt(self.noise_var_)
        # A = L_m^-1 K_mn / sigma, B = I + A A^T, accumulated over batches of samples
        b = torch.eye(m, dtype=x.dtype, device=x.device)
        ay = torch.zeros(m, dtype=x.dtype, device=x.device)
        for i in range(0, x.shape[0], self.batch_size):
            kmn = se_kernel(z, x[i : i + self.batch_size], self.lengthscale_, sf)
            a = torch.linalg.solve_triangular(chol_m, kmn, upper=False) / sigma
            b.addmm_(a, a.T)
            ay += a @ t[i : i + self.batch_size] / sigma
        chol_b, _ = cholesky_jitter(b, "SGPR matrix I + A A^T")
        c = torch.linalg.solve_triangular(chol_b, ay[:, None], upper=False)
        # mean_* = K_*m L_m^-T L_B^-T c
        w = torch.linalg.solve_triangular(chol_b.T, c, upper=True)
        w = torch.linalg.solve_triangular(chol_m.T, w, upper=True)[:, 0]
        self.basis_, self.weights_, self.chol_a_, self.chol_b_ = z, w, chol_m, chol_b
        del gen

    # --------------------------------------------------------------- prediction
    def _predict_work(self, X: ArrayLike) -> int:
        """(batch, basis) cross-kernel and triangular solves."""
        if self.basis_ is None or not self.n_features_in_:
            return 0
        return min(n_elements(X) // self.n_features_in_, self.batch_size) * self.basis_.shape[0]

    @threads_by_work(lambda self, X: (n_elements(X) // max(1, self.n_features_in_ or 1)) ** 2)
    def log_marginal_likelihood(self, X: ArrayLike, y: ArrayLike) -> float:
        """Log marginal likelihood of (X, y) under the fitted hyperparameters (targets
        standardised with the fit's mean and scale)."""
        check_fitted(self, "lengthscale_")
        x, _ = as_matrix(X, "X", dtype=self._torch_dtype, n_features=self.n_features_in_)
        t = (
            as_vector(y, "y", x.shape[0], dtype=x.dtype, device=x.device) - self.y_mean_
        ) / self.y_scale_
        ls = self.lengthscale_[:1] if self.kernel == "rbf" else self.lengthscale_
        theta = torch.cat(
            [ls.log(), torch.tensor([self.signal_var_, self.noise_var_]).log().to(ls)]
        )
        return -self._neg_lml(theta.to(x), x, t, grad=False)[0]

    def _predictor(self, include_noise: bool, dtype: torch.dtype, device: Any) -> _GPPredictor:
        return _GPPredictor(
            self.basis_.to(device=device, dtype=dtype),
            self.weights_.to(device=device, dtype=dtype),
            self.chol_a_.to(device=device, dtype=dtype),
            self.chol_b_.to(device=device, dtype=dtype),
            self.lengthscale_.to(device=device, dtype=dtype),
            self.signal_var_,
            self.noise_var_,
            self.y_mean_,
            self.y_scale_,
            bool(self.sparse_),
            include_noise,
        )

    @threads_by_work(_predict_work)
    def predict(
        self, X: ArrayLike, return_std: bool = False, include_noise: bool = False
    ) -> ArrayLike | tuple[ArrayLike, ArrayLike]:
        """Predictive mean (N,) of eq. 22 and, with ``return_std``, the standard deviation
        (N,) of eq. 23 (of the latent f; ``include_noise`` adds ``noise_var``, which is what
        scikit-learn reports for a kernel with a ``WhiteKernel``)."""
        check_fitted(self, "weights_")
        x, kind = as_matrix(X, "X", dtype=self._torch_dtype, n_features=self.n_features_in_)
        pred = self._predictor(include_noise, x.dtype, x.device)
        means, variances = [], []
        with torch.no_grad():
            for i in range(0, x.shape[0], self.batch_size):
                mu, var = pred(x[i : i + self.batch_size])
                means.append(mu)
                variances.append(var)
        mean = torch.cat(means) if means else x.new_zeros(0)
        if not return_std:
            return kind.wrap(mean)
        std = (torch.cat(variances) if variances else x.new_zeros(0)).sqrt()
        return kind.wrap(mean), kind.wrap(std)

    def to_torchscript(
        self, include_noise: bool = False, dtype: torch.dtype = torch.float64
    ) -> torch.jit.ScriptModule:
        """Scripted predictor: (N, D) -> ((N,) mean, (N,) variance) in ``dtype``."""
        check_fitted(self, "weights_")
        return self._script(self._predictor(include_noise, dtype, "cpu"))
