"""Heliocentric two-body dynamics with a propulsive acceleration: the one source of truth.

Canonical units (AU, TU, mu = 1), frame ECLIPJ2000. Every function here is written against
:mod:`esail._math`, so the same lines serve NumPy (verification, plots) and CasADi (NLPs).
"""

from __future__ import annotations

from . import _math as m
from .units import MU


def rtn_basis(r, v):
    """Unit vectors (r_hat, t_hat, h_hat) of the RTN frame at position r, velocity v.

    t_hat = h_hat x r_hat is transverse in the orbit plane, towards the motion.
    """
    r_hat = r / m.norm(r)
    h = m.cross(r, v)
    h_hat = h / m.norm(h)
    t_hat = m.cross(h_hat, r_hat)
    return r_hat, t_hat, h_hat


def rtn_to_inertial(a_rtn, r, v):
    """Rotate an RTN vector (a_R, a_T, a_N) at state (r, v) into the inertial frame."""
    r_hat, t_hat, h_hat = rtn_basis(r, v)
    return a_rtn[0] * r_hat + a_rtn[1] * t_hat + a_rtn[2] * h_hat


def inertial_to_rtn(a, r, v):
    """Components (a_R, a_T, a_N) of an inertial vector a at state (r, v)."""
    r_hat, t_hat, h_hat = rtn_basis(r, v)
    return m.vec(m.dot(a, r_hat), m.dot(a, t_hat), m.dot(a, h_hat))


def gravity(r):
    """The Sun's point-mass gravity, -mu r / |r|^3 (AU/TU^2)."""
    rn = m.norm(r)
    return -MU * r / rn**3


def state_derivative(r, v, a):
    """(r', v') = (v, gravity + a) for a propulsive acceleration a (inertial, AU/TU^2)."""
    return v, gravity(r) + a


def energy(r, v):
    """Specific orbital energy v^2/2 - mu/r (canonical)."""
    return 0.5 * m.dot(v, v) - MU / m.norm(r)


def angular_momentum(r, v):
    """Specific angular momentum vector r x v (canonical)."""
    return m.cross(r, v)
