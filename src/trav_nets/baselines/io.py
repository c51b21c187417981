"""Save/load of baseline learners in one documented, versioned format.

A saved learner is one file written with :func:`torch.save` holding a plain dictionary
(readable with ``torch.load(path, weights_only=True)``, so loading runs no pickled code)::

    {
        "format": "trav_nets.baselines",
        "format_version": 1,
        "class": "KMeans",                 # class name in trav_nets.baselines
        "params": {...},                   # constructor arguments (str/int/float/bool/None/list)
        "state": {...},                    # fitted attributes: CPU tensors, numbers, lists,
                                           # numpy arrays as {"ndarray": list, "dtype": str}
        "trav_nets_version": "0.1.0",
    }

``format_version`` is bumped whenever the meaning of a stored field changes; :func:`load`
refuses files from a newer version than it knows.
"""

from __future__ import annotations

import inspect
import io
import os
import warnings
from pathlib import Path
from typing import IO, Any, ClassVar

import numpy as np
import torch

from trav_nets import __version__
from trav_nets.atomic import write_bytes

FORMAT = "trav_nets.baselines"
FORMAT_VERSION = 1

_REGISTRY: dict[str, type[BaselineModel]] = {}


def _encode(value: Any) -> Any:
    if isinstance(value, torch.Tensor):
        return value.detach().cpu().clone()
    if isinstance(value, np.ndarray):
        return {"ndarray": value.tolist(), "dtype": str(value.dtype)}
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_encode(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _encode(v) for k, v in value.items()}
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise TypeError(f"cannot save attribute of type {type(value).__name__}")


def _decode(value: Any) -> Any:
    if isinstance(value, dict):
        if set(value) == {"ndarray", "dtype"}:
            return np.asarray(value["ndarray"], dtype=value["dtype"])
        return {k: _decode(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_decode(v) for v in value]
    return value


class BaselineModel:
    """Common parameter handling, save/load and TorchScript plumbing of the learners.

    Subclasses list their fitted attributes in ``_state_attrs``; constructor arguments are
    read back from attributes of the same name (as in scikit-learn).
    """

    _state_attrs: ClassVar[tuple[str, ...]] = ()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        _REGISTRY[cls.__name__] = cls

    def get_params(self) -> dict[str, Any]:
        """Constructor arguments of this learner."""
        sig = inspect.signature(type(self).__init__)
        return {
            name: getattr(self, name)
            for name in sig.parameters
            if name != "self"
            and sig.parameters[name].kind is inspect.Parameter.POSITIONAL_OR_KEYWORD
        }

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({args})"

    def state_dict(self) -> dict[str, Any]:
        """The learner as a plain dictionary (the file format above, without the file)."""
        state = {name: _encode(getattr(self, name, None)) for name in self._state_attrs}
        return {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "class": type(self).__name__,
            "params": _encode(self.get_params()),
            "state": state,
            "trav_nets_version": __version__,
        }

    def save(self, path: str | os.PathLike) -> None:
        """Write the learner to ``path`` (format described in :mod:`trav_nets.baselines.io`)."""
        buf = io.BytesIO()
        torch.save(self.state_dict(), buf)
        write_bytes(Path(path), buf.getvalue())

    @classmethod
    def load(cls, path: str | os.PathLike) -> BaselineModel:
        """Read a learner written by :meth:`save`; ``cls`` must match the stored class."""
        model = load(path)
        if cls is not BaselineModel and not isinstance(model, cls):
            raise TypeError(
                f"{os.fspath(path)}: holds a {type(model).__name__}, not a {cls.__name__}"
            )
        return model

    @staticmethod
    def _script(module: torch.nn.Module) -> torch.jit.ScriptModule:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)
            warnings.simplefilter("ignore", DeprecationWarning)
            return torch.jit.script(module.eval())


def from_state_dict(payload: Any, source: str = "state_dict") -> BaselineModel:
    """The learner described by ``payload`` (a :meth:`BaselineModel.state_dict`).

    Args:
        payload: the dictionary.
        source: what to name in errors (a file path, "checkpoint ...").
    """
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise ValueError(
            f"{source}: not a trav_nets.baselines file (missing format tag {FORMAT!r})"
        )
    version = payload.get("format_version")
    if not isinstance(version, int) or version > FORMAT_VERSION:
        raise ValueError(
            f"{source}: format_version {version!r} (written by trav_nets "
            f"{payload.get('trav_nets_version', '?')}) is newer than this code reads ({FORMAT_VERSION})"
        )
    name = payload.get("class")
    if name not in _REGISTRY:
        raise ValueError(f"{source}: unknown baseline class {name!r}")
    model = _REGISTRY[name](**_decode(payload["params"]))
    for attr, value in payload["state"].items():
        setattr(model, attr, _decode(value))
    return model


def create(name: str, **kwargs: Any) -> BaselineModel:
    """A new, unfitted baseline by class name (``"LogisticRegression"``, ...)."""
    if name not in _REGISTRY:
        raise ValueError(f"baseline {name!r}: expected one of {sorted(_REGISTRY)}")
    return _REGISTRY[name](**kwargs)


def load(path: str | os.PathLike | IO[bytes]) -> BaselineModel:
    """Read any learner written by ``save``; the class is taken from the file."""
    source = path if hasattr(path, "read") else os.fspath(path)
    payload = torch.load(source, map_location="cpu", weights_only=True)
    return from_state_dict(payload, "a stream" if hasattr(path, "read") else os.fspath(path))
