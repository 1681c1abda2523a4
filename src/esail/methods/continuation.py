"""Phase-free continuation: the direct method's path to far, thrust-dominated targets.

Why (measured on Earth -> Jupiter 2031-01-01, a_c = 1 mm/s^2, docs/direct.md): where the
sail's thrust is comparable with the Sun's gravity (a_c r_E / r over mu / r^2, i.e. a_c r in
canonical units, is 0.88 at Jupiter), the transfer is not a quasi-Keplerian spiral: the
sail crosses to 5.2 AU in about one revolution and then throttles down. The cubic guess with
the natural revolution count is then far from any solution, and the full rendezvous NLP from
it stalls (IPOPT's steps collapse while it hunts for feasibility). Each stage below starts
from a dynamically consistent trajectory (the previous stage's solution) with a small
terminal mismatch, and the arrival phase is left free until the orbit has been reached:

1. Orbit transfers to circular orbits of growing radius R (about 1 AU steps, from 1.5 r_dep to
   the target's semi-major axis; the circles' plane tilts from the ecliptic towards the
   target's), the arrival phase free (the target is the circle's point at t + delta, with
   delta a decision variable within half a period). The first stage starts from the cubic
   guess; the others from the previous solution.
2. The target's own orbit, phase still free: the target's ephemeris at t0 + tf + delta. This
   is the study's orbit-transfer problem (MODEL.md section 8: 60.59 TU for Jupiter; we find
   60.04 TU).
3. Homotopy delta -> 0 in steps of 1/12 of the target's period (halved when a step fails), each
   solve warm-started from the previous one; the last (delta = 0) is the true rendezvous.
4. Mesh refinement until the DOP853 verification passes (:meth:`Direct.refine`).

Each stage is the user's problem with another arrival boundary (:meth:`esail.problem._Leg.
with_arrival`, :mod:`esail.boundaries`): a circular orbit (:class:`~esail.boundaries.
CircularOrbit`) or the target read a shift later, the phase free where the boundary has the
shift as its variable; the departure, the sail and any path limit stay the problem's own, and
the transcription (:mod:`esail.methods.direct`) reads the stage like any problem. Only the last
stage and the refinement solve the user's problem itself. A problem whose own arrival has its
phase free (an orbit transfer) ends after stage 2, solved from it.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from .. import budget
from ..boundaries import Arrival, CircularOrbit
from ..units import DAY_S, MU, TU_DAYS, TU_S
from . import guess as guesses

THRUST_TO_GRAVITY = 0.5
"""The path is used when the sail's thrust at the target's semi-major axis is at least this
fraction of the Sun's gravity there (a_c r_E / a over mu / a^2). Earth -> Jupiter at 1 mm/s^2:
0.88; the reference transfers the cubic guess solves (Mars, Didymos, Dionysus): 0.26 to 0.37."""

RADIUS_STEP_AU = 1.0
"""Largest radius step between the circular-orbit stages (measured: 1.5, 2.5, ..., 5.2 AU
takes 87 to 274 IPOPT iterations a stage; a 2 AU first stage did not converge in 600)."""

MIN_RADIUS_STEP_AU = 0.25
"""A circular stage that fails is retried at the midpoint radius, down to steps of this size
(the phase homotopy halves its steps likewise). Earth -> Jupiter 2029-04-01: the 1.50 -> 2.43 AU
stage failed (400 iterations monotone, 200 adaptive); 1.50 -> 1.96 -> 2.43 AU converges (177 and
172 iterations), the later 0.93 AU steps too, and the rendezvous verifies (4191.66 d)."""

WARM_IPOPT = {"mu_strategy": "monotone", "mu_init": 1e-4}
"""IPOPT settings of the warm-started stages: the adaptive barrier walks away from a
near-feasible start (the 2.5 AU stage: 420 iterations adaptive, 59 monotone)."""

STAGE_MAX_ITER = 1000
STAGE_STALL_ITER = 300
"""A stage not converged after STAGE_STALL_ITER iterations is retried from the same start with
the next barrier setting (:data:`esail.methods.direct.RETRY_BARRIERS`), within STAGE_MAX_ITER in
all; the first circle's stage, which starts cold from the cubic guess, likewise
(:meth:`~esail.methods.direct.Direct.solve_shape_retrying`). Earth -> Jupiter 2029-02-01: the
target's-orbit stage (phase free) ran 600 iterations under the monotone barrier without
converging, the whole solve then falling to the cold candidate search (over 300 s); the adaptive
(loqo) barrier from the same start converges in 14. Measured on an AMD EPYC (2026-12-22; these
stalls depend on the CPU's OpenBLAS kernels): the first circle of Earth -> Jupiter 2031-01-01 at
2 mm/s^2 with up to 2 km/s of departure excess and of Earth -> Saturn 2032-01-01 at 0.5 mm/s^2
stalled under loqo for 600 iterations at their optima's flight times (421.1 and 638.4 d), which
ended both solves: the monotone barrier converges from the same guess in 160, the
quality-function oracle in 102; that Jupiter case's target's-orbit stage then stalled 400
iterations monotone and 200 under loqo (the cap was 600 then) and converged with a third
barrier (580 in all), verified: 3605.30 d. The longest converged warm stage measured before
took 325 iterations."""
HOMOTOPY_STEPS_PER_PERIOD = 12

BOUND_FRACTION = 0.95
"""A phase-free stage that fails with its last iterate's flight time past this fraction of the
flight-time bound has run into the bound (:func:`_at_bound`): the continuation stops there and
says so, without halving the step or running the direct method's cold search. Measured (grid,
2026-12-15): the phase-free transfers to Saturn's distance that failed ended their last iterate
at 98.5 % to 100 % of the bound (E-sail 1 and 2 mm/s^2: the 8.64 AU circle at 7207 of 7300 d and
7110 of 7220 d, after the 8.19 AU circle took 7238 and 7137 d; photon sail 1 mm/s^2 always on:
the 7.73 AU circle at 7271 d after 7.29 AU took 6951 d); halving the step then only spent 10-40
s to run into it again, and the cold search that followed reached no feasible point in the rest
of the budget (124 iterations, constraint violation still 0.97). Not a proof that no rendezvous
exists: a stage tracks one family of local optima (Saturn, photon sail 2 mm/s^2: 7070 d to the
9.08 AU circle from 2028, free throttle, against a 6257 d rendezvous always on from 2031), hence
the result is "not converged" with the reason, never a refusal. 0.98 until 2026-12-22: on
another CPU (an AMD EPYC; IPOPT's OpenBLAS kernels differ) the Saturn photon-sail stage of
tests/test_continuation.py, bounded at 450 d, failed with its last iterate at 436 d (96.9 %)."""

NEAR_CIRCULAR_ECC = 0.06
"""A circular stage at the bound stops the solve only for a target whose orbit is at most this
eccentric (Jupiter 0.048, Saturn 0.053): the circles stand in for the target's orbit, and a
rendezvous takes at least as long as a transfer to that orbit, only where the orbit is nearly
the circle. The path also takes eccentric targets at 2 mm/s^2 (Toutatis: e = 0.62, perihelion
0.94 AU, a rendezvous in 573 d; Mars 0.093, Vesta 0.089), whose orbit may be reached before the
circle at its semi-major axis; for them a stage at the bound is left to the old course."""


def applies(problem) -> bool:
    """Whether :func:`solve` is the direct method's first path for ``problem``: a body target
    (a rendezvous, its orbit, or a flyby in minimum time), a fixed departure epoch, the flight
    time free."""
    if getattr(problem, "kind", None) != "rendezvous" or problem.depart_offset_bounds is not None:
        return False
    if problem.tf_fixed is not None or problem.arrival_boundary.objective_kind != "min-time":
        return False
    a = _target_sma(problem)
    r0, _ = problem.departure_state()
    return a is not None and a > 1.5 * float(np.linalg.norm(r0)) and problem.sail.ac * a >= THRUST_TO_GRAVITY


def solved(sol, problem) -> bool:
    """Whether :func:`solve`'s answer verifies as a solution of ``problem`` itself: when a
    stage fails, the answer is that stage's, a view of the problem, and it may verify as such
    (Earth -> Pallas 2028, photon sail 2 mm/s^2 always on: the 1.80 AU circle's stage, 600
    iterations unconverged, verified against its circle and was returned as the answer)."""
    return sol.verified and sol.problem is problem


def _target_sma(problem):
    return guesses.semi_major_axis(*problem.arrival_state(0.0))


def radii(r_dep: float, a_target: float) -> list[float]:
    """Radii (AU) of the circular stages: from 1.5 r_dep to ``a_target``, steps <= RADIUS_STEP_AU."""
    first = 1.5 * r_dep
    n = max(1, math.ceil((a_target - first) / RADIUS_STEP_AU))
    return [first + (a_target - first) * k / n for k in range(n + 1)]


# ----------------------------------------------------------------------------- stage problems
def circle_stage(problem, R: float, normal, phi0: float, half: float | None):
    """``problem`` with its arrival on the circular orbit of radius ``R`` (AU) in the plane of
    unit normal ``normal`` (:class:`esail.boundaries.CircularOrbit`, angle ``phi0`` at the
    departure epoch), the phase free within +-``half`` TU (None: fixed)."""
    circle = CircularOrbit(R, normal, phi0, problem.et0)
    # A flyby's stages reach the circle's point (position only): matching the circular speed
    # too is a slow spiral far out, where the 1/r thrust is weak (Earth -> Neptune flyby 2048,
    # 1 mm/s^2: the 7.9 AU circle took 6897 d, against the bound of 7300).
    match = problem.arrival_boundary.match
    arrival = Arrival(circle, match, shift_bounds=None if half is None else (-half, half))
    return problem.with_arrival(arrival, stage=f"circular orbit R = {R:.3f} AU")


def shifted_stage(problem, delta: float, free: tuple | None = None):
    """``problem`` with its own target read ``delta`` TU later (``free``: a further shift, the
    phase free within it)."""
    name = problem.arrival_boundary.source.name
    return problem.with_arrival(problem.arrival_boundary.with_shift(delta, free),
                                stage=f"{name} {delta * TU_DAYS:.1f} d later")


def _shift(sol) -> float:
    """The arrival's solved target shift (TU) of a stage's solution."""
    return float(((sol.info.get("boundaries") or {}).get("arrival") or {}).get("shift_tu", 0.0))


def _circle(problem):
    """The circular orbit a circle stage arrives on, or None."""
    source = problem.arrival_boundary.source
    return source if isinstance(source, CircularOrbit) else None


def _stage_label(view, sol) -> str:
    """A stage by what it reached (a free shift at its optimum)."""
    circle = _circle(view)
    shift = _shift(sol) if sol.converged else view.arrival_boundary.shift_tu
    if circle is not None:
        return f"circular orbit R = {circle.R:.3f} AU, phase shift {shift:.3f} TU"
    return f"{view.arrival_boundary.source.name} {shift * TU_DAYS:.1f} d later"


def is_final(problem, sol) -> bool:
    """Whether the continuation's unverified ``sol`` is the direct method's answer, its cold
    search (the cubic guesses) skipped: a stage ran into the flight-time bound, or the target is
    a nearly circular far orbit (NEAR_CIRCULAR_ECC: Jupiter, Saturn), where the cold search has
    never converged: Earth -> Jupiter at 1 mm/s^2 over 300 s and 19 min (a tester's runs), and in
    the grid of 2026-12-15 none of the 6 Jupiter and Saturn cases in which it ran after a failed
    continuation (Saturn 2028, photon sail 2 mm/s^2: 124 iterations in 55 s, the constraint
    violation still 0.97), while the 3 verified ones on this path came from the continuation."""
    return "continuation_bound" in sol.info or _target_ecc(problem) <= NEAR_CIRCULAR_ECC


def _target_ecc(problem) -> float:
    rf, vf = problem.arrival_state(0.0)
    e_vec = np.cross(vf, np.cross(rf, vf)) / MU - rf / np.linalg.norm(rf)
    return float(np.linalg.norm(e_vec))


def _at_bound(problem, sol) -> bool:
    """Whether a phase-free stage ran into the flight-time bound: failed with its last iterate
    past BOUND_FRACTION of it, or converged with the bound active (a day to spare). A converged
    stage short of the bound stops nothing: a later stage may still fit (the 2028 photon-sail
    stages above went from 7.74 to 8.63 AU in 214 d, 3 % of the bound, on another family)."""
    hi = problem.tf_bounds[1]
    if not np.isfinite(sol.tf):
        return False
    return sol.tf >= (hi - DAY_S / TU_S if sol.converged else BOUND_FRACTION * hi)


def extrapolated_tf(circles, R: float) -> float | None:
    """The flight time (TU) to the circle of radius ``R`` (AU) extrapolated along the straight
    line through the last two converged circles ``circles`` ([(R, tf), ...], growing radii), or
    None with fewer than two. The flight time grows faster than linearly with the radius
    (Earth -> Saturn 2034-06-18, E-sail 2 mm/s^2: 597, 700, 798, 882, 960, 1047 and 1121 d per
    0.89 AU from 1.52 to 7.76 AU), so the line is an underestimate past the last circle."""
    if len(circles) < 2:
        return None
    (r1, t1), (r2, t2) = circles[-2], circles[-1]
    if not r2 > r1:
        return None
    return t2 + (t2 - t1) / (r2 - r1) * (R - r2)


def _bound_limited(problem, sol, view, a_target: float, reached, extrapolated: float | None = None):
    """``sol`` (a phase-free stage at the flight-time bound), its status saying why the
    continuation stops: no rendezvous found within the bound, and what would allow one."""
    bound_days = problem.tf_bounds[1] * TU_DAYS
    where = (f"the circular orbit of {_circle(view).R:.2f} AU" if _circle(view) is not None
             else f"{problem.tgt_body.name}'s orbit")
    before = ""
    if reached is not None and _circle(reached.problem) is not None:
        before = f" (the {_circle(reached.problem).R:.2f} AU circle took {reached.tf_days:.0f} d"
        if extrapolated is not None:
            before += (f"; extrapolated from the last two circles this one needs at least "
                       f"{extrapolated * TU_DAYS:.0f} d")
        before += ")"
    from ..problem import DEFAULT_MAX_DAYS

    if getattr(problem, "max_days", None) is None and bound_days < DEFAULT_MAX_DAYS - 1e-6:
        fix = "the ephemeris ends then: depart earlier or use a larger --ac"
    else:
        fix = "allow more days (--max-days, up to the ephemeris's end) or use a larger --ac"
    from ..problem import gravity_bound_tu

    lower = gravity_bound_tu(problem)
    proved = "" if not lower else (
        f" (not proved impossible: no flight can be shorter than {lower * TU_DAYS:.0f} days, "
        "the bound of the sail's thrust cone, docs/problems.md)")
    sol.converged = False
    sol.solver_status = (
        f"no feasible rendezvous found within the flight-time bound of {bound_days:.0f} days: "
        f"the continuation's phase-free transfer to {where} (the target's semi-major axis is "
        f"{a_target:.2f} AU) ran into the bound{before}, and a rendezvous takes at least as long "
        f"as a transfer to the target's orbit; {fix}{proved}")
    sol.info["continuation_bound"] = {"bound_days": bound_days, "stage_tf_days": sol.tf_days,
                                      "extrapolated_days": None if extrapolated is None else extrapolated * TU_DAYS,
                                      "stage": where, "target_sma_au": a_target,
                                      "lower_bound_days": None if lower is None else lower * TU_DAYS}
    return sol


# ----------------------------------------------------------------------------- the recipe
def solve(direct, problem):
    """Run the stages with ``direct``'s settings; return the true rendezvous's Solution.

    The returned solution (verified, or the last stage's outcome if a stage failed) carries
    ``info["continuation"]``: one entry per stage (label, converged, iterations, tf_days).
    """
    t_start, c_start = time.perf_counter(), time.process_time()
    stages = []
    cold = dataclasses.replace(direct, max_iter=min(direct.max_iter, STAGE_MAX_ITER))
    warm = dataclasses.replace(cold, ipopt_options={**WARM_IPOPT, **direct.ipopt_options})

    def record(view, sol):
        # Label the stage by what it reached (a free shift is reported at its optimum).
        label = problem.arrival_boundary.kind if view is problem else _stage_label(view, sol)
        if view.arrival_boundary.variables:
            label += " (phase free)"
        stages.append({"stage": label,
                       "converged": sol.converged, "iterations": sol.iterations,
                       "tf_days": sol.tf_days, "segments": len(sol.kappa),
                       "solve_time_s": sol.solve_time_s, "build_time_s": sol.build_time_s})
        return sol

    def finish(sol):
        if sol.problem is not problem:
            # A stage's answer (budget spent, or a stage failed) solves a view of the problem,
            # and may even verify against it: it is no answer to the user's problem.
            sol.converged, sol.verification = False, None
        if not sol.converged and stages and not sol.solver_status.startswith(("no feasible", "gave up")):
            sol.solver_status += f" (the continuation's stage: {stages[-1]['stage']})"
        sol.info["continuation"] = stages
        sol.info["warm_start"] = "phase-free continuation"
        sol.info["continuation_wall_time_s"] = time.perf_counter() - t_start
        sol.info["continuation_cpu_time_s"] = time.process_time() - c_start
        return sol

    r0, v0 = problem.departure_state()
    rf, vf = problem.arrival_state(0.0)
    a_target = _target_sma(problem)
    h_dep = np.cross(r0, v0)
    h_tgt = np.cross(rf, vf)
    h_dep, h_tgt = h_dep / np.linalg.norm(h_dep), h_tgt / np.linalg.norm(h_tgt)

    # 1. Circular orbits of growing radius, phase free; a failed step is halved (see
    #    MIN_RADIUS_STEP_AU).
    run = budget.current()
    sol, reached = None, None
    circles = []  # (R, tf) of the converged circles
    rs = radii(float(np.linalg.norm(r0)), a_target)
    near_circular = _target_ecc(problem) <= NEAR_CIRCULAR_ECC
    while rs:
        if sol is not None and run.expired():
            return finish(sol)
        R = rs[0]
        run.stage(f"continuation: circular orbit R = {R:.2f} AU (target {a_target:.2f} AU)")
        lam = R / a_target
        normal = (1.0 - lam) * h_dep + lam * h_tgt
        half = math.pi * R ** 1.5
        circle = CircularOrbit(R, normal, 0.0, problem.et0)
        if sol is None:
            T = guesses.flight_time_estimate(r0, v0, *circle.state(problem.et0), problem.sail.ac)
            T = min(max(T, problem.tf_bounds[0]), problem.tf_bounds[1])
            n0 = np.linalg.norm(np.cross(r0, v0)) / (r0 @ r0)
            sweep = 0.5 * (n0 + circle.n) * T
            # Place the circle's point where the natural sweep ends at time T.
            phi0 = circle.angle_of(r0) + sweep - circle.n * T
            view = circle_stage(problem, R, normal, phi0, half)
            rf_c, vf_c = view.arrival_state(T)
            shape = guesses.cubic_shape(r0, v0, rf_c, vf_c, T, sweep)
            trial = record(view, cold.solve_shape_retrying(view, shape, sweep, STAGE_STALL_ITER,
                                                           verify=False))
        else:
            # The previous stage's arrival azimuth, reached at its flight time.
            phi0 = circle.angle_of(np.asarray(sol.x_nodes)[-1, :3]) - circle.n * sol.tf
            view = circle_stage(problem, R, normal, phi0, half)
            trial = record(view, warm.solve_from_solution(view, sol, stall_iter=STAGE_STALL_ITER))
        if near_circular and _at_bound(problem, trial):
            return finish(_bound_limited(problem, trial, view, a_target, sol))
        if trial.converged:
            sol, reached = trial, rs.pop(0)
            circles.append((reached, sol.tf))
            continue
        beyond = extrapolated_tf(circles, R)
        if near_circular and beyond is not None and beyond >= problem.tf_bounds[1]:
            # A failed circle that the last two circles' line already puts past the bound (an
            # underestimate: extrapolated_tf); the target's orbit lies beyond it.
            return finish(_bound_limited(problem, trial, view, a_target, sol, extrapolated=beyond))
        if sol is not None and R - reached >= 2.0 * MIN_RADIUS_STEP_AU:
            rs.insert(0, 0.5 * (reached + R))
        else:
            return finish(trial)

    # 2. The target's own orbit, phase free: start from the shift that puts the target
    #    nearest the previous arrival (the last circle has the target's semi-major axis).
    period = 2.0 * math.pi * a_target ** 1.5
    half = 0.5 * period
    r_end = np.asarray(sol.x_nodes)[-1, :3]
    # Shifts whose arrival epoch the target's ephemeris covers (a day to spare): half of
    # Saturn's period reaches past DE421's end from a 2031 departure.
    start, end = problem.tgt_body.span
    lo = max(-half, (start + DAY_S - problem.et0) / TU_S - sol.tf)
    hi = min(half, (end - DAY_S - problem.et0) / TU_S - sol.tf)
    if not lo < hi:
        return finish(sol)
    shifts = np.linspace(lo, hi, 721)
    pos = np.array([problem.arrival_state(sol.tf + s)[0] for s in shifts])
    delta0 = float(shifts[int(np.argmin(np.linalg.norm(pos - r_end, axis=1)))])
    # (Bounding the total shift to half a period of zero instead, which would shorten some
    # homotopies, made this stage fail on 2031-01-01: 78 iterations, not converged.)
    if run.expired():
        return finish(sol)
    run.stage("continuation: the target's orbit, phase free")
    view = shifted_stage(problem, delta0, (lo - delta0, hi - delta0))  # (further shifts)
    previous = sol
    sol = record(view, warm.solve_from_solution(view, sol, stall_iter=STAGE_STALL_ITER))
    if _at_bound(problem, sol):
        return finish(_bound_limited(problem, sol, view, a_target, previous))
    if not sol.converged:
        return finish(sol)
    delta = _shift(sol)

    if problem.arrival_boundary.variables:
        # The problem's own arrival has its phase free (an orbit transfer): that stage was the
        # problem itself up to where the phase is counted from; solve it from there.
        if run.expired():
            return finish(sol)
        run.stage("continuation: the orbit transfer")
        sol = record(problem, warm.solve_from_solution(problem, sol, stall_iter=STAGE_STALL_ITER))
        if not sol.converged:
            return finish(sol)
        sol.verify()
        if not sol.verified and direct.segments is None:
            sol = direct.refine(problem, sol)
        return finish(sol)

    # 3. Homotopy of the phase shift to zero; the last solve is the user's problem.
    step = period / HOMOTOPY_STEPS_PER_PERIOD
    while True:
        if run.expired():
            return finish(sol)
        nxt = math.copysign(max(abs(delta) - step, 0.0), delta)
        run.stage(f"continuation: phase homotopy, {nxt * TU_DAYS:.0f} d from the rendezvous")
        target = problem if nxt == 0.0 else shifted_stage(problem, nxt)
        trial = warm.solve_from_solution(target, sol, stall_iter=STAGE_STALL_ITER)
        record(target, trial)
        if trial.converged:
            sol, delta = trial, nxt
            if delta == 0.0:
                break
        else:
            step *= 0.5
            if step < period / 400.0:
                return finish(trial)

    # 4. Refine the mesh until the independent re-integration verifies.
    sol.verify()
    if not sol.verified and direct.segments is None:
        sol = direct.refine(problem, sol)
    return finish(sol)


__all__ = ["applies", "solve", "radii", "circle_stage", "shifted_stage", "THRUST_TO_GRAVITY", "BOUND_FRACTION", "is_final"]
