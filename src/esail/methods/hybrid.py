"""The Bezier -> direct hybrid: an instant shape-based answer, then the direct method from it.

The Bezier method (:mod:`esail.methods.bezier`) picks the revolution count and gives a
feasible-or-nearly shape in a fraction of the direct method's time; the direct method
(:mod:`esail.methods.direct`) then starts from that shape's states, projected implied
controls and flight time (:meth:`Direct.solve_shape`) and solves the true problem, which
the independent verification accepts or not like any direct solution. If the warm start
fails to verify, the direct method's own cold candidate search runs as a fallback, so the
hybrid is never less robust than the direct method alone, only (when it helps) faster.
The shape's departure excess and arrival phase (a bounded v-infinity, an orbit arrival) start
the direct NLP's own boundary variables. What the shapes cannot pose
(:func:`esail.methods.bezier.unsupported`) goes straight to the direct method.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from .. import budget
from ..sail import ESail
from ..solution import Solution
from ..units import TU_DAYS
from . import guess as guesses
from . import throttle
from .bezier import DEFAULT_CHECK_POINTS, DEFAULT_DEGREE, Bezier
from .direct import Direct


WARM_START_IPOPT = {"mu_strategy": "monotone", "mu_init": 1e-4}
"""IPOPT settings for the direct stage. The default adaptive barrier update starts from
mu ~ 30 at this near-optimal point and walks away from it first (Earth -> Mars: 140
iterations from the Bezier shape against 41 from the cubic guess); a monotone barrier from
1e-4 keeps the warm start (26 iterations). Only the warm start uses them: the fallback's
cold search runs with the direct method's own defaults."""


def warm_stage(**options) -> Direct:
    """The direct method as the hybrid's warm-started stage: ``WARM_START_IPOPT`` and the
    (kappa, d) control form. Measured from the Bezier shapes (2026-12-14): with the lifted
    form (docs/direct.md) and the monotone barrier Didymos and Dionysus hit 2000 iterations,
    with the lifted form and the adaptive barrier Earth -> Mars needs 206 iterations against 27;
    (kappa, d) with the monotone barrier gives 912.61 d in 16.7 CPU-s and 1262.22 d in 17.7. The
    cold fallback and the continuation path use the direct method's own defaults (lifted).
    Its NLP is built as a mapped graph (``graph="mx"``): from a good shape it needs few
    iterations, so building dominates (quiet machine, CPU-s: Mars 1.54 against 1.90, Didymos
    10.6 against 15.9, Dionysus 12.3 against 17.0, the same optima); sweeps' continuation,
    which reuses one IPOPT instance for many dates, keeps the inlined graph."""
    return Direct(**options, ipopt_options=dict(WARM_START_IPOPT), lifted=False, graph="mx")


HYBRID_CHECK_POINTS = DEFAULT_CHECK_POINTS
"""Check points of the Bezier stage: the Bezier method's own (adaptive: its NLP enforces S at
40 points plus the worst of the 1501-point grid, so the stage costs little; it used m = 50
uniform points while every point was a constraint row)."""


BEZIER_ITERATIONS = 3000
"""IPOPT iterations the Bezier stage may use (all its guesses and refinement rounds together),
budget or not: its shapes only start the direct stage. A count, not a time, so that the shapes
a problem gets do not depend on the machine's load. On the grid of 2026-12-24 (before this
rule) the first 55 stages used p50 427 and at most 2000 iterations; the reference transfers' stages
0.4 s (Mars) to 4.4 s (Dionysus, 1646 iterations). A photon sail kept always on once spent
1640 iterations and 30 s there on an infeasible shape, from which the direct stage needed 18."""

BEZIER_TIME_NET = 0.25
"""The share of a solve's time budget after which the Bezier stage stops even short of
``BEZIER_ITERATIONS``: a net for a machine far slower than ours, not the rule. Before
2026-12-24 the stage had a tenth of the budget (11 s of 110) and no count, and under load it
bound often: Earth -> Phaethon 2030-01-01 (photon 2 mm/s^2, always on) got 771.84 d with a
test run beside it (the stage cut after its first guess, 421 iterations in 12 s) and 399.98 d
with 30 s; on the grid (2 workers on 2 cores) 30 of the first 58 stages reached 11 s."""


