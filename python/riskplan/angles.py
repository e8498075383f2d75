"""Angles: the one wrapping convention of the Python side, for numpy and JAX.

Its C++ twin is ``riskplan::geometry::wrapAngle`` (cpp/include/riskplan/geometry/angles.hpp);
tests/python/test_one_definition.py holds the two equal.
"""

from __future__ import annotations

import numpy as np


def wrap_angle(a, xp=np):
    """``a`` (rad) wrapped to (-pi, pi]; ``xp`` is the array module (numpy, or jax.numpy inside JAX code)."""
    return a - 2.0 * xp.pi * xp.ceil((a - xp.pi) / (2.0 * xp.pi))
