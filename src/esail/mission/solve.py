"""Solving a mission: the legs flown one after another (:func:`solve_chain`, the warm start and
the comparison), then all legs at once in the joint NLP (:func:`solve_joint`), from the chain.

The chain flies each leg with the single-leg method (the hybrid by default), leaving a
rendezvous after the shortest stay, a flyby with the arrival velocity, a gravity assist with
the arrival excess speed in any direction (the turn limit is the joint NLP's). The joint NLP
(:mod:`esail.mission.nlp`) then moves the intermediate epochs, the stays and the flyby
geometry together; its answer is kept when it ranks better (complete, then verified and
converged, then the objective) and is no longer than a verified chain, which is returned
otherwise (so the mission is never worse than its legs flown in turn).
"""

from __future__ import annotations

import math
import time

import numpy as np

from .. import budget
from ..methods.direct.transcription import NX, _ends, boundary_layout, lift, unlift, uses_lifted_controls
from ..units import DAY_S, TU_DAYS, TU_S, VU_KM_S
from .legs import chain_leg, joint_leg
from .solution import MissionSolution

RENDEZVOUS_FLYBYS = False
"""Whether the chain flies an intermediate small-body flyby as a rendezvous (a feasible flyby
at zero excess). Earth -> Didymos -> Dionysus -> Ryugu (flybys, 2029-01-01, 1 mm/s^2): as
flybys the chain takes 3745.33 d and the joint NLP 2364.55 d (547 + 53 iterations); as
rendezvous 3418.98 d and 2971.89 d (142): the joint optimum from the flyby chain is the
better one."""

JOINT_IPOPT = {"mu_strategy": "monotone", "mu_init": 1e-4}
"""The joint NLP's barrier (a method's own ``ipopt_options`` win): it starts from the chained
legs, a feasible or nearly feasible point, which the monotone barrier from 1e-4 keeps (as the
hybrid's WARM_START_IPOPT does for one leg). Earth -> Didymos -> Dionysus -> Ryugu (flybys,
2029-01-01, 1 mm/s^2): monotone 547 + 53 iterations (one mesh refinement) to 2364.55 d,
verified; the adaptive barrier from 1e-4 stopped at 2000 iterations, 3232.96 d."""

REPAIR_MAX_ITER = 400
"""Iteration cap of the joint NLP started from a chain with a leg that did not converge."""

CHAIN_WAITS_DAYS = (0.0, 30.0, 60.0, 90.0)
"""Extra days at a rendezvous the chain tries before its next leg (the earliest arrival kept).
A leg's minimum time jumps with its departure: Didymos -> Ryugu leaving 2031-06-29 takes
1762.70 d, leaving 2031-07-15 783.17 d; the three-asteroid tour Didymos -> Ryugu -> Itokawa
(20-day stays, 2029-01-01) flown after the shortest stays came to 2955.73 d jointly."""

JOINT_SHARE = 0.6
"""Of a mission's time budget, the share the chained legs may use before the joint NLP."""


def solve_mission(mission, method=None, *, max_time_s: float | None = None, progress=None,
                  joint: bool = True) -> MissionSolution:
    """Solve ``mission`` (:class:`esail.mission.Mission`): the chained legs, then (``joint``)
    the joint NLP; the result is verified leg by leg and event by event.

    ``method``: the single-leg method for the chain (default ``esail.methods.DEFAULT_METHOD``);
    the joint NLP uses its direct stage's settings. ``max_time_s``, ``progress``: as
    :func:`esail.solve`."""
    from ..methods import make_method

    method = method or make_method()
    with budget.solving(max_time_s=max_time_s, progress=progress):
        run = budget.current()
        t0 = time.perf_counter()
        cache = {}
        with run.share(JOINT_SHARE, "the joint NLP"):  # (no limit without a budget)
            chained = solve_chain(mission, method, waits=(0.0,), cache=cache)
            waited = chained
            if any(e.kind == "rendezvous" for e in mission.events) and chained.complete and not run.expired():
                waited = solve_chain(mission, method, cache=cache)
        # The joint NLP starts from the better chain; the answer is the best of the three.
        start = min((chained, waited), key=lambda c: c.rank)
        best = start
        # (Also from a chain with a leg that did not converge: the joint NLP may repair it, and
        # a gravity assist's chain ignores the turn limit anyway.)
        if joint and start.complete and not run.expired():
            run.stage(f"mission: the joint NLP over {mission.legs} legs")
            together = solve_joint(mission, start, _direct_of(method))
            # The better by rank (complete, verified and converged, then the objective); the
            # chain on a tie, so a mission is never worse than its legs flown in turn.
            if together.rank < start.rank and not (start.verified and together.cost > start.cost + 1e-6):
                best = together
            best.info["joint"] = together.info.get("joint")
        best.info["chained"] = _chain_record(chained)
        if waited is not chained:
            best.info["chained_with_waits"] = _chain_record(waited)
        best.solve_time_s = time.perf_counter() - t0
        return best