RIVAL_MARGIN = 0.05
"""Bezier shapes of another revolution count with a flight time below 1.05 times the best
(feasible) one's get a direct stage of their own, the better verified result kept. Dionysus
2030: the feasible revs-2 shape (1495 d) leads the direct stage to 1312 d, the stalled revs-1
shape (1268 d) to the direct method's own 1262 d. Didymos' families (980 and 1077 d) and
Mars' (504 and 1142 d) are further apart: one direct stage."""


SAME_SHAPE_RTOL = 1e-7
"""A feasible shape of another revolution count whose flight time equals the best one's to
this relative tolerance is the same shape, found from another guess, not a rival (Earth -> Mars
2030-10-27: the revs-0 and revs-1 guesses both end at 664.5717653 d)."""


@dataclass
class Hybrid:
    """Bezier first (``degree``, ``check_points``, ``revs``), then :class:`Direct`
    (``segments``: its mesh, None to size it from the Bezier shape's sweep).

    ``bezier`` / ``direct``: full settings objects, when given, override the shortcuts.
    ``fallback``: run the direct method's cold search when the warm start does not verify.
    ``rival_margin``: also start the direct stage from feasible shapes of other revolution
    counts this close (fraction) to the best shape's flight time, keeping the better result.
    """

    degree: int = DEFAULT_DEGREE
    check_points: int = HYBRID_CHECK_POINTS
    revs: int | None = None
    segments: int | None = None
    verbose: bool = False
    fallback: bool = True
    rival_margin: float = RIVAL_MARGIN
    bezier: Bezier | None = None
    direct: Direct | None = None

    name = "hybrid"

    def __post_init__(self):
        if self.bezier is None:
            self.bezier = Bezier(degree=self.degree, check_points=self.check_points, revs=self.revs,
                                 verbose=self.verbose)
        if self.direct is None:
            self.direct = warm_stage(segments=self.segments, revs=self.revs, verbose=self.verbose)

    def to_dict(self) -> dict:
        return {"name": self.name, "bezier": self.bezier.to_dict(), "direct": self.direct.to_dict(),
                "fallback": self.fallback, "rival_margin": self.rival_margin}

    def solve(self, problem) -> Solution:
        with budget.solving():
            return budget.settle(self._solve(problem))

    def _solve(self, problem) -> Solution:
        t0 = time.perf_counter()
        from . import continuation

        run = budget.current()
        if self.revs is None and self.direct.segments is None and continuation.applies(problem):
            # A thrust-dominated far target: no Bezier shape is a usable warm start there
            # (Earth -> Jupiter's is infeasible and the direct stage from it does not converge);
            # the direct method's phase-free continuation is the path (docs/direct.md).
            sol = self._far_target(problem)
            sol.method = self.to_dict()
            sol.info["bezier"] = None
            sol.info["wall_time_s"] = time.perf_counter() - t0
            return sol
        from . import limits

        if limits.applies(problem):
            # From this method's answer without the limits (methods/limits.py): the Bezier
            # shapes found none where a limit binds (bezier_skipped), the free transfer is theirs.
            sol = limits.solve(self, self._cold_direct(), problem)
            sol.method = self.to_dict()
            sol.info["wall_time_s"] = time.perf_counter() - t0
            return sol
        from . import objective

        if objective.applies(problem):
            # From this method's minimum-time flyby (methods/objective.py): the Bezier shapes
            # cannot pose the largest arrival speed, the minimum-time flyby is theirs.
            sol = objective.solve(self, self.direct, problem, cold=self._cold_direct())
            sol.method = self.to_dict()
            sol.info["wall_time_s"] = time.perf_counter() - t0
            return sol
        skipped = bezier_skipped(problem)
        if skipped is not None:
            # The direct method's own path, saying why.
            run.stage(f"hybrid: {skipped}; the direct method alone")
            sol = self._cold_direct().solve(problem)
            sol.method = self.to_dict()
            sol.info["bezier"] = None
            sol.info["bezier_skipped"] = skipped
            sol.info["wall_time_s"] = time.perf_counter() - t0
            return sol
        shape_problem = throttle.free_throttle(problem)
        with run.share(BEZIER_TIME_NET, "the Bezier stage", from_now=True,
                       iterations=run.iterations + BEZIER_ITERATIONS):
            results = self.bezier.solve_shapes(shape_problem)
        best = self.bezier.best(results)
        order = [] if best.feasible else _unranked(results)
        if order:
            best = order[0]  # (with no feasible shape: see _unranked)
        bez_build = self.bezier.build_time(shape_problem)
        bez_solve = sum(r.solve_time_s for r in results)
        bez_wall = time.perf_counter() - t0
        stage = {
            "tf_days": best.shape.T * TU_DAYS, "revs": best.revs, "converged": best.converged,
            "feasible": best.feasible, "max_violation": best.feasibility["max_violation"],
            "iterations": sum(r.iterations for r in results), "build_time_s": bez_build,
            "solve_time_s": bez_solve, "solve_cpu_s": sum(r.solve_cpu_s for r in results),
            "wall_time_s": bez_wall,
            "relaxed_throttle": shape_problem is not problem,
            "candidates": [{"revs": r.revs, "tf_days": r.shape.T * TU_DAYS, "feasible": r.feasible,
                            "iterations": r.iterations,
                            "check_points": r.feasibility["check_points"]} for r in results],
        }
        sol = self._shape_stages(problem, results, best, order, stage)
        sol.method = self.to_dict()
        sol.info["bezier"] = stage
        sol.build_time_s += bez_build
        sol.solve_time_s += bez_solve
        sol.info["wall_time_s"] = time.perf_counter() - t0
        return sol

    def _shape_stages(self, problem, results, best, order, stage: dict) -> Solution:
        """The direct stages from the Bezier shapes (``best`` first, then its rivals or, with no
        feasible shape, the others of ``order``), the relaxed arrival's rendezvous, and the
        cold fallback; notes go into ``stage`` (the solution's ``info["bezier"]``)."""
        run = budget.current()
        run.stage(f"hybrid: direct stage from the Bezier shape ({best.revs} revolutions)")
        unranked = not best.feasible  # (no shape is: see _unranked)
        cap = min(self.direct.max_iter, UNRANKED_MAX_ITER) if unranked else None
        bezier_iterations = run.iterations  # (the Bezier stage's: the direct stages start here)
        log = _StageLog(run)
        sol = log.add("shape", best.revs, self._from_shape(problem, best, max_iter=cap, unranked=unranked))
        if not sol.verified and best.feasible and _homotopy_applies(problem) and not run.expired():
            run.stage(f"hybrid: the free throttle from the Bezier shape ({best.revs} revolutions), "
                      "then the throttle homotopy")
            other = log.add("free throttle, homotopy", best.revs, self._always_on_from_free(problem, best))
            if other is not None and _better(other, sol):
                sol = other
        tighter = problem.tightened() if unranked else None
        if tighter is not None:
            rivals = []
        elif best.feasible:
            rivals = _rivals(results, best, self.rival_margin)
        else:
            rivals = order[1:]
        stage["rivals"] = [{"revs": r.revs, "tf_days": r.shape.T * TU_DAYS} for r in rivals]
        limit = _rival_iterations(run.iterations, bezier_iterations) if sol.verified else None
        for rival in rivals:
            if run.expired():
                break
            bounded = unranked and limit is not None  # (the others, once one verified, when no shape is feasible)
            if bounded and run.past(OTHER_SHAPES_SHARE, iterations=limit):
                break
            run.stage(f"hybrid: direct stage from the rival shape ({rival.revs} revolutions)")
            with run.share(OTHER_SHAPES_SHARE, "the other shapes", iterations=limit) if bounded else contextlib.nullcontext():
                other = log.add("rival", rival.revs, self._from_shape(problem, rival, max_iter=cap, unranked=unranked))
            if _better(other, sol):
                sol = other
            if limit is None and sol.verified:
                limit = _rival_iterations(run.iterations, bezier_iterations)
        if tighter is not None and not run.expired():
            other, stage["tighter"] = self._relaxed(problem, tighter)
            log.add("the rendezvous it relaxes", None, other)
            if other is not None and _better(other, sol):
                sol = other
        if not (sol.verified and sol.converged) and self.fallback and not run.expired():
            run.stage("hybrid: fallback, the direct method's own guesses")
            cold = log.add("fallback", None, self._cold_direct().solve(problem))
            cold.info["warm_start"] = "none (fallback: the Bezier warm start did not verify)"
            cold.info["warm_attempt"] = {"converged": sol.converged, "verified": sol.verified,
                                         "tf_days": sol.tf_days, "iterations": sol.iterations,
                                         "status": sol.solver_status}
            if _better(cold, sol):
                sol = cold
        stage["direct_stages"] = log.entries(sol)
        return sol

    def _always_on_from_free(self, problem, shape) -> Solution | None:
        """The always-on E-sail ``problem`` from the free throttle's direct stage from the
        feasible ``shape`` (a Bezier result: the shapes are the free throttle's), the throttle
        floor raised to 1 (:func:`throttle.solve`); None when the free throttle did not
        converge or the budget ran out. See :func:`_homotopy_applies`."""
        run = budget.current()
        free = self._from_shape(throttle.free_throttle(problem), shape)
        if not free.converged or run.expired():
            return None
        sol = throttle.solve(self.direct, problem, free)
        sol.info["free_throttle"] = {"tf_days": free.tf_days, "verified": free.verified,
                                     "iterations": free.iterations}
        return sol

    @property
    def max_iter(self) -> int:
        """The direct stage's IPOPT iteration cap."""
        return self.direct.max_iter

    def solve_from_solution(self, problem, previous: Solution, max_iter=None,
                            stall_iter: int | None = None) -> Solution:
        """Continuation (a launch window's next date): the direct stage alone, warm-started from
        ``previous`` (:meth:`Direct.solve_from_solution`, ``stall_iter`` as there); a
        neighbour's solution is a better start than a Bezier shape. Sweeps fall back to
        :meth:`solve` when it does not verify."""
        direct = dataclasses.replace(self.direct, graph="sx")  # one instance serves the chain
        sol = direct.solve_from_solution(problem, previous, max_iter=max_iter, stall_iter=stall_iter)
        if sol.converged and not sol.verified and direct.segments is None:
            sol = direct.refine(problem, sol)
        sol.method = self.to_dict()
        return sol

    def _far_target(self, problem) -> Solution:
        """The continuation path. For an always-on sail whose own continuation fails, the
        free-throttle continuation and the throttle homotopy from it (Earth -> Psyche 2028,
        E-sail 2 mm/s^2: the always-on continuation failed after 12 s and the cold guesses after
        85 s more; the free throttle verifies in 12 s), the cold guesses last (where the
        E-sail's homotopy stopped short, within ``STOPPED_SHORT_SHARE``). For the photon sail
        the always-on continuation stays first: run first, the homotopy landed on longer flights
        where it verifies (2 mm/s^2: Ceres 2029 1444 d against 1116 d, Mars 2029 422 d against
        382 d). For the E-sail it is skipped: its circular-orbit stages failed at every
        always-on case measured (Psyche, Lutetia, Dionysus 2032: 20-51 s each; the grid's E-sail
        cases verified always on by this path came from the cold guesses after it)."""
        from . import continuation

        cold = self._cold_direct()
        if not throttle.applies(problem):
            return cold.solve(problem)
        run = budget.current()
        sol = None
        if not isinstance(problem.sail, ESail):
            sol = continuation.solve(cold, problem)
            if continuation.solved(sol, problem) or "continuation_bound" in sol.info or run.expired():
                return sol  # (the bound: a free throttle would reach the target's orbit no sooner)
            if sol.problem is not problem:
                sol = None  # a failed stage's answer, a view of the problem: no rival
        run.stage("hybrid: free-throttle continuation for the always-on sail")
        free_problem = throttle.free_throttle(problem)
        free = continuation.solve(cold, free_problem)
        if free.converged and free.problem is free_problem and not run.expired():
            other = throttle.solve(self.direct, problem, free)
            if sol is None or _better(other, sol) or not other.converged:
                sol = other
        if sol is not None and (sol.verified or run.expired() or continuation.is_final(problem, sol)):
            return sol
        if sol is not None and isinstance(problem.sail, ESail) and _stopped_short(sol):
            if run.past(STOPPED_SHORT_SHARE):
                return sol
            # The homotopy stopped short: the cold guesses within a share of the budget, and
            # the stopped-short answer (its reason) unless they verify (STOPPED_SHORT_SHARE).
            run.stage("hybrid: the direct method's own guesses, always on")
            with run.share(STOPPED_SHORT_SHARE, "the always-on guesses"):
                other = cold.solve_guesses(problem)
            return other if other.verified else sol
        other = cold.solve_guesses(problem)
        return other if sol is None or _better(other, sol) else sol

    def _relaxed(self, problem, tighter) -> tuple[Solution | None, dict]:
        """``problem`` from the verified optimum of ``tighter``, the rendezvous its arrival
        relaxes (:meth:`problem.tightened`), solved first by this method: a trajectory that
        meets both ends, so the relaxed optimum found from it is no slower. Used when no Bezier
        shape is feasible, in place of the other shapes' direct stages. Earth -> Mercury
        2029-02-01 (E-sail 1 mm/s^2), orbit arrival: from its own four infeasible shapes the
        direct stage verified 625.69 d at best (641.08, 836.66 d, one infeasible), slower than
        the rendezvous' 613.03 d; from that rendezvous 612.86 d in 141 iterations.

        Returns the relaxed solution (None when the rendezvous did not verify, or the budget
        ran out) and a note of the rendezvous' outcome for the solution's ``info``."""
        run = budget.current()
        run.stage(f"hybrid: first {tighter.stage}")
        first = self._solve(tighter)
        note = {"tf_days": first.tf_days, "verified": first.verified, "status": first.solver_status}
        if not first.verified or run.expired():
            return None, note
        run.stage("hybrid: the relaxed arrival from the rendezvous it relaxes")
        sol = self.solve_from_solution(problem, first)
        sol.info["warm_start"] = "the rendezvous this arrival relaxes"
        return sol, note

    def _cold_direct(self) -> Direct:
        """The direct method with its own defaults (the warm stage's settings removed), for
        the cold fallback and the continuation path."""
        own = {k: v for k, v in self.direct.ipopt_options.items() if k not in WARM_START_IPOPT}
        return dataclasses.replace(self.direct, ipopt_options=own, lifted=True, graph="sx")

    def _from_shape(self, problem, result, max_iter: int | None = None, unranked: bool = False) -> Solution:
        """The direct stage from one Bezier shape (refined when it converges but misses;
        ``max_iter`` caps the first solve, not the refinement). With no feasible shape
        (``unranked``), from one that ran off (:func:`_ran_off`) the direct method's own cold
        start from that shape's guess."""
        if unranked and _ran_off(result):
            # (The direct method's own start from the same (T, sweep): its cubic, not the
            # shape's degree-n copy of it, whose controls differ by 1e-8 and, from a cold
            # start, can lead IPOPT elsewhere: Mars -> Earth 2030-08-18, 175 iterations to
            # 816.77 d from the cubic, 600 unconverged from its copy.)
            direct, label = self._cold_direct(), RAN_OFF_START
            cand = guesses.Candidate(result.guess.T, result.guess.sweep, result.revs)
            sol = direct.solve_from_shape(problem, cand, max_iter=max_iter)
        else:
            # The shape's departure excess and arrival shift start the direct NLP's own variables.
            direct, label = self.direct, "bezier"
            sol = direct.solve_shape(problem, result.shape, result.shape.sweep, max_iter=max_iter,
                                     values=result.shape.boundaries)
        sol.info.update({"revs": result.revs, "warm_start": label})
        if sol.converged and not sol.verified and direct.segments is None:
            sol = direct.refine(problem, sol)  # a mesh too coarse for the transcription error
            sol.info["warm_start"] = label
        sol.info["bezier_tf_days"] = result.shape.T * TU_DAYS
        return sol


