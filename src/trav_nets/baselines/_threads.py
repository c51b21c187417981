"""How many intra-op threads a fit or a prediction gets: one, unless its ops are large.

Rule: ops of ``work`` elements run on ``work // WORK_PER_THREAD`` threads, at least 1 and
at most the caller's ``torch.get_num_threads()``; every public ``fit``/``predict``/
``transform``/``score`` of the learners runs inside :func:`intra_op_threads` with the work
of its hot loop, and the caller's setting is restored afterwards.

Why: torch runs each op on all its OpenMP threads (one per core by default) and ends it
at a barrier that waits for the slowest. When another process holds a core, one thread is
descheduled a time slice at a time, so a sub-millisecond op takes tens of milliseconds.
On the 2-core machine of benchmarks/baselines.py, with one competing busy process, two
threads were slower than one on every op up to 1e7 elements (0.7 ms matmul: 40x, 1e6
exp: 25x, 1e7 exp: 2x, Cholesky of 2582: 1.6x) and whole fits slowed 2-8x (AdaBoost,
k-means), while on a quiet machine two threads gained at most 1.9x; at 4e7 elements
(~100 ms per op) two threads were no slower than one under load.
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TypeVar

import numpy as np
import torch

F = TypeVar("F", bound=Callable[..., object])

WORK_PER_THREAD = 1 << 24
"""Elements per op that one more intra-op thread needs (about 50 ms of one core's work)."""

_state = threading.local()  # .ceiling: the caller's thread count while inside a context


def threads_for(work: int, max_threads: int) -> int:
    """Intra-op threads for ops of ``work`` elements: ``work // WORK_PER_THREAD``, at
    least 1 and at most ``max_threads``."""
    return max(1, min(int(max_threads), int(work) // WORK_PER_THREAD))


@contextmanager
def intra_op_threads(work: int) -> Iterator[int]:
    """Run the block on :func:`threads_for` ``(work, caller's torch.get_num_threads())``
    threads and restore the caller's setting afterwards, also on an exception.

    Args:
        work: elements touched by one typical op of the block (the largest tensor of its
            hot loop).

    Yields:
        The thread count in effect inside the block. Nested blocks are measured against
        the outermost caller's setting, so an inner block may use more threads than its
        enclosing one, never more than the caller allowed.
    """
    before = torch.get_num_threads()
    outer = getattr(_state, "ceiling", None) is None
    if outer:
        _state.ceiling = before
    n = threads_for(work, _state.ceiling)
    try:
        if n != before:
            torch.set_num_threads(n)
        yield n
    finally:
        if torch.get_num_threads() != before:
            torch.set_num_threads(before)
        if outer:
            _state.ceiling = None


def n_elements(a: object) -> int:
    """Elements of a numpy array, torch tensor or nested list, without copying arrays."""
    if isinstance(a, torch.Tensor):
        return a.numel()
    try:
        return int(np.size(a))
    except (TypeError, ValueError):  # not array-like: validation will say so
        return 0


def input_work(model: object, X: object) -> int:
    """The work of a method that makes a few passes over its input: X's element count."""
    return n_elements(X)


def threads_by_work(work: Callable[..., int]) -> Callable[[F], F]:
    """Decorate a ``method(self, X, ...)`` to run inside ``intra_op_threads(work(self, X))``.

    ``work`` must not fail on bad input or an unfitted model (return 0 then): the method
    itself raises the error that names the problem.
    """

    def decorate(method: F) -> F:
        @functools.wraps(method)
        def wrapper(self: object, X: object, *args: object, **kwargs: object) -> object:
            with intra_op_threads(work(self, X)):
                return method(self, X, *args, **kwargs)

        return wrapper  # type: ignore[return-value]

    return decorate