def _direct_of(method):
    from ..methods import Direct

    if isinstance(method, Direct):
        return method
    return getattr(method, "direct", None) or Direct()


def _chain_record(chained: MissionSolution) -> dict:
    return {"total_days": chained.total_days if chained.legs else None, "verified": chained.verified,
            "complete": chained.complete, "legs_days": [leg.tf_days for leg in chained.legs],
            "stays_days": [e.get("stay_days") for e in chained.events]}


# ----------------------------------------------------------------------------- the chain
def solve_chain(mission, method, rendezvous_flybys: bool = RENDEZVOUS_FLYBYS, waits=CHAIN_WAITS_DAYS,
                cache: dict | None = None) -> MissionSolution:
    """The legs one after another, each leaving where and when the last one's event says.

    After a rendezvous the next leg leaves after the shortest stay plus each of ``waits``
    (days, within the stay's bound), and the departure that arrives first is kept (a greedy
    choice: ``waits=(0.0,)`` is the legs flown after the shortest stays). ``cache``: legs
    already flown, shared between chains ({(k, departure, excess): Solution})."""
    run = budget.current()
    cache = {} if cache is None else cache
    legs = []
    departures, excess = [mission.et0], {}
    status = "chained"
    for k in range(mission.legs):
        # A small-body flyby flown as a rendezvous: a feasible flyby (zero excess, velocity
        # continuous) from which the next leg starts on the body's own orbit.
        as_rendezvous = rendezvous_flybys and k < mission.legs - 1 and mission.events[k].kind == "flyby"
        sol = None
        for depart_et in departures:
            key = (k, round(float(depart_et), 3), tuple(sorted(excess.items())), as_rendezvous)
            if key not in cache:
                used = (depart_et - mission.et0) / DAY_S if k else 0.0
                cache[key] = _chain_leg_solved(mission, k, depart_et, method, mission.max_days_used - used,
                                               arrive="rendezvous" if as_rendezvous else None, **excess)
            attempt = cache[key]
            if sol is None or _arrives_before(attempt, sol):
                sol = attempt
            if run.expired():
                break
        legs.append(sol)
        if not (sol.converged or sol.verified):
            status = f"leg {k + 1} flown alone did not converge ({sol.solver_status})"
            break
        if k == mission.legs - 1:
            break
        event = mission.events[k]
        arrival = sol.arrival_et
        gap_lo, gap_hi = event.gap_bounds_tu(mission.max_days_used)
        departures = [arrival + gap_lo * TU_S + w * DAY_S for w in waits
                      if w == 0.0 or gap_lo * TU_DAYS + w <= gap_hi * TU_DAYS] if event.kind == "rendezvous" \
            else [arrival + gap_lo * TU_S]
        _, v_body = mission.bodies[k + 1].state(arrival)
        vinf = (np.asarray(sol.x_nodes)[-1, 3:6] - np.asarray(v_body)) * VU_KM_S
        if event.kind == "flyby" and not as_rendezvous:
            excess = {"vinf_vector": tuple(float(c) for c in vinf), "vinf_max": None}
        elif event.kind == "gravity-assist":
            excess = {"vinf_vector": None, "vinf_max": float(np.linalg.norm(vinf))}
        else:
            excess = {}
        if run.expired():
            status = "gave up: the time budget was spent during the chained legs"
            break
    result = MissionSolution(mission, legs, [], converged=all(leg.converged for leg in legs)
                             and len(legs) == mission.legs, solver_status=status,
                             iterations=sum(max(leg.iterations, 0) for leg in legs))
    result.events = event_records(result)
    result.info["method"] = "chained legs"
    if result.complete:
        result.verify()
    return result


