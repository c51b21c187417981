"""LogisticRegression against scikit-learn's lbfgs solution with the same penalty."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.datasets import load_breast_cancer, make_classification
from sklearn.linear_model import LogisticRegression as SkLogisticRegression
from sklearn.preprocessing import StandardScaler

from trav_nets.baselines import LogisticRegression, load

# the 2-core CI box is shared; intra-op threads only add contention at these sizes
pytestmark = pytest.mark.usefixtures("one_thread")


def _datasets():
    x1, y1 = make_classification(400, 6, n_informative=4, random_state=0)
    x2, y2 = make_classification(300, 10, n_informative=5, n_classes=3, random_state=1)
    x3, y3 = load_breast_cancer(return_X_y=True)
    x3 = StandardScaler().fit_transform(x3)
    return {"binary": (x1, y1), "three_class": (x2, y2), "breast_cancer": (x3, y3)}


DATA = _datasets()


@pytest.mark.parametrize("name", list(DATA))
def test_coefficients_match_sklearn(name):
    x, y = DATA[name]
    l2 = 1e-2
    ours = LogisticRegression(l2=l2, standardize=False).fit(x, y)
    ref = SkLogisticRegression(C=1.0 / (l2 * len(y)), tol=1e-12, max_iter=10_000).fit(x, y)
    np.testing.assert_allclose(ours.coef_.numpy(), ref.coef_, atol=1e-3)
    np.testing.assert_allclose(ours.intercept_.numpy(), ref.intercept_, atol=1e-3)
    np.testing.assert_allclose(ours.predict_proba(x), ref.predict_proba(x), atol=1e-4)
    assert (ours.predict(x) == ref.predict(x)).mean() > 0.995


def test_sample_weight_matches_sklearn():
    x, y = DATA["binary"]
    w = np.random.default_rng(0).uniform(0.1, 3.0, len(y))
    l2 = 1e-2
    ours = LogisticRegression(l2=l2, standardize=False).fit(x, y, sample_weight=w)
    ref = SkLogisticRegression(C=1.0 / (l2 * w.sum()), tol=1e-12, max_iter=10_000)
    ref.fit(x, y, sample_weight=w)
    np.testing.assert_allclose(ours.coef_.numpy(), ref.coef_, atol=1e-3)


def test_standardize_is_sklearn_on_scaled_inputs():
    x, y = DATA["binary"]
    x = x * np.array([1, 10, 100, 0.1, 1, 5]) + 3.0
    ours = LogisticRegression(l2=1e-2).fit(x, y)
    xs = StandardScaler().fit_transform(x)
    ref = SkLogisticRegression(C=1.0 / (1e-2 * len(y)), tol=1e-12, max_iter=10_000).fit(xs, y)
    np.testing.assert_allclose(ours.decision_function(x), ref.decision_function(xs), atol=1e-3)


@pytest.mark.filterwarnings("ignore::FutureWarning")
def test_torch_inputs_labels_and_torchscript(tmp_path):
    x, y = DATA["binary"]
    labels = np.where(y == 1, "rough", "smooth")
    model = LogisticRegression().fit(torch.as_tensor(x, dtype=torch.float32), labels)
    p = model.predict_proba(torch.as_tensor(x, dtype=torch.float32))
    assert isinstance(p, torch.Tensor) and p.dtype == torch.float32 and p.shape == (len(y), 2)
    assert set(model.predict(x)) <= {"rough", "smooth"}
    scripted = model.to_torchscript()
    out = scripted(torch.as_tensor(x, dtype=torch.float32))
    assert out.shape == (len(y),)
    torch.testing.assert_close(out, p[:, 1], atol=1e-5, rtol=0)
    path = tmp_path / "lr.pt"
    model.save(path)
    again = load(path)
    np.testing.assert_array_equal(again.predict(x), model.predict(x))
    np.testing.assert_allclose(again.predict_proba(x), model.predict_proba(x))
    scripted.save(str(tmp_path / "lr_ts.pt"))
    reloaded = torch.jit.load(str(tmp_path / "lr_ts.pt"))
    torch.testing.assert_close(reloaded(torch.as_tensor(x[:5], dtype=torch.float32)), out[:5])


def test_bad_inputs_raise():
    x, y = DATA["binary"]
    with pytest.raises(ValueError, match="distinct classes"):
        LogisticRegression().fit(x, np.zeros(len(x)))
    bad = x.copy()
    bad[3, 2] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        LogisticRegression().fit(bad, y)
    with pytest.raises(ValueError, match="labels but X has"):
        LogisticRegression().fit(x, y[:-1])
    model = LogisticRegression().fit(x, y)
    with pytest.raises(ValueError, match="expected 6 features"):
        model.predict(x[:, :5])
    with pytest.raises(RuntimeError, match="fit"):
        LogisticRegression().predict(x)


@settings(max_examples=10, deadline=None)
@given(scale=st.floats(1e-3, 1e3), seed=st.integers(0, 1000))
def test_weight_scaling_and_permutation_invariance(scale, seed):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(60, 3))
    y = (x[:, 0] + rng.normal(size=60) > 0).astype(int)
    if len(np.unique(y)) < 2:
        return
    w = rng.uniform(0.5, 2.0, 60)
    ref = LogisticRegression(l2=0.1).fit(x, y, sample_weight=w)
    scaled = LogisticRegression(l2=0.1).fit(x, y, sample_weight=scale * w)
    perm = rng.permutation(60)
    permuted = LogisticRegression(l2=0.1).fit(x[perm], y[perm], sample_weight=w[perm])
    np.testing.assert_allclose(scaled.coef_.numpy(), ref.coef_.numpy(), atol=1e-6)
    np.testing.assert_allclose(permuted.coef_.numpy(), ref.coef_.numpy(), atol=1e-6)
