"""The Bezier shapes' algebra: the Bernstein basis and its derivatives, the control points a
shape's boundary values fix, :class:`BezierShape` (a flight's rho, theta, z as Bezier curves in
tau = t / T) and the least-squares fit of a guess to a degree.

NumPy only; the NLP that optimises the free control points is :mod:`esail.methods.bezier.nlp`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import guess as guesses


def bernstein(n: int, tau) -> np.ndarray:
    """Bernstein basis B_{j,n}(tau), j = 0..n, as an array of shape (len(tau), n + 1)."""
    t = np.atleast_1d(np.asarray(tau, dtype=float))[:, None]
    j = np.arange(n + 1)[None, :]
    binom = np.array([math.comb(n, k) for k in range(n + 1)], dtype=float)[None, :]
    # 0**0 = 1 in NumPy, so the end points come out exact.
    return binom * t**j * (1.0 - t) ** (n - j)


def bernstein_derivative(n: int, tau, order: int = 1) -> np.ndarray:
    """d^order/dtau^order of B_{j,n}(tau), shape (len(tau), n + 1).

    From the identity dB_{j,n}/dtau = n (B_{j-1,n-1} - B_{j,n-1}) (with B_{-1} = B_n = 0),
    applied ``order`` times.
    """
    if order == 0:
        return bernstein(n, tau)
    if n == 0:
        return np.zeros((np.atleast_1d(tau).size, 1))
    lower = bernstein_derivative(n - 1, tau, order - 1)
    pad = np.zeros((lower.shape[0], 1))
    return n * (np.hstack([pad, lower]) - np.hstack([lower, pad]))


def boundary_points(q0, dq0, qf, dqf, n: int):
    """Control points fixed by the boundary values and tau-derivatives: P_0, P_1, P_{n-1}, P_n.

    Works on NumPy values and CasADi symbols alike (the arrival side depends on tf).
    """
    return q0, q0 + dq0 / n, qf - dqf / n, qf


@dataclass
class BezierShape:
    """Bezier curves of rho, theta, z over a flight time T (TU).

    ``P``: control points, shape (3, n + 1), rows rho (AU), theta (rad, unwrapped), z (AU).
    ``boundaries``: what the shape's ends come to, recorded like a solution's
    ``info["boundaries"]`` (:func:`shape_boundaries`), None until solved.
    Provides ``coords`` and ``cartesian`` like :class:`esail.methods.guess.CubicShape`, so the
    direct method can start from it (:meth:`esail.methods.direct.Direct.solve_shape`).
    """

    P: np.ndarray
    T: float
    delta_tu: float = 0.0
    """An orbit arrival's free phase: the target is met at T + shift_tu + delta_tu (TU)."""
    boundaries: dict | None = None

    @property
    def degree(self) -> int:
        return self.P.shape[1] - 1

    @property
    def sweep(self) -> float:
        """Unwrapped azimuth change theta_f - theta_0 (rad)."""
        return float(self.P[1, -1] - self.P[1, 0])

    def coords(self, tau):
        """(q, q', q'') at tau, arrays of shape (3, len(tau)); primes are tau-derivatives."""
        n = self.degree
        return tuple(self.P @ bernstein_derivative(n, tau, k).T for k in range(3))

    # The same cylindrical-to-Cartesian map as the cubic guess: one copy of that algebra.
    cartesian = guesses.CubicShape.cartesian


def fit_control_points(shape, n: int, fixed, tau) -> np.ndarray:
    """Least-squares fit of a degree-n Bezier to ``shape`` sampled at ``tau``.

    ``fixed`` = (P_0, P_1, P_{n-1}, P_n), each a 3-vector, are kept; the free points
    P_2..P_{n-2} are fitted. Returns the full (3, n + 1) control-point array. (A cubic guess is
    reproduced exactly for n >= 3: this is then degree elevation.)
    """
    B = bernstein(n, tau)
    q, _, _ = shape.coords(tau)
    P = np.zeros((3, n + 1))
    P[:, 0], P[:, 1], P[:, n - 1], P[:, n] = fixed
    fixed_idx = [0, 1, n - 1, n]
    free_idx = list(range(2, n - 1))
    rhs = q.T - B[:, fixed_idx] @ P[:, fixed_idx].T
    if free_idx:
        sol, *_ = np.linalg.lstsq(B[:, free_idx], rhs, rcond=None)
        P[:, free_idx] = sol.T
    return P


def _cubic_points(cubic) -> np.ndarray:
    """The cubic's Bezier control points (3, 4): exact, a cubic is its own degree-3 Bezier."""
    return np.stack([cubic.q0, cubic.q0 + cubic.dq0 / 3, cubic.qf - cubic.dqf / 3, cubic.qf], axis=1)
