"""The Bezier NLP: the acceleration a shape demands (:func:`_required_function`), the
per-check-point constraints that depend on the sail alone (:func:`_local`), where the
boundaries' variables sit (:func:`_layout`), the NLP itself with its structured derivatives
(:func:`_build`), the boundaries' rows (:func:`_boundary_rows`), a shape's variable vector
(:func:`_initial_point`) and the azimuth unwrapping's rate (:func:`_mean_motion`).

CasADi is imported inside the functions; the method that solves these NLPs is
:mod:`esail.methods.bezier.method`.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .. import guess as guesses
from .basis import BezierShape, bernstein_derivative, boundary_points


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

    from ...dynamics import gravity, inertial_to_rtn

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
    ``local`` (y, tf, u) -> constraint values, its bounds, and the point's Jacobian and
    Hessian-of-the-Lagrangian functions (in (y, tf), and u when there is a witness: then they
    take u too). y = (q, q', q''), u the witness.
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
        # The point's derivatives in (y, tf, u), assembled by _build like the witness-free ones.
        ytu = ca.vertcat(ys, ts, us)
        c_loc = ca.vertcat(*exprs)
        lam = ca.SX.sym("lam", c_loc.numel())
        hess, grad = ca.hessian(ca.dot(lam, c_loc), ytu)
        out["jac"] = ca.Function("loc_jac", [ys, ts, us], [ca.jacobian(c_loc, ytu)])
        out["hess"] = ca.Function("loc_hess", [ys, ts, us, lam], [hess, grad])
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
    # With witness controls (the photon sail) each point's inputs are (y, tf, u), 10 + nu
    # wide: A and T grow by the identity on the witnesses, and the Hessian stays sparse.
    nc, nu = loc["nc"], loc["nu"]
    width = 10 + nu
    if nu:
        k_u, j_u = np.meshgrid(np.arange(m), np.arange(nu), indexing="ij")
        rows_in = np.concatenate([rows + nu * (rows // 10), (width * k_u + 10 + j_u).ravel()])
        cols_in = np.concatenate([cols, (n_z + nu * k_u + j_u).ravel()])
        vals_in = np.concatenate([vals.ravel(), np.ones(m), np.ones(nu * m)])
        A = ca.DM.triplet(rows_in.tolist(), cols_in.tolist(), ca.DM(vals_in), width * m, n_z + nu * m)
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
    if nu:
        T = ca.diagcat(T, ca.DM.eye(nu * m))
    tf_rep = ca.repmat(tf, 1, m)
    inputs = (Y[:9, :], tf_rep, U) if nu else (Y[:9, :], tf_rep)
    # The mapped outputs are the blocks side by side; their nonzeros, column by column, are
    # exactly those of the block-diagonal matrix.
    jac_sp = loc["jac"].sparsity_out(0)
    Jy = loc["jac"].map(m)(*inputs)  # nc x width m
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
    H_all, G_all = loc["hess"].map(m)(*inputs, ca.reshape(lam_pts, nc, m))  # width x width m, width x m
    Hbig = ca.sparsity_cast(H_all, ca.diagcat(*[loc["hess"].sparsity_out(0)] * m))
    Hz = ca.mtimes(ca.mtimes(At, Hbig), A)
    if not nu:
        Hz = ca.densify(Hz)
    dLdz = ca.mtimes(At, ca.vec(G_all))[1:n_z]  # (the control points' part)
    Hw = ca.mtimes([ca.transpose(T), Hz, T])
    # first-order term through the curvature of the arrival points in tf (and delta)
    Hw[0, 0] = Hw[0, 0] + ca.dot(dLdz, ddP)
    if delta is not None:
        d = n_w - 1
        cross = ca.dot(dLdz, ca.jacobian(dP, delta))
        Hw[0, d] = Hw[0, d] + cross
        Hw[d, 0] = Hw[d, 0] + cross
        Hw[d, d] = Hw[d, d] + ca.dot(dLdz, ca.jacobian(dPd, delta))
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

    from ...units import VU_KM_S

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


def _mean_motion(r, v) -> float:
    """Mean motion (rad/TU) of the osculating orbit of (r, v); the azimuth unwrapping's rate.

    The target's azimuth stays within about 4 e of a line at this rate through the reference
    point, well inside the +-pi an unwrapped atan2 tolerates (e < 0.75).
    """
    inv_a = 2.0 / np.linalg.norm(r) - float(np.dot(v, v))
    if inv_a <= 0.0:  # hyperbolic target: fall back to the instantaneous rate
        return float(guesses.cylindrical(r, v)[1][1])
    return float(inv_a**1.5)
