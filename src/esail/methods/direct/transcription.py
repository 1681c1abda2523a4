"""The direct transcription's NLP: Legendre-Gauss collocation on the Sundman mesh
(:func:`collocation_points`, :func:`_symbolic`), its bounds (:func:`_bounds`), the
boundaries' blocks and their layout (:func:`_ends`, :func:`boundary_layout`,
:func:`_layout`), and the controls' form (:func:`uses_lifted_controls`, :func:`lift`,
:func:`unlift`, :func:`_control_constraints`).

CasADi is imported inside the functions. Nothing here solves: the IPOPT instances are
:mod:`esail.methods.direct.solvers`, the method :mod:`esail.methods.direct.method`.
"""

from __future__ import annotations

import numpy as np

NX = 7  # r (3), v (3), t


def collocation_points(degree: int) -> np.ndarray:
    """Legendre-Gauss points on (0, 1), preceded by 0."""
    return np.concatenate([[0.0], 0.5 * (np.polynomial.legendre.leggauss(degree)[0] + 1.0)])


def _ends(problem):
    """The departure and arrival boundaries, in the order their variables and constraints
    follow the transcription's own; the departure's are left out when its node is fixed by
    bounds (:attr:`esail.problem._Leg.departure_fixed_by_bounds`)."""
    ends = [] if problem.departure_fixed_by_bounds else [problem.departure_boundary]
    return ends + [problem.arrival_boundary]


def boundary_layout(problem) -> tuple:
    """The sizes of the boundaries' variable and constraint blocks, and of the path limit's
    rows (a warm start's exact point, multipliers included, must match them)."""
    ends = tuple((end.side, end.variables, len(end.constraint_bounds()[0])) for end in _ends(problem))
    return ends + ((("path", 0, 1),) if problem.path_limits.active else ())


def _layout(layout, free_departure: bool = False) -> tuple:
    """A layout as read back from JSON (lists) or absent (a point written before boundaries
    had their own blocks: a zero-excess departure, a rendezvous arrival), comparable."""
    if not layout:
        return (("departure", 0, 6),) * bool(free_departure) + (("arrival", 0, 6),)
    return tuple((str(side), int(n), int(rows)) for side, n, rows in layout)