def bezier_skipped(problem) -> str | None:
    """Why the hybrid runs no Bezier stage for ``problem`` (None: it runs one).

    * What the shapes cannot pose (:func:`esail.methods.bezier.unsupported`: max-vinf).
    * A distance limit: the Bezier method poses it (a |r|^2 row per check point) but found
      no feasible shape where it binds, so the stage only costs time before the direct
      stage starts from an infeasible shape (2026-12-15: Earth -> Mars 2029-02-01 with
      r_max 1.45 AU, four candidates, 420 to 500 iterations each, 4.4 CPU-s; Earth -> Venus
      2029-04-01 with r_min 0.722 AU, likewise 4.4 CPU-s).

    A flyby, an orbit arrival and a departure excess go through the Bezier stage: measured
    (2026-12-15, load 6, whole-solve CPU-s, direct alone -> hybrid, the same verified optima
    within 0.06 %) Mars 2029-02-01 flyby 4.8 -> 0.9, orbit 7.4 -> 0.5, 3 km/s excess 4.1 ->
    0.9; Venus 2029-04-01 flyby not converged in 2000 iterations -> 2.3 (254.36 d), orbit
    9.3 -> 0.8, excess 14.4 -> 0.9; Didymos 2031-01-01 9.9 -> 1.6, 11.5 -> 3.2, 11.6 -> 4.3;
    Dionysus 2030-01-01 10.8 -> 1.4, 7.5 -> 0.9, 24.9 -> 15.0 (docs/bezier.md)."""
    from .bezier import unsupported

    reason = unsupported(problem)
    if reason is not None:
        return f"the Bezier shapes cannot pose {reason}"
    if problem.path_limits.active:
        return ("a distance limit (r_min/r_max) skips the Bezier stage: it found no feasible "
                "shape where the limit binds")
    return None


