"""The Bezier shape-based method (the study's chapter 4, MODEL.md section 6), checked honestly.

Each cylindrical coordinate q in {rho (AU), theta (rad, unwrapped), z (AU)} is a Bezier curve
of degree n in tau = t / tf in [0, 1]. The boundary states fix four control points per
coordinate; the free ones, P_2 .. P_{n-2}, and tf are the decision variables. The sail's
required acceleration follows from the equations of motion (:mod:`esail.dynamics`), and the
shape is feasible where it lies in the attainable set S.

What this implementation does that the study did not:

* **True rendezvous.** The target's state (and its unwrapped azimuth) is a CasADi function of
  tf inside the NLP, as in the direct method, so P_{n-1}, P_n move with the arrival epoch.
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

from ..errors import InputError
from ..solution import Solution
from ..units import TU_DAYS
from . import guess as guesses

DEFAULT_DEGREE = 12
DEFAULT_CHECK_POINTS = 150
DENSE_FACTOR = 10
FEASIBILITY_TOLERANCE = 1e-3
"""Largest excursion of the shape's required acceleration outside S, as a fraction of the
local scale a_c r_E / r, for the shape to count as feasible (the check points themselves are
met to IPOPT's constraint tolerance)."""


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
    Provides ``coords`` and ``cartesian`` like :class:`esail.methods.guess.CubicShape`, so the
    direct method can start from it (:meth:`esail.methods.direct.Direct.solve_shape`).
    """

    P: np.ndarray
    T: float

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
def _required_function(sail):
    """CasADi Function (q, q', q'', tf) -> (a_RTN, r): the acceleration the shape demands.

    The equations of motion solved for the propulsive term, in the cylindrical basis
    (rho_hat, theta_hat, z_hat); the RTN frame is rotation invariant, so the cylindrical
    components of r, v and a give the RTN components directly.
    """
    import casadi as ca

    from ..dynamics import gravity, inertial_to_rtn

    q, dq, ddq = ca.SX.sym("q", 3), ca.SX.sym("dq", 3), ca.SX.sym("ddq", 3)
    tf = ca.SX.sym("tf")
    rho, z = q[0], q[2]
    r_cyl = ca.vertcat(rho, 0, z)
    v_cyl = ca.vertcat(dq[0], rho * dq[1], dq[2]) / tf
    kin = ca.vertcat(ddq[0] - rho * dq[1] ** 2, rho * ddq[1] + 2 * dq[0] * dq[1], ddq[2]) / tf**2
    a_rtn = inertial_to_rtn(kin - gravity(r_cyl), r_cyl, v_cyl)
    return ca.Function("required", [q, dq, ddq, tf], [a_rtn, ca.norm_2(r_cyl)])


def _arrival_cylindrical(arrival, tf, ref):
    """Target (q_f, q'_f) at tf: q = (rho, theta unwrapped, z), primes tau-derivatives.

    The azimuth is unwrapped continuously in tf about the reference line
    theta_ref(tf) = ref[0] + ref[2] (tf - ref[1]) (the guess's unwrapped target azimuth and
    the target's mean motion), so the revolution count stays fixed while tf moves.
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
    return ca.vertcat(rho, theta, pz), tf * ca.vertcat(rho_dot, theta_dot, vz)


@lru_cache(maxsize=16)
def _bases(n: int, m: int):
    tau = np.linspace(0.0, 1.0, m)
    return tau, [bernstein_derivative(n, tau, k) for k in range(3)]


def _build(problem, n: int, m: int) -> dict:
    """The Bezier NLP: variables [tf, free control points P_2..P_{n-2} (column by column)]
    and, for sails without a witness-free description of S, a witness control per point.

    Parameters p = (theta_ref, tf_ref, rate_ref) of the azimuth unwrapping. Constraints, at
    each of the m check points tau_k = k / (m - 1):

    * E-sail (free throttle): the required RTN acceleration lies in S, written directly in
      the acceleration (:meth:`esail.sail.ESail.accel_constraints`: three smooth inequalities,
      no extra variables). A witness (kappa, d) would be non-unique wherever the thrust is
      below full, a flat direction IPOPT crawls along (measured: 75 iterations instead of 30);
    * other sails: a witness control (kappa, d) whose acceleration equals the required one
      (scaled by 1 / a_c) under the sail's own :meth:`nlp_constraints`.
    """
    import casadi as ca

    sail = problem.sail
    r0, v0 = problem.departure_state()
    q0, qd0 = guesses.cylindrical(r0, v0)
    tau, (B0, B1, B2) = _bases(n, m)

    tf = ca.MX.sym("tf")
    Pf = ca.MX.sym("P", 3, n - 3)
    ref = ca.MX.sym("ref", 3)
    qf, dqf = _arrival_cylindrical(problem.arrival_function(), tf, ref)
    p0, p1, pn1, pn = boundary_points(ca.DM(q0), tf * ca.DM(qd0), qf, dqf, n)
    P = ca.horzcat(p0, p1, Pf, pn1, pn)
    Q, dQ, ddQ = (ca.mtimes(P, ca.DM(B.T)) for B in (B0, B1, B2))

    required = _required_function(sail)
    ys, ts = ca.SX.sym("y", 9), ca.SX.sym("tf")
    a_s, r_s = required(ys[0:3], ys[3:6], ys[6:9], ts)
    direct_set = sail.accel_constraints(a_s, r_s)
    if direct_set is not None:
        us = ca.SX.sym("u", 0)
        cons = direct_set
        exprs = [e for e, _, _ in cons]
        u_lo = u_hi = np.zeros(0)
        loc_lo = np.array([lo for _, lo, _ in cons])
        loc_hi = np.array([hi for _, _, hi in cons])
    else:
        us = ca.SX.sym("u", 4)
        cons = sail.nlp_constraints(us[0], us[1:4])
        exprs = [(a_s - sail.accel_rtn(us[0], us[1:4], r_s)) / sail.ac] + [e for e, _, _ in cons]
        k_lo, k_hi = sail.kappa_bounds
        u_lo = np.tile([k_lo, sail.d_lower_bound_radial(), -1.0, -1.0], m)
        u_hi = np.tile([k_hi, 1.0, 1.0, 1.0], m)
        loc_lo = np.concatenate([np.zeros(3), [lo for _, lo, _ in cons]])
        loc_hi = np.concatenate([np.zeros(3), [hi for _, _, hi in cons]])
    local = ca.Function("local", [ys, ts, us], [ca.vertcat(*exprs)])
    U = ca.MX.sym("U", us.numel(), m)
    Y = ca.vertcat(Q, dQ, ddQ)
    g = ca.vec(local.map(m)(Y, ca.repmat(tf, 1, m), U))

    lbg, ubg = np.tile(loc_lo, m), np.tile(loc_hi, m)
    t_lo, t_hi = problem.tf_bounds
    if problem.tf_fixed is not None:
        t_lo = t_hi = problem.tf_fixed
    w = ca.vertcat(tf, ca.vec(Pf), ca.vec(U))
    free = np.full(3 * (n - 3), np.inf)
    lbx = np.concatenate([[t_lo], -free, u_lo])
    ubx = np.concatenate([[t_hi], free, u_hi])
    objective = tf if problem.tf_fixed is None else 0 * tf
    points = ca.Function("points", [tf, ca.vec(Pf), ref], [P])
    out = {"nlp": {"x": w, "p": ref, "f": objective, "g": g}, "lbx": lbx, "ubx": ubx,
           "lbg": lbg, "ubg": ubg, "witness": direct_set is None, "points": points,
           "required": required, "tau": tau, "options": {}}
    if direct_set is None:
        return out
    # Derivatives assembled from their structure (every constraint depends on the control
    # points only through the linear Bernstein maps): per-point 10 x 10 Hessians from CasADi,
    # then sums of weighted Gram matrices B_d1^T diag(h) B_d2. Identical to CasADi's own
    # (tests/test_bezier.py checks it) at a fraction of the cost: the automatic Hessian
    # spent 13 ms per call on Earth -> Mars, n = 12, m = 150.
    nc = len(exprs)
    yt = ca.vertcat(ys, ts)
    c_loc = ca.vertcat(*exprs)
    lam = ca.SX.sym("lam", nc)
    loc_jac = ca.Function("loc_jac", [ys, ts], [ca.jacobian(c_loc, yt)]).map(m)
    hess, grad = ca.hessian(ca.dot(lam, c_loc), yt)
    loc_hess = ca.Function("loc_hess", [ys, ts, lam], [hess, grad]).map(m)
    tf_rep = ca.repmat(tf, 1, m)
    Bs = [ca.DM(B) for B in (B0, B1, B2)]
    dP = ca.jacobian(P, tf)  # (3 (n + 1)) x 1, column-major over P
    ddP = ca.jacobian(dP, tf)
    n_w = 1 + 3 * (n - 3)
    # T = dz/dw with z = [tf; vec(P)]
    T_rows = [ca.horzcat(1, ca.MX(1, n_w - 1))]
    for l in range(n + 1):
        for c in range(3):
            row = ca.MX(1, n_w)
            row[0] = dP[3 * l + c]
            if 2 <= l <= n - 2:
                row[1 + 3 * (l - 2) + c] = 1
            T_rows.append(row)
    T = ca.vertcat(*T_rows)

    def z_index(c, l):
        return 1 + 3 * l + c

    # Jacobian
    Jy = loc_jac(Y, tf_rep)  # nc x 10 m
    cols = lambda M, j: ca.transpose(M[:, [j + 10 * k for k in range(m)]])  # noqa: E731  (m x rows)
    blocks = []
    for i in range(nc):
        Jz = ca.MX(m, 1 + 3 * (n + 1))
        Jz[:, 0] = cols(Jy[i, :], 9)
        for c in range(3):
            acc = sum(ca.repmat(cols(Jy[i, :], 3 * d + c), 1, n + 1) * Bs[d] for d in range(3))
            Jz[:, [z_index(c, l) for l in range(n + 1)]] = acc
        blocks.append(ca.mtimes(Jz, T))
    J = ca.vertcat(*blocks)
    perm = [i * m + k for k in range(m) for i in range(nc)]
    J = J[perm, :]
    jac_g = ca.Function("jac_g", [w, ref], [g, J], ["x", "p"], ["g", "jac_g_x"])
    # Hessian of the Lagrangian (the objective tf is linear)
    lam_g = ca.MX.sym("lam_g", nc * m)
    lam_f = ca.MX.sym("lam_f")
    H_all, G_all = loc_hess(Y, tf_rep, ca.reshape(lam_g, nc, m))  # 10 x 10m, 10 x m
    hy = lambda a, b: ca.transpose(H_all[a, [b + 10 * k for k in range(m)]])  # noqa: E731
    Hz = ca.MX(1 + 3 * (n + 1), 1 + 3 * (n + 1))
    Hz[0, 0] = ca.sum1(hy(9, 9))
    for c1 in range(3):
        idx1 = [z_index(c1, l) for l in range(n + 1)]
        row = sum(ca.mtimes(ca.transpose(hy(9, 3 * d + c1)), Bs[d]) for d in range(3))
        Hz[0, idx1] = row
        Hz[idx1, 0] = ca.transpose(row)
        for c2 in range(c1, 3):
            idx2 = [z_index(c2, l) for l in range(n + 1)]
            blk = 0
            for d1 in range(3):
                for d2 in range(3):
                    blk = blk + ca.mtimes(ca.transpose(Bs[d1]),
                                          ca.repmat(hy(3 * d1 + c1, 3 * d2 + c2), 1, n + 1) * Bs[d2])
            Hz[idx1, idx2] = blk
            if c2 != c1:
                Hz[idx2, idx1] = ca.transpose(blk)
    # first-order term through the curvature of the arrival points in tf
    dLdP = ca.MX(3 * (n + 1), 1)
    for c in range(3):
        gc = sum(ca.mtimes(ca.transpose(Bs[d]), ca.transpose(G_all[3 * d + c, :])) for d in range(3))
        dLdP[[3 * l + c for l in range(n + 1)]] = gc
    Hw = ca.mtimes([ca.transpose(T), Hz, T])
    Hw[0, 0] = Hw[0, 0] + ca.dot(dLdP, ddP)
    hess_lag = ca.Function("hess_lag", [w, ref, lam_f, lam_g], [ca.triu(Hw)],
                           ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
    out["options"] = {"jac_g": jac_g, "hess_lag": hess_lag}
    return out


def _initial_point(nlp, shape: BezierShape, witness) -> np.ndarray:
    """The NLP's variable vector for a shape (and witness controls (m, 4) when used)."""
    n = shape.degree
    parts = [[shape.T], shape.P[:, 2:n - 1].ravel(order="F")]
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

    @property
    def feasible(self) -> bool:
        return self.converged and self.feasibility["feasible"]


@dataclass
class Bezier:
    """Bezier shape-based settings (MODEL.md section 6).

    ``degree``: Bezier degree n of each coordinate (>= 4). ``check_points``: m points where
    the required acceleration must lie in S. ``revs``: force the number of whole revolutions
    (None: try the ``candidates`` guesses of :func:`esail.methods.guess.candidates` and keep
    the best feasible). ``segments``: piecewise-constant control segments of the reported
    Solution (None: m). ``feasibility_tol``: allowed excursion outside S between check
    points, fraction of a_c r_E / r.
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
        if self.revs is not None and not (isinstance(self.revs, int) and 0 <= self.revs <= 50):
            raise InputError(f"revs (--revs) = {self.revs!r}: use a whole number from 0 to 50.")
        if self.segments is not None and not (isinstance(self.segments, int) and 4 <= self.segments <= 100000):
            raise InputError(f"segments (--segments) = {self.segments!r}: use a whole number from 4 to 100000.")
        if not (isinstance(self.candidates, int) and self.candidates >= 1):
            raise InputError(f"candidates={self.candidates!r}: try at least one initial guess.")
        self._cache = {}

    def to_dict(self) -> dict:
        return {"name": self.name, "degree": self.degree, "check_points": self.check_points,
                "revs": self.revs, "segments": self.segments or self.check_points,
                "tol": self.tol, "constr_tol": self.constr_tol,
                "feasibility_tol": self.feasibility_tol}

    # ------------------------------------------------------------------ public
    def solve(self, problem) -> Solution:
        """Best feasible shape over the revolution-count candidates, as a verified Solution."""
        t0 = time.perf_counter()
        results = self.solve_shapes(problem)
        best = self.best(results)
        sol = self.to_solution(problem, best)
        sol.build_time_s = self._cache[id(problem)]["build_s"]
        sol.info["candidates"] = [_summary(r) for r in results]
        sol.info["wall_time_s"] = time.perf_counter() - t0
        return sol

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
        budget = self.max_iter
        for cand in cands:
            # The NLP finds tf itself: a second flight-time guess for a revolution count that
            # already gave a feasible shape finds the same shape again.
            if any(r.revs == cand.revs and r.feasible for r in results):
                continue
            res = self.solve_candidate(problem, cand, max_iter=budget)
            if not results and res.converged:
                # As in the direct method: other revolution counts are checked, not chased.
                budget = min(self.max_iter, max(60, 2 * res.iterations))
            results.append(res)
        return results

    def solve_candidate(self, problem, cand, max_iter: int | None = None) -> ShapeResult:
        """Fit the cubic guess of candidate (T, sweep, revs) to degree n and optimise it."""
        nlp = self._nlp(problem)
        solver = self._solver(nlp, max_iter or self.max_iter)
        n, m = self.degree, self.check_points
        tau = nlp["tau"]
        r0, v0 = problem.departure_state()
        rf, vf = problem.arrival_state(cand.T)
        cubic = guesses.cubic_shape(r0, v0, rf, vf, cand.T, cand.sweep)
        fixed = boundary_points(cubic.q0, cubic.dq0, cubic.qf, cubic.dqf, n)
        guess = BezierShape(fit_control_points(cubic, n, fixed, tau), cand.T)
        ref = [float(cubic.qf[1]), cand.T, _mean_motion(rf, vf)]
        witness = self._witness_guess(problem.sail, nlp, guess) if nlp["witness"] else None
        w0 = _initial_point(nlp, guess, witness)
        t_solve = time.perf_counter()
        res = solver(x0=w0, p=ref, lbx=nlp["lbx"], ubx=nlp["ubx"], lbg=nlp["lbg"], ubg=nlp["ubg"])
        solve_s = time.perf_counter() - t_solve
        stats = solver.stats()
        w = np.asarray(res["x"]).ravel()
        tf = float(w[0])
        shape = BezierShape(np.asarray(nlp["points"](tf, w[1:1 + 3 * (n - 3)], ref)), tf)
        return ShapeResult(
            shape=shape, guess=guess, revs=cand.revs,
            converged=bool(stats.get("success", False)),
            status=str(stats.get("return_status", "unknown")),
            iterations=int(stats.get("iter_count", -1)),
            solve_time_s=solve_s,
            feasibility=self.feasibility(problem, shape),
        )

    def feasibility(self, problem, shape: BezierShape, points: int | None = None) -> dict:
        """The shape's required acceleration against S on a dense grid (DENSE_FACTOR m + 1).

        ``max_violation``: the largest distance outside S as a fraction of the local
        a_c r_E / r; ``max_thrust``: the largest required |a| over the same scale.
        """
        sail = problem.sail
        k = points or DENSE_FACTOR * self.check_points + 1
        tau = np.linspace(0.0, 1.0, k)
        a, r = _required_on(sail, shape, tau, self._nlp(problem)["required"])
        dist = np.array([sail.distance(a[i], r[i]) for i in range(k)])
        worst = int(np.argmax(dist))
        scale = np.asarray(sail.scale(r), dtype=float)
        return {
            "dense_points": k,
            "check_points": self.check_points,
            "max_violation": float(dist[worst]),
            "t_days_of_max_violation": float(tau[worst] * shape.T * TU_DAYS),
            "points_outside": int(np.sum(dist > self.feasibility_tol)),
            "max_thrust": float(np.max(np.linalg.norm(a, axis=1) / scale)),
            "tolerance": self.feasibility_tol,
            "feasible": bool(dist[worst] <= self.feasibility_tol),
        }

    def to_solution(self, problem, result: ShapeResult, segments: int | None = None) -> Solution:
        """The shape as a Solution: node states on the shape, controls the projected implied
        controls at each segment's midpoint, then verified by re-integration.

        An infeasible or unconverged shape comes back with ``converged`` False and a status
        that says why, never as a solution.
        """
        n_seg = segments or self.segments or self.check_points
        shape = result.shape
        sol = shape_solution(problem, shape, n_seg, self.to_dict(), self._nlp(problem)["required"])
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
        elif not f["feasible"]:
            sol.solver_status = (
                f"infeasible shape: the required acceleration leaves the attainable set by "
                f"{f['max_violation']:.3g} of a_c r_E/r (tolerance {f['tolerance']:g}) at "
                f"t = {f['t_days_of_max_violation']:.1f} d")
        else:
            sol.solver_status = result.status
        sol.info.update({
            "revs": result.revs,
            "feasibility": f,
            "segments": n_seg,
            "tf_guess_days": result.guess.T * TU_DAYS,
            "initial_guess": _path(result.guess, n_seg),
            "control_points": shape.P.tolist(),
        })
        sol.verify()
        return sol

    # ------------------------------------------------------------------ internals
    def _nlp(self, problem) -> dict:
        """The NLP of this problem and settings, built once (one problem cached at a time)."""
        key = id(problem)
        cached = self._cache.get(key)
        if cached is not None and cached["problem"] is problem:
            return cached
        t_build = time.perf_counter()
        nlp = _build(problem, self.degree, self.check_points)
        nlp["problem"] = problem
        nlp["solvers"] = {}
        self._cache = {key: nlp}  # keeps memory flat in sweeps
        self._solver(nlp, self.max_iter)
        nlp["build_s"] = time.perf_counter() - t_build
        return nlp

    def _solver(self, nlp, max_iter: int):
        """IPOPT on the NLP with an iteration limit (one instance per limit)."""
        solver = nlp["solvers"].get(max_iter)
        if solver is not None:
            return solver
        import casadi as ca

        opts = {
            "ipopt.print_level": 5 if self.verbose else 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.max_iter": max_iter,
            "ipopt.tol": self.tol,
            "ipopt.constr_viol_tol": self.constr_tol,
            "ipopt.acceptable_iter": 0,
            "ipopt.mu_strategy": "adaptive",
            "ipopt.mu_oracle": "loqo",
        }
        opts.update({f"ipopt.{k}": v for k, v in self.ipopt_options.items()})
        if self.structured_derivatives:
            opts.update(nlp["options"])
        solver = ca.nlpsol("bezier", "ipopt", nlp["nlp"], opts)
        nlp["solvers"][max_iter] = solver
        return solver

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


def _path(shape, n_seg: int) -> dict:
    tau = np.linspace(0.0, 1.0, n_seg + 1)
    r, _, _ = shape.cartesian(tau)
    return {"t_tu": (tau * shape.T).tolist(), "r_au": r.tolist()}


def _summary(r: ShapeResult) -> dict:
    return {"revs": r.revs, "tf_guess_days": r.guess.T * TU_DAYS, "converged": r.converged,
            "status": r.status, "tf_days": r.shape.T * TU_DAYS, "feasible": r.feasible,
            "max_violation": r.feasibility["max_violation"], "iterations": r.iterations,
            "solve_time_s": r.solve_time_s}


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
           "fit_control_points", "shape_solution"]
