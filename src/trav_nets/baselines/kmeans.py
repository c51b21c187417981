"""k-means (k-means++ and Lloyd, optionally mini-batch) and Howard et al. (JPL)'s k-means regression.

All ``n_init`` restarts run together as one batch of tensors (runs x samples x clusters),
so the cost of a restart is a wider matrix product rather than another Python loop.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from trav_nets.baselines._threads import input_work, n_elements, threads_by_work
from trav_nets.baselines._validation import (
    ArrayLike,
    as_matrix,
    as_sample_weight,
    as_vector,
    check_fitted,
    check_positive,
)
from trav_nets.baselines.io import BaselineModel

_CHUNK_ELEMENTS = 1 << 20  # runs * clusters * samples per block: bounds memory, helps caches


def _partial_dist(xt: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
    """``|c|^2 - 2 c.x`` (R, K, N) for xt (D, N) and centres c (R, K, D).

    Adding ``|x|^2`` gives the squared distance; the nearest centre does not need it.
    The (R, K, N) layout keeps the reductions over centres vectorised along samples.
    """
    r, k, d = c.shape
    cf = c.reshape(r * k, d)
    return torch.addmm((cf * cf).sum(1)[:, None], cf, xt, alpha=-2.0).view(r, k, -1)


def _sq_dist_t(xt: torch.Tensor, x_sq: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
    """Squared distances (R, K, N), clamped at 0."""
    return _partial_dist(xt, c).add_(x_sq).clamp_min_(0.0)


def _nearest(partial: torch.Tensor, x_sq: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """One-hot nearest centre (R, K, N) bool (first index on ties) and squared distance (R, N)."""
    m = partial.amin(1, keepdim=True)
    onehot = partial == m
    if int(onehot.sum()) != onehot.shape[0] * onehot.shape[2]:
        onehot = _first_only(onehot)
    return onehot, (m[:, 0] + x_sq).clamp_min_(0.0)


def _first_only(onehot: torch.Tensor) -> torch.Tensor:
    """Keep the first centre where a sample is exactly equidistant from several."""
    return onehot & (onehot.cumsum(1) == 1)


def _sample(p: torch.Tensor, n_draws: int, generator: torch.Generator) -> torch.Tensor:
    """Indices (R, n_draws) drawn with replacement with probabilities proportional to the
    rows of p (R, N) (inverse-CDF sampling; faster than torch.multinomial here)."""
    cdf = p.cumsum(1)
    u = torch.rand(p.shape[0], n_draws, generator=generator, dtype=p.dtype, device=p.device)
    idx = torch.searchsorted(cdf, u * cdf[:, -1:], right=True)
    return idx.clamp_max_(p.shape[1] - 1)


def _chunks(n: int, r: int, k: int) -> list[tuple[int, int]]:
    step = max(1, _CHUNK_ELEMENTS // max(1, r * k))
    return [(i, min(n, i + step)) for i in range(0, n, step)]


def _e_step(
    xt: torch.Tensor, x_sq: torch.Tensor, xw1t: torch.Tensor, c: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Assignment and accumulation of one Lloyd iteration for R runs at once.

    Args:
        xt: (D, N) samples (transposed); x_sq: (N,) squared norms.
        xw1t: (D + 1, N) weighted samples with the weight appended, transposed.
        c: (R, K, D) centres.

    Returns:
        Weighted sums with weights appended (R, K, D + 1) and nearest distances (R, N).
    """
    r, k, _ = c.shape
    n = xt.shape[1]
    sums = torch.zeros(r, k, xw1t.shape[0], dtype=xt.dtype, device=xt.device)
    mind = torch.empty(r, n, dtype=xt.dtype, device=xt.device)
    for i, j in _chunks(n, r, k):
        partial = _partial_dist(xt[:, i:j], c)
        m = partial.amin(1, keepdim=True)
        onehot = torch.empty_like(partial)
        torch.eq(partial, m, out=onehot)  # straight into floats: saves a bool pass
        # (D + 1, n) @ (n, R K): the skinny side on the left is several times faster
        part = (xw1t[:, i:j] @ onehot.view(r * k, -1).T).T.reshape(r, k, -1)
        # an exact tie counts a sample twice; the total weight shows it without a pass over N
        total = float(xw1t[-1, i:j].sum())
        if float((part[..., -1].sum(1) - total).abs().max()) > 1e-7 * total:
            first = _first_only(onehot.bool()).to(xt.dtype)
            part = (xw1t[:, i:j] @ first.view(r * k, -1).T).T.reshape(r, k, -1)
        sums += part
        mind[:, i:j] = (m[:, 0] + x_sq[i:j]).clamp_min_(0.0)
    return sums, mind


