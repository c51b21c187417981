"""Classical learners of the seed papers, re-implemented in PyTorch.

Every learner has the same interface: ``fit(X, y=None, sample_weight=None) -> self``,
``predict(X)`` and, where meaningful, ``predict_proba``/``decision_function``/
``predict(X, return_std=True)``; ``save(path)``/``load(path)`` and
``state_dict()``/``from_state_dict(d)`` (format in :mod:`trav_nets.baselines.io`),
``create(name, **kwargs)`` and ``to_torchscript()``. Inputs may be numpy arrays or
torch tensors (float32/float64, CPU or CUDA); outputs come back in the input's kind.
See docs/baselines.md for the equations and the comparison with scikit-learn.

- ``AdaBoost``: boosted stumps, Sarvadevabhatla's one-vs-all scheme (eq. 6-8) or SAMME.
- ``GaussianProcess``: SE/ARD GP regression (TNUD eq. 15-23), sparse beyond 5,000.
- ``KMeans``, ``KMeansRegressor``: k-means++/Lloyd/mini-batch; Howard et al. (JPL) section 4.1.
- ``OnlineClusters``: Kim et al. (LAGR)'s fixed-radius assign-or-create clustering (eq. 1).
- ``GaussianMixture``, ``MixtureDiscriminant``: EM mixtures; Howard et al. (JPL) section 4.2.
- ``LogisticRegression``: L2 logistic regression (the Manta thesis's patch-statistics baseline).
"""

from trav_nets.baselines.adaboost import AdaBoost
from trav_nets.baselines.gaussian_process import GaussianProcess
from trav_nets.baselines.io import FORMAT_VERSION, BaselineModel, create, from_state_dict, load
from trav_nets.baselines.kmeans import KMeans, KMeansRegressor
from trav_nets.baselines.logistic import LogisticRegression
from trav_nets.baselines.mixture import GaussianMixture, MixtureDiscriminant
from trav_nets.baselines.online_clusters import OnlineClusters

__all__ = [
    "FORMAT_VERSION",
    "AdaBoost",
    "BaselineModel",
    "GaussianMixture",
    "GaussianProcess",
    "KMeans",
    "KMeansRegressor",
    "LogisticRegression",
    "MixtureDiscriminant",
    "OnlineClusters",
    "create",
    "from_state_dict",
    "load",
]
