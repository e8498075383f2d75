"""Read-only arrays: what frozen results and scenarios hold."""

from __future__ import annotations

import numpy as np


def frozen(a, dtype=float) -> np.ndarray:
    """A read-only copy of ``a`` as ``dtype``."""
    arr = np.array(a, dtype=dtype)
    arr.setflags(write=False)
    return arr
