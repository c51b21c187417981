"""Classical learners of the seed papers, re-implemented in PyTorch.

Every learner has the same interface: ``fit(X, y=None, sample_weight=None) -> self``,
``predict(X)`` and, where meaningful, ``predict_proba``/``decision_function``/
``predict(X, return_std=True)``; ``save(path)``/``load(path)`` (format in
:mod:`trav_nets.baselines.io`) and ``to_torchscript()``. Inputs may be numpy arrays or
torch tensors (float32/float64, CPU or CUDA); outputs come back in the input's kind.
See docs/baselines.md for the equations and the comparison with scikit-learn.
"""

from trav_nets.baselines.io import BaselineModel, load
from trav_nets.baselines.logistic import LogisticRegression

__all__ = [
    "BaselineModel",
    "LogisticRegression",
    "load",
]
