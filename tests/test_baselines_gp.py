"""GaussianProcess against scikit-learn's GaussianProcessRegressor(C * RBF + WhiteKernel)."""

import numpy as np
import pytest
import torch
from sklearn.datasets import load_diabetes, make_friedman1
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, WhiteKernel
from sklearn.gaussian_process.kernels import ConstantKernel as C
from sklearn.preprocessing import StandardScaler

from trav_nets.baselines import GaussianProcess

# the 2-core CI box is shared; intra-op threads only add contention at these sizes
pytestmark = pytest.mark.usefixtures("one_thread")


def _sine(n=180, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-3, 3, (n, 2))
    return x, np.sin(x[:, 0]) * np.cos(0.5 * x[:, 1]) + 0.1 * rng.normal(size=n)


def _friedman():
    return make_friedman1(200, n_features=5, noise=0.5, random_state=0)


def _diabetes():
    x, y = load_diabetes(return_X_y=True)
    return StandardScaler().fit_transform(x[:200]), y[:200]


DATA = {"sine": _sine(), "friedman1": _friedman(), "diabetes": _diabetes()}


def _train_test(name):
    x, y = DATA[name]
    n = int(0.75 * len(y))
    return x[:n], x[n:], y[:n], y[n:]


@pytest.mark.parametrize("name", list(DATA))
@pytest.mark.parametrize("normalize_y", [True, False])
def test_fixed_hyperparameters_match_sklearn(name, normalize_y):
    xtr, xte, ytr, _ = _train_test(name)
    ls, sf, sn = 1.7, 0.8, 0.05
    ref = GaussianProcessRegressor(
        C(sf) * RBF(ls) + WhiteKernel(sn), optimizer=None, alpha=0.0, normalize_y=normalize_y
    ).fit(xtr, ytr)
    ours = GaussianProcess(
        optimize=False, lengthscale=ls, signal_var=sf, noise_var=sn, normalize_y=normalize_y
    ).fit(xtr, ytr)
    mean_ref, std_ref = ref.predict(xte, return_std=True)
    # scikit-learn's std includes the WhiteKernel noise: include_noise=True
    mean, std = ours.predict(xte, return_std=True, include_noise=True)
    np.testing.assert_allclose(mean, mean_ref, rtol=1e-6, atol=1e-9 * np.abs(mean_ref).max())
    np.testing.assert_allclose(std, std_ref, rtol=1e-6)
    _, std_f = ours.predict(xte, return_std=True)
    np.testing.assert_allclose(std_f**2, std_ref**2 - sn * ours.y_scale_**2, rtol=1e-5, atol=1e-9)
    np.testing.assert_allclose(
        ours.log_marginal_likelihood_, ref.log_marginal_likelihood_value_, rtol=1e-9
    )


def test_fixed_ard_hyperparameters_match_sklearn():
    xtr, xte, ytr, _ = _train_test("friedman1")
    ls = np.array([0.5, 1.0, 2.0, 4.0, 8.0])
    ref = GaussianProcessRegressor(
        C(1.3) * RBF(ls) + WhiteKernel(0.1), optimizer=None, alpha=0.0, normalize_y=True
    ).fit(xtr, ytr)
    ours = GaussianProcess("ard", optimize=False, lengthscale=ls, signal_var=1.3, noise_var=0.1)
    mean, std = ours.fit(xtr, ytr).predict(xte, return_std=True, include_noise=True)
    mean_ref, std_ref = ref.predict(xte, return_std=True)
    np.testing.assert_allclose(mean, mean_ref, rtol=1e-6)
    np.testing.assert_allclose(std, std_ref, rtol=1e-6)


@pytest.fixture(scope="module")
def optimised():
    out = {}
    for name in DATA:
        xtr, xte, ytr, yte = _train_test(name)
        ref = GaussianProcessRegressor(
            C(1.0) * RBF(1.0) + WhiteKernel(1.0),
            n_restarts_optimizer=2,
            alpha=0.0,
            normalize_y=True,
            random_state=0,
        ).fit(xtr, ytr)
        ours = GaussianProcess("rbf", restarts=3).fit(xtr, ytr)
        out[name] = (ref, ours)
    return out


@pytest.mark.parametrize("name", list(DATA))
def test_fitted_lml_and_rmse_match_sklearn(optimised, name):
    _, xte, _, yte = _train_test(name)
    ref, ours = optimised[name]
    lml_ref = ref.log_marginal_likelihood_value_
    assert ours.log_marginal_likelihood_ >= lml_ref - 0.01 * abs(lml_ref)
    rmse_ref = np.sqrt(np.mean((ref.predict(xte) - yte) ** 2))
    rmse = np.sqrt(np.mean((ours.predict(xte) - yte) ** 2))
    assert rmse <= 1.02 * rmse_ref, (rmse, rmse_ref)


