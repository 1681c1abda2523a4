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

The phase freedom reuses the direct NLP's free-departure variable (``depart_offset_bounds``):
the views below hold the departure state fixed and move the target by that shift, so the
transcription (:mod:`esail.methods.direct`) is not touched. Only the last stage and the
refinement solve the user's problem itself.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from .. import budget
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

STAGE_MAX_ITER = 600
STAGE_STALL_ITER = 400
"""A warm-started stage not converged after this many iterations is retried from the same start
with the next barrier setting (:data:`esail.methods.direct.RETRY_BARRIERS`), within
STAGE_MAX_ITER in all. Earth -> Jupiter 2029-02-01: the target's-orbit stage (phase free) ran
600 iterations under the monotone barrier without converging, the whole solve then falling to
the cold candidate search (over 300 s); the adaptive (loqo) barrier from the same start
converges in 14. The longest converged warm stage measured took 325 iterations."""
HOMOTOPY_STEPS_PER_PERIOD = 12

BOUND_FRACTION = 0.98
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
the result is "not converged" with the reason, never a refusal."""

NEAR_CIRCULAR_ECC = 0.06
"""A circular stage at the bound stops the solve only for a target whose orbit is at most this
eccentric (Jupiter 0.048, Saturn 0.053): the circles stand in for the target's orbit, and a
rendezvous takes at least as long as a transfer to that orbit, only where the orbit is nearly
the circle. The path also takes eccentric targets at 2 mm/s^2 (Toutatis: e = 0.62, perihelion
0.94 AU, a rendezvous in 573 d; Mars 0.093, Vesta 0.089), whose orbit may be reached before the
circle at its semi-major axis; for them a stage at the bound is left to the old course."""


def applies(problem) -> bool:
    """Whether :func:`solve` is the direct method's first path for ``problem``."""
    if getattr(problem, "kind", None) != "rendezvous" or problem.depart_offset_bounds is not None:
        return False
    if problem.tf_fixed is not None:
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
    rf, vf = problem.arrival_state(0.0)
    energy = 0.5 * float(vf @ vf) - MU / float(np.linalg.norm(rf))
    return None if energy >= 0 else -MU / (2.0 * energy)


def radii(r_dep: float, a_target: float) -> list[float]:
    """Radii (AU) of the circular stages: from 1.5 r_dep to ``a_target``, steps <= RADIUS_STEP_AU."""
    first = 1.5 * r_dep
    n = max(1, math.ceil((a_target - first) / RADIUS_STEP_AU))
    return [first + (a_target - first) * k / n for k in range(n + 1)]


# ----------------------------------------------------------------------------- problem views
class _View:
    """What the direct NLP reads from a problem, with the departure fixed and the target moved.

    ``free`` (TU, TU): bounds on a further shift of the target, added to ``delta`` (the NLP's
    free-departure variable drives it); None fixes the shift at ``delta``.
    """

    kind = "continuation-stage"
    tf_fixed = None

    def __init__(self, base, delta: float, free: tuple | None):
        self.base, self.delta, self.free = base, float(delta), free
        self.sail, self.et0, self.tf_bounds = base.sail, base.et0, base.tf_bounds
        self.max_days_used = base.max_days_used

    def departure_state(self):
        return self.base.departure_state()

    @property
    def depart_offset_bounds(self):
        return self.free

    def departure_function(self):
        import casadi as ca

        r0, v0 = self.departure_state()
        t = ca.SX.sym("t")
        return ca.Function("departure", [t], [ca.DM(np.concatenate([r0, v0])) + 0 * t])

    def at_departure(self, et: float):
        # The NLP reports the optimised shift as a departure epoch: it is the target's shift.
        return self._fixed(self.delta + (et - self.et0) / TU_S)

    def to_dict(self) -> dict:
        return {**self.base.to_dict(), "continuation_stage": self.label()}

    # The NLP's ephemeris interface (``Rendezvous.epoch_functions``): the views' functions take
    # the time since ``et0`` in TU, so the epoch parameter is 0; the key names the stage's
    # target exactly (its IPOPT instance may be reused by a later stage with the same target).
    epoch_tu = 0.0

    def epoch_functions(self):
        departure = self.departure_function() if self.free is not None else None
        return (type(self).__name__, self.base.et0, *self._key()), self.arrival_function(), departure