def _rivals(results, best, margin: float) -> list:
    """Shapes of other revolution counts (per count its feasible one, else its shortest)
    whose flight time is below the best shape's times (1 + margin): the Bezier ranking cannot
    tell such families apart (its flight times run 0.1 % to 17 % above the direct optima, and
    a count whose NLP stalled may still be the better family), so the direct stage decides.
    (When no shape is feasible, :func:`_unranked` orders every count's shape instead.)"""
    close = [r for r in results if r.revs != best.revs and np.isfinite(r.shape.T)
             and r.shape.T <= best.shape.T * (1.0 + margin)
             # (not another count's guess that found the best shape itself)
             and not (r.feasible and abs(r.shape.T - best.shape.T) <= SAME_SHAPE_RTOL * best.shape.T)]
    return _best_per_count(close, lambda r: (0 if r.feasible else 1, r.shape.T))


def _best_per_count(shapes, key) -> list:
    """Per revolution count the shape with the smallest ``key``, those sorted by it."""
    out = {}
    for r in shapes:
        if r.revs not in out or key(r) < key(out[r.revs]):
            out[r.revs] = r
    return sorted(out.values(), key=key)


OTHER_SHAPES_SHARE = 0.5
"""The share of the budget the other shapes' stages may use up to (see ``RIVAL_ITERATIONS_FACTOR``)."""

