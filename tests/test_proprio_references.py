"""The proprio family's reference rows: BorealTC's moment features and SVM against scipy and
scikit-learn built by hand."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.stats as st
import torch
from sklearn.multiclass import OutputCodeClassifier
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from trav_nets.eval.proprio import borealtc_svm_reference
from trav_nets.features import moment_features


def _scipy_moments(x: np.ndarray) -> np.ndarray:
    """BorealTC's stat_moments as it calls scipy: mean, std, skew(bias=False), Pearson
    kurtosis; NaN (a constant channel) as 0; moment-major."""
    with warnings.catch_warnings():  # scipy warns of a constant channel, then gives NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        skew = st.skew(x, axis=2, bias=False)
        kurt = st.kurtosis(x, axis=2, fisher=False)
    skew[~np.isfinite(skew)] = 0
    kurt[~np.isfinite(kurt)] = 0
    return np.concatenate([x.mean(2), x.std(2), skew, kurt], axis=1)


def test_moment_features_equal_scipys_and_a_constant_channel_gives_zeros():
    rng = np.random.default_rng(0)
    x = rng.gamma(2.0, 1.0, size=(6, 4, 170))  # skewed, as vibration is
    x[1, 2] = 9.81  # a constant channel
    got = moment_features(torch.from_numpy(x)).numpy()
    np.testing.assert_allclose(got, _scipy_moments(x), rtol=1e-10, atol=1e-12)
    assert got[1, 2 + 8] == 0 and got[1, 2 + 12] == 0  # skewness, kurtosis of channel 2
    # a Gaussian's Pearson kurtosis is about 3, its skewness about 0
    g = moment_features(torch.from_numpy(rng.normal(size=(1, 1, 200_000)))).numpy()[0]
    assert abs(g[2]) < 0.02 and abs(g[3] - 3.0) < 0.05


def test_moment_features_refuse_too_short_windows():
    with pytest.raises(ValueError, match="moment_features: windows need T >= 3"):
        moment_features(torch.zeros(2, 3, 2))


def _three_terrains(n: int, seed: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Windows of three terrains told apart by their vibration's spread and skew."""
    rng = np.random.default_rng(seed)
    y = rng.integers(0, 3, size=n)
    scale = np.array([0.2, 1.0, 2.5])[y][:, None, None]
    x = rng.normal(size=(n, 3, 60)) * scale
    x[y == 2] = np.abs(x[y == 2])  # one terrain's bumps only push up
    return torch.from_numpy(x).float(), torch.from_numpy(y)


def test_borealtc_svm_equals_the_pipeline_built_by_hand_and_separates_the_terrains():
    train, test = _three_terrains(300, 1), _three_terrains(120, 2)
    pred, note = borealtc_svm_reference(train, test[0], max_train=5000, seed=3)
    assert "degree 4, C = 100" in note and "fitted on 300 training windows" in note
    svm = SVC(kernel="poly", degree=4, gamma="auto", C=100.0, random_state=3)
    hand = make_pipeline(StandardScaler(), OutputCodeClassifier(svm, random_state=3))
    hand.fit(_scipy_moments(train[0].double().numpy()), train[1].numpy())
    want = hand.predict(_scipy_moments(test[0].double().numpy()))
    np.testing.assert_array_equal(pred, want)
    assert (pred == test[1].numpy()).mean() > 0.9


def test_borealtc_svm_says_why_it_is_left_out():
    x, _ = _three_terrains(10, 0)
    assert borealtc_svm_reference((x, torch.zeros(10, dtype=torch.long)), x)[1] == (
        "no BorealTC SVM reference: the training split holds one class"
    )
    empty = (x[:0], torch.zeros(0, dtype=torch.long))
    assert "no training split" in borealtc_svm_reference(empty, x)[1]
