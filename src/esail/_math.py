"""Arithmetic that works on NumPy arrays and CasADi symbols alike.

The equations of motion and the sail models are written once, against these few functions,
and evaluated by NumPy (verification, plots) or traced by CasADi (the NLPs). Vectors are
3-vectors: NumPy shape (3,) or CasADi column vectors (3x1). CasADi is only imported when a
CasADi value is actually passed in.
"""

from __future__ import annotations

import numpy as np


def is_symbolic(x) -> bool:
    """True for CasADi SX/MX/DM values (checked by module name, without importing CasADi)."""
    return type(x).__module__.startswith("casadi")


def _any_symbolic(*xs) -> bool:
    return any(is_symbolic(x) for x in xs)


def vec(*components):
    """Stack scalars into a 3-vector of the right kind."""
    if _any_symbolic(*components):
        import casadi

        return casadi.vertcat(*components)
    return np.array(components, dtype=float)


def dot(a, b):
    if _any_symbolic(a, b):
        import casadi

        return casadi.dot(a, b)
    return np.dot(a, b)


def cross(a, b):
    if _any_symbolic(a, b):
        import casadi

        return casadi.cross(a, b)
    return np.cross(a, b)


def sqrt(x):
    if is_symbolic(x):
        import casadi

        return casadi.sqrt(x)
    return np.sqrt(x)


def norm(a):
    return sqrt(dot(a, a))


def fmax(a, b):
    if _any_symbolic(a, b):
        import casadi

        return casadi.fmax(a, b)
    return np.maximum(a, b)
