"""Warm starts for the direct transcription: mesh-point states, controls and the Sundman
constant from any shape (:func:`_guess_from_shape`, through :func:`_s_to_tau`) or from an
earlier solution (:func:`_guess_from_solution`), and the boundary values a solution carries
over to another problem (:func:`_carried_values`). SciPy is imported inside the functions.
"""

from __future__ import annotations

import numpy as np

from ...solution import Solution
from .transcription import collocation_points


def _s_to_tau(shape):
    """Map s in [0, 1] (Sundman variable) to tau = t / T along a shape, and the constant c."""
    tau = np.linspace(0.0, 1.0, 4001)
    r, _, _ = shape.cartesian(tau)
    dsdtau = np.linalg.norm(r, axis=1) ** -1.5
    s = np.concatenate([[0.0], np.cumsum(0.5 * (dsdtau[1:] + dsdtau[:-1]) * np.diff(tau))])
    total = s[-1]
    # dt/ds = c r^1.5 with t = T tau and ds/dtau = r^-1.5 / total  =>  c = T total
    return (lambda sq: np.interp(sq, s / total, tau)), shape.T * total


def _guess_from_shape(sail, shape, n_seg, degree):
    """States at every mesh point (nodes and collocation points), controls, Sundman constant."""
    to_tau, c = _s_to_tau(shape)
    tau_c = collocation_points(degree)
    s_all = (np.arange(n_seg)[:, None] + tau_c[None, :]).ravel() / n_seg
    s_all = np.concatenate([s_all, [1.0]])  # (d+1) points per segment, then the final node
    tau_all = to_tau(s_all)
    r, v, _ = shape.cartesian(tau_all)
    x = np.column_stack([r, v, tau_all * shape.T])
    tau_mid = to_tau((np.arange(n_seg) + 0.5) / n_seg)
    rm, vm, am = shape.cartesian(tau_mid)
    from ...dynamics import gravity, inertial_to_rtn

    u = np.zeros((n_seg, 4))
    lo, hi = sail.kappa_bounds
    for k in range(n_seg):
        need = am[k] - gravity(rm[k])
        rnk = float(np.linalg.norm(rm[k]))
        kappa, pitch, clock = sail.controls_from_accel(inertial_to_rtn(need, rm[k], vm[k]), rnk)
        u[k, 0] = min(max(kappa, lo), hi)
        u[k, 1:] = sail.d_from_angles(pitch, clock)
    return x, u, c


def _guess_from_solution(previous: Solution, n_seg: int | None, degree: int):
    """Mesh-point states, controls and Sundman constant interpolated from a solution.

    Node times are interpolated in the Sundman variable s with their known slope
    dt/ds = c r^1.5, and states in time by cubic Hermite splines whose slopes are the
    node velocities and accelerations, so the guess is close to dynamically consistent.
    A direct solution's nodes sit at uniform s; other solutions get s by integrating
    ds/dt = r^-1.5 / c along their nodes.
    """
    from scipy.interpolate import CubicHermiteSpline

    from ...dynamics import gravity, rtn_to_inertial

    t = np.asarray(previous.t_nodes, dtype=float)
    x = np.asarray(previous.x_nodes, dtype=float)
    n_prev = len(previous.kappa)
    rn = np.linalg.norm(x[:, :3], axis=1)
    if "sundman_c" in previous.info and previous.method.get("name") == "direct":
        c = float(previous.info["sundman_c"])
        s = np.linspace(0.0, 1.0, n_prev + 1)
    else:
        dsdt = rn ** -1.5
        s = np.concatenate([[0.0], np.cumsum(0.5 * (dsdt[1:] + dsdt[:-1]) * np.diff(t))])
        c = t[-1] / s[-1]
        s = s / s[-1]
    sail = previous.problem.sail
    if previous.kappa_raw is not None and previous.d_raw is not None:
        u_prev = np.column_stack([previous.kappa_raw, previous.d_raw])
    else:
        u_prev = np.array([[k, *sail.d_from_angles(p, q)] for k, p, q in
                           zip(previous.kappa, previous.pitch, previous.clock)])
    seg = np.minimum(np.arange(n_prev + 1), n_prev - 1)
    acc = np.array([gravity(x[i, :3]) + rtn_to_inertial(
        np.asarray(sail.accel_rtn(u_prev[k, 0], u_prev[k, 1:], rn[i])), x[i, :3], x[i, 3:])
        for i, k in enumerate(seg)])
    n_seg = n_seg or n_prev
    tau_c = collocation_points(degree)
    s_all = np.concatenate([((np.arange(n_seg)[:, None] + tau_c[None, :]).ravel() / n_seg), [1.0]])
    t_all = CubicHermiteSpline(s, t, c * rn**1.5)(s_all)
    t_all = np.clip(t_all, 0.0, t[-1])
    r_all = CubicHermiteSpline(t, x[:, :3], x[:, 3:])(t_all)
    v_all = CubicHermiteSpline(t, x[:, 3:], acc)(t_all)
    xs = np.column_stack([r_all, v_all, t_all])
    s_mid_prev = 0.5 * (s[1:] + s[:-1])
    s_mid = (np.arange(n_seg) + 0.5) / n_seg
    idx = np.clip(np.searchsorted(s_mid_prev, s_mid), 0, n_prev - 1)
    return xs, u_prev[idx].copy(), c


def _carried_values(previous: Solution, problem) -> dict | None:
    """The boundary values of ``previous`` that mean the same in ``problem``: its departure
    excess, and its arrival shift when both arrive at the same source (a continuation stage on
    a circular orbit says nothing about where on the target's orbit to arrive). None: the
    point's own variables are kept (as before boundaries had values: Earth -> Jupiter's
    circle-to-orbit restart then takes the iterations it always took)."""
    values = dict(previous.info.get("boundaries") or {})
    if not values:
        return None
    from ...boundaries import source_key

    if source_key(previous.problem.arrival_boundary.source) != source_key(problem.arrival_boundary.source):
        return None
    return values
