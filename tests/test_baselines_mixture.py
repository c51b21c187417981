"""GaussianMixture against sklearn.mixture.GaussianMixture; MixtureDiscriminant against
a reference built from scikit-learn mixtures (Howard et al. (JPL) section 4.2)."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.datasets import load_iris, load_wine, make_blobs
from sklearn.mixture import GaussianMixture as SkGaussianMixture

from trav_nets.baselines import GaussianMixture, MixtureDiscriminant

# the 2-core CI box is shared; intra-op threads only add contention at these sizes
pytestmark = pytest.mark.usefixtures("one_thread")


DATA = {
    "blobs_3d": (make_blobs(1500, 3, centers=4, random_state=0)[0], [2, 4]),
    "iris": (load_iris().data, [2, 3]),
    "wine": (load_wine().data, [2, 3]),
    "rgb_like": (np.random.default_rng(1).dirichlet([2, 3, 4], 2000), [3]),
}


@pytest.mark.parametrize("name", list(DATA))
def test_log_likelihood_matches_sklearn(name):
    x, ks = DATA[name]
    for k in ks:
        ref = SkGaussianMixture(k, covariance_type="full", n_init=3, random_state=0).fit(x)
        ours = GaussianMixture(k, n_init=3).fit(x)
        ll_ref, ll = ref.score(x), ours.score(x)
        assert ll >= ll_ref - 0.01 * abs(ll_ref), (k, ll, ll_ref)
        # score() is the mean of score_samples, checked with scipy's density
        from scipy.stats import multivariate_normal

        dens = sum(
            float(w) * multivariate_normal(m.numpy(), c.numpy()).pdf(x)
            for w, m, c in zip(ours.weights_, ours.means_, ours.covariances_)
        )
        np.testing.assert_allclose(ll, np.log(dens).mean(), rtol=1e-8)


def test_same_init_gives_sklearns_em_path():
    # started from the same hard assignment, one EM step equals scikit-learn's M-step
    x = load_iris().data
    ref = SkGaussianMixture(3, max_iter=1, init_params="random_from_data", random_state=0)
    ours = GaussianMixture(3)
    resp = np.eye(3)[np.arange(len(x)) % 3]
    w, m, c = ours._m_step(
        torch.as_tensor(x), torch.ones(len(x), dtype=torch.float64), torch.as_tensor(resp)
    )
    from sklearn.mixture._gaussian_mixture import _estimate_gaussian_parameters

    nk, means, covs = _estimate_gaussian_parameters(x, resp, 1e-6, "full")
    np.testing.assert_allclose(m.numpy(), means, rtol=1e-10)
    np.testing.assert_allclose(c.numpy(), covs, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(w.numpy(), nk / nk.sum(), rtol=1e-10)
    del ref


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 10_000), k=st.integers(1, 4))
def test_em_is_monotone_and_weight_scale_invariant(seed, k):
    rng = np.random.default_rng(seed)
    x = np.concatenate([rng.normal(size=(60, 2)), rng.normal(3, 0.5, size=(60, 2))])
    w = rng.uniform(0.5, 2.0, 120)
    model = GaussianMixture(k, tol=0.0, max_iter=30, seed=seed).fit(x, sample_weight=w)
    path = np.array(model.lower_bound_path_)
    assert np.all(np.diff(path) >= -1e-9 * abs(path[0]))
    scaled = GaussianMixture(k, tol=0.0, max_iter=30, seed=seed).fit(x, sample_weight=7.0 * w)
    np.testing.assert_allclose(scaled.means_.numpy(), model.means_.numpy(), rtol=1e-6, atol=1e-8)


def _two_population_data(seed=0, n=1500):
    rng = np.random.default_rng(seed)
    colour = rng.normal(size=(n, 3)) * [0.3, 0.2, 0.2] + [0.4, 0.5, 0.3]
    obstacle = colour[:, 0] + 0.1 * rng.normal(size=n) > 0.5
    delta_z = np.where(obstacle, rng.uniform(0.15, 0.6, n), rng.uniform(0.0, 0.15, n))
    return colour, delta_z


def test_mixture_discriminant_matches_a_sklearn_reference():
    x, dz = _two_population_data()
    model = MixtureDiscriminant().fit(x, dz)
    t0, t1 = dz <= 0.1, dz > 0.2
    p0 = SkGaussianMixture(3, random_state=0).fit(x[t0])
    p1 = SkGaussianMixture(3, random_state=0).fit(x[t1])
    keep = t0 | t1
    ratio = p1.score_samples(x[keep]) - p0.score_samples(x[keep])
    # brute-force training-error threshold on the reference ratio
    cands = np.sort(ratio)
    errs = [np.mean((ratio > c) != t1[keep]) for c in cands]
    ref_err = min(errs)
    our_err = np.mean(model.predict(x[keep]) != t1[keep])
    assert our_err <= ref_err + 0.01, (our_err, ref_err)
    # the threshold is the error minimiser of our own ratio, checked by brute force
    ours_ratio = model.decision_function(x[keep]) + model.threshold_
    errs_ours = [np.mean((ours_ratio > c) != t1[keep]) for c in np.sort(ours_ratio)]
    assert our_err <= min(errs_ours) + 1e-12


def test_mixture_discriminant_sets_and_errors():
    x, dz = _two_population_data(n=300)
    with pytest.raises(ValueError, match="T1"):
        MixtureDiscriminant(tau1=10.0).fit(x, dz)
    with pytest.raises(ValueError, match="must not exceed"):
        MixtureDiscriminant(tau0=0.3, tau1=0.2)
    labels = (dz > 0.15).astype(float)  # a 0/1 label works as the proxy
    model = MixtureDiscriminant(k=2).fit(x, labels)
    p = model.predict_proba(x)
    np.testing.assert_allclose(p.sum(1), 1.0)
    np.testing.assert_array_equal(model.predict(x), (p[:, 1] > 0.5).astype(int))