def _symbolic(problem, n_seg: int, degree: int, ephemerides, lifted: bool = True,
              graph: str = "sx") -> dict:
    """The NLP's expressions; ``ephemerides`` = (arrival, departure) from ``epoch_functions``.

    Variables, in order: for each segment its start node and ``degree`` collocation states
    (7 each), then the final node; the controls (kappa, d) of each segment; the Sundman c;
    with a free departure, the departure shift (TU). The parameter is the departure epoch in
    TU past J2000, so one NLP (and one IPOPT instance, :func:`_solver`) serves every
    departure date whose ephemeris fits it shares (a launch window, a survey). Boundary
    states, flight-time bounds and the departure window are variable bounds, not expressions.

    ``graph``: "sx" inlines every segment into one SX graph (fastest per IPOPT iteration);
    "mx" maps one SX segment function over the mesh, so the IPOPT instance builds in a fraction
    of the time. Either way the Jacobian and Hessian IPOPT evaluates are assembled from one
    segment's (``"derivatives"`` in the result, :func:`_assembled_derivatives`). Measured
    2026-12-22, Earth -> Mars on 30 / 120 segments: "sx" builds in 0.22 / 0.95 s, "mx" in
    0.037 / 0.063 s; the Hessian, Jacobian and constraints evaluate in 2.5 / 8.3 ms for "sx"
    and 2.5 / 10.6 ms for "mx" (docs/direct.md; with CasADi's own derivatives of the graphs
    "sx" built in 0.37 / 1.63 s and "mx" evaluated in 7.9 / 29.6 ms).
    """
    import casadi as ca

    from ...dynamics import rtn_to_inertial, state_derivative

    sail = problem.sail
    arrival, departure = ephemerides
    free_departure = problem.depart_offset_bounds is not None
    tau = collocation_points(degree)
    # Lagrange basis on tau: derivative matrix at the collocation points and end weights.
    C = np.zeros((degree + 1, degree + 1))
    D = np.zeros(degree + 1)
    for j in range(degree + 1):
        poly = np.poly1d([1.0])
        for r in range(degree + 1):
            if r != j:
                poly *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        D[j] = poly(1.0)
        dpoly = np.polyder(poly)
        for r in range(degree + 1):
            C[j, r] = dpoly(tau[r])
    h = 1.0 / n_seg

    xs = ca.SX.sym("x", NX)
    us = ca.SX.sym("u", 4)
    cs = ca.SX.sym("c")
    r, v = xs[:3], xs[3:6]
    rn = ca.norm_2(r)
    accel = sail.accel_rtn_lifted if uses_lifted_controls(problem, lifted) else sail.accel_rtn
    acc = rtn_to_inertial(accel(us[0], us[1:4], rn), r, v)
    rd, vd = state_derivative(r, v, acc)
    wgt = cs * rn**1.5
    f = ca.Function("f", [xs, us, cs], [ca.vertcat(rd * wgt, vd * wgt, wgt)])

    n_pts = n_seg * (degree + 1) + 1
    sym = ca.MX.sym if graph == "mx" else ca.SX.sym
    W = sym("X", NX, n_pts)
    U = sym("U", 4, n_seg)
    Cs = sym("c")
    epoch = sym("epoch")  # departure epoch (the first guess, if free), TU past J2000
    cons = _control_constraints(problem, us[0], us[1:4], lifted)
    gfun = ca.Function("control_set", [us], [ca.vertcat(*[e for e, _, _ in cons])])
    # One segment's defects: collocation at each point, then continuity with the next node.
    Ps = ca.SX.sym("P", NX, degree + 1)
    xn = ca.SX.sym("xn", NX)
    seg = [sum(C[r_, j] * Ps[:, r_] for r_ in range(degree + 1)) - h * f(Ps[:, j], us, cs)
           for j in range(1, degree + 1)]
    seg.append(sum(D[r_] * Ps[:, r_] for r_ in range(degree + 1)) - xn)
    segment = ca.Function("segment", [ca.vec(Ps), us, cs, xn], [ca.vertcat(*seg)])
    starts = ca.reshape(W[:, : n_seg * (degree + 1)], NX * (degree + 1), n_seg)
    ends = W[:, degree + 1:: degree + 1]
    if graph == "mx":  # mapped: CasADi differentiates the segment once
        eqs = [ca.vec(segment.map(n_seg)(starts, U, ca.repmat(Cs, 1, n_seg), ends))]
        gset = [ca.vec(gfun.map(n_seg)(U))]
    else:  # inlined into one SX graph
        eqs = [segment(starts[:, k], U[:, k], Cs, ends[:, k]) for k in range(n_seg)]
        gset = [gfun(U[:, k]) for k in range(n_seg)]
    tf = W[6, n_pts - 1]
    T0 = sym("t0")  # departure-epoch shift from the epoch parameter, TU (free departure only)
    t_dep = epoch + T0 if free_departure else epoch
    # The boundaries own their rows and variables (esail.boundaries): departure, then arrival.
    terminal, extra, objective = [], [], None
    for end in _ends(problem):
        z = sym(f"z_{end.side}", end.variables)
        if end.side == "departure":
            terminal += end.constraints(W[:6, 0], t_dep, departure, z)
        else:
            terminal += end.constraints(W[:6, n_pts - 1], t_dep + tf, arrival, z)
            objective = end.objective(W[:6, n_pts - 1], t_dep + tf, arrival, z)
        extra.append(z)
    if problem.path_limits.active:
        terminal += problem.path_limits.constraints(W[:3, :])
    g = ca.vertcat(*eqs, *gset, *terminal)
    w = ca.vertcat(ca.vec(W), ca.vec(U), Cs)
    if free_departure:
        w = ca.vertcat(w, T0)
    w = ca.vertcat(w, *extra)
    if objective is None:
        objective = tf if problem.tf_fixed is None else 0 * tf
    out = {"nlp": {"x": w, "p": epoch, "f": objective, "g": g}, "n_pts": n_pts}
    out["derivatives"] = lambda: _assembled_derivatives(
        w, epoch, objective, g, segment, gfun, ca.vertcat(*terminal), (starts, U, Cs, ends), n_seg, degree)
    return out


