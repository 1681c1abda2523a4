"""A shape measured against the attainable set S and the distance limits, off the NLP's check
points: the required acceleration along a shape (:func:`_required_on`), the sail's excess over
its acceleration constraints (:func:`_excess_function`), distances outside S
(:func:`distances`), distance-limit overshoots (:func:`path_excess`), the feasibility record
(:func:`feasibility_summary`), the points the adaptive scheme adds (:func:`_worst_points`); and
any shape as a :class:`~esail.solution.Solution` (:func:`shape_solution`,
:func:`shape_boundaries`).
"""

from __future__ import annotations

import math

import numpy as np

from ...solution import Solution
from ...units import TU_DAYS
from .nlp import _required_function


def _excess_function(sail):
    """CasADi Function (a_RTN, r) -> the largest amount by which the sail's acceleration
    constraints are exceeded (<= 0 inside S), or None for sails without them."""
    import casadi as ca

    a, r = ca.SX.sym("a", 3), ca.SX.sym("r")
    cons = sail.accel_constraints(a, r)
    if cons is None:
        return None
    terms = []
    for e, lo, hi in cons:
        if math.isfinite(lo):
            terms.append(lo - e)
        if math.isfinite(hi):
            terms.append(e - hi)
    return ca.Function("excess", [a, r], [ca.mmax(ca.vertcat(*terms))])


def _worst_points(dist: np.ndarray, threshold: float, enforced) -> np.ndarray:
    """Dense-grid indices to add: the local maxima of the excursion above ``threshold``
    (each bump between check points contributes its peak), not already enforced."""
    above = dist > threshold
    if not above.any():
        return np.zeros(0, dtype=int)
    left = np.concatenate([[-np.inf], dist[:-1]])
    right = np.concatenate([dist[1:], [-np.inf]])
    peaks = np.flatnonzero(above & (dist >= left) & (dist > right))
    return np.setdiff1d(peaks, enforced)


def _required_on(sail, shape, tau, required=None):
    """Required RTN acceleration (k, 3) and distance (k,) along a shape at tau."""
    if required is None:
        required = _required_function(sail)
    q, dq, ddq = shape.coords(tau)
    k = len(np.atleast_1d(tau))
    a, r = required.map(k)(q, dq, ddq, np.full((1, k), shape.T))
    return np.asarray(a).T, np.asarray(r).ravel()


def shape_solution(problem, shape, n_seg: int, method: dict, required=None) -> Solution:
    """A Solution from any shape: nodes on the shape at uniform tau, and per segment the
    shape's required acceleration at the midpoint, projected onto S, as (kappa, pitch, clock)."""
    sail = problem.sail
    tau_nodes = np.linspace(0.0, 1.0, n_seg + 1)
    r, v, _ = shape.cartesian(tau_nodes)
    a_mid, r_mid = _required_on(sail, shape, 0.5 * (tau_nodes[1:] + tau_nodes[:-1]), required)
    ctrl = np.array([sail.controls_from_accel(a_mid[k], r_mid[k]) for k in range(n_seg)])
    return Solution(
        problem=problem, method=method, converged=True, solver_status="shape",
        iterations=0, t_nodes=tau_nodes * shape.T, x_nodes=np.hstack([r, v]),
        kappa=ctrl[:, 0].copy(), pitch=ctrl[:, 1].copy(), clock=ctrl[:, 2].copy(),
    )


def shape_boundaries(problem, shape) -> dict:
    """What a shape's ends come to, as the boundaries record it (``info["boundaries"]``): the
    departure excess v(0) - v_source, the arrival's shift and excess over the target."""
    from ...units import TU_S

    dep, arr = problem.departure_boundary, problem.arrival_boundary
    r, v, _ = shape.cartesian(np.array([0.0, 1.0]))
    z_dep = v[0] - problem.departure_state()[1] if dep.variables else np.zeros(0)
    z_arr = np.array([shape.delta_tu]) if arr.variables else np.zeros(0)
    x_end = np.concatenate([r[-1], v[-1]])
    return {"departure": dep.values(z_dep),
            "arrival": arr.values(z_arr, x_end, problem.et0 + shape.T * TU_S)}


def distances(sail, shape, k: int, required, excess) -> np.ndarray:
    """Distance outside S (fraction of a_c r_E / r) at k uniform tau. ``excess``: the sail's
    :func:`_excess_function`, or False for sails without acceleration constraints. Points
    strictly inside S by those constraints (margin 1e-6) are 0 without the scalar geometry;
    the rest go through :meth:`esail.sail.SailModel.distance`."""
    tau = np.linspace(0.0, 1.0, k)
    a, r = _required_on(sail, shape, tau, required)
    if excess is False:
        todo = np.arange(k)
    else:
        todo = np.flatnonzero(np.asarray(excess.map(k)(a.T, r[None, :])).ravel() > -1e-6)
    dist = np.zeros(k)
    for i in todo:
        dist[i] = sail.distance(a[i], r[i])
    return dist


def path_excess(limits, shape, k: int):
    """How far (km) the shape oversteps the distance ``limits`` (:class:`esail.boundaries.PathLimits`)
    at k uniform tau, or None without limits."""
    if not limits.active:
        return None
    from ...units import AU_KM

    q, _, _ = shape.coords(np.linspace(0.0, 1.0, k))
    r = np.hypot(q[0], q[2])
    lo = limits.r_min_au if limits.r_min_au is not None else 0.0
    hi = limits.r_max_au if limits.r_max_au is not None else math.inf
    return np.maximum(0.0, np.maximum(lo - r, r - hi)) * AU_KM


def feasibility_summary(sail, shape, dist, check_points: int, tolerance: float, rounds, path=None,
                        required=None) -> dict:
    """The feasibility record of a shape (``info["feasibility"]``) from its distances outside S
    on the dense grid (``dist``) and, with distance limits, its overshoots (``path``, km):
    the worst excursion and where, the points outside ``tolerance``, the largest required
    thrust over a_c r_E / r, and whether the shape is feasible."""
    k = len(dist)
    tau = np.linspace(0.0, 1.0, k)
    a, r = _required_on(sail, shape, tau, required)
    worst = int(np.argmax(dist))
    scale = np.asarray(sail.scale(r), dtype=float)
    out = {
        "dense_points": k,
        "check_points": check_points,
        "max_violation": float(dist[worst]),
        "t_days_of_max_violation": float(tau[worst] * shape.T * TU_DAYS),
        "points_outside": int(np.sum(dist > tolerance)),
        "max_thrust": float(np.max(np.linalg.norm(a, axis=1) / scale)),
        "tolerance": tolerance,
        "feasible": bool(dist[worst] <= tolerance),
    }
    if rounds is not None:
        out["refinement_rounds"] = int(rounds)
    if path is not None:
        from ...boundaries import PATH_TOLERANCE_KM

        out["max_path_excess_km"] = float(np.max(path))
        out["feasible"] = out["feasible"] and out["max_path_excess_km"] <= PATH_TOLERANCE_KM
    return out
