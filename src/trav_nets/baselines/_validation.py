"""Input checking and numpy/torch conversion shared by every baseline learner.

Every public ``fit``/``predict`` goes through :func:`as_matrix` (and friends) so that a
bad input fails with one message that names the argument, and so that the result of a
prediction can be handed back in the caller's kind (numpy array or torch tensor, same
device, same floating dtype).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

ArrayLike = Any  # numpy array or torch tensor


@dataclass(frozen=True)
class InputKind:
    """How the caller passed its data, so outputs can be returned the same way."""

    is_numpy: bool
    device: torch.device
    dtype: torch.dtype  # floating dtype of the input (float32 or float64)

    def wrap(self, t: torch.Tensor, *, keep_dtype: bool = False) -> ArrayLike:
        """Return ``t`` as the caller's kind; floating tensors get the caller's dtype."""
        if t.is_floating_point() and not keep_dtype:
            t = t.to(self.dtype)
        if self.is_numpy:
            return t.detach().cpu().numpy()
        return t.detach().to(self.device)


def _to_tensor(a: ArrayLike, name: str) -> tuple[torch.Tensor, bool]:
    if isinstance(a, torch.Tensor):
        return a.detach(), False
    if isinstance(a, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(a)), True
    if isinstance(a, (list, tuple)):
        return torch.as_tensor(np.asarray(a)), True
    raise TypeError(f"{name}: expected a numpy array or a torch tensor, got {type(a).__name__}")


def as_matrix(
    X: ArrayLike,
    name: str = "X",
    *,
    dtype: torch.dtype | None = None,
    device: torch.device | None = None,
    min_samples: int = 1,
    n_features: int | None = None,
) -> tuple[torch.Tensor, InputKind]:
    """Check a feature matrix and return it as a floating tensor.

    Args:
        X: (N, D) features, numpy array or torch tensor, float32/float64 (integers accepted).
        name: argument name used in error messages.
        dtype: compute dtype; ``None`` keeps float32/float64 as given (integers -> float64).
        device: move to this device; ``None`` keeps the input's device.
        min_samples: the least N accepted.
        n_features: expected D (the one seen at fit), or ``None``.

    Returns:
        The (N, D) tensor and the :class:`InputKind` describing the caller's input.
    """
    t, is_numpy = _to_tensor(X, name)
    if t.dtype == torch.bool or t.is_complex():
        raise TypeError(f"{name}: expected real numbers, got dtype {t.dtype}")
    in_dtype = t.dtype if t.dtype in (torch.float32, torch.float64) else torch.float64
    if t.ndim != 2:
        raise ValueError(
            f"{name}: expected a 2-D (n_samples, n_features) array, got shape {tuple(t.shape)}"
        )
    if t.shape[0] < min_samples:
        raise ValueError(f"{name}: needs at least {min_samples} samples, got {t.shape[0]}")
    if t.shape[1] < 1:
        raise ValueError(f"{name}: has no features (shape {tuple(t.shape)})")
    if n_features is not None and t.shape[1] != n_features:
        raise ValueError(f"{name}: expected {n_features} features (as at fit), got {t.shape[1]}")
    kind = InputKind(is_numpy=is_numpy, device=t.device, dtype=in_dtype)
    t = t.to(device=device if device is not None else t.device, dtype=dtype or in_dtype)
    check_finite(t, name)
    return t, kind


def check_finite(t: torch.Tensor, name: str) -> None:
    """Raise if ``t`` holds NaN or infinity, naming the first offending row."""
    bad = ~torch.isfinite(t)
    if bool(bad.any()):
        idx = torch.nonzero(bad)[0].tolist()
        what = "NaN" if bool(torch.isnan(t).any()) else "infinite values"
        raise ValueError(f"{name}: contains {what} (first at index {tuple(idx)})")


def as_vector(
    y: ArrayLike,
    name: str,
    n_samples: int,
    *,
    dtype: torch.dtype | None = torch.float64,
    device: torch.device | None = None,
) -> torch.Tensor:
    """Check a per-sample vector (targets, weights) of length ``n_samples``."""
    t, _ = _to_tensor(y, name)
    if t.ndim == 2 and t.shape[1] == 1:
        t = t[:, 0]
    if t.ndim != 1:
        raise ValueError(
            f"{name}: expected a 1-D array of length {n_samples}, got shape {tuple(t.shape)}"
        )
    if t.shape[0] != n_samples:
        raise ValueError(f"{name}: has {t.shape[0]} entries but X has {n_samples} samples")
    if dtype is not None:
        t = t.to(dtype)
    t = t.to(device) if device is not None else t
    if t.is_floating_point():
        check_finite(t, name)
    return t


def as_sample_weight(
    sample_weight: ArrayLike | None,
    n_samples: int,
    *,
    device: torch.device,
    dtype: torch.dtype = torch.float64,
) -> torch.Tensor:
    """Per-sample weights, (N,) non-negative with a positive sum; ``None`` means ones."""
    if sample_weight is None:
        return torch.ones(n_samples, dtype=dtype, device=device)
    w = as_vector(sample_weight, "sample_weight", n_samples, dtype=dtype, device=device)
    if bool((w < 0).any()):
        raise ValueError("sample_weight: must be non-negative")
    if not float(w.sum()) > 0:
        raise ValueError("sample_weight: must have a positive sum")
    return w


def encode_labels(
    y: ArrayLike, n_samples: int, *, device: torch.device, min_classes: int = 2
) -> tuple[torch.Tensor, np.ndarray]:
    """Map class labels to 0..K-1.

    Returns:
        (N,) int64 codes on ``device`` and the (K,) sorted array of original labels.
    """
    y_np = y.detach().cpu().numpy() if isinstance(y, torch.Tensor) else np.asarray(y)
    if y_np.ndim == 2 and y_np.shape[1] == 1:
        y_np = y_np[:, 0]
    if y_np.ndim != 1:
        raise ValueError(f"y: expected a 1-D array of class labels, got shape {y_np.shape}")
    if y_np.shape[0] != n_samples:
        raise ValueError(f"y: has {y_np.shape[0]} labels but X has {n_samples} samples")
    if y_np.dtype.kind == "f" and not np.isfinite(y_np).all():
        raise ValueError("y: contains NaN or infinite labels")
    classes, codes = np.unique(y_np, return_inverse=True)
    if classes.shape[0] < min_classes:
        raise ValueError(
            f"y: needs at least {min_classes} distinct classes, got {classes.shape[0]} "
            f"({classes.tolist()})"
        )
    return torch.as_tensor(codes.reshape(-1), dtype=torch.int64, device=device), classes


def decode_labels(codes: torch.Tensor, classes: np.ndarray, kind: InputKind) -> ArrayLike:
    """Map 0..K-1 codes back to the original labels, in the caller's kind."""
    labels = classes[codes.detach().cpu().numpy()]
    if kind.is_numpy:
        return labels
    if labels.dtype.kind in "iub":
        return torch.as_tensor(labels.astype(np.int64), device=kind.device)
    if labels.dtype.kind == "f":
        return torch.as_tensor(labels, device=kind.device)
    return labels  # non-numeric labels cannot be a tensor


def check_fitted(model: object, attr: str) -> None:
    """Raise a clear error when ``predict`` is called before ``fit``."""
    if getattr(model, attr, None) is None:
        raise RuntimeError(f"{type(model).__name__}: call fit() before using the model")


def check_positive(value: float, name: str, *, allow_zero: bool = False) -> None:
    ok = value >= 0 if allow_zero else value > 0
    if not (ok and np.isfinite(value)):
        raise ValueError(
            f"{name}: expected a {'non-negative' if allow_zero else 'positive'} number, got {value}"
        )