RIVAL_ITERATIONS_FACTOR = 3.0
"""With no feasible shape, once a direct stage has verified after ``n`` IPOPT iterations of
direct stages (its refinement included), the other shapes' stages may run only
max(``RIVAL_MIN_ITERATIONS``, ``RIVAL_ITERATIONS_FACTOR * n``) iterations more, and at most
until ``OTHER_SHAPES_SHARE`` of the time budget is spent (the direct method's rule for its
other guesses, ``direct.OTHER_GUESSES_SHARE``, is the second). Iterations, not seconds, so that
the answer does not depend on the machine's load: under the rule it replaces (until 3 times the
wall time of the first verification) two grid runs of the same code gave Earth -> Icarus
2031-01-01 (photon 1 mm/s^2, always on) 452.09 and 828.18 d, and three gave Earth -> Phaethon
2030-01-01 (photon 2, always on) 430.79, 406.52 and 399.98 d. Measured on the grid
(2026-12-22, 50 cases with no feasible shape and a rival stage after a verification,
iterations logged): in 11 a rival found a shorter flight, 10 of them ending 0.14 to 1.53
times ``n`` after the first verification (Phaethon 2030 photon 2 on: 144 after 94, 771.8 ->
400.0 d; Icarus 2028-01-01 photon 1: 336 after 237, 1489.1 -> 687.4 d) and one 5.1 times
(Icarus 2029-01-01 photon 2: 199 after 39, which the floor keeps); the rule cuts the
600-iteration failures that followed a quick verification (Earth -> Apollo 2033-01-01 photon
1: 611 after 109; Dionysus -> Earth 2033-01-01: 601 after 76)."""