class CircularTarget(_View):
    """A target on the circular orbit of radius ``R`` (AU) in the plane with unit normal
    ``normal``, at angle ``phi0 + n (t + delta)`` from ``p_hat`` (n = R^-1.5, t in TU)."""

    def __init__(self, base, R, normal, phi0, delta=0.0, free=None):
        super().__init__(base, delta, free)
        self.R, self.phi0 = float(R), float(phi0)
        self.normal = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
        node = np.cross([0.0, 0.0, 1.0], self.normal)
        self.p_hat = node / np.linalg.norm(node) if np.linalg.norm(node) > 1e-9 else np.array([1.0, 0.0, 0.0])
        self.q_hat = np.cross(self.normal, self.p_hat)
        self.n = self.R ** -1.5

    def angle_of(self, r) -> float:
        """Angle of position r in this circle's plane, from p_hat (rad)."""
        return math.atan2(float(np.dot(r, self.q_hat)), float(np.dot(r, self.p_hat)))

    def _state(self, t, cos, sin):
        ph = self.phi0 + self.n * (t + self.delta)
        vc = self.R ** -0.5
        r = [self.R * (cos(ph) * p + sin(ph) * q) for p, q in zip(self.p_hat, self.q_hat)]
        v = [vc * (-sin(ph) * p + cos(ph) * q) for p, q in zip(self.p_hat, self.q_hat)]
        return r, v

    def arrival_state(self, t_tu):
        r, v = self._state(float(t_tu), math.cos, math.sin)
        return np.array(r), np.array(v)

    def arrival_function(self):
        import casadi as ca

        t = ca.SX.sym("t")
        r, v = self._state(t, ca.cos, ca.sin)
        return ca.Function("arrival", [t], [ca.vertcat(*r, *v)])

    def _fixed(self, delta):
        return CircularTarget(self.base, self.R, self.normal, self.phi0, delta, None)

    def _key(self) -> tuple:
        return (self.R, self.phi0, *self.normal, self.delta, tuple(self.departure_state()[0]))

    def label(self) -> str:
        return f"circular orbit R = {self.R:.3f} AU, phase shift {self.delta:.3f} TU"


class ShiftedTarget(_View):
    """The base problem's target, its ephemeris read ``delta`` TU later than the arrival epoch."""

    def __init__(self, base, delta, free=None, fit=None):
        """``fit``: (span, Function) of an earlier view to share (its span covers this one's)."""
        super().__init__(base, delta, free)
        self._fit_span, self._fit = fit if fit is not None else (None, None)

    def _span(self):
        body = self.base.tgt_body
        margin = (max(map(abs, self.free)) if self.free else 0.0) * TU_S + DAY_S
        lo = max(body.span[0], self.et0 + self.delta * TU_S - margin)
        hi = min(body.span[1], self.et0 + (self.delta * TU_DAYS + self.max_days_used) * DAY_S + margin)
        return lo, hi

    def _function(self):
        if self._fit is None:
            self._fit_span = self._span()
            self._fit = self.base.tgt_body.casadi_state(*self._fit_span)
        return self._fit

    def arrival_state(self, t_tu):
        return self.base.arrival_state(np.asarray(t_tu) + self.delta)

    def arrival_function(self):
        import casadi as ca

        fit = self._function()
        t = ca.SX.sym("t")
        return ca.Function("arrival", [t], [fit(self.et0 + (t + self.delta) * TU_S)])

    def _fixed(self, delta):
        return ShiftedTarget(self.base, delta, None, self.fit)

    @property
    def fit(self):
        """(span, Function): the ephemeris fit this view reads, for views to share."""
        self._function()
        return self._fit_span, self._fit

    def _key(self) -> tuple:
        self._function()
        return (self.base.tgt_body.name, self.delta, *self._fit_span, tuple(self.departure_state()[0]))

    def label(self) -> str:
        return f"{self.base.tgt_body.name} {self.delta * TU_DAYS:.1f} d later"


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


