"""A loaded ``.pt2`` program behind a check of its input's type, dtype and shape, in words.

A ``torch.export`` program checks its input with the guards decided while exporting
(``Guard failed: windows.size()[1] == 7``), and given anything but a tensor (a numpy array)
it fails inside torch's argument flattening with a message that names nothing (``'int'
object is not callable``). :func:`trav_nets.export.load_predictor` therefore returns a
``.pt2`` as a :class:`CheckedProgram`, which first checks what meta.json ``input`` declares
(``name``, ``shape``, ``dtype``, ``min_size_px``) and names what it expects. The values
(NaN, infinity, meta.json ``input_range``) the program checks itself.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import nn


def _expected(spec: dict[str, Any]) -> str:
    """``a torch.Tensor of shape (N, 7, 170), dtype float32 (meta.json input)``."""
    shape = ", ".join(str(d) for d in spec.get("shape", []))
    text = f"a torch.Tensor of shape ({shape}), dtype {spec.get('dtype')}"
    if spec.get("min_size_px"):
        text += f", H and W >= {spec['min_size_px']}"
    return text + " (meta.json input)"


def _given(x: Any) -> str:
    """What ``x`` is, as an error message describes it."""
    if isinstance(x, (torch.Tensor, np.ndarray)):
        shape = ", ".join(str(d) for d in x.shape)
        kind = "tensor" if isinstance(x, torch.Tensor) else "numpy.ndarray"
        return f"a {kind} of shape ({shape}), dtype {str(x.dtype).removeprefix('torch.')}"
    return f"a {type(x).__module__}.{type(x).__qualname__}"


def _fits(x: torch.Tensor, spec: dict[str, Any]) -> bool:
    """Whether ``x`` has the dtype, rank and sizes of ``spec`` (meta.json ``input``)."""
    shape = spec.get("shape")
    if spec.get("dtype") and str(x.dtype) != f"torch.{spec['dtype']}":
        return False
    if shape is None:
        return True
    if x.dim() != len(shape):
        return False
    least = int(spec.get("min_size_px") or 1)
    for size, want in zip(x.shape, shape):
        if (isinstance(want, int) and size != want) or (want in ("H", "W") and size < least):
            return False
    return True


def check_input(x: Any, spec: dict[str, Any], where: str) -> None:
    """Refuse ``x`` unless it is a tensor as ``spec`` (meta.json ``input``) declares.

    Raises:
        TypeError: ``x`` is not a torch.Tensor (a numpy array: how to convert it).
        ValueError: another dtype, rank or size; the message names ``where``, the input,
            what was expected and what was given.
    """
    name = spec.get("name", "input")
    if not isinstance(x, torch.Tensor):
        hint = ""
        if isinstance(x, np.ndarray):
            hint = f"; convert it with torch.from_numpy(array).to(torch.{spec.get('dtype')})"
        raise TypeError(f"{where}: {name}: expected {_expected(spec)}, got {_given(x)}{hint}")
    if not _fits(x, spec):
        raise ValueError(f"{where}: {name}: expected {_expected(spec)}, got {_given(x)}")


class CheckedProgram(nn.Module):
    """A ``.pt2`` program (``torch.export.load(path).module()``) whose input is checked
    first against meta.json ``input`` (:func:`check_input`); its outputs are the program's.

    Args:
        program: the loaded program's module.
        meta: its meta.json.
        where: the file, named in errors.
    """

    def __init__(self, program: nn.Module, meta: dict[str, Any], where: str) -> None:
        super().__init__()
        self.program = program
        self.spec = dict(meta.get("input") or {})
        self.where = str(where)

    def forward(self, x: Any) -> Any:
        check_input(x, self.spec, self.where)
        return self.program(x)