RIVAL_MIN_ITERATIONS = 300
"""The floor of the other shapes' iterations (see ``RIVAL_ITERATIONS_FACTOR``)."""


def _rival_iterations(now: int, bezier: int) -> int:
    """The iteration count at which the other shapes' stages stop (``RIVAL_ITERATIONS_FACTOR``):
    ``now`` the solve's count at the first verification, ``bezier`` the count when the direct
    stages began."""
    return now + max(RIVAL_MIN_ITERATIONS, int(math.ceil(RIVAL_ITERATIONS_FACTOR * (now - bezier))))


UNRANKED_MAX_ITER = 600
"""The direct stage's iteration cap when no shape is feasible (its first solve; a refinement
has its own). Measured on Earth -> Mercury (E-sail 1 mm/s^2), the direct stages
from infeasible shapes that verified took 46 to 387 iterations (2029-02-01: 46, 180, 164;
2028-07-01: 276, 387, 253) and one 638 (an orbit arrival, 625.69 d, which its rendezvous then
beat); the least infeasible shape of 2028-07-01 ran 1294 iterations and 67.5 s to
Infeasible_Problem_Detected."""

UNRANKED_RIVALS = 3
"""At most this many other shapes get a direct stage when no shape is feasible (the Bezier
method tries at most four revolution counts)."""


