"""Interface checks shared by every baseline learner: input kinds, errors, save/load,
TorchScript parity and CUDA placement."""

import numpy as np
import pytest
import torch

from trav_nets.baselines import (
    AdaBoost,
    GaussianMixture,
    GaussianProcess,
    KMeans,
    KMeansRegressor,
    LogisticRegression,
    MixtureDiscriminant,
    OnlineClusters,
    load,
)

# the 2-core CI box is shared; intra-op threads only add contention at these sizes
pytestmark = pytest.mark.usefixtures("one_thread")


RNG = np.random.default_rng(0)
X = RNG.random((120, 5))
Y_CLASS = (X[:, 0] + 0.5 * X[:, 1] > 0.8).astype(np.int64) + (X[:, 2] > 0.7)
Y_BIN = (Y_CLASS > 0).astype(np.int64)
Y_REG = np.sin(3 * X[:, 0]) + X[:, 1]
Y_PROXY = np.where(X[:, 0] > 0.5, 0.3, 0.05)

# name -> (factory, target or None, method used for the parity check)
LEARNERS = {
    "adaboost_ova": (lambda: AdaBoost(20), Y_CLASS, "decision_function"),
    "adaboost_samme": (lambda: AdaBoost(20, scheme="samme"), Y_CLASS, "decision_function"),
    "gp": (lambda: GaussianProcess(restarts=1, max_iter=30), Y_REG, "predict"),
    "kmeans": (lambda: KMeans(3, n_init=2), None, "predict"),
    "kmeans_regressor": (lambda: KMeansRegressor(bandwidth=0.3), Y_REG, "predict"),
    "online_clusters": (lambda: OnlineClusters(0.4, distance="euclidean"), None, "predict"),
    "gaussian_mixture": (lambda: GaussianMixture(2), None, "score_samples"),
    "mixture_discriminant": (lambda: MixtureDiscriminant(k=2), Y_PROXY, "predict_proba"),
    "logistic": (lambda: LogisticRegression(), Y_BIN, "predict_proba"),
}


def _fit(name, x=X):
    factory, target, _ = LEARNERS[name]
    return factory().fit(x) if target is None else factory().fit(x, target)


def _scripted_output(name, model, x):
    out = model.to_torchscript()(torch.as_tensor(x, dtype=torch.float32))
    return out[0] if isinstance(out, tuple) else out


@pytest.mark.parametrize("name", list(LEARNERS))
@pytest.mark.filterwarnings("ignore::FutureWarning")
def test_torchscript_parity(name, tmp_path):
    model = _fit(name)
    method = LEARNERS[name][2]
    expected = torch.as_tensor(np.asarray(getattr(model, method)(X)))
    if name in ("logistic", "mixture_discriminant"):
        expected = expected[:, 1]  # the scripted module returns P(class 1)
    got = _scripted_output(name, model, X)
    path = str(tmp_path / "m.pt")
    torch.jit.save(model.to_torchscript(), path)
    again = torch.jit.load(path)(torch.as_tensor(X, dtype=torch.float32))
    again = again[0] if isinstance(again, tuple) else again
    if expected.dtype.is_floating_point:
        torch.testing.assert_close(got.double(), expected.double(), atol=1e-4, rtol=1e-4)
    else:
        assert (got == expected).float().mean() > 0.97  # float32 vs float64 near-ties
    torch.testing.assert_close(again, got)


@pytest.mark.parametrize("name", list(LEARNERS))
def test_save_load_roundtrip(name, tmp_path):
    model = _fit(name)
    method = LEARNERS[name][2]
    path = tmp_path / f"{name}.pt"
    model.save(path)
    again = load(path)
    assert type(again) is type(model)
    np.testing.assert_array_equal(
        np.asarray(getattr(again, method)(X)), np.asarray(getattr(model, method)(X))
    )
    payload = torch.load(path, weights_only=True)
    assert payload["format"] == "trav_nets.baselines" and payload["format_version"] == 1


def test_load_rejects_newer_format(tmp_path):
    path = tmp_path / "m.pt"
    _fit("kmeans").save(path)
    payload = torch.load(path, weights_only=True)
    payload["format_version"] = 99
    torch.save(payload, path)
    with pytest.raises(ValueError, match="newer"):
        load(path)
    with pytest.raises(TypeError, match="not a KMeans"):
        _fit("logistic").save(path) or KMeans.load(path)


@pytest.mark.parametrize("name", list(LEARNERS))
def test_output_kind_follows_input(name):
    model = _fit(name, torch.as_tensor(X, dtype=torch.float32))
    method = LEARNERS[name][2]
    out_np = getattr(model, method)(X)
    out_t = getattr(model, method)(torch.as_tensor(X, dtype=torch.float32))
    assert isinstance(out_np, np.ndarray)
    assert isinstance(out_t, torch.Tensor)
    if out_t.is_floating_point():
        assert out_t.dtype == torch.float32
        assert out_np.dtype == np.float64


@pytest.mark.parametrize("name", list(LEARNERS))
def test_bad_inputs_name_the_problem(name):
    factory, target, _ = LEARNERS[name]
    bad = X.copy()
    bad[7, 1] = np.inf
    args = () if target is None else (target,)
    with pytest.raises(ValueError, match="X: contains infinite"):
        factory().fit(bad, *args)
    with pytest.raises(ValueError, match="2-D"):
        factory().fit(X[:, 0], *args)
    n_few = 0 if name == "online_clusters" else 1  # streaming accepts a single sample
    with pytest.raises(ValueError, match="at least"):
        factory().fit(X[:n_few], *(a[:n_few] for a in args))
    model = _fit(name)
    with pytest.raises(ValueError, match="expected 5 features"):
        getattr(model, LEARNERS[name][2])(X[:, :4])
    with pytest.raises(RuntimeError, match="fit"):
        getattr(factory(), LEARNERS[name][2])(X)


@pytest.mark.parametrize("name", ["adaboost_ova", "adaboost_samme", "logistic"])
def test_single_class_is_rejected(name):
    with pytest.raises(ValueError, match="distinct classes"):
        LEARNERS[name][0]().fit(X, np.ones(len(X)))


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
@pytest.mark.parametrize("name", list(LEARNERS))
def test_cuda_inputs_stay_on_cuda(name):
    xc = torch.as_tensor(X, device="cuda")
    factory, target, method = LEARNERS[name]
    model = factory().fit(xc) if target is None else factory().fit(xc, target)
    out = getattr(model, method)(xc)
    assert out.device.type == "cuda"
    # k-means seeding draws from the device's generator, so the clusterers' CUDA and CPU
    # results differ by a relabelling; the deterministic learners must agree in value
    if name not in ("kmeans", "kmeans_regressor", "gaussian_mixture", "mixture_discriminant"):
        cpu = getattr(_fit(name), method)(X)
        np.testing.assert_allclose(out.cpu().numpy(), cpu, rtol=1e-4, atol=1e-4)
    # a CUDA-fitted model predicts CPU inputs on the CPU, with the same values
    np.testing.assert_allclose(out.cpu().numpy(), getattr(model, method)(X), rtol=1e-5, atol=1e-6)
    # export from a CUDA-fitted model gives a CPU module
    assert _scripted_output(name, model, X).device.type == "cpu"
