"""The Bezier shape-based method (the study's chapter 4, MODEL.md section 6), checked honestly.

Each cylindrical coordinate q in {rho (AU), theta (rad, unwrapped), z (AU)} is a Bezier curve
of degree n in tau = t / tf in [0, 1]. The boundary states fix four control points per
coordinate; the free ones, P_2 .. P_{n-2}, and tf are the decision variables. The sail's
required acceleration follows from the equations of motion (:mod:`esail.dynamics`), and the
shape is feasible where it lies in the attainable set S.

What this implementation does that the study did not:

* **True rendezvous.** The target's state (and its unwrapped azimuth) is a CasADi function of
  tf inside the NLP, as in the direct method, so P_{n-1}, P_n move with the arrival epoch.
* **The boundaries read, not the problem's class** (:func:`_layout`): a departure excess
  frees P_1 (or shifts it), a flyby frees P_{n-1}, an orbit arrival adds its phase; each adds
  variables and rows only when its boundary needs them (docs/bezier.md, "Boundary kinds").
* **Exact membership in S at the check points.** Each check point carries a witness control
  (kappa, d) in the sail's own singularity-free form, with the sail's own NLP constraints
  (:meth:`esail.sail.SailModel.nlp_constraints`), and the required acceleration must *equal*
  the sail's acceleration for that control: no penalty, no relaxed tolerance.
* **Feasibility measured, not assumed**, between check points on a grid ten times denser
  (:meth:`esail.sail.SailModel.distance`, as a fraction of the local a_c r_E / r), and the
  shape's projected controls re-integrated like every other solution (:mod:`esail.verify`).
  A shape that leaves S by more than ``feasibility_tol`` is reported as infeasible.
* IPOPT with CasADi's exact first and second derivatives.

Units: canonical (AU, TU, mu = 1) throughout; states ECLIPJ2000.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from .. import budget
from ..errors import InputError
from ..solution import Solution
from ..units import TU_DAYS
from . import guess as guesses
from . import ipopt

DEFAULT_DEGREE = 12
DEFAULT_CHECK_POINTS = 150
DENSE_FACTOR = 10
FEASIBILITY_TOLERANCE = 1e-3
"""Largest excursion of the shape's required acceleration outside S, as a fraction of the
local scale a_c r_E / r, for the shape to count as feasible (the check points themselves are
met to IPOPT's constraint tolerance)."""
REFINE_TOLERANCE = 1e-4
"""Adaptive check points: grid points whose excursion exceeds this (fraction of a_c r_E / r)
become check points, until none does."""
SCAN_FACTORS = np.array([0.85, 1.0, 1.2, 1.4, 1.7, 2.0])
"""Flight times (times the candidate's guess) whose cubic starts are compared."""
SCAN_ABOVE = 5.0
"""Only a guess whose cubic exceeds S's constraints by more than this is moved (Didymos 2031:
43 and 210 at the flight-time estimate; Earth -> Mars 3.5, where moving it cost 68 iterations
instead of 40)."""
INITIAL_POINTS = 40
"""Adaptive check points: the first solve enforces S at max(40, 3 (n + 1)) uniform points
(Earth -> Mars, Didymos, Dionysus at n = 12: 26 to 64 points tried; fewer made the cold solve
fail more often, more cost more per iteration)."""
OUTRUN_MARGIN = 0.05
"""A later revolution-count candidate whose first (coarse) solve is already more than this
fraction longer than the best feasible shape so far is not refined: added check points only
constrain it further, so it can neither become the best shape nor a hybrid rival
(:data:`esail.methods.hybrid.RIVAL_MARGIN`, the same 5 %). Earth -> Mars 2029: the revs-1
shape (1139 d against 504 d) skips four re-solves, 0.16 s of 0.5 s."""
BARRIER = {"mu_strategy": "adaptive", "mu_oracle": "quality-function"}
"""IPOPT's barrier update in every Bezier solve unless ``ipopt_options`` say otherwise."""
PATH_REFINE_KM = 10.0
"""Adaptive check points with a distance limit: grid points where the shape oversteps it by
more than this (km) become check points too (the verification allows 100 km,
:data:`esail.boundaries.PATH_TOLERANCE_KM`, which a feasible shape must meet)."""
PHASE_EDGE = 1e-4
"""An orbit arrival's solved phase within this fraction of its range from a bound counts as
on the bound (IPOPT ends within about 1e-8 of it)."""
REFINE_IPOPT = {"warm_start_init_point": "yes", "mu_init": 1e-3,
                "warm_start_bound_push": 1e-5, "warm_start_mult_bound_push": 1e-5}
"""IPOPT settings of the warm re-solves after check points were added."""


class UnsupportedProblem(InputError):
    """The problem has a boundary or a limit the Bezier shapes cannot represent."""


def unsupported(problem) -> str | None:
    """What of ``problem`` the Bezier NLP cannot represent, or None.

    Its shapes fix control points from the two ends, read off the boundaries: a pinned end
    fixes two per coordinate (P_0, P_1 or P_{n-1}, P_n); a departure excess bounded in
    magnitude frees P_1 (the start velocity within the bound, one constraint row), a given
    one shifts it; a flyby (position matched) frees P_{n-1}, with its optional arrival
    v-infinity bounds one constraint row; an orbit arrival's free phase is one more variable,
    the time shift at which the target is read. Not representable: an objective other than
    the flight time (the candidates are ranked and pruned by it). A distance limit is a
    |r|^2 row at each check point, and the dense check adds the points that overstep it."""
    arr = problem.arrival_boundary
    if arr.objective_kind != "min-time":
        return f"the objective {arr.objective_kind}"
    return None


# --------------------------------------------------------------------------- Bernstein basis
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


# --------------------------------------------------------------------------- the NLP
def _required_function(sail, frame: str = "rtn"):
    """CasADi Function (q, q', q'', tf) -> (a, r): the acceleration the shape demands.

    The equations of motion solved for the propulsive term, in the cylindrical basis
    (rho_hat, theta_hat, z_hat); the RTN frame is rotation invariant, so the cylindrical
    components of r, v and a give the RTN components directly.

    ``frame`` "rtn": a in RTN. "radial": a in (r_hat, theta_hat, r_hat x theta_hat), a frame
    that shares r_hat with RTN and differs from it by a rotation about r_hat only; it needs
    no velocity, which makes its derivatives a third of the size. Every sail's attainable set
    is axisymmetric about r_hat (its geometry is written in a_R and |a_perp| alone), so
    membership in S reads the same in both.
    """
    import casadi as ca

    from ..dynamics import gravity, inertial_to_rtn

    q, dq, ddq = ca.SX.sym("q", 3), ca.SX.sym("dq", 3), ca.SX.sym("ddq", 3)
    tf = ca.SX.sym("tf")
    rho, z = q[0], q[2]
    r_cyl = ca.vertcat(rho, 0, z)
    r = ca.norm_2(r_cyl)
    kin = ca.vertcat(ddq[0] - rho * dq[1] ** 2, rho * ddq[1] + 2 * dq[0] * dq[1], ddq[2]) / tf**2
    a_cyl = kin - gravity(r_cyl)
    if frame == "radial":
        a = ca.vertcat((rho * a_cyl[0] + z * a_cyl[2]) / r, a_cyl[1], (rho * a_cyl[2] - z * a_cyl[0]) / r)
    else:
        v_cyl = ca.vertcat(dq[0], rho * dq[1], dq[2]) / tf
        a = inertial_to_rtn(a_cyl, r_cyl, v_cyl)
    return ca.Function("required", [q, dq, ddq, tf], [a, r])


def _arrival_cylindrical(arrival, tf, ref, scale=None):
    """Target (q_f, q'_f) at tf: q = (rho, theta unwrapped, z), primes tau-derivatives
    (time derivatives times ``scale``, the flight time; None: ``tf`` itself).

    The azimuth is unwrapped continuously in tf about the reference line
    theta_ref(tf) = ref[0] + ref[2] (tf - ref[1]) (the guess's unwrapped target azimuth and
    the target's mean motion), so the revolution count stays fixed while tf moves. (An orbit
    arrival reads the target at tf + delta, its free phase, and scales by tf alone.)
    """
    import casadi as ca

    x = arrival(tf)
    px, py, pz, vx, vy, vz = (x[i] for i in range(6))
    rho = ca.sqrt(px**2 + py**2)
    th_ref = ref[0] + ref[2] * (tf - ref[1])
    c, s = ca.cos(th_ref), ca.sin(th_ref)
    theta = th_ref + ca.atan2(py * c - px * s, px * c + py * s)
    rho_dot = (px * vx + py * vy) / rho
    theta_dot = (px * vy - py * vx) / rho**2
    return ca.vertcat(rho, theta, pz), (tf if scale is None else scale) * ca.vertcat(rho_dot, theta_dot, vz)


@lru_cache(maxsize=8)
def _local(sail, path: bool = False) -> dict:
    """The per-check-point part of the NLP, which depends on the sail alone (cached):
    ``local`` (y, tf, u) -> constraint values, its bounds, and for the witness-free form the
    point's Jacobian and Hessian-of-the-Lagrangian functions. y = (q, q', q''), u the witness.
    ``path``: one more row, |r|^2 = rho^2 + z^2 (AU^2), for a distance limit (its bounds
    set by the NLP: :func:`_build`).

    * E-sail (free throttle): the required acceleration lies in S, written directly in the
      acceleration (:meth:`esail.sail.ESail.accel_constraints`: three smooth inequalities,
      no extra variables), in the velocity-free frame of :func:`_required_function`. A
      witness (kappa, d) would be non-unique wherever the thrust is below full, a flat
      direction IPOPT crawls along (measured: 75 iterations instead of 30);
    * other sails: a witness control (kappa, d) whose acceleration equals the required one
      (scaled by 1 / a_c) under the sail's own :meth:`nlp_constraints`.
    """
    import casadi as ca

    ys, ts = ca.SX.sym("y", 9), ca.SX.sym("tf")
    a_s, r_s = _required_function(sail)(ys[0:3], ys[3:6], ys[6:9], ts)
    direct_set = sail.accel_constraints(a_s, r_s)
    out = {"witness": direct_set is None}
    if direct_set is not None:
        # The same set in the velocity-free frame (see _required_function): same values.
        cons = sail.accel_constraints(*_required_function(sail, "radial")(ys[0:3], ys[3:6], ys[6:9], ts))
        us = ca.SX.sym("u", 0)
        if path:
            cons = [*cons, (ys[0] ** 2 + ys[2] ** 2, 0.0, math.inf)]
        exprs = [e for e, _, _ in cons]
        out["u_lo"] = out["u_hi"] = np.zeros(0)
        out["lo"] = np.array([lo for _, lo, _ in cons])
        out["hi"] = np.array([hi for _, _, hi in cons])
        yt = ca.vertcat(ys, ts)
        c_loc = ca.vertcat(*exprs)
        lam = ca.SX.sym("lam", len(exprs))
        jac = ca.jacobian(c_loc, yt)
        hess, grad = ca.hessian(ca.dot(lam, c_loc), yt)
        out["jac"] = ca.Function("loc_jac", [ys, ts], [jac])
        out["hess"] = ca.Function("loc_hess", [ys, ts, lam], [hess, grad])
    else:
        us = ca.SX.sym("u", 4)
        cons = sail.nlp_constraints(us[0], us[1:4])
        if path:
            cons = [*cons, (ys[0] ** 2 + ys[2] ** 2, 0.0, math.inf)]
        exprs = [(a_s - sail.accel_rtn(us[0], us[1:4], r_s)) / sail.ac] + [e for e, _, _ in cons]
        k_lo, k_hi = sail.kappa_bounds
        out["u_lo"] = np.array([k_lo, sail.d_lower_bound_radial(), -1.0, -1.0])
        out["u_hi"] = np.array([k_hi, 1.0, 1.0, 1.0])
        out["lo"] = np.concatenate([np.zeros(3), [lo for _, lo, _ in cons]])
        out["hi"] = np.concatenate([np.zeros(3), [hi for _, _, hi in cons]])
    out["nc"] = len(out["lo"])
    out["nu"] = us.numel()
    out["local"] = ca.Function("local", [ys, ts, us], [ca.vertcat(*exprs)])
    return out


def _start_state(problem):
    """The departure state the shape starts from (canonical): the source's, plus a given
    excess vector (which shifts P_1); with a bounded excess the source's own state is the
    start guess and P_1 is free."""
    dep = problem.departure_boundary
    if dep.pinned or dep.variables:
        return problem.departure_state()
    return dep.start_state(problem.et0)


def _layout(problem, n: int) -> dict:
    """Where the boundaries' variables sit in the NLP's vector: [tf, P_2..P_{n-2}, then P_1
    when the departure excess is free (bounded magnitude), P_{n-1} when the arrival velocity
    is free (a flyby), the arrival's time shift delta when its phase is free (an orbit), then
    the witnesses]. Read off the boundaries; a rendezvous adds nothing."""
    dep, arr = problem.departure_boundary, problem.arrival_boundary
    at = 1 + 3 * (n - 3)
    out = {"p1": None, "pn1": None, "delta": None}
    if dep.variables:
        out["p1"], at = at, at + 3
    if arr.match == "position":
        out["pn1"], at = at, at + 3
    if arr.variables:
        out["delta"], at = at, at + 1
    out["ns"] = at
    return out


def _build(problem, n: int, tau) -> dict:
    """The Bezier NLP: variables [tf, free control points P_2..P_{n-2} (column by column), the
    boundaries' own (:func:`_layout`)] and, for sails without a witness-free description of
    S, a witness control per point.

    ``tau``: the check points (an int m for m uniform ones, tau_k = k / (m - 1)).
    Parameters p = (theta_ref, tf_ref, rate_ref) of the azimuth unwrapping. Constraints
    (:func:`_local`) at each check point, point-major: the constraints of point k are rows
    k nc .. k nc + nc - 1; then the boundaries' rows (:func:`_boundary_rows`).
    """
    import casadi as ca

    sail = problem.sail
    limits = problem.path_limits
    loc = _local(sail, True) if limits.active else _local(sail)
    lay = _layout(problem, n)
    r0, v0 = _start_state(problem)
    q0, qd0 = guesses.cylindrical(r0, v0)
    tau = np.linspace(0.0, 1.0, tau) if np.ndim(tau) == 0 else np.asarray(tau, dtype=float)
    m = len(tau)
    B0, B1, B2 = (bernstein_derivative(n, tau, k) for k in range(3))

    tf = ca.MX.sym("tf")
    Pf = ca.MX.sym("P", 3, n - 3)
    ref = ca.MX.sym("ref", 3)
    own = {k: ca.MX.sym(k, 3) for k in ("p1", "pn1") if lay[k] is not None}
    delta = ca.MX.sym("delta") if lay["delta"] is not None else None
    # An orbit arrival reads the target delta later: the end points move with tf + delta.
    qf, dqf = (_arrival_cylindrical(problem.arrival_function(), tf, ref) if delta is None
               else _arrival_cylindrical(problem.arrival_function(), tf + delta, ref, scale=tf))
    p0, p1, pn1, pn = boundary_points(ca.DM(q0), tf * ca.DM(qd0), qf, dqf, n)
    p1, pn1 = own.get("p1", p1), own.get("pn1", pn1)
    P = ca.horzcat(p0, p1, Pf, pn1, pn)
    # A: (10 m) x n_z, z = [tf; vec(P)]: row 10 k + 3 d + c is d^d q_c / dtau^d at tau_k, row
    # 10 k + 9 is tf; so the stacked per-point inputs are Y = A z.
    n_z = 1 + 3 * (n + 1)
    k_, d_, c_, l_ = np.meshgrid(np.arange(m), np.arange(3), np.arange(3), np.arange(n + 1), indexing="ij")
    vals = np.stack([B0, B1, B2], axis=1)[k_, d_, l_]  # (m, 3, 3, n + 1)
    rows = np.concatenate([(10 * k_ + 3 * d_ + c_).ravel(), 10 * np.arange(m) + 9])
    cols = np.concatenate([(1 + 3 * l_ + c_).ravel(), np.zeros(m, dtype=int)])
    A = ca.DM.triplet(rows.tolist(), cols.tolist(), ca.DM(np.concatenate([vals.ravel(), np.ones(m)])),
                      10 * m, n_z)
    z = ca.vertcat(tf, ca.vec(P))
    Y = ca.reshape(ca.mtimes(A, z), 10, m)

    U = ca.MX.sym("U", loc["nu"], m)
    g_pts = ca.vec(loc["local"].map(m)(Y[:9, :], Y[9, :], U))
    g_b, lo_b, hi_b = _boundary_rows(problem, n, tf, P, q0, qd0, dqf, delta)
    g = ca.vertcat(g_pts, *g_b)
    lo_pt, hi_pt = loc["lo"].copy(), loc["hi"].copy()
    if limits.active:  # the last row of each point is |r|^2
        (lo_pt[-1],), (hi_pt[-1],) = limits.constraint_bounds(1)
    lbg = np.concatenate([np.tile(lo_pt, m), lo_b])
    ubg = np.concatenate([np.tile(hi_pt, m), hi_b])
    t_lo, t_hi = problem.tf_bounds
    if problem.tf_fixed is not None:
        t_lo = t_hi = problem.tf_fixed
    shape_vars = [tf, ca.vec(Pf), *own.values(), *([delta] if delta is not None else [])]
    ws = ca.vertcat(*shape_vars)
    w = ca.vertcat(*shape_vars, ca.vec(U))
    free = np.full(lay["ns"] - 1, np.inf)
    if delta is not None:
        d_lo, d_hi = problem.arrival_boundary.variable_bounds()
        free_lo, free_hi = -free, free.copy()
        free_lo[-1], free_hi[-1] = d_lo[0], d_hi[0]
    else:
        free_lo, free_hi = -free, free
    lbx = np.concatenate([[t_lo], free_lo, np.tile(loc["u_lo"], m)])
    ubx = np.concatenate([[t_hi], free_hi, np.tile(loc["u_hi"], m)])
    objective = tf if problem.tf_fixed is None else 0 * tf
    points = ca.Function("points", [ws, ref], [P])
    out = {"nlp": {"x": w, "p": ref, "f": objective, "g": g}, "lbx": lbx, "ubx": ubx,
           "lbg": lbg, "ubg": ubg, "witness": loc["witness"], "points": points,
           "required": _required_function(sail), "tau": tau, "options": {}, "nc": loc["nc"],
           "layout": lay, "boundary_rows": len(lo_b)}
    if loc["witness"]:
        return out
    # Derivatives assembled from their structure: with the per-point 10 x 10 derivatives
    # stacked block-diagonally,
    #   dg/dz = blockdiag(J_k) A,    d2L/dz2 = A^T blockdiag(H_k) A,
    # a few sparse products on a handful of MX nodes; the tf-dependence of the boundary
    # points enters through T = dz/dw and the curvature d2P/dtf2. Identical to CasADi's own
    # derivatives (tests/test_bezier.py checks it) at a fraction of the cost: the automatic
    # Hessian spent 13 ms per call on Earth -> Mars, n = 12, m = 150, a Gram-matrix
    # assembly in the RTN frame 4.2 ms, this form in the velocity-free frame 1.9 ms.
    # The boundaries' few rows (a v-infinity bound, an epoch range) take CasADi's own
    # derivatives, and an orbit's shift delta enters like tf (T's last column, its curvature).
    nc = loc["nc"]
    At = A.T
    dP = ca.jacobian(ca.vec(P), tf)  # (3 (n + 1)) x 1, column-major over P
    ddP = ca.jacobian(dP, tf)
    n_w = lay["ns"]
    # T = dz/dw: the tf column [1; dP], the free points' identity (P_2..P_{n-2}, then P_1 and
    # P_{n-1} when free), delta's column d vec(P) / d delta
    free_cols = list(range(2, n - 1)) + [l for k, l in (("p1", 1), ("pn1", n - 1)) if lay[k] is not None]
    n_lin = 3 * len(free_cols)
    T_const = np.zeros((n_z - 1, n_lin))
    for j, l in enumerate(free_cols):
        for c in range(3):
            T_const[3 * l + c, 3 * j + c] = 1.0
    lower = [dP, ca.DM(ca.sparsify(ca.DM(T_const)))]
    if delta is not None:
        dPd = ca.jacobian(ca.vec(P), delta)
        lower.append(dPd)
    T = ca.vertcat(ca.horzcat(1, ca.DM(1, n_w - 1)), ca.horzcat(*lower))
    tf_rep = ca.repmat(tf, 1, m)
    # The mapped outputs are the blocks side by side; their nonzeros, column by column, are
    # exactly those of the block-diagonal matrix.
    jac_sp = loc["jac"].sparsity_out(0)
    Jy = loc["jac"].map(m)(Y[:9, :], tf_rep)  # nc x 10 m
    Jbig = ca.sparsity_cast(Jy, ca.diagcat(*[jac_sp] * m))
    J = ca.mtimes(ca.mtimes(Jbig, A), T)  # rows point-major, like g
    if g_b:
        J = ca.vertcat(J, ca.jacobian(ca.vertcat(*g_b), w))
    jac_g = ca.Function("jac_g", [w, ref], [g, J], ["x", "p"], ["g", "jac_g_x"])
    # Hessian of the Lagrangian (the objective tf is linear)
    n_b = len(lo_b)
    lam_g = ca.MX.sym("lam_g", nc * m + n_b)
    lam_f = ca.MX.sym("lam_f")
    lam_pts = lam_g[: nc * m] if n_b else lam_g
    H_all, G_all = loc["hess"].map(m)(Y[:9, :], tf_rep, ca.reshape(lam_pts, nc, m))  # 10 x 10m, 10 x m
    Hbig = ca.sparsity_cast(H_all, ca.diagcat(*[loc["hess"].sparsity_out(0)] * m))
    Hz = ca.densify(ca.mtimes(ca.mtimes(At, Hbig), A))
    dLdz = ca.mtimes(At, ca.vec(G_all))
    Hw = ca.mtimes([ca.transpose(T), Hz, T])
    # first-order term through the curvature of the arrival points in tf (and delta)
    Hw[0, 0] = Hw[0, 0] + ca.dot(dLdz[1:], ddP)
    if delta is not None:
        d = n_w - 1
        cross = ca.dot(dLdz[1:], ca.jacobian(dP, delta))
        Hw[0, d] = Hw[0, d] + cross
        Hw[d, 0] = Hw[d, 0] + cross
        Hw[d, d] = Hw[d, d] + ca.dot(dLdz[1:], ca.jacobian(dPd, delta))
    if n_b:
        Hw = Hw + ca.hessian(ca.dot(lam_g[nc * m:], ca.vertcat(*g_b)), w)[0]
    hess_lag = ca.Function("hess_lag", [w, ref, lam_f, lam_g], [ca.triu(Hw)],
                           ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
    out["options"] = {"jac_g": jac_g, "hess_lag": hess_lag}
    return out


def _boundary_rows(problem, n: int, tf, P, q0, qd0, dqf, delta):
    """The boundaries' constraint rows beyond the fixed control points, with their bounds.

    * a departure excess bounded in magnitude: |v(0) - v_source|^2 <= vinf_max^2, v(0) from
      the free P_1 (v = (rho', rho theta', z') / tf at tau = 0 in the cylindrical basis, whose
      rotation about z leaves the norm alone);
    * a flyby's bounded arrival excess: vinf_min^2 <= |v(1) - v_target|^2 <= vinf_max^2, the
      shape's end velocity from the free P_{n-1} against the target's, both in the basis at
      the target's position, which the shape's end shares;
    * an orbit arrival with an ephemeris span: the shifted target epoch within it.
    """
    import casadi as ca

    from ..units import VU_KM_S

    dep, arr = problem.departure_boundary, problem.arrival_boundary
    rows, lo, hi = [], [], []
    if dep.variables:
        s0 = ca.DM([1.0, q0[0], 1.0])
        dv = (n * (P[:, 1] - P[:, 0]) / tf - ca.DM(qd0)) * s0
        rows.append(ca.sumsqr(dv))
        lo.append(0.0)
        hi.append((dep.vinf_max_km_s / VU_KM_S) ** 2)
    if arr.match == "position" and (arr.vinf_min_km_s is not None or arr.vinf_max_km_s is not None):
        sf = ca.vertcat(1.0, P[0, n], 1.0)
        dv = (n * (P[:, n] - P[:, n - 1]) - dqf) * sf / tf
        rows.append(ca.sumsqr(dv))
        lo.append(((arr.vinf_min_km_s or 0.0) / VU_KM_S) ** 2)
        hi.append((arr.vinf_max_km_s / VU_KM_S) ** 2 if arr.vinf_max_km_s is not None else math.inf)
    if delta is not None and arr.epoch_span_tu is not None:
        rows.append(problem.epoch_tu + tf + arr.shift_tu + delta)
        lo.append(arr.epoch_span_tu[0])
        hi.append(arr.epoch_span_tu[1])
    return rows, np.array(lo, dtype=float), np.array(hi, dtype=float)


def _initial_point(nlp, shape: BezierShape, witness) -> np.ndarray:
    """The NLP's variable vector for a shape (and witness controls (m, 4) when used)."""
    n = shape.degree
    lay = nlp["layout"]
    parts = [[shape.T], shape.P[:, 2:n - 1].ravel(order="F")]
    if lay["p1"] is not None:
        parts.append(shape.P[:, 1])
    if lay["pn1"] is not None:
        parts.append(shape.P[:, n - 1])
    if lay["delta"] is not None:
        parts.append([shape.delta_tu])
    if nlp["witness"]:
        parts.append(np.asarray(witness).ravel())
    return np.concatenate(parts)


# --------------------------------------------------------------------------- the method
@dataclass
class ShapeResult:
    """One Bezier NLP solve: the shape, IPOPT's outcome and the shape's measured feasibility."""

    shape: BezierShape
    guess: BezierShape
    revs: int
    converged: bool
    status: str
    iterations: int
    solve_time_s: float
    feasibility: dict
    solve_cpu_s: float = float("nan")
    outrun: bool = False
    """Converged, but already longer than a feasible shape's bound, so not refined."""

    @property
    def feasible(self) -> bool:
        return self.converged and self.feasibility["feasible"]


@dataclass
class Bezier:
    """Bezier shape-based settings (MODEL.md section 6).

    ``degree``: Bezier degree n of each coordinate (>= 4). ``check_points``: m, the resolution
    of the feasibility guarantee: the shape is measured against S on 10 m + 1 uniform points.
    ``adaptive`` (default): the NLP enforces S at ``initial_points`` uniform points of that
    grid, then at the grid points where the solved shape leaves S by more than ``refine_tol``
    (the local maxima of the excursion), re-solved warm, until no grid point exceeds
    ``refine_tol`` or ``max_rounds`` re-solves are spent; ``adaptive=False``: S at m uniform
    check points, one solve (the study's scheme). ``revs``: force the number of whole
    revolutions (None: try the ``candidates`` guesses of
    :func:`esail.methods.guess.candidates` and keep the best feasible). ``segments``:
    piecewise-constant control segments of the reported Solution (None: m).
    ``feasibility_tol``: allowed excursion outside S anywhere on the dense grid, fraction of
    a_c r_E / r; ``refine_tol`` the same in the same units, the adaptive target.
    """

    degree: int = DEFAULT_DEGREE
    check_points: int = DEFAULT_CHECK_POINTS
    revs: int | None = None
    candidates: int = 4
    segments: int | None = None
    max_iter: int = 500
    tol: float = 1e-9
    constr_tol: float = 1e-10
    feasibility_tol: float = FEASIBILITY_TOLERANCE
    adaptive: bool = True
    initial_points: int | None = None
    refine_tol: float = REFINE_TOLERANCE
    max_rounds: int = 6
    scan_start: bool = True
    verbose: bool = False
    ipopt_options: dict = field(default_factory=dict)
    structured_derivatives: bool = True

    name = "bezier"

    def __post_init__(self):
        if not (isinstance(self.degree, int) and 4 <= self.degree <= 60):
            raise InputError(f"degree (--degree) = {self.degree!r}: use a whole number from 4 to 60.")
        if not (isinstance(self.check_points, int) and max(10, self.degree) <= self.check_points <= 5000):
            raise InputError(
                f"check_points (--check-points) = {self.check_points!r}: use a whole number from "
                f"max(10, degree) = {max(10, self.degree)} to 5000."
            )
        if self.initial_points is not None and not (
                isinstance(self.initial_points, int) and self.degree <= self.initial_points <= self.check_points):
            raise InputError(
                f"initial_points = {self.initial_points!r}: use a whole number from the degree "
                f"({self.degree}) to check_points ({self.check_points}), or None for the default.")
        if self.revs is not None and not (isinstance(self.revs, int) and 0 <= self.revs <= 50):
            raise InputError(f"revs (--revs) = {self.revs!r}: use a whole number from 0 to 50.")
        if self.segments is not None and not (isinstance(self.segments, int) and 4 <= self.segments <= 100000):
            raise InputError(f"segments (--segments) = {self.segments!r}: use a whole number from 4 to 100000.")
        if not (isinstance(self.candidates, int) and self.candidates >= 1):
            raise InputError(f"candidates={self.candidates!r}: try at least one initial guess.")
        if not (0.0 < self.refine_tol <= self.feasibility_tol):
            raise InputError(f"refine_tol = {self.refine_tol!r}: use a value in (0, feasibility_tol = "
                             f"{self.feasibility_tol:g}].")
        if not (isinstance(self.max_rounds, int) and self.max_rounds >= 0):
            raise InputError(f"max_rounds = {self.max_rounds!r}: use a whole number >= 0.")
        self._cache = {}

    def to_dict(self) -> dict:
        return {"name": self.name, "degree": self.degree, "check_points": self.check_points,
                "revs": self.revs, "segments": self.segments or self.check_points,
                "tol": self.tol, "constr_tol": self.constr_tol,
                "feasibility_tol": self.feasibility_tol, "adaptive": self.adaptive,
                "initial_points": self._initial_count(), "refine_tol": self.refine_tol}

    # ------------------------------------------------------------------ public
    def solve(self, problem) -> Solution:
        """Best feasible shape over the revolution-count candidates, as a verified Solution."""
        with budget.solving():
            return budget.settle(self._solve(problem))

    def _solve(self, problem) -> Solution:
        t0 = time.perf_counter()
        results = self.solve_shapes(problem)
        best = self.best(results)
        sol = self.to_solution(problem, best)
        sol.build_time_s = self.build_time(problem)
        sol.info["candidates"] = [_summary(r) for r in results]
        sol.info["wall_time_s"] = time.perf_counter() - t0
        return sol

    def build_time(self, problem) -> float:
        """Wall time (s) spent building this problem's NLPs and IPOPT instances so far."""
        return self._problem_cache(problem)["build_s"]

    @staticmethod
    def best(results: list[ShapeResult]) -> ShapeResult:
        """Feasible before converged-but-infeasible before failed; then the shortest flight,
        and among infeasible ones the least infeasible."""
        def rank(r):
            tier = 0 if r.feasible else 1 if r.converged else 2
            key = r.shape.T if tier == 0 else r.feasibility["max_violation"]
            return (tier, key)

        return min(results, key=rank)

    def solve_shapes(self, problem) -> list[ShapeResult]:
        """One NLP solve per revolution-count candidate (the NLP is built once per problem)."""
        reason = unsupported(problem)
        if reason is not None:
            raise UnsupportedProblem(
                f"the Bezier method cannot pose {reason}; use --method direct, or --method hybrid "
                "(which then goes straight to the direct method).")
        if problem.sail.throttle == "on":
            raise InputError(
                "throttle (--throttle) = 'on': a Bezier shape cannot keep the thrust on the "
                "attainable set's boundary at every instant; use --throttle free, or "
                "--method hybrid (its Bezier stage relaxes the throttle, the direct stage keeps it on)."
            )
        cands = guesses.candidates(problem, problem.sail.ac, count=self.candidates)
        if self.revs is not None:
            cands = [c for c in cands if c.revs == self.revs] or [_forced(problem, self.revs)]
        results: list[ShapeResult] = []
        settled: set[int] = set()
        iter_cap = self.max_iter
        run = budget.current()
        for i, cand in enumerate(cands):
            # The NLP finds tf itself: a second flight-time guess for a revolution count that
            # already gave a feasible shape (or one outrun by a feasible shape) finds the same
            # shape again.
            if cand.revs in settled:
                continue
            if results and run.expired():
                break
            run.stage(f"bezier: guess {i + 1} of {len(cands)} ({cand.revs} revolutions)")
            feasible = [r.shape.T for r in results if r.feasible]
            below = min(feasible) * (1.0 + OUTRUN_MARGIN) if feasible else None
            res = self.solve_candidate(problem, cand, max_iter=iter_cap, refine_below=below)
            if res.feasible or res.outrun:
                settled.add(cand.revs)
            if not results and res.converged:
                # As in the direct method: other revolution counts are checked, not chased.
                iter_cap = min(self.max_iter, max(60, 2 * res.iterations))
            results.append(res)
        return results

    def solve_candidate(self, problem, cand, max_iter: int | None = None,
                        refine_below: float | None = None) -> ShapeResult:
        """Fit the cubic guess of candidate (T, sweep, revs) to degree n and optimise it; with
        ``adaptive``, add the worst dense-grid points and re-solve warm (see the class), unless
        the first solve's flight time (TU) is already above ``refine_below``."""
        max_iter = max_iter or self.max_iter
        n = self.degree
        idx = self._initial_indices() if self.adaptive else None
        nlp = self._nlp(problem, idx)
        if self.scan_start and problem.tf_fixed is None:
            cand = self._scan_start(problem, cand)
        r0, v0 = _start_state(problem)
        rf, vf = problem.arrival_state(cand.T)
        cubic = guesses.cubic_shape(r0, v0, rf, vf, cand.T, cand.sweep)
        fixed = boundary_points(cubic.q0, cubic.dq0, cubic.qf, cubic.dqf, n)
        guess = BezierShape(fit_control_points(cubic, n, fixed, nlp["tau"]), cand.T)
        ref = [float(cubic.qf[1]), cand.T, _mean_motion(rf, vf)]
        res = self._optimise(problem, cand, guess, ref, max_iter, refine_below)
        wrapped = _wrapped_phase(problem, nlp, res, ref)
        if wrapped is not None and not budget.current().expired():
            # The free phase ran into its bound: the same arrival point a target period
            # earlier (or later) lies inside them, and the solve may go on from there.
            start, ref_w = wrapped
            other = self._optimise(problem, cand, guess, ref_w, max_iter, refine_below, start=start)
            other.status += " (resumed from the phase wrapped by one target period)"
            keep = other if self.best([res, other]) is other else res
            keep.iterations = res.iterations + other.iterations
            keep.solve_time_s = res.solve_time_s + other.solve_time_s
            keep.solve_cpu_s = res.solve_cpu_s + other.solve_cpu_s
            res = keep
        return res

    def _optimise(self, problem, cand, guess, ref, max_iter, refine_below, start=None) -> ShapeResult:
        """The NLP solve from ``start`` (default: the fitted ``guess``) with unwrapping
        reference ``ref``, then the adaptive refinement rounds."""
        idx = self._initial_indices() if self.adaptive else None
        nlp = self._nlp(problem, idx)
        first = start if start is not None else guess
        witness = self._witness_guess(problem.sail, nlp, first) if nlp["witness"] else None
        out = self._run(nlp, max_iter, _initial_point(nlp, first, witness), ref)
        iterations, solve_s, cpu_s, rounds = out["iterations"], out["solve_s"], out["cpu_s"], 0
        converged, status = out["success"], out["status"]
        shape = self._shape(problem, nlp, out["x"], ref)
        dist = self._distances(problem, shape)
        path = self._path_excess(problem, shape)
        outrun = bool(converged) and refine_below is not None and shape.T > refine_below
        if outrun and self.adaptive:
            status = (f"{status}; not refined: {shape.T * TU_DAYS:.1f} d already exceeds a "
                      f"feasible shape by more than {OUTRUN_MARGIN:.0%}")
        while self.adaptive and converged and not outrun and rounds < self.max_rounds \
                and not budget.current().expired():
            add = _worst_points(dist, self.refine_tol, idx)
            if path is not None:
                add = np.union1d(add, _worst_points(path, PATH_REFINE_KM, idx))
            if add.size == 0:
                break
            rounds += 1
            new_idx = np.union1d(idx, add)
            new = self._nlp(problem, new_idx)
            pos = np.searchsorted(new_idx, idx)  # where the old points sit in the new set
            nc, ns = nlp["nc"], nlp["layout"]["ns"]
            lam_old = np.asarray(out["lam_g"]).ravel()
            lam_g = np.zeros((len(new_idx), nc))
            lam_g[pos] = lam_old[:nc * len(idx)].reshape(len(idx), nc)
            lam_g = np.concatenate([lam_g.ravel(), lam_old[nc * len(idx):]])  # the boundaries' rows
            x0 = np.asarray(out["x"]).ravel()
            if new["witness"]:
                wit = self._witness_guess(problem.sail, new, shape)
                wit[pos] = x0[ns:].reshape(len(idx), -1)
                x0 = np.concatenate([x0[:ns], wit.ravel()])
            lam_x = np.zeros(len(x0))
            lam_x[:ns] = np.asarray(out["lam_x"]).ravel()[:ns]
            warm = self._run(new, max_iter, x0, ref, lam_x=lam_x, lam_g=lam_g, warm=True)
            iterations += warm["iterations"]
            solve_s += warm["solve_s"]
            cpu_s += warm["cpu_s"]
            if not warm["success"]:
                # A warm start can stall where a cold one does not: retry from the guess.
                w0 = _initial_point(new, guess, self._witness_guess(problem.sail, new, guess)
                                    if new["witness"] else None)
                warm = self._run(new, max_iter, w0, ref)
                iterations += warm["iterations"]
                solve_s += warm["solve_s"]
                cpu_s += warm["cpu_s"]
            if not warm["success"]:
                status = (f"{warm['status']} in refinement round {rounds} ({len(new_idx)} check "
                          f"points); kept the converged shape of round {rounds - 1}")
                break
            idx, nlp, out, status = new_idx, new, warm, warm["status"]
            shape = self._shape(problem, nlp, out["x"], ref)
            dist = self._distances(problem, shape)
            path = self._path_excess(problem, shape)
        return ShapeResult(
            shape=shape, guess=guess, revs=cand.revs, converged=bool(converged), status=str(status),
            iterations=int(iterations), solve_time_s=solve_s, solve_cpu_s=cpu_s,
            feasibility=self._feasibility_dict(problem, shape, dist, len(nlp["tau"]), rounds, path),
            outrun=outrun,
        )

    def _scan_start(self, problem, cand):
        """The candidate's flight time moved to where its cubic demands the least excess over
        S (a handful of flight times from 0.85 to 2 times the guess, the revolution count kept by
        unwrapping the target's azimuth continuously, as the NLP does): a start IPOPT need
        not first drag out of deep infeasibility (Dionysus 2030: every candidate converged,
        against none of four from the guesses themselves). Only for a guess exceeding the
        constraints by more than SCAN_ABOVE, and for sails with acceleration constraints."""
        cache = self._problem_cache(problem)
        excess = cache.get("excess")
        if excess is None:
            excess = cache["excess"] = _excess_function(problem.sail) or False
        if excess is False:
            return cand
        r0, v0 = _start_state(problem)
        lo, hi = problem.tf_bounds
        tau = np.linspace(0.0, 1.0, 41)
        rf0, vf0 = problem.arrival_state(cand.T)
        th0, rate = math.atan2(rf0[1], rf0[0]), _mean_motion(rf0, vf0)
        best = None
        for T in np.unique(np.clip(cand.T * np.concatenate([[1.0], SCAN_FACTORS]), lo, hi)):
            rf, vf = problem.arrival_state(T)
            pred = rate * (T - cand.T)
            dth = pred + (math.atan2(rf[1], rf[0]) - th0 - pred + math.pi) % (2 * math.pi) - math.pi
            cubic = guesses.cubic_shape(r0, v0, rf, vf, T, cand.sweep + dth)
            a, r = _required_on(problem.sail, BezierShape(_cubic_points(cubic), T), tau, cache["required"])
            worst = float(np.max(np.asarray(excess.map(len(tau))(a.T, r[None, :]))))
            if best is None and worst <= SCAN_ABOVE:
                return cand  # the guess is good enough (Earth -> Mars: 3.5)
            if best is None or worst < best[0] - 1e-12:
                best = (worst, guesses.Candidate(float(T), float(cand.sweep + dth), cand.revs))
        return best[1]

    def feasibility(self, problem, shape: BezierShape, points: int | None = None) -> dict:
        """The shape's required acceleration against S on a dense grid (DENSE_FACTOR m + 1).

        ``max_violation``: the largest distance outside S as a fraction of the local
        a_c r_E / r; ``max_thrust``: the largest required |a| over the same scale.
        """
        k = points or DENSE_FACTOR * self.check_points + 1
        dist = self._distances(problem, shape, k)
        return self._feasibility_dict(problem, shape, dist, None, None, self._path_excess(problem, shape, k))

    def _path_excess(self, problem, shape, k: int | None = None):
        """How far (km) the shape oversteps the distance limits at k uniform tau (default the
        dense grid), or None without limits."""
        limits = problem.path_limits
        if not limits.active:
            return None
        from ..units import AU_KM

        k = k or DENSE_FACTOR * self.check_points + 1
        q, _, _ = shape.coords(np.linspace(0.0, 1.0, k))
        r = np.hypot(q[0], q[2])
        lo = limits.r_min_au if limits.r_min_au is not None else 0.0
        hi = limits.r_max_au if limits.r_max_au is not None else math.inf
        return np.maximum(0.0, np.maximum(lo - r, r - hi)) * AU_KM

    def _feasibility_dict(self, problem, shape, dist, enforced, rounds, path=None) -> dict:
        sail = problem.sail
        k = len(dist)
        tau = np.linspace(0.0, 1.0, k)
        a, r = _required_on(sail, shape, tau, self._problem_cache(problem)["required"])
        worst = int(np.argmax(dist))
        scale = np.asarray(sail.scale(r), dtype=float)
        out = {
            "dense_points": k,
            "check_points": self.check_points if enforced is None else int(enforced),
            "max_violation": float(dist[worst]),
            "t_days_of_max_violation": float(tau[worst] * shape.T * TU_DAYS),
            "points_outside": int(np.sum(dist > self.feasibility_tol)),
            "max_thrust": float(np.max(np.linalg.norm(a, axis=1) / scale)),
            "tolerance": self.feasibility_tol,
            "feasible": bool(dist[worst] <= self.feasibility_tol),
        }
        if rounds is not None:
            out["refinement_rounds"] = int(rounds)
        if path is not None:
            from ..boundaries import PATH_TOLERANCE_KM

            out["max_path_excess_km"] = float(np.max(path))
            out["feasible"] = out["feasible"] and out["max_path_excess_km"] <= PATH_TOLERANCE_KM
        return out

    def to_solution(self, problem, result: ShapeResult, segments: int | None = None) -> Solution:
        """The shape as a Solution: node states on the shape, controls the projected implied
        controls at each segment's midpoint, then verified by re-integration.

        An infeasible or unconverged shape comes back with ``converged`` False and a status
        that says why, never as a solution.
        """
        n_seg = segments or self.segments or self.check_points
        shape = result.shape
        sol = shape_solution(problem, shape, n_seg, self.to_dict(), self._problem_cache(problem)["required"])
        sol.iterations = result.iterations
        sol.solve_time_s = result.solve_time_s
        sol.converged = result.feasible
        f = result.feasibility
        if not result.converged:
            sol.solver_status = (
                f"no feasible shape found: the best candidate (revs {result.revs}) ended with "
                f"IPOPT status {result.status}, its thrust leaving the attainable set by "
                f"{f['max_violation']:.3g} of a_c r_E/r; a larger --ac, a longer --max-days or "
                f"another --revs may help")
        elif not f["feasible"] and f["max_violation"] <= f["tolerance"]:
            sol.solver_status = (
                f"infeasible shape: it oversteps the distance limit by {f['max_path_excess_km']:.0f} km "
                f"between check points")
        elif not f["feasible"]:
            sol.solver_status = (
                f"infeasible shape: the required acceleration leaves the attainable set by "
                f"{f['max_violation']:.3g} of a_c r_E/r (tolerance {f['tolerance']:g}) at "
                f"t = {f['t_days_of_max_violation']:.1f} d")
        else:
            sol.solver_status = result.status
        sol.info.update({
            "revs": result.revs,
            "solve_cpu_s": result.solve_cpu_s,
            "feasibility": f,
            "segments": n_seg,
            "tf_guess_days": result.guess.T * TU_DAYS,
            "initial_guess": _path(result.guess, n_seg),
            "control_points": shape.P.tolist(),
        })
        if shape.boundaries is not None:  # the start's excess and the arrival's shift, verified
            sol.info["boundaries"] = shape.boundaries
        sol.verify()
        return sol

    # ------------------------------------------------------------------ internals
    def _dense_tau(self) -> np.ndarray:
        return np.linspace(0.0, 1.0, DENSE_FACTOR * self.check_points + 1)

    def _initial_count(self) -> int:
        if not self.adaptive:
            return self.check_points
        return self.initial_points or min(self.check_points, max(INITIAL_POINTS, 3 * (self.degree + 1)))

    def _initial_indices(self) -> np.ndarray:
        """Dense-grid indices of the adaptive scheme's first check points, about uniform."""
        k = DENSE_FACTOR * self.check_points
        return np.unique(np.round(np.linspace(0, k, self._initial_count())).astype(int))

    def _problem_cache(self, problem) -> dict:
        """This problem's NLPs (by check-point set) and build time; one problem at a time,
        which keeps memory flat in sweeps."""
        cached = self._cache
        if cached.get("problem") is not problem:
            cached = {"problem": problem, "nlps": {}, "build_s": 0.0,
                      "required": _required_function(problem.sail)}
            self._cache = cached
        return cached

    def _nlp(self, problem, idx=None) -> dict:
        """The NLP enforcing S at the dense-grid points ``idx``; None: the first check points
        (with ``adaptive`` False the m uniform points tau_k = k / (m - 1) exactly)."""
        if idx is None and self.adaptive:
            idx = self._initial_indices()
        cache = self._problem_cache(problem)
        key = b"uniform" if idx is None else np.asarray(idx, dtype=np.int64).tobytes()
        nlp = cache["nlps"].get(key)
        if nlp is not None:
            return nlp
        t_build = time.perf_counter()
        tau = self.check_points if idx is None else self._dense_tau()[np.asarray(idx)]
        nlp = _build(problem, self.degree, tau)
        nlp["solvers"] = {}
        if len(cache["nlps"]) >= 8:  # refinement sets are rarely reused: keep the first few
            cache["nlps"].pop(next(iter(list(cache["nlps"])[1:])))
        cache["nlps"][key] = nlp
        self._solver(nlp, self.max_iter)
        cache["build_s"] += time.perf_counter() - t_build
        return nlp

    def _solver(self, nlp, max_iter: int, warm: bool = False):
        """IPOPT on the NLP with an iteration limit (one instance per limit and start kind), and
        its iteration monitor (:func:`esail.budget.iteration_monitor`)."""
        entry = nlp["solvers"].get((max_iter, warm))
        if entry is not None:
            return entry
        import casadi as ca

        opts = ipopt.options(max_iter=max_iter, tol=self.tol, constr_tol=self.constr_tol,
                             verbose=self.verbose, barrier=BARRIER,
                             extra={**(REFINE_IPOPT if warm else {}), **self.ipopt_options})
        if self.structured_derivatives:
            opts.update(nlp["options"])
        expr = nlp["nlp"]
        monitor = budget.iteration_monitor(expr["x"].numel(), expr["g"].numel(), expr["p"].numel())
        entry = (ca.nlpsol("bezier", "ipopt", expr, {**opts, "iteration_callback": monitor}), monitor)
        nlp["solvers"][(max_iter, warm)] = entry
        return entry

    def _run(self, nlp, max_iter, x0, ref, lam_x=None, lam_g=None, warm=False) -> dict:
        """One IPOPT solve; its outcome, multipliers and wall time."""
        solver, monitor = self._solver(nlp, max_iter, warm)
        args = dict(x0=x0, p=ref, lbx=nlp["lbx"], ubx=nlp["ubx"], lbg=nlp["lbg"], ubg=nlp["ubg"])
        if lam_x is not None:
            args.update(lam_x0=lam_x, lam_g0=lam_g)
        t_solve, c_solve = time.perf_counter(), time.process_time()
        res = budget.call_solver(solver, monitor, nlp, **args)
        solve_s, cpu_s = time.perf_counter() - t_solve, time.process_time() - c_solve
        stats = budget.solver_stats(solver, res)
        return {"x": np.asarray(res["x"]).ravel(), "lam_x": np.asarray(res["lam_x"]).ravel(),
                "lam_g": np.asarray(res["lam_g"]).ravel(), "solve_s": solve_s, "cpu_s": cpu_s,
                "success": bool(stats.get("success", False)),
                "status": budget.stopped_status(str(stats.get("return_status", "unknown"))),
                "iterations": int(stats.get("iter_count", -1))}

    def _shape(self, problem, nlp, x, ref) -> BezierShape:
        lay = nlp["layout"]
        tf = float(x[0])
        delta = float(x[lay["delta"]]) if lay["delta"] is not None else 0.0
        shape = BezierShape(np.asarray(nlp["points"](x[:lay["ns"]], ref)), tf, delta)
        shape.boundaries = shape_boundaries(problem, shape)
        return shape

    def _distances(self, problem, shape, k: int | None = None) -> np.ndarray:
        """Distance outside S (fraction of a_c r_E / r) at k uniform tau (default the dense
        grid). Points strictly inside S by the sail's own constraints (margin 1e-6) are 0
        without the scalar geometry; the rest go through :meth:`SailModel.distance`."""
        sail = problem.sail
        cache = self._problem_cache(problem)
        k = k or DENSE_FACTOR * self.check_points + 1
        tau = np.linspace(0.0, 1.0, k)
        a, r = _required_on(sail, shape, tau, cache["required"])
        excess = cache.get("excess")
        if excess is None:
            excess = cache["excess"] = _excess_function(sail) or False
        if excess is False:
            todo = np.arange(k)
        else:
            todo = np.flatnonzero(np.asarray(excess.map(k)(a.T, r[None, :])).ravel() > -1e-6)
        dist = np.zeros(k)
        for i in todo:
            dist[i] = sail.distance(a[i], r[i])
        return dist

    @staticmethod
    def _witness_guess(sail, nlp, shape) -> np.ndarray:
        """(kappa, d) per check point: the projected implied control of the guess shape."""
        a, r = _required_on(sail, shape, nlp["tau"], nlp["required"])
        lo, hi = sail.kappa_bounds
        out = np.zeros((len(r), 4))
        for i in range(len(r)):
            kappa, pitch, clock = sail.controls_from_accel(a[i], r[i])
            out[i, 0] = min(max(kappa, lo), hi)
            out[i, 1:] = sail.d_from_angles(pitch, clock)
        return out


def _wrapped_phase(problem, nlp, res, ref):
    """For an orbit arrival whose solved phase delta sits on a bound: the same shape with
    delta moved by one target period 2 pi / rate back inside the bounds, and the unwrapping
    reference moved with it (the target is at the same point of its orbit, so the end points
    and the revolution count stay); None otherwise. Didymos 2031: the shape ran to the +385 d
    bound at 569 d flight time, while the direct method's cold guesses found 516 d at -281 d."""
    at = nlp["layout"]["delta"]
    if at is None or not res.converged:
        return None
    lo, hi = problem.arrival_boundary.variable_bounds()
    lo, hi = float(lo[0]), float(hi[0])
    period = 2.0 * math.pi / ref[2]
    delta = res.shape.delta_tu
    edge = PHASE_EDGE * (hi - lo)
    if delta >= hi - edge:
        moved = delta - period
    elif delta <= lo + edge:
        moved = delta + period
    else:
        return None
    moved = min(max(moved, lo + edge), hi - edge)
    if abs(moved - delta) < 0.5 * period:
        return None  # the bounds span less than a period: no other phase to go on from
    start = BezierShape(res.shape.P.copy(), res.shape.T, moved)
    # the reference line read at the moved epoch gives the azimuth it gave before
    return start, [ref[0], ref[1] + (moved - delta), ref[2]]


def _cubic_points(cubic) -> np.ndarray:
    """The cubic's Bezier control points (3, 4): exact, a cubic is its own degree-3 Bezier."""
    return np.stack([cubic.q0, cubic.q0 + cubic.dq0 / 3, cubic.qf - cubic.dqf / 3, cubic.qf], axis=1)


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
    from ..units import TU_S

    dep, arr = problem.departure_boundary, problem.arrival_boundary
    r, v, _ = shape.cartesian(np.array([0.0, 1.0]))
    z_dep = v[0] - problem.departure_state()[1] if dep.variables else np.zeros(0)
    z_arr = np.array([shape.delta_tu]) if arr.variables else np.zeros(0)
    x_end = np.concatenate([r[-1], v[-1]])
    return {"departure": dep.values(z_dep),
            "arrival": arr.values(z_arr, x_end, problem.et0 + shape.T * TU_S)}


def _path(shape, n_seg: int) -> dict:
    tau = np.linspace(0.0, 1.0, n_seg + 1)
    r, _, _ = shape.cartesian(tau)
    return {"t_tu": (tau * shape.T).tolist(), "r_au": r.tolist()}


def _summary(r: ShapeResult) -> dict:
    return {"revs": r.revs, "tf_guess_days": r.guess.T * TU_DAYS, "converged": r.converged,
            "status": r.status, "tf_days": r.shape.T * TU_DAYS, "feasible": r.feasible,
            "max_violation": r.feasibility["max_violation"], "iterations": r.iterations,
            "solve_time_s": r.solve_time_s, "solve_cpu_s": r.solve_cpu_s,
            "check_points": r.feasibility["check_points"],
            "refinement_rounds": r.feasibility.get("refinement_rounds")}


def _mean_motion(r, v) -> float:
    """Mean motion (rad/TU) of the osculating orbit of (r, v); the azimuth unwrapping's rate.

    The target's azimuth stays within about 4 e of a line at this rate through the reference
    point, well inside the +-pi an unwrapped atan2 tolerates (e < 0.75).
    """
    inv_a = 2.0 / np.linalg.norm(r) - float(np.dot(v, v))
    if inv_a <= 0.0:  # hyperbolic target: fall back to the instantaneous rate
        return float(guesses.cylindrical(r, v)[1][1])
    return float(inv_a**1.5)


def _forced(problem, revs: int) -> guesses.Candidate:
    """A candidate with a forced revolution count at the flight-time estimate (as Direct does)."""
    from .direct import Direct

    return Direct(revs=revs)._forced(problem, problem.sail)


__all__ = ["Bezier", "BezierShape", "bernstein", "bernstein_derivative", "boundary_points",
           "fit_control_points", "shape_boundaries", "shape_solution", "unsupported"]