def _assembled_derivatives(w, epoch, objective, g, segment, gfun, terminal, per_segment, n_seg: int,
                           degree: int) -> dict:
    """IPOPT's constraint Jacobian and Lagrangian Hessian of :func:`_symbolic`'s NLP, put
    together from one segment's derivatives instead of CasADi differentiating the whole
    graph (``casadi.nlpsol``'s ``jac_g`` and ``hess_lag`` options).

    The defects of segment k depend only on its own collocation states, its controls, the
    Sundman constant and the next node (linearly), so their derivatives are one small SX
    function's, mapped over the segments (``per_segment``: their states, controls, the constant
    and the next nodes) and placed at each one's rows and columns; the control
    set's rows likewise; the boundaries' and path limit's rows (a few, touching few variables)
    are differentiated directly. The same values as CasADi's own derivatives, to rounding
    (tests/test_direct.py compares them), for a fraction of the work (:func:`_symbolic`).
    """
    import casadi as ca

    nx = NX * (degree + 1)  # one segment's collocation states, and its rows of defects
    nw = w.numel()
    ps, us, cs, xn = (ca.SX.sym(n, k) for n, k in (("P", nx), ("u", 4), ("c", 1), ("xn", NX)))
    defects = segment(ps, us, cs, xn)
    local = ca.vertcat(ps, us, cs)  # the next node enters linearly: no second derivatives
    lam_seg = ca.SX.sym("lam", nx)
    set_out = gfun(us)
    n_set = set_out.numel()
    lam_set = ca.SX.sym("lam", n_set)
    seg_jac = ca.Function("seg_jac", [ps, us, cs, xn], [ca.jacobian(defects, ca.vertcat(local, xn))])
    seg_hess = ca.Function("seg_hess", [ps, us, cs, lam_seg], [ca.hessian(ca.dot(lam_seg, defects), local)[0]])
    set_jac = ca.Function("set_jac", [us], [ca.jacobian(set_out, us)])
    set_hess = ca.Function("set_hess", [us, lam_set], [ca.hessian(ca.dot(lam_set, set_out), us)[0]])

    sym = type(w).sym
    lam_f, lam_g = sym("lam_f"), sym("lam_g", g.numel())
    n_dyn = nx * n_seg
    i_u = n_dyn + NX  # the variables: every point's state, the controls, the constant c, ...
    i_c = i_u + 4 * n_seg
    # Each segment's variables in its block functions' order: states, controls, c, next node.
    seg = np.arange(n_seg)[:, None]
    cols = np.hstack([seg * nx + np.arange(nx), i_u + 4 * seg + np.arange(4), np.full((n_seg, 1), i_c),
                      (seg + 1) * nx + np.arange(NX)])
    u_cols = cols[:, nx: nx + 4]
    states, controls, sundman, nodes = per_segment
    c_all = ca.repmat(sundman, 1, n_seg)
    lam_dyn = ca.reshape(lam_g[: n_dyn], nx, n_seg)
    lam_sets = ca.reshape(lam_g[n_dyn: n_dyn + n_set * n_seg], n_set, n_seg)

    def mapped(fn, args, row_of, col_of):
        """fn over every segment: (global rows, global columns, nonzeros) of its blocks."""
        rows, columns = (np.asarray(i) for i in fn.sparsity_out(0).get_triplet())
        values = fn.map(n_seg)(*args)
        return row_of(rows), col_of(columns), ca.vec(values.nz[:])

    def whole(matrix, row0):
        """A matrix over all the variables, its rows from ``row0``."""
        rows, columns = (np.asarray(i) for i in matrix.sparsity().get_triplet())
        return row0 + rows, columns, ca.vec(matrix.nz[:])

    row0 = n_dyn + n_set * n_seg
    jac = _assemble(g.numel(), nw, [
        mapped(seg_jac, [states, controls, c_all, nodes], lambda r: (seg * nx + r).ravel(), lambda k: cols[:, k].ravel()),
        mapped(set_jac, [controls], lambda r: (n_dyn + seg * n_set + r).ravel(), lambda k: u_cols[:, k].ravel()),
        whole(ca.jacobian(terminal, w), row0)], upper=False)
    lagrangian = lam_f * objective + ca.dot(lam_g[row0:], terminal)
    hess = _assemble(nw, nw, [
        mapped(seg_hess, [states, controls, c_all, lam_dyn], lambda r: cols[:, r].ravel(), lambda k: cols[:, k].ravel()),
        mapped(set_hess, [controls, lam_sets], lambda r: u_cols[:, r].ravel(), lambda k: u_cols[:, k].ravel()),
        whole(ca.hessian(lagrangian, w)[0], 0)], upper=True)
    return {"jac_g": ca.Function("nlp_jac_g", [w, epoch], [g, jac], ["x", "p"], ["g", "jac_g_x"]),
            "hess_lag": ca.Function("nlp_hess_l", [w, epoch, lam_f, lam_g], [hess],
                                    ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])}