def test_fitted_ard_lml_matches_sklearn():
    xtr, _, ytr, _ = _train_test("friedman1")
    ref = GaussianProcessRegressor(
        C(1.0) * RBF(np.ones(5)) + WhiteKernel(1.0), alpha=0.0, normalize_y=True, random_state=0
    ).fit(xtr, ytr)
    ours = GaussianProcess("ard", restarts=1).fit(xtr, ytr)
    lml_ref = ref.log_marginal_likelihood_value_
    assert ours.log_marginal_likelihood_ >= lml_ref - 0.01 * abs(lml_ref)


def test_gradient_matches_finite_differences():
    x, y = _sine(60)
    gp = GaussianProcess("ard")
    xt, yt = torch.as_tensor(x), torch.as_tensor(y - y.mean())
    theta = np.log([0.7, 1.3, 0.9, 0.2])
    _, grad = gp._neg_lml(torch.as_tensor(theta), xt, yt)
    eps = 1e-6
    num = []
    for i in range(theta.size):
        e = np.zeros_like(theta)
        e[i] = eps
        hi = gp._neg_lml(torch.as_tensor(theta + e), xt, yt, grad=False)[0]
        lo = gp._neg_lml(torch.as_tensor(theta - e), xt, yt, grad=False)[0]
        num.append((hi - lo) / (2 * eps))
    np.testing.assert_allclose(grad, num, rtol=1e-5, atol=1e-6)


def test_sparse_mode_is_close_to_exact():
    x, y = _sine(1200, seed=1)
    xte = np.random.default_rng(5).uniform(-3, 3, (200, 2))
    kwargs = {"optimize": False, "lengthscale": 1.2, "signal_var": 1.0, "noise_var": 0.02}
    exact = GaussianProcess(**kwargs).fit(x, y)
    sparse = GaussianProcess(max_exact=500, n_inducing=150, **kwargs).fit(x, y)
    assert sparse.sparse_ and not exact.sparse_
    m_e, s_e = exact.predict(xte, return_std=True)
    m_s, s_s = sparse.predict(xte, return_std=True)
    # inducing points cover a smooth 2-D function well: means within 2% of the signal range
    assert np.abs(m_s - m_e).max() < 0.02 * np.ptp(m_e)
    assert np.abs(s_s - s_e).max() < 0.05 * s_e.max() + 1e-3


def test_duplicated_inputs_need_jitter_not_an_error():
    x = np.repeat(np.linspace(0, 1, 20)[:, None], 3, 0)
    y = np.sin(6 * x[:, 0])
    gp = GaussianProcess(optimize=False, lengthscale=0.3, signal_var=1.0, noise_var=1e-12).fit(x, y)
    np.testing.assert_allclose(gp.predict(x[:20]), y[:20], atol=1e-3)


def test_float32_torch_inputs_and_batches():
    x, y = _sine(100)
    gp = GaussianProcess(restarts=1, batch_size=7).fit(torch.as_tensor(x, dtype=torch.float32), y)
    mean, std = gp.predict(torch.as_tensor(x, dtype=torch.float32), return_std=True)
    assert mean.dtype == torch.float32 and std.shape == (100,)
    full = GaussianProcess(restarts=1).fit(x, y).predict(x)
    np.testing.assert_allclose(mean.numpy(), full, rtol=1e-4, atol=1e-4)


def test_optimize_false_needs_hyperparameters():
    with pytest.raises(ValueError, match="needs lengthscale"):
        GaussianProcess(optimize=False)
    with pytest.raises(ValueError, match="sample_weight"):
        GaussianProcess().fit(*_sine(20), sample_weight=np.ones(20))


def test_screened_restarts_reach_sklearns_optimum(optimised):
    # restarts screened on a 60-sample subset, best one polished on all samples
    xtr, _, ytr, _ = _train_test("friedman1")
    ref, _ = optimised["friedman1"]
    ours = GaussianProcess("rbf", restarts=3, screen_size=60).fit(xtr, ytr)
    lml_ref = ref.log_marginal_likelihood_value_
    assert ours.log_marginal_likelihood_ >= lml_ref - 0.01 * abs(lml_ref)


def test_permuting_the_samples_does_not_change_predictions():
    x, y = _sine(80)
    xq = np.random.default_rng(3).uniform(-3, 3, (30, 2))
    kw = {"optimize": False, "lengthscale": 0.9, "signal_var": 1.1, "noise_var": 0.03}
    perm = np.random.default_rng(4).permutation(80)
    m1, s1 = GaussianProcess(**kw).fit(x, y).predict(xq, return_std=True)
    m2, s2 = GaussianProcess(**kw).fit(x[perm], y[perm]).predict(xq, return_std=True)
    np.testing.assert_allclose(m2, m1, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(s2, s1, rtol=1e-9, atol=1e-12)
