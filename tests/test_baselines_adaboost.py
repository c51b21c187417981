"""AdaBoost against scikit-learn's AdaBoostClassifier (SAMME, stumps) and Sarvadevabhatla's
one-vs-all properties (eq. 6-8, eq. 15)."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.datasets import load_breast_cancer, load_digits, make_classification
from sklearn.ensemble import AdaBoostClassifier
from sklearn.model_selection import train_test_split
from sklearn.tree import DecisionTreeClassifier

from trav_nets.baselines import AdaBoost

# the 2-core CI box is shared; intra-op threads only add contention at these sizes
pytestmark = pytest.mark.usefixtures("one_thread")


def _split(x, y):
    return train_test_split(x, y, test_size=0.3, random_state=0, stratify=y)


DATA = {
    "synthetic_4class": _split(
        *make_classification(1500, 20, n_informative=8, n_classes=4, random_state=0)
    ),
    "digits": _split(*load_digits(return_X_y=True)),
    "breast_cancer": _split(*load_breast_cancer(return_X_y=True)),
}


@pytest.fixture(scope="module")
def fitted():
    out = {}
    for name, (xtr, _xte, ytr, _yte) in DATA.items():
        ref = AdaBoostClassifier(
            DecisionTreeClassifier(max_depth=1), n_estimators=60, random_state=0
        )
        ref.fit(xtr, ytr)
        samme = AdaBoost(60, scheme="samme").fit(xtr, ytr)
        ova = AdaBoost(60, scheme="one_vs_all").fit(xtr, ytr)
        out[name] = (ref, samme, ova)
    return out


@pytest.mark.parametrize("name", list(DATA))
def test_samme_accuracy_matches_sklearn(fitted, name):
    _, xte, _, yte = DATA[name]
    ref, samme, _ = fitted[name]
    acc_ref = (ref.predict(xte) == yte).mean()
    acc = (samme.predict(xte) == yte).mean()
    assert abs(acc - acc_ref) <= 0.01, (acc, acc_ref)


@pytest.mark.parametrize("name", ["synthetic_4class", "digits"])
def test_samme_decision_matches_sklearn_multiclass(fitted, name):
    # same Gini stump search and vote weights: the decision values agree closely
    xtr = DATA[name][0]
    ref, samme, _ = fitted[name]
    np.testing.assert_allclose(samme.decision_function(xtr), ref.decision_function(xtr), atol=1e-6)
    np.testing.assert_array_equal(samme.predict(xtr), ref.predict(xtr))


@pytest.mark.parametrize("name", list(DATA))
def test_one_vs_all_at_least_as_accurate_as_samme(fitted, name):
    _, xte, _, yte = DATA[name]
    _, samme, ova = fitted[name]
    acc_samme = (samme.predict(xte) == yte).mean()
    acc_ova = (ova.predict(xte) == yte).mean()
    # multi-class: K separate ensembles of n_rounds stumps each beat one shared ensemble;
    # two classes: both are plain discrete AdaBoost up to the split criterion (error vs Gini)
    slack = 0.0 if len(np.unique(yte)) > 2 else 0.015
    assert acc_ova >= acc_samme - slack, (acc_ova, acc_samme)


def test_one_vs_all_confidences_and_softmax(fitted):
    xte = DATA["synthetic_4class"][1]
    _, _, ova = fitted["synthetic_4class"]
    conf = ova.decision_function(xte)
    assert conf.shape == (len(xte), 4)
    assert conf.min() >= -1 - 1e-12 and conf.max() <= 1 + 1e-12
    proba = ova.predict_proba(xte)
    np.testing.assert_allclose(proba.sum(1), 1.0, rtol=1e-12)
    # eq. 8 with shape parameter k, by hand
    expected = np.exp(ova.softmax_k * conf)
    np.testing.assert_allclose(proba, expected / expected.sum(1, keepdims=True), rtol=1e-10)
    np.testing.assert_array_equal(ova.predict(xte), ova.classes_[conf.argmax(1)])


def test_stumps_are_exact_on_a_hand_case():
    # one informative feature, threshold between 2 and 3; ties in the noise feature
    x = np.array([[0, 1], [1, 1], [2, 0], [3, 0], [4, 1], [5, 0]], dtype=float)
    y = np.array([0, 0, 0, 1, 1, 1])
    for scheme in ("one_vs_all", "samme"):
        model = AdaBoost(1, scheme=scheme).fit(x, y)
        np.testing.assert_array_equal(model.predict(x), y)
        assert float(model.threshold_[0]) == 2.5


@pytest.mark.parametrize("scheme", ["one_vs_all", "samme"])
def test_integer_weights_equal_duplicated_samples(scheme):
    x, y = make_classification(200, 6, n_informative=4, n_classes=3, random_state=3)
    reps = np.random.default_rng(0).integers(1, 4, len(y))
    weighted = AdaBoost(15, scheme=scheme).fit(x, y, sample_weight=reps)
    duplicated = AdaBoost(15, scheme=scheme).fit(np.repeat(x, reps, 0), np.repeat(y, reps))
    np.testing.assert_allclose(
        weighted.decision_function(x), duplicated.decision_function(x), atol=1e-5
    )


def test_retraining_weights_of_eq15_favour_relabelled_samples():
    # Sarvadevabhatla eq. 15: re-labelled samples get alpha, old ones alpha / 100
    x, y = make_classification(400, 5, n_informative=3, random_state=1)
    relabel = np.zeros(len(y), dtype=bool)
    relabel[:80] = True
    y_new = y.copy()
    y_new[relabel] = 1 - y_new[relabel]
    alpha = 1.0
    w = np.where(relabel, alpha, alpha / 100)
    plain = AdaBoost(30).fit(x, y_new)
    weighted = AdaBoost(30).fit(x, y_new, sample_weight=w)
    acc_plain = (plain.predict(x[relabel]) == y_new[relabel]).mean()
    acc_weighted = (weighted.predict(x[relabel]) == y_new[relabel]).mean()
    assert acc_weighted > acc_plain + 0.2


@settings(max_examples=10, deadline=None)
@given(scale=st.floats(1e-3, 1e3), seed=st.integers(0, 1000))
def test_weight_scaling_and_permutation_do_not_change_the_model(scale, seed):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(80, 4))
    y = (x[:, 0] + 0.5 * rng.normal(size=80) > 0).astype(int) + (x[:, 1] > 0.8)
    if len(np.unique(y)) < 2:
        return
    w = rng.uniform(0.5, 2.0, 80)
    ref = AdaBoost(10, scheme="samme").fit(x, y, sample_weight=w)
    scaled = AdaBoost(10, scheme="samme").fit(x, y, sample_weight=w * scale)
    perm = rng.permutation(80)
    permuted = AdaBoost(10, scheme="samme").fit(x[perm], y[perm], sample_weight=w[perm])
    np.testing.assert_allclose(scaled.decision_function(x), ref.decision_function(x), atol=1e-4)
    np.testing.assert_allclose(permuted.decision_function(x), ref.decision_function(x), atol=1e-4)


def test_torch_labels_roundtrip():
    x, y = make_classification(100, 4, n_informative=3, n_redundant=1, n_classes=3, random_state=0)
    model = AdaBoost(5).fit(torch.as_tensor(x), torch.as_tensor(y) + 10)
    pred = model.predict(torch.as_tensor(x))
    assert isinstance(pred, torch.Tensor) and set(pred.tolist()) <= {10, 11, 12}
