"""Quality at the papers' sizes (the benchmark's cases, asserted). Slow: run with -m slow."""

import numpy as np
import pytest

from trav_nets.baselines import AdaBoost, GaussianProcess, KMeans

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("one_thread")]


def _gp_data(n, d, seed):
    # like benchmarks/baselines.py: a smooth cost of a few of 24 features, plus noise
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, (n, d))
    f = np.sin(2 * x[:, 0]) + 0.5 * np.cos(3 * x[:, 1]) * x[:, 2] + 0.3 * x[:, 3:8].sum(1)
    return x, f + 0.1 * rng.normal(size=n)


def _pixels(n, seed):
    # like benchmarks/baselines.py: four terrain colours under varying light
    rng = np.random.default_rng(seed)
    base = np.array([[0.25, 0.45, 0.2], [0.45, 0.35, 0.25], [0.55, 0.55, 0.5], [0.7, 0.7, 0.75]])
    light = rng.uniform(0.7, 1.3, (n, 1))
    x = base[rng.integers(0, 4, n)] * light + 0.04 * rng.normal(size=(n, 3))
    return np.clip(x, 0, 1).astype(np.float32)


def test_adaboost_10000x112_matches_sklearn():
    from sklearn.datasets import make_classification
    from sklearn.ensemble import AdaBoostClassifier
    from sklearn.tree import DecisionTreeClassifier

    x, y = make_classification(
        12_000, 112, n_informative=24, n_redundant=16, n_classes=4, random_state=0
    )
    xtr, ytr, xte, yte = x[:10_000], y[:10_000], x[10_000:], y[10_000:]
    ref = AdaBoostClassifier(
        DecisionTreeClassifier(max_depth=1), n_estimators=100, random_state=0
    ).fit(xtr, ytr)
    samme = AdaBoost(100, scheme="samme").fit(xtr, ytr)
    ova = AdaBoost(100).fit(xtr, ytr)
    acc_ref = (ref.predict(xte) == yte).mean()
    assert abs((samme.predict(xte) == yte).mean() - acc_ref) <= 0.01
    assert (ova.predict(xte) == yte).mean() >= (samme.predict(xte) == yte).mean()


def test_gp_1500x24_reaches_sklearns_optimum():
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, WhiteKernel
    from sklearn.gaussian_process.kernels import ConstantKernel as C

    x, y = _gp_data(1650, 24, 1)
    xtr, ytr, xte, yte = x[:1500], y[:1500], x[1500:], y[1500:]
    ref = GaussianProcessRegressor(
        C(1.0) * RBF(1.0) + WhiteKernel(1.0),
        n_restarts_optimizer=2,
        alpha=0.0,
        normalize_y=True,
        random_state=0,
    ).fit(xtr, ytr)
    ours = GaussianProcess(restarts=3).fit(xtr, ytr)
    lml_ref = ref.log_marginal_likelihood_value_
    assert ours.log_marginal_likelihood_ >= lml_ref - 0.01 * abs(lml_ref)
    rmse_ref = np.sqrt(np.mean((ref.predict(xte) - yte) ** 2))
    assert np.sqrt(np.mean((ours.predict(xte) - yte) ** 2)) <= 1.02 * rmse_ref


def test_kmeans_one_frame_of_pixels():
    from sklearn.cluster import KMeans as SkKMeans

    x = _pixels(50_000, 0)
    ref = SkKMeans(4, n_init=10, random_state=0).fit(x)
    assert KMeans(4, n_init=10).fit(x).inertia_ <= 1.01 * ref.inertia_
    assert KMeans(4, n_init=10, batch_size=4096).fit(x).inertia_ <= 1.03 * ref.inertia_
