"""The intra-op thread rule of trav_nets.baselines: which count, restored after, same results."""

import numpy as np
import pytest
import torch

from trav_nets.baselines import (
    AdaBoost,
    GaussianMixture,
    GaussianProcess,
    KMeans,
    LogisticRegression,
    MixtureDiscriminant,
    OnlineClusters,
    _threads,
    kmeans,
)
from trav_nets.baselines._threads import (
    WORK_PER_THREAD,
    intra_op_threads,
    n_elements,
    threads_by_work,
    threads_for,
)

# the 2-core CI box is shared; intra-op threads only add contention at these sizes
pytestmark = pytest.mark.usefixtures("one_thread")


@pytest.fixture
def caller_threads():
    """The caller asks torch for 3 intra-op threads (more than 1, whatever the machine)."""
    before = torch.get_num_threads()
    torch.set_num_threads(3)
    yield 3
    torch.set_num_threads(before)


def test_rule_one_thread_for_small_work_the_maximum_for_large():
    assert threads_for(0, 8) == 1
    assert threads_for(WORK_PER_THREAD - 1, 8) == 1
    assert threads_for(2 * WORK_PER_THREAD, 8) == 2
    assert threads_for(5 * WORK_PER_THREAD + 7, 8) == 5
    assert threads_for(100 * WORK_PER_THREAD, 8) == 8
    assert threads_for(100 * WORK_PER_THREAD, 1) == 1


def test_context_sets_the_rule_and_restores(caller_threads):
    with intra_op_threads(1000) as n:
        assert n == 1 and torch.get_num_threads() == 1
    assert torch.get_num_threads() == caller_threads
    with intra_op_threads(100 * WORK_PER_THREAD) as n:
        assert n == caller_threads and torch.get_num_threads() == caller_threads
    assert torch.get_num_threads() == caller_threads


def test_context_restores_on_exception(caller_threads):
    with pytest.raises(KeyError), intra_op_threads(10):
        assert torch.get_num_threads() == 1
        raise KeyError("inside")
    assert torch.get_num_threads() == caller_threads
    # and the next context again measures against the caller's setting
    with intra_op_threads(100 * WORK_PER_THREAD) as n:
        assert n == caller_threads


def test_nested_contexts_are_capped_by_the_outermost_caller(caller_threads):
    with intra_op_threads(10):
        assert torch.get_num_threads() == 1
        with intra_op_threads(2 * WORK_PER_THREAD) as n:
            assert n == 2 and torch.get_num_threads() == 2
            with intra_op_threads(100 * WORK_PER_THREAD) as n:
                assert n == caller_threads
            assert torch.get_num_threads() == 2
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == caller_threads


def test_decorated_method_restores_when_it_raises(caller_threads):
    class Model:
        @threads_by_work(lambda self, X: n_elements(X))
        def fit(self, X):
            assert torch.get_num_threads() == 1
            raise ValueError("X: bad")

    with pytest.raises(ValueError, match="X: bad"):
        Model().fit(np.zeros((10, 2)))
    assert torch.get_num_threads() == caller_threads


def test_n_elements_of_every_input_kind():
    assert n_elements(np.zeros((4, 3))) == 12
    assert n_elements(torch.zeros(5, 2)) == 10
    assert n_elements([[1, 2], [3, 4]]) == 4
    assert n_elements(object()) == 1  # not an array: validation rejects it later


def test_paper_size_fits_run_on_one_thread(caller_threads, monkeypatch):
    """AdaBoost's (K, D, N) rounds and k-means' E-step blocks are below the threshold."""
    seen = []
    e_step = kmeans._e_step

    def spy(*args):
        seen.append(torch.get_num_threads())
        return e_step(*args)

    monkeypatch.setattr(kmeans, "_e_step", spy)
    x = np.random.default_rng(0).random((50_000, 3)).astype(np.float32)
    KMeans(4, n_init=10, max_iter=3).fit(x)
    assert seen and set(seen) == {1}
    assert torch.get_num_threads() == caller_threads
    # AdaBoost at Sarvadevabhatla's size: K * D * N = 4 * 112 * 10,000 elements per round
    assert threads_for(4 * 112 * 10_000, caller_threads) == 1


def test_large_work_gets_the_callers_threads(caller_threads, monkeypatch):
    seen = []
    e_step = kmeans._e_step

    def spy(*args):
        seen.append(torch.get_num_threads())
        return e_step(*args)

    monkeypatch.setattr(kmeans, "_e_step", spy)
    monkeypatch.setattr(_threads, "WORK_PER_THREAD", 1)
    KMeans(3, n_init=2, max_iter=2).fit(np.random.default_rng(0).random((200, 2)))
    assert seen and set(seen) == {caller_threads}


RNG = np.random.default_rng(1)
X = RNG.random((400, 6))
Y_CLASS = (X[:, 0] + 0.5 * X[:, 1] > 0.8).astype(np.int64) + (X[:, 2] > 0.7)
Y_REG = np.sin(3 * X[:, 0]) + X[:, 1]
Y_PROXY = np.where(X[:, 0] > 0.5, 0.3, 0.05)

# name -> (factory, target, method whose output is compared)
LEARNERS = {
    "adaboost_ova": (lambda: AdaBoost(15), Y_CLASS, "decision_function"),
    "adaboost_samme": (lambda: AdaBoost(15, scheme="samme"), Y_CLASS, "decision_function"),
    "gp": (lambda: GaussianProcess(restarts=2, max_iter=30), Y_REG, "predict"),
    "kmeans": (lambda: KMeans(4, n_init=3), None, "transform"),
    "online_clusters": (lambda: OnlineClusters(0.5, distance="euclidean"), None, "transform"),
    "gaussian_mixture": (lambda: GaussianMixture(2), None, "score_samples"),
    "mixture_discriminant": (lambda: MixtureDiscriminant(k=2), Y_PROXY, "predict_proba"),
    "logistic": (lambda: LogisticRegression(), Y_CLASS, "predict_proba"),
}


@pytest.mark.parametrize("name", list(LEARNERS))
def test_results_do_not_depend_on_the_thread_count(name, caller_threads, monkeypatch):
    factory, target, method = LEARNERS[name]

    def fit_and_predict():
        model = factory().fit(X) if target is None else factory().fit(X, target)
        return np.asarray(getattr(model, method)(X))

    one = fit_and_predict()  # every op below WORK_PER_THREAD: one thread
    monkeypatch.setattr(_threads, "WORK_PER_THREAD", 1)  # every op on the caller's 3
    many = fit_and_predict()
    np.testing.assert_allclose(many, one, rtol=1e-6, atol=1e-8)
    assert torch.get_num_threads() == caller_threads


@pytest.mark.parametrize("name", list(LEARNERS))
def test_unfitted_model_still_says_so(name):
    factory, _, method = LEARNERS[name]
    with pytest.raises(RuntimeError, match="call fit"):
        getattr(factory(), method)(X)