def _assemble(n_rows: int, n_cols: int, blocks, upper: bool):
    """One sparse matrix (SX or MX, as the blocks' values) from blocks of (global rows, global
    columns, nonzeros): summed where they overlap; with ``upper`` only the upper triangle
    (IPOPT's Hessian)."""
    import casadi as ca

    rows = np.concatenate([r for r, _, _ in blocks]).astype(np.int64)
    cols = np.concatenate([c for _, c, _ in blocks]).astype(np.int64)
    values = ca.vertcat(*[v for r, _, v in blocks if r.size])
    keep = np.flatnonzero(rows <= cols) if upper else np.arange(rows.size)
    key = cols[keep] * n_rows + rows[keep]  # column-major: CasADi's order of nonzeros
    unique, where = np.unique(key, return_inverse=True)
    gather = ca.DM(ca.Sparsity.triplet(unique.size, rows.size, where.tolist(), keep.tolist()), 1.0)
    pattern = ca.Sparsity.triplet(n_rows, n_cols, (unique % n_rows).tolist(), (unique // n_rows).tolist())
    return type(values)(pattern, ca.mtimes(gather, values))


def _bounds(problem, n_seg: int, degree: int, lifted: bool = True) -> dict:
    """Variable and constraint bounds of :func:`_symbolic`'s NLP for ``problem``."""
    sail = problem.sail
    n_pts = n_seg * (degree + 1) + 1
    cons = _control_constraints(problem, *_placeholder_controls(), lifted)
    shift = problem.depart_offset_bounds
    n_dyn = NX * degree * n_seg + NX * n_seg
    ends = _ends(problem)
    rows = [end.constraint_bounds() for end in ends]
    if problem.path_limits.active:
        rows.append(problem.path_limits.constraint_bounds(n_pts))
    lbg = np.concatenate([np.zeros(n_dyn), np.tile([lo for _, lo, _ in cons], n_seg), *[lo for lo, _ in rows]])
    ubg = np.concatenate([np.zeros(n_dyn), np.tile([hi for _, _, hi in cons], n_seg), *[hi for _, hi in rows]])

    t_lo, t_hi = problem.tf_bounds
    xlo = np.tile([-60.0] * 3 + [-5.0] * 3 + [0.0], (n_pts, 1))
    xhi = np.tile([60.0] * 3 + [5.0] * 3 + [t_hi], (n_pts, 1))
    if problem.departure_fixed_by_bounds:
        r0, v0 = problem.departure_state()
        xlo[0] = xhi[0] = np.concatenate([r0, v0, [0.0]])
    else:
        xlo[0, 6] = xhi[0, 6] = 0.0
    xlo[-1, 6] = t_lo
    if problem.tf_fixed is not None:
        xlo[-1, 6] = xhi[-1, 6] = problem.tf_fixed
    k_lo, k_hi = sail.kappa_bounds
    ulo = np.tile([k_lo, -1.0 if uses_lifted_controls(problem, lifted) else sail.d_lower_bound_radial(), -1.0, -1.0],
                  (n_seg, 1))
    uhi = np.tile([k_hi, 1.0, 1.0, 1.0], (n_seg, 1))
    lbx = np.concatenate([xlo.ravel(), ulo.ravel(), [1e-4]])
    ubx = np.concatenate([xhi.ravel(), uhi.ravel(), [1e4]])
    if shift is not None:
        lbx = np.append(lbx, shift[0])
        ubx = np.append(ubx, shift[1])
    for end in ends:
        lo, hi = end.variable_bounds()
        lbx, ubx = np.concatenate([lbx, lo]), np.concatenate([ubx, hi])
    return {"lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg, "p": problem.epoch_tu, "n_pts": n_pts}


def uses_lifted_controls(problem, allowed: bool = True) -> bool:
    """Whether the NLP's controls are (kappa, w = kappa d) rather than (kappa, d).

    The lifted form makes the acceleration linear in the controls and the attainable set a
    convex cone: IPOPT then needs Hessian regularisation in far fewer iterations (Earth ->
    Mars on 120 segments: 47 of 107 iterations against 161 of 163, 3.9 against 7.1 CPU-s;
    Didymos' first guess 3.9 against 10.0 CPU-s, the same optimum). It applies where the sail
    has such a form (the E-sail with a free throttle) and the flight time is free: its smooth
    cone keeps kappa >= 1e-5 (a pure coast of 250 d becomes 4e-6 longer; with 1e-6 Earth -> Mars
    on 60 segments did not converge), and a fixed-time problem may need exact coasting.
    """
    return bool(allowed and problem.sail.lifted and problem.tf_fixed is None)


def _control_constraints(problem, kappa, d, lifted: bool = True):
    """The attainable set in the NLP's control form."""
    sail = problem.sail
    if uses_lifted_controls(problem, lifted):
        return sail.nlp_constraints_lifted(kappa, d)
    return sail.nlp_constraints(kappa, d)


def lift(problem, u: np.ndarray, lifted: bool = True) -> np.ndarray:
    """Controls (kappa, d) per row -> the NLP's form."""
    if not uses_lifted_controls(problem, lifted):
        return u
    return np.column_stack([u[:, 0], u[:, :1] * u[:, 1:]])


def unlift(problem, u: np.ndarray, lifted: bool = True) -> np.ndarray:
    """The NLP's controls per row -> (kappa, d), |d| <= 1 even where an unconverged iterate
    has |w| > kappa (its acceleration is then projected onto S, like any such control)."""
    if not uses_lifted_controls(problem, lifted):
        return u
    scale = np.maximum(np.maximum(u[:, :1], np.linalg.norm(u[:, 1:], axis=1, keepdims=True)), 1e-300)
    return np.column_stack([u[:, 0], u[:, 1:] / scale])


def _placeholder_controls():
    import casadi as ca

    u = ca.SX.sym("u", 4)
    return u[0], u[1:4]
