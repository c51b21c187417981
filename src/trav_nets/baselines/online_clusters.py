"""Online hypersphere clustering of appearance vectors (Kim et al. (LAGR), section 4).

Every cluster is a hypersphere of fixed radius r around its running mean. A new sample
joins the nearest cluster if it lies within r of its mean (and moves that mean), and
otherwise founds a new cluster at itself; clusters are never pruned, because small
clusters are often the rare obstacles. The distance is the chi-square distance of eq. 1,

    Dist(p, q) = w_v sum_{i < n_visual} (p_i - q_i)^2 / (2 (p_i + q_i))
               + (1 - w_v) sum_{i >= n_visual} (p_i - q_i)^2 / (2 (p_i + q_i))

(0/0 counted as 0; 8 orientation bins then 5 height bins in the paper), or Euclidean.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from trav_nets.baselines._threads import input_work, n_elements, threads_by_work
from trav_nets.baselines._validation import (
    ArrayLike,
    as_matrix,
    as_sample_weight,
    check_fitted,
    check_positive,
)
from trav_nets.baselines.io import BaselineModel
from trav_nets.baselines.kmeans import KMeans


def chi2_distance(
    x: torch.Tensor, centres: torch.Tensor, w_v: float, n_visual: int
) -> torch.Tensor:
    """Eq. 1 between samples (N, D) and centres (M, D) -> (N, M)."""
    num = (x[:, None, :] - centres[None, :, :]) ** 2
    den = 2.0 * (x[:, None, :] + centres[None, :, :])
    terms = torch.where(den > 0, num / den.clamp_min(1e-300), torch.zeros_like(num))
    weight = torch.full((x.shape[1],), 1.0 - w_v, dtype=x.dtype, device=x.device)
    weight[:n_visual] = w_v
    return terms @ weight


class _NearestCluster(nn.Module):
    def __init__(self, centres: torch.Tensor, w_v: float, n_visual: int, chi2: bool) -> None:
        super().__init__()
        self.register_buffer("centres", centres)
        self.w_v = w_v
        self.n_visual = n_visual
        self.chi2 = chi2

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x.to(self.centres.dtype)
        if not self.chi2:
            return torch.cdist(x, self.centres).argmin(dim=1)
        num = (x[:, None, :] - self.centres[None, :, :]) ** 2
        den = 2.0 * (x[:, None, :] + self.centres[None, :, :])
        terms = torch.where(den > 0, num / den.clamp_min(1e-300), torch.zeros_like(num))
        weight = torch.full((x.shape[1],), 1.0 - self.w_v, dtype=x.dtype, device=x.device)
        weight[: self.n_visual] = self.w_v
        return (terms @ weight).argmin(dim=1)


class OnlineClusters(BaselineModel):
    """Assign-or-create clustering with fixed-radius hyperspheres and running means.

    Args:
        radius: r, in units of the distance (chi-square of eq. 1, or Euclidean).
        distance: ``"chi2"`` (inputs must be non-negative histograms) or ``"euclidean"``.
        w_v: weight of the first ``n_visual`` (visual) features in eq. 1.
        n_visual: features counted as visual in eq. 1 (8 orientation bins in the paper).
        init_k: if > 0, the first batch seeds ``init_k`` clusters by k-means (the paper
            starts "with the first frame using a K-means clustering algorithm with a small
            value of K"); assign-or-create continues from the next batch on.
        max_clusters: safety bound; exceeding it raises (the paper needs fewer than 1000).

    Attributes:
        cluster_centers_ (M, D), counts_ (M,) total weight per cluster, labels_ (N,)
        clusters of the last batch passed to ``fit``/``partial_fit``.
    """

    _state_attrs = ("cluster_centers_", "counts_", "n_features_in_")

    def __init__(
        self,
        radius: float,
        distance: str = "chi2",
        w_v: float = 0.5,
        n_visual: int = 8,
        init_k: int = 0,
        max_clusters: int = 100_000,
    ) -> None:
        check_positive(radius, "radius")
        if distance not in ("chi2", "euclidean"):
            raise ValueError(f"distance: expected 'chi2' or 'euclidean', got {distance!r}")
        if not 0.0 <= w_v <= 1.0:
            raise ValueError(f"w_v: expected a weight in [0, 1], got {w_v}")
        self.radius = float(radius)
        self.distance = distance
        self.w_v = float(w_v)
        self.n_visual = int(n_visual)
        self.init_k = int(init_k)
        self.max_clusters = int(max_clusters)
        self.cluster_centers_: torch.Tensor | None = None
        self.counts_: torch.Tensor | None = None
        self.labels_: torch.Tensor | None = None
        self.n_features_in_: int | None = None

    def _predict_work(self, X: ArrayLike) -> int:
        """(N, M, D): distances of every sample to every cluster."""
        m = 0 if self.cluster_centers_ is None else self.cluster_centers_.shape[0]
        return n_elements(X) * m

    def _dist(self, x: torch.Tensor, centres: torch.Tensor) -> torch.Tensor:
        if self.distance == "chi2":
            return chi2_distance(x, centres, self.w_v, self.n_visual)
        return torch.cdist(x, centres)

    def _check(self, X: ArrayLike) -> tuple[torch.Tensor, object]:
        x, kind = as_matrix(X, "X", dtype=torch.float64, n_features=self.n_features_in_)
        if self.distance == "chi2" and bool((x < 0).any()):
            raise ValueError("X: the chi-square distance needs non-negative (histogram) features")
        return x, kind

    def fit(
        self, X: ArrayLike, y: ArrayLike | None = None, sample_weight: ArrayLike | None = None
    ) -> OnlineClusters:
        """Forget all clusters, then :meth:`partial_fit` on (N, D) ``X``."""
        self.cluster_centers_ = None
        self.counts_ = None
        self.n_features_in_ = None
        return self.partial_fit(X, sample_weight=sample_weight)

    @threads_by_work(input_work)  # the loop over samples is numpy
    def partial_fit(
        self, X: ArrayLike, y: ArrayLike | None = None, sample_weight: ArrayLike | None = None
    ) -> OnlineClusters:
        """Process (N, D) samples in order: join the nearest cluster within ``radius``
        (moving its mean) or found a new one."""
        x, _ = self._check(X)
        w = as_sample_weight(sample_weight, x.shape[0], device=torch.device("cpu"))
        xn, wn = x.cpu().numpy(), w.numpy()
        labels = np.empty(x.shape[0], dtype=np.int64)
        start = 0
        if self.cluster_centers_ is None:
            self.n_features_in_ = x.shape[1]
            if self.init_k > 0:
                km = KMeans(min(self.init_k, x.shape[0]), n_init=3).fit(x, sample_weight=w)
                lab = km.labels_.cpu()
                counts = torch.zeros(km.k, dtype=torch.float64).index_add_(0, lab, w)
                keep = counts > 0
                centres = km.cluster_centers_.cpu()[keep].numpy()
                counts_np = counts[keep].numpy()
                remap = np.cumsum(keep.numpy()) - 1
                labels[:] = remap[lab.numpy()]
                start = x.shape[0]
            else:
                centres, counts_np = xn[:1].copy(), wn[:1].copy()
                labels[0] = 0
                start = 1
        else:
            centres = self.cluster_centers_.cpu().numpy()
            counts_np = self.counts_.cpu().numpy()
        centres, counts_np = self._stream(xn, wn, labels, start, centres, counts_np)
        dev = x.device
        self.cluster_centers_ = torch.from_numpy(centres).to(dev)
        self.counts_ = torch.from_numpy(counts_np).to(dev)
        self.labels_ = torch.from_numpy(labels).to(dev)
        return self

    def _stream(
        self,
        x: np.ndarray,
        w: np.ndarray,
        labels: np.ndarray,
        start: int,
        centres: np.ndarray,
        counts: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        # the loop is sequential by definition (each sample may found a cluster); numpy
        # keeps its per-sample cost at a few microseconds
        n_c = centres.shape[0]
        cap = max(16, 2 * n_c)
        buf = np.empty((cap, x.shape[1]))
        buf[:n_c] = centres
        cnt = np.empty(cap)
        cnt[:n_c] = counts
        chi2 = self.distance == "chi2"
        weight = np.full(x.shape[1], 1.0 - self.w_v)
        weight[: self.n_visual] = self.w_v
        for i in range(start, x.shape[0]):
            v = x[i]
            c = buf[:n_c]
            if chi2:
                num = (c - v) ** 2
                den = 2.0 * (c + v)
                with np.errstate(divide="ignore", invalid="ignore"):
                    d = np.where(den > 0, num / den, 0.0) @ weight
            else:
                d = np.sqrt(((c - v) ** 2).sum(1))
            j = int(np.argmin(d))
            if d[j] <= self.radius:
                cnt[j] += w[i]
                if cnt[j] > 0:
                    buf[j] += (w[i] / cnt[j]) * (v - buf[j])
                labels[i] = j
            else:
                if n_c >= self.max_clusters:
                    raise ValueError(
                        f"OnlineClusters: more than max_clusters={self.max_clusters} clusters; "
                        f"radius {self.radius} is too small for this data"
                    )
                if n_c == cap:
                    cap *= 2
                    buf = np.concatenate([buf, np.empty_like(buf)])
                    cnt = np.concatenate([cnt, np.empty_like(cnt)])
                buf[n_c] = v
                cnt[n_c] = w[i]
                labels[i] = n_c
                n_c += 1
        return buf[:n_c].copy(), cnt[:n_c].copy()

    @threads_by_work(_predict_work)
    def predict(self, X: ArrayLike) -> ArrayLike:
        """(N,) nearest existing cluster (no cluster is created or moved)."""
        check_fitted(self, "cluster_centers_")
        x, kind = self._check(X)
        return kind.wrap(self._dist(x, self.cluster_centers_.to(x.device)).argmin(1))

    @threads_by_work(_predict_work)
    def transform(self, X: ArrayLike) -> ArrayLike:
        """(N, M) distances to the cluster means."""
        check_fitted(self, "cluster_centers_")
        x, kind = self._check(X)
        return kind.wrap(self._dist(x, self.cluster_centers_.to(x.device)))

    def to_torchscript(self, dtype: torch.dtype = torch.float32) -> torch.jit.ScriptModule:
        """Scripted predictor: (N, D) -> (N,) int64 nearest cluster."""
        check_fitted(self, "cluster_centers_")
        module = _NearestCluster(
            self.cluster_centers_.detach().cpu().to(dtype),
            self.w_v,
            self.n_visual,
            self.distance == "chi2",
        )
        return self._script(module)