def _arrives_before(a, b) -> bool:
    """Whether leg solution ``a`` is better than ``b`` for the chain: verified first, then the
    earlier arrival."""
    return (a.rank[0], a.arrival_et) < (b.rank[0], b.arrival_et)


def _chain_leg_solved(mission, k, depart_et, method, left_days, **leg):
    """Leg k flown alone, its flight time bounded by what the mission's max_days leaves it;
    one that does not converge so is flown again with a single leg's own bound (or the other
    way round when nothing is left). A far leg's solve depends on the bound: Earth -> Mars
    gravity assist -> Jupiter flyby, 2029-01-01: the Jupiter leg converged bounded by the
    7108 d the mission left it, and stopped at its iteration cap with 7300 d; the tour
    Apophis -> Bennu -> Ryugu came to 1250.14 d with max_days 2000 against 713.59 d unbounded."""
    from ..errors import InputError

    run = budget.current()
    bounds = [left_days, None] if left_days > 2.0 else [None]
    sol = None
    for bound in bounds:
        try:
            prob = chain_leg(mission, k, depart_et, max_days=bound, **leg)
        except InputError:
            if bound is None or len(bounds) == 1:
                raise
            continue
        run.stage(f"mission: leg {k + 1} of {mission.legs} alone ({prob.label()})")
        attempt = method.solve(prob)
        if sol is None or attempt.rank < sol.rank:
            sol = attempt
        if sol.verified or run.expired():
            break
    return sol


def event_records(sol: MissionSolution) -> list[dict]:
    """What each event between the solved legs came to (from the solver's states)."""
    from ..epochs import et_to_iso

    out = []
    for k, event in enumerate(sol.mission.events[: max(len(sol.legs) - 1, 0)]):
        a, b = sol.legs[k], sol.legs[k + 1]
        body = sol.mission.bodies[k + 1]
        _, v_body = body.state(a.arrival_et)
        gap = (b.departure_et - a.arrival_et) / TU_S
        out.append({"stop": k + 1, "body": body.name, "kind": event.kind,
                    "arrival_tdb": et_to_iso(a.arrival_et), "departure_tdb": et_to_iso(b.departure_et),
                    **event.values(gap, np.asarray(a.x_nodes)[-1, 3:6], np.asarray(b.x_nodes)[0, 3:6],
                                   np.asarray(v_body))})
    return out


# ----------------------------------------------------------------------------- joint
def solve_joint(mission, chained: MissionSolution, direct) -> MissionSolution:
    """All legs in one NLP, started from the chained legs' solutions; a leg whose mesh is too
    coarse to verify is refined (as :meth:`esail.methods.direct.Direct.refine` does for one
    leg) and the joint NLP re-solved from the answer, up to ``direct.refinements`` times."""
    from .nlp import LegLayout

    run = budget.current()
    layouts = [LegLayout(joint_leg(mission, k, leg.departure_et), len(leg.kappa), direct.degree)
               for k, leg in enumerate(chained.legs)]
    # From a chain with a leg that did not converge, a repair attempt: capped, since from a
    # leg that wandered off the joint NLP rarely recovers (Earth -> Mars flyby -> Earth assist
    # -> Jupiter, 2029-06-01: the Jupiter leg alone did not converge; the joint NLP then ran
    # 2000 iterations, 376 s, without converging).
    repair = not all(leg.converged for leg in chained.legs)
    result = _solve_layouts(mission, layouts, chained.legs, direct,
                            max_iter=min(direct.max_iter, REPAIR_MAX_ITER) if repair else None)
    history = []
    for _ in range(direct.refinements):
        if result.verified or not result.converged or run.expired():
            break
        sizes = [_refined_size(leg, v, direct) for leg, v in zip(result.legs, result.verification["legs"])]
        if all(n == len(leg.kappa) for n, leg in zip(sizes, result.legs)):
            break  # (an event fails, not a mesh: refining would not help)
        history.append(_attempt_record(result))
        run.stage(f"mission: joint NLP on refined meshes ({', '.join(map(str, sizes))} segments)")
        layouts = [LegLayout(joint_leg(mission, k, leg.departure_et), n, direct.degree)
                   for k, (leg, n) in enumerate(zip(result.legs, sizes))]
        finer = _solve_layouts(mission, layouts, result.legs, direct)
        if not finer.converged:
            history.append(_attempt_record(finer))
            break
        result = finer
    result.info["joint"]["refinements"] = history
    return result