def _unranked(results) -> list:
    """With no feasible shape, the shapes the direct stages start from, in order: per
    revolution count its least infeasible shape (a finite flight time), those whose Bezier NLP
    converged first (least infeasible first), then the others fewest revolutions first; the
    first and at most ``UNRANKED_RIVALS`` more. An infeasible shape's violation says little
    about where the direct stage goes from it, while a shape with more revolutions than the
    answer's makes that stage unwind them on a finer mesh (25 segments per revolution), the
    dearest kind of failure. Measured 2026-12-24, every shape's direct stage (600-iteration
    cap, E-sail 1 mm/s^2; revolutions: outcome, wall time): Earth -> Mercury 2029-01-01, 3:
    616.03 d verified in 22 s; 7, 8, 12: not converged in 58, 52 and 96 s, the iterates drifting
    to 6.7-7.8 revolutions (the least infeasible, 8, went first, and the solve gave up at the
    110 s budget); 2029-07-21, 4: failed in 5 s, 5: 779.8 d verified in 50 s, 6 and 8: not
    converged in 65 and 184 s (the least infeasible, 8, first); against it, 2028-07-01, 3 and 6:
    718.14 and 718.06 d verified in 70 iterations each, 7 (the least infeasible): not converged,
    10: 683.23 d in 387 (its stage unwinds to 2.99 revolutions), which the rival rule's
    iterations no longer reach (docs/bezier.md). Of the six asteroid cases whose
    every direct stage was logged (photon sail and E-sail, docs/robustness.md) the least
    infeasible shape had the fewest revolutions in five; in the sixth, Earth -> Dionysus
    2033-01-01 (photon sail 0.5 mm/s^2), the 1-revolution stage failed in 306 iterations (9 s)
    and the 2-revolution one verified. Until 2026-12-24 the least infeasible shape went first
    and the others followed by violation."""
    finite = [r for r in results if np.isfinite(r.shape.T)]
    per_count = _best_per_count(finite, lambda r: (0 if r.converged else 1, r.feasibility["max_violation"]))
    order = sorted(per_count, key=lambda r: (0, r.feasibility["max_violation"]) if r.converged else (1, r.revs))
    return order[:1 + UNRANKED_RIVALS]


RAN_OFF_SWEEP = 3.0
"""An infeasible Bezier shape whose azimuth sweep ended more than this factor from its guess's
(either way) has run off to another revolution count's family: with no feasible shape the
direct stage starts from its guess instead (the cubic of its (T, sweep), with the direct method's
own cold settings), on a mesh sized for the candidate's count. Measured 2026-12-22 (E-sail, no
feasible shape; sweeps in revolutions, guess -> shape):

* Mars -> Earth 2030-08-18 (1 mm/s^2): the four shapes ran to 3.8 to 29 times their guesses'
  sweeps, the least infeasible from 509 to 4556 d and 1.0 to 12.1 revolutions (a 303-segment
  mesh); the direct stage from it took 552 iterations and 50 s to 1051.99 d, the command 62 s,
  while the direct method alone verified 816.77 d in 14 s. From the guesses: 816.77 d in 24 s.
* Where the shapes were the better starts, their sweeps grew less: Psyche -> Earth 2031-01-01
  (0.5 mm/s^2), 1.8 and 2.6 times (4.16 -> 7.65 and 3.39 -> 8.73): from the shapes it verifies
  in 56 s, from their guesses it gave up (600 iterations each; a rule of +2 revolutions);
  Earth -> Apollo 2030-01-01 (1 mm/s^2 always on), 1.9 times with the flight time 4.6 times
  (244 -> 1117 d): 982.15 d from the shape, 1955.41 d from its guess (a rule on the flight
  time). The shapes that helped on Earth -> Mercury kept their guesses' sweeps.

One case for it, two against the looser rules tried first: a heuristic with its evidence, not a
law; cold solves are sensitive enough (docs/bezier.md) that a single case says little."""

RAN_OFF_START = "the cubic guess of a Bezier shape that ran off"


