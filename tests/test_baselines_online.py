"""OnlineClusters (Kim et al. (LAGR) section 4): hand-computed streams and eq. 1 by hand."""

import numpy as np
import pytest
import torch

from trav_nets.baselines import OnlineClusters
from trav_nets.baselines.online_clusters import chi2_distance


def _eq1(p, q, w_v, n_visual=8):
    def part(a, b):
        s = 0.0
        for ai, bi in zip(a, b):
            if ai + bi > 0:
                s += (ai - bi) ** 2 / (2 * (ai + bi))
        return s

    return w_v * part(p[:n_visual], q[:n_visual]) + (1 - w_v) * part(p[n_visual:], q[n_visual:])


def test_chi2_distance_is_eq1():
    rng = np.random.default_rng(0)
    pv, pz = rng.dirichlet(np.ones(8), 6), rng.dirichlet(np.ones(5), 6)
    pv[0, :3] = 0  # empty bins on both sides count as zero
    p = np.c_[pv, pz]
    d = chi2_distance(torch.as_tensor(p), torch.as_tensor(p[:4]), 0.7, 8).numpy()
    expected = np.array([[_eq1(a, b, 0.7) for b in p[:4]] for a in p])
    np.testing.assert_allclose(d, expected, rtol=1e-12)


def test_assign_or_create_with_running_means():
    x = np.array([[0.0], [0.1], [1.0], [0.2], [1.05], [3.0]])
    model = OnlineClusters(0.25, distance="euclidean").fit(x)
    # 0 -> new c0; 0.1 joins (mean .05); 1.0 new c1; 0.2 joins c0 (mean .1);
    # 1.05 joins c1 (mean 1.025); 3.0 new c2
    np.testing.assert_array_equal(model.labels_.numpy(), [0, 0, 1, 0, 1, 2])
    np.testing.assert_allclose(model.cluster_centers_.numpy()[:, 0], [0.1, 1.025, 3.0])
    np.testing.assert_allclose(model.counts_.numpy(), [3, 2, 1])


def test_partial_fit_equals_one_pass_and_no_pruning():
    rng = np.random.default_rng(1)
    x = np.c_[rng.dirichlet(np.ones(8), 400), rng.dirichlet(np.ones(5), 400)]
    whole = OnlineClusters(0.15).fit(x)
    stream = OnlineClusters(0.15)
    for chunk in np.array_split(x, 7):
        stream.partial_fit(chunk)
    np.testing.assert_allclose(stream.cluster_centers_.numpy(), whole.cluster_centers_.numpy())
    assert float(whole.counts_.sum()) == 400  # every sample counted, singletons kept
    assert int((whole.counts_ == 1).sum()) > 0
    # every sample was within radius of its cluster mean at the time it joined, and no
    # two founding samples are within radius of each other at founding time: check the
    # weaker end-state fact that predict picks the nearest mean under eq. 1
    d = np.array([[_eq1(a, b, 0.5) for b in whole.cluster_centers_.numpy()] for a in x[:50]])
    np.testing.assert_array_equal(whole.predict(x[:50]), d.argmin(1))


def test_kmeans_seeding_of_the_first_frame():
    rng = np.random.default_rng(2)
    x = np.concatenate([rng.normal(0, 0.05, (100, 2)), rng.normal(1, 0.05, (100, 2))])
    model = OnlineClusters(0.3, distance="euclidean", init_k=2).fit(x)
    assert model.cluster_centers_.shape == (2, 2)
    model.partial_fit(np.array([[5.0, 5.0], [0.0, 0.02]]))
    assert model.cluster_centers_.shape == (3, 2)


def test_chi2_rejects_negative_features():
    with pytest.raises(ValueError, match="non-negative"):
        OnlineClusters(0.1).fit(-np.ones((3, 13)))