def _refined_size(leg, verification: dict, direct) -> int:
    """Leg's segment count for the next joint solve: unchanged when it verified, else grown by
    the factor its miss implies for an order-2*degree method (1.5 to 4, as Direct.refine)."""
    from ..methods.direct.method import MAX_SEGMENTS
    from ..verify import POSITION_TOLERANCE_KM, VELOCITY_TOLERANCE_M_S

    if verification.get("passed"):
        return len(leg.kappa)
    vel = verification.get("velocity_miss_m_s")
    ratio = max(verification.get("position_miss_km", math.inf) / POSITION_TOLERANCE_KM,
                0.0 if vel is None else vel / VELOCITY_TOLERANCE_M_S)
    factor = min(4.0, max(1.5, 1.3 * ratio ** (1.0 / (2 * direct.degree))))
    return min(MAX_SEGMENTS, int(math.ceil(len(leg.kappa) * factor)))


def _attempt_record(sol: MissionSolution) -> dict:
    return {"segments": [len(leg.kappa) for leg in sol.legs], "converged": sol.converged,
            "total_days": sol.total_days, "iterations": sol.iterations, "verified": sol.verified,
            "position_miss_km": [v.get("position_miss_km") for v in (sol.verification or {}).get("legs", [])]}


def _solve_layouts(mission, layouts, starts, direct, max_iter=None) -> MissionSolution:
    """One joint solve on ``layouts``, started from the solutions ``starts`` (one per leg)."""
    import casadi as ca

    from ..methods import ipopt
    from ..methods.direct.method import BARRIER
    from .nlp import build

    t_build = time.perf_counter()
    joint = build(mission, layouts, direct.lifted)
    nlp, bounds = joint["nlp"], joint["bounds"]
    w0 = np.concatenate([_leg_guess(lay, leg, direct) for lay, leg in zip(layouts, starts)])
    opts = ipopt.options(max_iter=max_iter or direct.max_iter, tol=direct.tol, constr_tol=direct.constr_tol,
                         verbose=direct.verbose, barrier=BARRIER,
                         extra={**JOINT_IPOPT, **direct.ipopt_options})
    monitor = budget.iteration_monitor(nlp["x"].numel(), nlp["g"].numel(), nlp["p"].numel())
    solver = ca.nlpsol("mission", "ipopt", nlp, {**ipopt.size_options(nlp["x"].numel(), opts),
                                                 "iteration_callback": monitor})
    build_s = time.perf_counter() - t_build
    t_solve = time.perf_counter()
    res = budget.call_solver(solver, monitor, bounds, x0=np.clip(w0, bounds["lbx"], bounds["ubx"]),
                             p=bounds["p"], lbx=bounds["lbx"], ubx=bounds["ubx"],
                             lbg=bounds["lbg"], ubg=bounds["ubg"])
    solve_s = time.perf_counter() - t_solve
    stats = budget.solver_stats(solver, res)
    w = np.asarray(res["x"]).ravel()
    legs = [_leg_solution(lay, w[lay.offset: lay.offset + lay.size], direct, stats, build_s, solve_s)
            for lay in layouts]
    result = MissionSolution(mission, legs, [], converged=bool(stats.get("success", False)),
                             solver_status=budget.stopped_status(str(stats.get("return_status", "unknown"))),
                             iterations=int(stats.get("iter_count", -1)))
    result.events = event_records(result)
    result.info["method"] = "joint NLP"
    result.info["joint"] = {"iterations": result.iterations, "status": result.solver_status,
                            "build_time_s": build_s, "solve_time_s": solve_s,
                            "variables": int(nlp["x"].numel()), "constraints": int(nlp["g"].numel()),
                            "segments": [lay.n_seg for lay in layouts]}
    result.verify()
    return result