def _bound_limited(problem, sol, view, a_target: float, reached):
    """``sol`` (a phase-free stage at the flight-time bound), its status saying why the
    continuation stops: no rendezvous found within the bound, and what would allow one."""
    bound_days = problem.tf_bounds[1] * TU_DAYS
    where = (f"the circular orbit of {view.R:.2f} AU" if isinstance(view, CircularTarget)
             else f"{problem.tgt_body.name}'s orbit")
    before = ""
    if reached is not None and isinstance(reached.problem, CircularTarget):
        before = f" (the {reached.problem.R:.2f} AU circle took {reached.tf_days:.0f} d)"
    from ..problem import DEFAULT_MAX_DAYS

    if getattr(problem, "max_days", None) is None and bound_days < DEFAULT_MAX_DAYS - 1e-6:
        fix = "the ephemeris ends then: depart earlier or use a larger --ac"
    else:
        fix = "allow more days (--max-days, up to the ephemeris's end) or use a larger --ac"
    sol.converged = False
    sol.solver_status = (
        f"no feasible rendezvous found within the flight-time bound of {bound_days:.0f} days: "
        f"the continuation's phase-free transfer to {where} (the target's semi-major axis is "
        f"{a_target:.2f} AU) ran into the bound{before}, and a rendezvous takes at least as long "
        f"as a transfer to the target's orbit; {fix}")
    sol.info["continuation_bound"] = {"bound_days": bound_days, "stage_tf_days": sol.tf_days,
                                      "stage": where, "target_sma_au": a_target}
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
        label = "rendezvous" if view is problem else (sol.problem if sol.converged else view).label()
        if getattr(view, "free", None):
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
        if sol is None:
            view = CircularTarget(problem, R, normal, 0.0)
            T = guesses.flight_time_estimate(r0, v0, *view.arrival_state(0.0), problem.sail.ac)
            T = min(max(T, problem.tf_bounds[0]), problem.tf_bounds[1])
            n0 = np.linalg.norm(np.cross(r0, v0)) / (r0 @ r0)
            sweep = 0.5 * (n0 + view.n) * T
            # Place the circle's point where the natural sweep ends at time T.
            phi0 = view.angle_of(r0) + sweep - view.n * T
            view = CircularTarget(problem, R, normal, phi0, 0.0, (-half, half))
            rf_c, vf_c = view.arrival_state(T)
            shape = guesses.cubic_shape(r0, v0, rf_c, vf_c, T, sweep)
            trial = record(view, cold.solve_shape(view, shape, sweep, verify=False))
        else:
            view = CircularTarget(problem, R, normal, 0.0)
            # The previous stage's arrival azimuth, reached at its flight time.
            phi0 = view.angle_of(np.asarray(sol.x_nodes)[-1, :3]) - view.n * sol.tf
            view = CircularTarget(problem, R, normal, phi0, 0.0, (-half, half))
            trial = record(view, warm.solve_from_solution(view, sol, stall_iter=STAGE_STALL_ITER))
        if near_circular and _at_bound(problem, trial):
            return finish(_bound_limited(problem, trial, view, a_target, sol))
        if trial.converged:
            sol, reached = trial, rs.pop(0)
        elif sol is not None and R - reached >= 2.0 * MIN_RADIUS_STEP_AU:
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
    view = ShiftedTarget(problem, delta0, (lo - delta0, hi - delta0))  # (further shifts)
    previous = sol
    sol = record(view, warm.solve_from_solution(view, sol, stall_iter=STAGE_STALL_ITER))
    if _at_bound(problem, sol):
        return finish(_bound_limited(problem, sol, view, a_target, previous))
    if not sol.converged:
        return finish(sol)
    delta = sol.problem.delta

    # 3. Homotopy of the phase shift to zero; the last solve is the user's problem.
    step = period / HOMOTOPY_STEPS_PER_PERIOD
    fit = view.fit
    while True:
        if run.expired():
            return finish(sol)
        nxt = math.copysign(max(abs(delta) - step, 0.0), delta)
        run.stage(f"continuation: phase homotopy, {nxt * TU_DAYS:.0f} d from the rendezvous")
        target = problem if nxt == 0.0 else ShiftedTarget(problem, nxt, None, fit)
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


__all__ = ["applies", "solve", "radii", "CircularTarget", "ShiftedTarget", "THRUST_TO_GRAVITY", "BOUND_FRACTION", "is_final"]
