"""KMeans and KMeansRegressor against scikit-learn and closed forms."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.cluster import KMeans as SkKMeans
from sklearn.datasets import load_digits, load_iris, make_blobs

from trav_nets.baselines import KMeans, KMeansRegressor

# the 2-core CI box is shared; intra-op threads only add contention at these sizes
pytestmark = pytest.mark.usefixtures("one_thread")


DATA = {
    "blobs": (make_blobs(3000, 3, centers=6, cluster_std=1.5, random_state=0)[0], 6),
    "uniform_pixels": (np.random.default_rng(0).random((5000, 3)).astype(np.float32), 4),
    "iris": (load_iris().data, 3),
    "digits": (load_digits().data, 10),
}


@pytest.mark.parametrize("name", list(DATA))
def test_inertia_matches_sklearn(name):
    x, k = DATA[name]
    ref = SkKMeans(k, n_init=10, random_state=0).fit(x)
    ours = KMeans(k, n_init=10).fit(x)
    assert ours.inertia_ <= 1.01 * ref.inertia_, (ours.inertia_, ref.inertia_)
    # inertia_ is what the centres give, computed independently here
    d = ((x[:, None, :] - ours.cluster_centers_.numpy()[None]) ** 2).sum(-1).min(1)
    np.testing.assert_allclose(ours.inertia_, d.sum(), rtol=1e-4)


def test_minibatch_inertia_within_3_percent():
    x, _ = make_blobs(60_000, 3, centers=4, cluster_std=2.0, random_state=1)
    ref = SkKMeans(4, n_init=10, random_state=0).fit(x)
    ours = KMeans(4, n_init=3, batch_size=2048).fit(x)
    assert ours.inertia_ <= 1.03 * ref.inertia_, (ours.inertia_, ref.inertia_)


def test_weighted_kmeans_matches_sklearn():
    x, _ = make_blobs(800, 2, centers=3, random_state=2)
    w = np.random.default_rng(0).uniform(0.1, 5.0, len(x))
    ref = SkKMeans(3, n_init=10, random_state=0).fit(x, sample_weight=w)
    ours = KMeans(3, n_init=10).fit(x, sample_weight=w)
    assert ours.inertia_ <= 1.01 * ref.inertia_


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), k=st.integers(1, 6), scale=st.floats(1e-2, 1e2))
def test_lloyd_is_monotone_and_invariant(seed, k, scale):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(150, 3)) * rng.uniform(0.5, 2.0, 3)
    w = rng.uniform(0.2, 2.0, 150)
    model = KMeans(k, n_init=2, seed=seed, tol=0.0, max_iter=50).fit(x, sample_weight=w)
    path = model.inertia_path_.numpy()
    assert np.all(np.diff(path) <= 1e-9 * path[0])  # Lloyd never increases the objective
    # scaling every weight changes neither the seeding distribution nor the centres
    scaled = KMeans(k, n_init=2, seed=seed, tol=0.0, max_iter=50).fit(x, sample_weight=w * scale)

    def ordered(c):  # the order of the clusters is arbitrary
        c = c.numpy()
        return c[np.lexsort(c.T[::-1])]

    np.testing.assert_allclose(
        ordered(scaled.cluster_centers_), ordered(model.cluster_centers_), atol=1e-8
    )
    np.testing.assert_allclose(scaled.inertia_, scale * model.inertia_, rtol=1e-7)
    # with k well-separated clusters the optimum is unique: a permutation of the samples
    # (which changes every random draw of the seeding) must find the same partition
    centres = 20.0 * np.stack([np.arange(k), np.arange(k) % 2, np.zeros(k)], 1)
    xs = centres[np.arange(150) % k] + rng.normal(size=(150, 3))
    perm = rng.permutation(150)
    permuted = KMeans(k, n_init=5, seed=seed).fit(xs[perm], sample_weight=w[perm])
    best = KMeans(k, n_init=5, seed=seed).fit(xs, sample_weight=w)
    np.testing.assert_allclose(permuted.inertia_, best.inertia_, rtol=1e-6)


def test_kmeans_predict_and_transform_agree_with_centres():
    x, k = DATA["blobs"]
    m = KMeans(k, n_init=2).fit(x)
    d = np.sqrt(((x[:, None, :] - m.cluster_centers_.numpy()[None]) ** 2).sum(-1))
    np.testing.assert_allclose(m.transform(x), d, rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(m.predict(x), d.argmin(1))
    np.testing.assert_array_equal(m.labels_.numpy(), d.argmin(1))


def test_too_few_samples_for_k():
    with pytest.raises(ValueError, match="at least 5 samples"):
        KMeans(5).fit(np.zeros((3, 2)))


def test_kmeans_regressor_is_the_papers_formula():
    # Howard et al. (JPL) section 4.1 with K = 4 and lambda = 0.1 on normalised-colour-like inputs
    rng = np.random.default_rng(0)
    centres = np.array([[0.2, 0.3], [0.5, 0.2], [0.3, 0.6], [0.7, 0.7]])
    lab = rng.integers(0, 4, 2000)
    v = centres[lab] + 0.03 * rng.normal(size=(2000, 2))
    proxy = np.array([0.0, 0.05, 0.3, 0.5])[lab] + 0.01 * rng.normal(size=2000)
    model = KMeansRegressor().fit(v, proxy)
    assert model.k == 4 and model.bandwidth == 0.1
    mu = model.cluster_centers_.numpy()
    # per-cluster mean target from the nearest-centre partition, by hand
    part = ((v[:, None] - mu[None]) ** 2).sum(-1).argmin(1)
    t_k = np.array([proxy[part == j].mean() for j in range(4)])
    np.testing.assert_allclose(model.cluster_values_.numpy(), t_k, rtol=1e-10)
    q = rng.uniform(0, 1, (50, 2))
    e = np.exp(-((q[:, None] - mu[None]) ** 2).sum(-1) / (2 * 0.1**2))
    np.testing.assert_allclose(model.predict(q), (e * t_k).sum(1) / e.sum(1), rtol=1e-8)
    sk = SkKMeans(4, n_init=10, random_state=0).fit(v)
    assert np.allclose(np.sort(mu, 0), np.sort(sk.cluster_centers_, 0), atol=1e-3)