def _leg_guess(lay, leg, direct) -> np.ndarray:
    """Leg ``lay``'s start in the joint vector from a solution ``leg`` of it: its exact NLP
    point where the mesh and the controls' form match, else its path interpolated onto the
    mesh; the departure shift and the boundaries' variables from what it flew."""
    from ..methods.direct.warmstart import _guess_from_solution

    prob = lay.problem
    point = leg.nlp_point
    own = None
    if (point is not None and point.get("segments") == lay.n_seg and point.get("degree") == lay.degree
            and point.get("lifted_controls") == uses_lifted_controls(prob, direct.lifted)):
        own = np.asarray(point["x"], dtype=float)[: NX * lay.n_pts + 4 * lay.n_seg + 1]
    if own is None:
        xg, ug, cg = _guess_from_solution(leg, lay.n_seg, lay.degree)
        own = np.concatenate([xg.T.ravel(order="F"), lift(prob, ug, direct.lifted).T.ravel(order="F"), [cg]])
    parts = [own]
    if lay.free:
        parts.append([(leg.departure_et - prob.et0) / TU_S])
    values = leg.info.get("boundaries") or {}
    for end in _ends(prob):
        if end.side == "departure" and end.variables:
            # The excess it left with (a chained leg after a flyby left with a given one).
            _, v_body = end.source.state(leg.departure_et)
            parts.append(np.asarray(leg.x_nodes)[0, 3:6] - np.asarray(v_body))
        else:
            parts.append(end.variable_guess(values.get(end.side)))
    return np.concatenate([np.asarray(p, dtype=float).ravel() for p in parts])


def _leg_solution(lay, x, direct, stats, build_s, solve_s):
    """Leg ``lay``'s part ``x`` of the joint answer as a single-leg Solution, its problem fixed
    at the solved departure epoch."""
    from ..methods.direct.method import _to_solution

    prob = lay.problem
    n_pts = lay.n_pts
    W = x[: NX * n_pts].reshape((n_pts, NX))
    X = W[:: lay.degree + 1]
    U = unlift(prob, x[NX * n_pts: NX * n_pts + 4 * lay.n_seg].reshape((lay.n_seg, 4)), direct.lifted)
    dep_et = prob.et0 + (float(x[lay.t0]) * TU_S if lay.free else 0.0)
    fixed = prob.at_departure(dep_et) if lay.free else prob
    values = {}
    slices = lay.boundary_slices()
    for end in _ends(prob):
        z = x[slices[end.side]]
        values[end.side] = (end.values(z, W[-1, :6], dep_et + W[-1, 6] * TU_S)
                            if end.side == "arrival" else end.values(z))
    if "departure" not in values:
        values["departure"] = prob.departure_boundary.values(np.zeros(0))
    sol = _to_solution(fixed, direct, X, U, stats, build_s, solve_s)
    sol.info["boundaries"] = values
    sol.info["segments"] = lay.n_seg
    sol.info["sundman_c"] = float(x[NX * n_pts + 4 * lay.n_seg])
    # The leg's point as its fixed-departure NLP counts it (no departure shift), without
    # multipliers: a later joint solve (a refinement) starts from it.
    sol.nlp_point = {"segments": lay.n_seg, "degree": lay.degree, "free_departure": False,
                     "lifted_controls": uses_lifted_controls(prob, direct.lifted), "departure_et": dep_et,
                     "x": np.concatenate([x[: lay.own - lay.free], x[lay.own:]]),
                     "lam_x": np.zeros(0), "lam_g": np.zeros(0),
                     "boundary_layout": boundary_layout(fixed)}
    return sol
