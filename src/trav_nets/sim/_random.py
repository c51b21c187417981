"""The world's random streams: one per component, so changing one leaves the others alone.

Component ``c`` (and, where it has several, instance ``k``) of a world with seed ``s`` draws
from ``numpy.random.default_rng([s, c, k])``.
"""

from __future__ import annotations

import numpy as np

# Random-stream ids, one per world component (never renumber: it would change every world).
STREAM_RELIEF = 1
STREAM_REGIONS = 2
STREAM_ROUGHNESS = 3
STREAM_STONES = 4
STREAM_ROOTS = 5
STREAM_OBSTACLES = 6
STREAM_TEXTURE = 7


def component_rng(seed: int, *stream: int) -> np.random.Generator:
    """The random generator of one world component (``seed``, stream id, instance...)."""
    return np.random.default_rng([seed, *stream])
