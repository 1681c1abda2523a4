"""The Bezier method: its settings and constants, what it cannot pose (:func:`unsupported`),
one solve's outcome (:class:`ShapeResult`) and :class:`Bezier`, which picks the revolution
count, fits and optimises each candidate's shape, refines its check points and reports the
best shape as a verified Solution.

The basis is :mod:`~esail.methods.bezier.basis`, the NLP :mod:`~esail.methods.bezier.nlp`,
the measurements off the check points :mod:`~esail.methods.bezier.feasibility`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ... import budget
from ...errors import InputError
from ...solution import Solution
from ...units import TU_DAYS
from .. import guess as guesses
from .. import ipopt
from .basis import BezierShape, _cubic_points, boundary_points, fit_control_points
from .feasibility import (_excess_function, _required_on, _worst_points, distances,
                          feasibility_summary, path_excess, shape_boundaries, shape_solution)
from .nlp import _build, _initial_point, _mean_motion, _required_function, _start_state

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
KEEP_FEASIBLE = 1e-8
"""A Bezier solve that ends unconverged (the iteration cap, restoration failure, a point of
local infeasibility) returns instead the shortest iterate on its path whose constraint
violation (canonical units: the S constraints at the check points, the boundary rows) was at
most this, if any: the shape is a warm start, and a feasible one ranks (and is refined) as
converged. Measured on the spiral 1 -> 0.5 AU (photon sail 1 mm/s^2, always on, 3000-day
bound): each of its four guesses passed below 3e-9 (three below 3e-12) and ended at the cap
at 0.8 to 17; of 23 guesses of six asteroid cases the one that went below it converged there
and the others never came below 0.04 (unchanged; docs/bezier.md)."""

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


SHORTER_GUESS_FULL_CAP = True
"""A later guess whose flight time is below the shortest feasible shape found so far gets the
full iteration cap (``max_iter``), not twice the first solve's: it is the one that may lead to
a shorter family. Earth -> Mars 2028-05-20 (E-sail 1 mm/s^2): the 0-revolution shape is
feasible at 1090 d after 63 iterations; the (762 d, 1 revolution) guess, capped at 126, had run
off to 3572 d, and with the full cap converges to a feasible 773 d shape after 427 (2.8 s),
from which the direct stage verifies 753.86 d where the hybrid gave 1057.90 d."""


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
            shortest = min((r.shape.T for r in results if r.feasible), default=None)
            below = shortest * (1.0 + OUTRUN_MARGIN) if shortest is not None else None
            # A guess that flies faster than the shortest feasible shape so far may lead to a
            # shorter family: chased with the full cap (SHORTER_GUESS_FULL_CAP), not checked.
            shorter = shortest is not None and cand.T < shortest
            cap = self.max_iter if shorter and SHORTER_GUESS_FULL_CAP else iter_cap
            res = self.solve_candidate(problem, cand, max_iter=cap, refine_below=below)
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
        dense grid), or None without limits (:func:`~.feasibility.path_excess`)."""
        return path_excess(problem.path_limits, shape, k or DENSE_FACTOR * self.check_points + 1)

    def _feasibility_dict(self, problem, shape, dist, enforced, rounds, path=None) -> dict:
        """:func:`~.feasibility.feasibility_summary` with this method's check points (or the
        ``enforced`` count) and tolerance."""
        return feasibility_summary(problem.sail, shape, dist,
                                   self.check_points if enforced is None else int(enforced),
                                   self.feasibility_tol, rounds, path,
                                   self._problem_cache(problem)["required"])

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
        res = budget.call_solver(solver, monitor, nlp, keep_feasible=KEEP_FEASIBLE, **args)
        solve_s, cpu_s = time.perf_counter() - t_solve, time.process_time() - c_solve
        stats = budget.solver_stats(solver, res)
        success = bool(stats.get("success", False))
        status = budget.stopped_status(str(stats.get("return_status", "unknown")))
        if not success and monitor.best is not None:
            # The path passed through a feasible shape and left it: that shape, not the end.
            res, success = monitor.best, True
            status = (f"{status}; kept the feasible iterate of iteration {monitor.best_iteration} "
                      f"(constraint violation {monitor.best_violation:.1e}), not a KKT point")
        return {"x": np.asarray(res["x"]).ravel(), "lam_x": np.asarray(res["lam_x"]).ravel(),
                "lam_g": np.asarray(res["lam_g"]).ravel(), "solve_s": solve_s, "cpu_s": cpu_s,
                "success": success, "status": status,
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
        cache = self._problem_cache(problem)
        excess = cache.get("excess")
        if excess is None:
            excess = cache["excess"] = _excess_function(problem.sail) or False
        return distances(problem.sail, shape, k or DENSE_FACTOR * self.check_points + 1,
                         cache["required"], excess)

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


def _forced(problem, revs: int) -> guesses.Candidate:
    """A candidate with a forced revolution count at the flight-time estimate (as Direct does)."""
    from ..direct import Direct

    return Direct(revs=revs)._forced(problem, problem.sail)