def _labels(
    xt: torch.Tensor, x_sq: torch.Tensor, c: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Nearest centre per run: labels (R, N) int64 and squared distances (R, N)."""
    r, k, _ = c.shape
    n = xt.shape[1]
    ar = torch.arange(k, device=xt.device)[None, :, None]
    labels, dists = [], []
    for i, j in _chunks(n, r, k):
        onehot, m = _nearest(_partial_dist(xt[:, i:j], c), x_sq[i:j])
        labels.append((onehot * ar).sum(1))
        dists.append(m)
    return torch.cat(labels, 1), torch.cat(dists, 1)


def kmeans_plusplus(
    xt: torch.Tensor,
    x_sq: torch.Tensor,
    w: torch.Tensor,
    k: int,
    n_runs: int,
    generator: torch.Generator,
) -> torch.Tensor:
    """Greedy k-means++ seeding (Arthur & Vassilvitskii 2007), ``n_runs`` at once.

    Each new centre is the best of ``2 + log(k)`` candidates drawn with probability
    proportional to weight times squared distance to the nearest chosen centre.

    Args:
        xt: (D, N) samples (transposed); x_sq: (N,) squared norms; w: (N,) weights.

    Returns:
        (n_runs, k, D) initial centres.
    """
    x = xt.T
    n_trials = 2 + int(math.log(k))
    runs = torch.arange(n_runs, device=xt.device)
    first = _sample(w.expand(n_runs, -1), 1, generator)[:, 0]
    centres = [x[first]]  # list of (R, D)
    closest = _sq_dist_t(xt, x_sq, x[first][:, None, :])[:, 0]  # (R, N)
    for _ in range(1, k):
        p = w * closest
        total = p.sum(1, keepdim=True)
        # every point already a centre (duplicates): fall back to the weights
        p = torch.where(total > 0, p, w.expand_as(p))
        cand = _sample(p, n_trials, generator)  # (R, L)
        new_closest = torch.minimum(closest[:, None, :], _sq_dist_t(xt, x_sq, x[cand]))
        best = (new_closest @ w).argmin(1)  # potential of each candidate: (R, L)
        centres.append(x[cand[runs, best]])
        closest = new_closest[runs, best]
    return torch.stack(centres, dim=1)


class _NearestCentre(nn.Module):
    def __init__(self, centres: torch.Tensor) -> None:
        super().__init__()
        self.register_buffer("centres", centres)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.cdist(x.to(self.centres.dtype), self.centres).argmin(dim=1)


class KMeans(BaselineModel):
    """k-means clustering: k-means++ seeding, Lloyd iterations, best of ``n_init``.

    Args:
        k: number of clusters.
        n_init: restarts (run together); the one with the lowest inertia is kept.
        max_iter: Lloyd iterations at most (mini-batch: passes over the data at most).
        tol: stop when the squared centre shift is below ``tol`` times the mean
            per-feature variance of X (scikit-learn's convention).
        batch_size: ``None`` for full Lloyd; otherwise mini-batch k-means (Sculley 2010)
            with batches of this many samples, for millions of pixels: as in scikit-learn's
            ``MiniBatchKMeans``, the ``n_init`` seedings are drawn and compared on a random
            subset of ``3 * batch_size`` samples and the best one is refined.
        seed: random seed of the seeding and the batch draws.

    Attributes after fit:
        cluster_centers_: (k, D) centres, in the fit data's dtype.
        inertia_: weighted sum of squared distances to the nearest centre.
        labels_: (N,) cluster of each training sample.
        n_iter_: iterations of the kept run.
        inertia_path_: (n_iter_ + 1,) inertia at the start of each Lloyd iteration of the
            kept run, ending with the final inertia (full mode only).
    """

    _state_attrs = ("cluster_centers_", "inertia_", "n_iter_", "n_features_in_")

    def __init__(
        self,
        k: int = 8,
        n_init: int = 10,
        max_iter: int = 300,
        tol: float = 1e-4,
        batch_size: int | None = None,
        seed: int = 0,
    ) -> None:
        if int(k) < 1:
            raise ValueError(f"k: expected at least one cluster, got {k}")
        if int(n_init) < 1:
            raise ValueError(f"n_init: expected at least 1, got {n_init}")
        check_positive(tol, "tol", allow_zero=True)
        if batch_size is not None and int(batch_size) < 1:
            raise ValueError(f"batch_size: expected a positive integer or None, got {batch_size}")
        self.k = int(k)
        self.n_init = int(n_init)
        self.max_iter = int(max_iter)
        self.tol = float(tol)
        self.batch_size = None if batch_size is None else int(batch_size)
        self.seed = int(seed)
        self.cluster_centers_: torch.Tensor | None = None
        self.inertia_: float | None = None
        self.n_iter_: int | None = None
        self.n_features_in_: int | None = None
        self.labels_: torch.Tensor | None = None
        self.inertia_path_: torch.Tensor | None = None

    def _fit_work(self, X: ArrayLike) -> int:
        """runs x clusters x samples of the seeding and the E-step (in blocks of
        ``_CHUNK_ELEMENTS``), or the samples' elements if more."""
        e_step = min(n_elements(X) * self.n_init * self.k, _CHUNK_ELEMENTS)
        return max(e_step, n_elements(X))

    def _predict_work(self, X: ArrayLike) -> int:
        return n_elements(X) * self.k  # (N, k) distances over D features

    @threads_by_work(_fit_work)
    def fit(
        self, X: ArrayLike, y: ArrayLike | None = None, sample_weight: ArrayLike | None = None
    ) -> KMeans:
        """Cluster (N, D) ``X``; ``y`` is ignored."""
        x, _ = as_matrix(X, "X", min_samples=self.k)
        w = as_sample_weight(sample_weight, x.shape[0], device=x.device, dtype=x.dtype)
        if int((w > 0).sum()) < self.k:
            raise ValueError(f"sample_weight: fewer than k={self.k} samples have positive weight")
        gen = torch.Generator(device=x.device).manual_seed(self.seed)
        offset = (w[:, None] * x).sum(0) / w.sum()
        xc = x - offset  # centring keeps the |x|^2 - 2xc + |c|^2 expansion accurate
        xt = xc.T.contiguous()
        x_sq = (xc * xc).sum(1)
        xw1t = torch.cat([w[None, :] * xt, w[None, :]], dim=0)  # (D + 1, N)
        tol = self.tol * float(xc.var(0, unbiased=False).mean())
        path = None
        if self.batch_size is None or self.batch_size >= x.shape[0]:
            centres = kmeans_plusplus(xt, x_sq, w, self.k, self.n_init, gen)
            centres, n_iter, path = self._lloyd(xt, x_sq, xw1t, centres, tol)
        else:
            # seed on a subset of 3 batches (scikit-learn's init_size) so that seeding
            # millions of pixels does not hold runs x candidates x N distances
            # and, like it, keep the seeding with the lowest inertia on that subset and
            # run the mini-batch updates once
            m = min(x.shape[0], max(3 * self.batch_size, 10 * self.k))
            sub = torch.randperm(x.shape[0], generator=gen, device=x.device)[:m]
            seeds = kmeans_plusplus(xt[:, sub], x_sq[sub], w[sub], self.k, self.n_init, gen)
            _, d_sub = _labels(xt[:, sub], x_sq[sub], seeds)
            best_seed = int((d_sub @ w[sub]).argmin())
            centres = seeds[best_seed : best_seed + 1]
            centres, n_iter = self._minibatch(xt, x_sq, xw1t, centres, tol, gen)
        labels, d = _labels(xt, x_sq, centres)
        inertia = d @ w
        best = int(inertia.argmin())
        self.cluster_centers_ = centres[best] + offset
        self.inertia_ = float(inertia[best])
        self.labels_ = labels[best]
        self.n_iter_ = int(n_iter[best])
        self.inertia_path_ = (
            None if path is None else torch.cat([path[best], inertia[best : best + 1]])
        )
        self.n_features_in_ = x.shape[1]
        return self

    def _lloyd(
        self, xt: torch.Tensor, x_sq: torch.Tensor, xw1t: torch.Tensor, c: torch.Tensor, tol: float
    ) -> tuple[torch.Tensor, torch.Tensor, list[torch.Tensor]]:
        """Lloyd iterations; a run leaves the batch once its centres stop moving."""
        r = c.shape[0]
        c = c.clone()
        w = xw1t[-1]
        n_iter = torch.zeros(r, dtype=torch.int64)
        paths: list[list[float]] = [[] for _ in range(r)]
        active = torch.arange(r)
        for _ in range(self.max_iter):
            ca = c[active]
            sums, mind = _e_step(xt, x_sq, xw1t, ca)
            for run, value in zip(active.tolist(), (mind @ w).tolist()):
                paths[run].append(value)
            counts = sums[..., -1]
            new_c = sums[..., :-1] / counts.clamp_min(torch.finfo(xt.dtype).tiny)[..., None]
            empty = counts <= 0
            if bool(empty.any()):
                new_c = self._relocate_empty(xt.T, w, mind, new_c, empty)
            shift = ((new_c - ca) ** 2).sum((1, 2))
            c[active] = new_c
            n_iter[active] += 1
            active = active[(shift > tol).cpu()]
            if active.numel() == 0:
                break
        dtype = xt.dtype
        return c, n_iter, [torch.tensor(p, dtype=dtype) for p in paths]

    @staticmethod
    def _relocate_empty(
        x: torch.Tensor,
        w: torch.Tensor,
        mind: torch.Tensor,
        c: torch.Tensor,
        empty: torch.Tensor,
    ) -> torch.Tensor:
        """Move empty clusters onto the samples farthest from their centres."""
        for run in torch.nonzero(empty.any(1))[:, 0].tolist():
            idx = torch.nonzero(empty[run])[:, 0]
            far = torch.topk(w * mind[run], idx.numel()).indices
            c[run, idx] = x[far]
        return c

    def _minibatch(
        self,
        xt: torch.Tensor,
        x_sq: torch.Tensor,
        xw1t: torch.Tensor,
        c: torch.Tensor,
        tol: float,
        gen: torch.Generator,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        n, r = xt.shape[1], c.shape[0]
        bs = self.batch_size
        tiny = torch.finfo(xt.dtype).tiny
        steps = max(1, self.max_iter * n // bs)
        counts = torch.zeros(r, self.k, dtype=xt.dtype, device=xt.device)
        n_iter = torch.zeros(r, dtype=torch.int64)
        # stopping as scikit-learn's MiniBatchKMeans: no improvement of the smoothed batch
        # inertia for 10 steps; or centres calm (shift below tol) for 10 steps
        alpha = min(1.0, 2.0 * bs / (n + 1))
        ewa, best_ewa, no_gain, calm = None, float("inf"), 0, 0
        for _ in range(steps):
            idx = torch.randint(0, n, (bs,), generator=gen, device=xt.device)
            wb = xw1t[-1, idx]
            sums, mind = _e_step(xt[:, idx], x_sq[idx], xw1t[:, idx], c)
            batch_inertia = float((mind @ wb).min() / wb.sum().clamp_min(tiny))
            cnt = sums[..., -1]
            counts += cnt
            # per-centre rate 1/count: each centre is the running mean of its samples
            rate = (cnt / counts.clamp_min(tiny))[..., None]
            batch_mean = sums[..., :-1] / cnt.clamp_min(tiny)[..., None]
            new_c = torch.where(cnt[..., None] > 0, c + rate * (batch_mean - c), c)
            shift = float(((new_c - c) ** 2).sum((1, 2)).max())
            c = new_c
            n_iter += 1
            ewa = batch_inertia if ewa is None else (1 - alpha) * ewa + alpha * batch_inertia
            if ewa < best_ewa:
                best_ewa, no_gain = ewa, 0
            else:
                no_gain += 1
            calm = calm + 1 if shift <= tol else 0
            if calm >= 10 or no_gain >= 10:
                break
        return c, n_iter

    def _distances(self, X: ArrayLike) -> tuple[torch.Tensor, object]:
        check_fitted(self, "cluster_centers_")
        x, kind = as_matrix(X, "X", n_features=self.n_features_in_)
        c = self.cluster_centers_.to(device=x.device, dtype=x.dtype)
        return torch.cdist(x, c) ** 2, kind

    @threads_by_work(_predict_work)
    def predict(self, X: ArrayLike) -> ArrayLike:
        """(N,) index of the nearest centre."""
        d, kind = self._distances(X)
        return kind.wrap(d.argmin(1))

    @threads_by_work(_predict_work)
    def transform(self, X: ArrayLike) -> ArrayLike:
        """(N, k) Euclidean distances to the centres."""
        d, kind = self._distances(X)
        return kind.wrap(d.sqrt())

    @threads_by_work(_predict_work)
    def score(self, X: ArrayLike, sample_weight: ArrayLike | None = None) -> float:
        """Negative (weighted) inertia of ``X`` under the fitted centres."""
        d, _ = self._distances(X)
        w = as_sample_weight(sample_weight, d.shape[0], device=d.device, dtype=d.dtype)
        return -float((w * d.min(1).values).sum())

    def to_torchscript(self, dtype: torch.dtype = torch.float32) -> torch.jit.ScriptModule:
        """Scripted predictor: (N, D) -> (N,) int64 nearest-centre index."""
        check_fitted(self, "cluster_centers_")
        return self._script(_NearestCentre(self.cluster_centers_.detach().cpu().to(dtype)))


class _KernelRegression(nn.Module):
    def __init__(self, centres: torch.Tensor, values: torch.Tensor, bandwidth: float) -> None:
        super().__init__()
        self.register_buffer("centres", centres)
        self.register_buffer("values", values)
        self.inv_two_lambda_sq = 1.0 / (2.0 * bandwidth * bandwidth)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        d = torch.cdist(x.to(self.centres.dtype), self.centres) ** 2
        a = torch.softmax(-d * self.inv_two_lambda_sq, dim=1)
        return a @ self.values


class KMeansRegressor(BaselineModel):
    """Howard et al. (JPL) section 4.1: k-means on the inputs, Gaussian-weighted per-cluster targets.

    ``T(v) = sum_k T_k exp(-|v - mu_k|^2 / 2 lambda^2) / sum_k exp(-|v - mu_k|^2 / 2 lambda^2)``
    with ``T_k`` the (weighted) mean target of cluster k.

    Args:
        k: clusters (K = 4 in the paper).
        bandwidth: lambda, in input units (0.1 in the paper, for normalised colour).
        n_init, max_iter, tol, batch_size, seed: passed to :class:`KMeans`.

    Attributes after fit:
        cluster_centers_: (k, D); cluster_values_: (k,) mean target per cluster.
    """

    _state_attrs = ("cluster_centers_", "cluster_values_", "n_features_in_")

    def __init__(
        self,
        k: int = 4,
        bandwidth: float = 0.1,
        n_init: int = 10,
        max_iter: int = 300,
        tol: float = 1e-4,
        batch_size: int | None = None,
        seed: int = 0,
    ) -> None:
        check_positive(bandwidth, "bandwidth")
        self.k = int(k)
        self.bandwidth = float(bandwidth)
        self.n_init = int(n_init)
        self.max_iter = int(max_iter)
        self.tol = float(tol)
        self.batch_size = batch_size
        self.seed = int(seed)
        self.cluster_centers_: torch.Tensor | None = None
        self.cluster_values_: torch.Tensor | None = None
        self.n_features_in_: int | None = None

    @threads_by_work(input_work)  # the k-means inside picks its own
    def fit(
        self, X: ArrayLike, y: ArrayLike, sample_weight: ArrayLike | None = None
    ) -> KMeansRegressor:
        """Fit on (N, D) inputs and (N,) targets (the traversability proxy)."""
        x, _ = as_matrix(X, "X", min_samples=self.k)
        t = as_vector(y, "y", x.shape[0], dtype=x.dtype, device=x.device)
        w = as_sample_weight(sample_weight, x.shape[0], device=x.device, dtype=x.dtype)
        km = KMeans(self.k, self.n_init, self.max_iter, self.tol, self.batch_size, self.seed)
        km.fit(x, sample_weight=w)
        labels = km.labels_
        tw = torch.zeros(self.k, dtype=x.dtype, device=x.device).index_add_(0, labels, w * t)
        ws = torch.zeros(self.k, dtype=x.dtype, device=x.device).index_add_(0, labels, w)
        # a cluster with no weight (cannot happen after Lloyd, can after mini-batch) gets the global mean
        glob = (w * t).sum() / w.sum()
        self.cluster_values_ = torch.where(ws > 0, tw / ws.clamp_min(1e-300), glob)
        self.cluster_centers_ = km.cluster_centers_
        self.n_features_in_ = x.shape[1]
        return self

    @threads_by_work(lambda self, X: n_elements(X) * self.k)
    def predict(self, X: ArrayLike) -> ArrayLike:
        """(N,) regressed target."""
        check_fitted(self, "cluster_centers_")
        x, kind = as_matrix(X, "X", n_features=self.n_features_in_)
        c = self.cluster_centers_.to(device=x.device, dtype=x.dtype)
        v = self.cluster_values_.to(device=x.device, dtype=x.dtype)
        d = torch.cdist(x, c) ** 2
        a = torch.softmax(-d / (2.0 * self.bandwidth**2), dim=1)
        return kind.wrap(a @ v)

    def to_torchscript(self, dtype: torch.dtype = torch.float32) -> torch.jit.ScriptModule:
        """Scripted predictor: (N, D) -> (N,) regressed target."""
        check_fitted(self, "cluster_centers_")
        module = _KernelRegression(
            self.cluster_centers_.detach().cpu().to(dtype),
            self.cluster_values_.detach().cpu().to(dtype),
            self.bandwidth,
        )
        return self._script(module)