def _ran_off(result) -> bool:
    """Whether an infeasible shape's sweep ran off from its guess's (``RAN_OFF_SWEEP``)."""
    if result.feasible:
        return False
    sweep, guess = abs(result.shape.sweep), abs(result.guess.sweep)
    if not (np.isfinite(result.shape.T) and np.isfinite(sweep)):
        return True
    if not guess > 0.0:
        return False
    return max(sweep / guess, guess / max(sweep, 1e-12)) > RAN_OFF_SWEEP


STOPPED_SHORT_SHARE = 0.85
"""The share of the budget up to which the direct method's own guesses run after the
always-on E-sail's throttle homotopy stopped short (``Hybrid._far_target``); their answer
replaces the stopped-short one only if it verifies, so that the reason stays. Earth ->
Dionysus 2032-01-13 (2 mm/s^2 always on, 2026-12-25): the free-throttle continuation's 713.3
d optimum took the floor to 0.75 only (731.3 d), while the first cold guess verifies 654.67 d
in 344 iterations (the grid's 2032-01-03 case took that path after a failed continuation:
654.75 d). Where the guesses fail (Psyche, Lutetia, Vesta, Pallas at 2 mm/s^2: 30-90 s each,
Infeasible_Problem_Detected, measured before this rule) the share keeps them from turning the
reason into "gave up"."""


def _homotopy_applies(problem) -> bool:
    """Whether the hybrid reaches the always-on ``problem`` through the throttle homotopy when
    its always-on direct stage from the best shape does not verify and that shape is feasible
    (the shapes are the free throttle's): an always-on E-sail (its radial thrust is at least half
    its thrust, so it cannot coast, and a start that is not one of its trajectories can leave
    IPOPT far from one), not the photon sail (it can feather to no thrust; its always-on
    spirals verify from infeasible shapes in 16-34 s). Measured 2026-12-25: the point-to-point
    spiral 1 -> 2 AU at 0.5 mm/s^2 always on, from its feasible 2-revolution shape the always-on
    direct stage ran 2000 iterations (40 s) unconverged and the cold fallback took the rest of
    the budget; the free throttle's stage from the same shape converges in 1.9 s (1403.18 d) and
    the homotopy verifies 1430.33 d in 10.3 s. From an infeasible shape the free throttle's
    stage is no better a start: Earth -> Mercury 2032-01-01 (E-sail 1 mm/s^2), 613 iterations
    unconverged, whose time kept the 5-revolution rival (665.52 d) from running (761.17 d);
    Earth -> Apophis 2034-01-07 (2 mm/s^2), a homotopy stalled at floor 0.875 until the budget,
    where the cold fallback verifies in 58 s."""
    return throttle.applies(problem) and isinstance(problem.sail, ESail)


class _StageLog:
    """What each direct stage of :meth:`Hybrid._shape_stages` gave and cost (the solution's
    ``info["bezier"]["direct_stages"]``): where a solve's time went, and whether the stages
    after the first answer (the rivals) found a better one."""

    def __init__(self, run):
        self.run, self.rows = run, []
        self.t, self.iterations = time.perf_counter(), run.iterations

    def add(self, kind: str, revs: int | None, sol: Solution | None) -> Solution | None:
        now = time.perf_counter()
        row = {"stage": kind, "revs": revs, "wall_time_s": now - self.t,
               "iterations": self.run.iterations - self.iterations}
        if sol is not None:
            row.update(converged=bool(sol.converged), verified=bool(sol.verified),
                       tf_days=float(sol.tf_days) if np.isfinite(sol.tf_days) else None,
                       revs_flown=_flown(sol))
        self.rows.append((row, sol))
        self.t, self.iterations = now, self.run.iterations
        return sol

    def entries(self, kept: Solution) -> list[dict]:
        return [{**row, "kept": sol is kept} for row, sol in self.rows]


def _flown(sol) -> float | None:
    """The revolutions a stage's answer flies (:attr:`Solution.sweep_revolutions`), if it has nodes."""
    try:
        revs = float(sol.sweep_revolutions)
    except (AttributeError, TypeError, ValueError, IndexError):
        return None
    return round(revs, 3) if math.isfinite(revs) else None


def _better(a: Solution, b: Solution) -> bool:
    """Order: :attr:`Solution.rank`."""
    return a.rank < b.rank


def _stopped_short(sol: Solution) -> bool:
    """The throttle homotopy stopped short of the always-on sail (:func:`throttle.solve`)."""
    return (not sol.converged) and sol.solver_status.startswith(throttle.STOPPED_SHORT)


__all__ = ["Hybrid", "bezier_skipped"]
