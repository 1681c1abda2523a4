"""The direct method: its constants and :class:`Direct`, which searches the revolution-count
candidates, solves from shapes, guesses, earlier solutions and NLP points, refines meshes that
do not verify and retries stalled solves with other barrier settings (:func:`_best_attempt`),
and turns the NLP's answer into a Solution (:func:`_to_solution`).

The NLP is :mod:`~esail.methods.direct.transcription`, its warm starts
:mod:`~esail.methods.direct.warmstart`, the IPOPT instances :mod:`~esail.methods.direct.solvers`.
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from ... import budget
from ...errors import InputError
from ...solution import Solution
from ...units import TU_DAYS, TU_S
from .. import guess as guesses
from .. import ipopt
from .solvers import _solver
from .transcription import NX, _ends, _layout, boundary_layout, lift, unlift, uses_lifted_controls
from .warmstart import _carried_values, _guess_from_shape, _guess_from_solution

MAX_SEGMENTS = 5000
BARRIER = {"mu_strategy": "adaptive", "mu_oracle": "loqo"}
"""IPOPT's barrier update in every direct solve unless ``ipopt_options`` say otherwise."""
RETRY_BARRIERS = (
    BARRIER,
    {"mu_strategy": "adaptive", "mu_oracle": "quality-function"},
    {"mu_strategy": "monotone", "mu_init": 1e-6},
)
"""Barrier settings a stalled continuation restart is retried with, in order (those equal to
the first attempt's are skipped); see :meth:`Direct.solve_from_solution`."""

OTHER_GUESSES_SHARE = 0.5
"""Once a guess has converged, the other guesses may run only until this share of the solve's
time budget is spent (none without a budget), so that the converged one's mesh refinement
still has time. Earth -> Didymos 2028-01-01, photon sail 0.5 mm/s^2: the 1-revolution guess
converged at 22 s (314 km miss on 34 segments), then the 3-revolution guess took the rest of
the 120 s (iterations of 5 s each under inertia corrections), and the converged flight was
returned unrefined and unverified."""

REFINE_IPOPT = {"mu_strategy": "monotone", "mu_init": 1e-4}
"""IPOPT's barrier for a refinement's re-solve (unless ``ipopt_options`` set one): it starts
from the coarser optimum interpolated onto the finer mesh, without multipliers, and with IPOPT's
ordinary initialisation. Earth -> Venus 2029-04-01, 30 -> 52 segments from the 435.28 d optimum
that missed by 143 km: the adaptive barrier, with or without the primal warm start, and the
monotone one with it (bound push 1e-9, zero multipliers) all left for an infeasible 303 d point
(323 to 570 iterations); this setting converges in 111 to 434.34 d, verified (5.1 km)."""

REFINE_STALL_ITER = 300
"""A refinement's re-solve not converged after this many iterations is retried from the same
guess with the next barrier of ``RETRY_BARRIERS`` (:meth:`Direct._solve_retrying`). Point to
point 1 -> 0.5 AU at 1 mm/s^2 (free throttle, ``max_days`` 3000): the 585.43 d optimum on 71
segments missed by 172 km; its re-solve on 132 segments with REFINE_IPOPT ran 1177 iterations
without converging (the case gave up at 120 s), with the adaptive (loqo) barrier it converges
in 78 and verifies (585.42 d, 4.2 km). Earth -> Venus 2029-04-01's REFINE_IPOPT re-solve,
which motivated that setting, takes 111."""


@dataclass
class Direct:
    """Direct transcription settings.

    ``segments``: number of control segments N (None: sized from the expected number of
    revolutions, ``segments_per_rev`` per revolution). ``degree``: Legendre-Gauss
    collocation points per segment (order 2 * degree).
    ``revs``: force a revolution count (None: try ``candidates`` guesses and keep the best).
    ``refinements``: how many times a converged solution that fails verification gets a finer,
    warm-started mesh (automatic meshes only). ``lifted``: use the lifted controls (kappa,
    kappa d) where they apply (:func:`uses_lifted_controls`). ``graph``: "sx" (fastest per
    iteration) or "mx" (fastest to build; see :func:`_symbolic`). ``tol``: IPOPT's tolerance; constraints are met to ``constr_tol`` (canonical units,
    1e-10 AU = 15 m).
    """

    segments: int | None = None
    segments_per_rev: int = 25
    min_segments: int = 30
    degree: int = 3
    revs: int | None = None
    candidates: int = 3
    refinements: int = 3
    max_iter: int = 2000
    tol: float = 1e-9
    constr_tol: float = 1e-10
    verbose: bool = False
    ipopt_options: dict = field(default_factory=dict)
    lifted: bool = True
    graph: str = "sx"

    name = "direct"

    def __post_init__(self):
        if self.segments is not None and not (isinstance(self.segments, int) and 4 <= self.segments <= MAX_SEGMENTS):
            raise InputError(f"segments (--segments) = {self.segments!r}: use a whole number from 4 to 5000.")
        if not (isinstance(self.degree, int) and 1 <= self.degree <= 9):
            raise InputError(f"degree={self.degree!r}: use 1 to 9 collocation points per segment.")
        if self.revs is not None and not (isinstance(self.revs, int) and 0 <= self.revs <= 50):
            raise InputError(f"revs (--revs) = {self.revs!r}: use a whole number from 0 to 50.")
        if not (isinstance(self.refinements, int) and self.refinements >= 0):
            raise InputError(f"refinements={self.refinements!r}: use a whole number >= 0 (0 turns mesh refinement off).")
        if self.graph not in ("sx", "mx"):
            raise InputError(f"graph={self.graph!r}: choose 'sx' (fastest per iteration) or 'mx' (fastest to build).")
        if not (isinstance(self.candidates, int) and self.candidates >= 1):
            raise InputError(f"candidates={self.candidates!r}: try at least one initial guess.")

    def to_dict(self) -> dict:
        return {"name": self.name, "segments": self.segments, "degree": self.degree, "transcription": "legendre-gauss collocation, sundman s",
                "revs": self.revs, "tol": self.tol, "constr_tol": self.constr_tol,
                "lifted_controls": self.lifted, "graph": self.graph}

    # ------------------------------------------------------------------ public
    def solve(self, problem) -> Solution:
        """Solve the problem from automatic guesses; return the best verified solution."""
        with budget.solving():
            return budget.settle(self._solve(problem))

    def _solve(self, problem) -> Solution:
        from .. import limits

        if limits.applies(problem):
            return limits.solve(self, self, problem)
        from .. import objective

        if objective.applies(problem):
            return objective.solve(self, self, problem)
        if self.revs is None and self.segments is None:
            from .. import continuation  # thrust-dominated far targets (docs/direct.md)

            if continuation.applies(problem):
                sol = continuation.solve(self, problem)
                if continuation.solved(sol, problem) or continuation.is_final(problem, sol):
                    return sol  # (is_final: the cold search below is no way round it there)
        return self.solve_guesses(problem)

    def solve_guesses(self, problem, max_iter: int | None = None) -> Solution:
        """The candidate search alone: the cubic guesses of a few revolution counts, the best
        refined until it verifies (:meth:`solve` without its continuation path). ``max_iter``:
        each guess's IPOPT iteration cap, when lower than the method's (a refinement keeps the
        method's)."""
        sail = problem.sail
        cands = guesses.candidates(problem, sail.ac, count=self.candidates)
        if self.revs is not None:
            cands = [c for c in cands if c.revs == self.revs] or [self._forced(problem, sail)]
        tried = []
        sols = []
        iter_cap = min(self.max_iter, max_iter or self.max_iter)
        run = budget.current()
        for i, cand in enumerate(cands):
            if sols and run.expired():
                break
            rival = any(s.converged for s in sols)
            if rival and run.past(OTHER_GUESSES_SHARE):
                break
            run.stage(f"direct: guess {i + 1} of {len(cands)} ({cand.revs} revolutions)")
            # Verification (a DOP853 re-integration) waits until a candidate could be kept.
            with run.share(OTHER_GUESSES_SHARE, "the other guesses") if rival else contextlib.nullcontext():
                sol = self.solve_from_shape(problem, cand, max_iter=iter_cap, verify=False)
            if i == 0 and sol.converged:
                # Neighbouring revolution counts are checked, not chased: a wrong count that
                # needs many times the iterations of the natural one is a far worse optimum.
                # (An iteration budget, not a time limit: results must not depend on the load.)
                iter_cap = min(iter_cap, max(60, 2 * sol.iterations))
            sols.append(sol)
        refined = []
        best = self._refine_best(problem, sols, refined)
        tried = [_summary(sol, revs=cand.revs, tf_guess_days=cand.T * TU_DAYS)
                 for cand, sol in zip(cands, sols)] + refined
        best.info["candidates"] = tried
        return best

    def _refine_best(self, problem, sols, tried):
        """Keep the shortest verified flight, refining the mesh of converged ones that miss.

        A converged coarse mesh may be too coarse to verify (the transcription error shows as a
        miss); its mesh is refined from the miss until it verifies. Candidates are taken
        shortest first and dropped once they cannot beat the best verified flight.
        """
        best = None
        outcomes = list(sols)
        for sol in sorted((s for s in sols if s.converged), key=lambda s: s.cost):
            if best is not None and sol.cost >= best.cost:
                break
            if sol.verification is None:
                sol.verify()
            if not sol.verified and self.segments is None and not budget.current().expired():
                sol = self.refine(problem, sol)
                tried.append(_summary(sol, revs=sol.info.get("revs"), refined=True))
                outcomes.append(sol)
            if sol.verified and (best is None or sol.cost < best.cost):
                best = sol
        if best is None:
            # None verified: the best of what was tried, refined meshes included (a refined
            # mesh that still misses is closer than the coarse one it came from).
            best = min(outcomes, key=lambda s: (0 if s.converged else 1, s.cost))
        if best.verification is None:
            best.verify()
        return best

    def refine(self, problem, sol: Solution) -> Solution:
        """Re-solve on finer meshes, warm-started, until the solution verifies or the budget ends.

        The segment count grows by the factor the miss implies for an order-2*degree method
        (at least 1.5, at most 4), up to ``refinements`` times.
        """
        from dataclasses import replace

        from ...verify import POSITION_TOLERANCE_KM, VELOCITY_TOLERANCE_M_S

        history = list(sol.info.get("mesh_refinements", []))
        run = budget.current()
        for _ in range(self.refinements):
            if run.expired():
                break
            v = sol.verification or {}
            vel = v.get("velocity_miss_m_s", math.inf)  # (None: a flyby, velocity free)
            ratio = max(v.get("position_miss_km", math.inf) / POSITION_TOLERANCE_KM,
                        0.0 if vel is None else vel / VELOCITY_TOLERANCE_M_S)
            factor = min(4.0, max(1.5, 1.3 * ratio ** (1.0 / (2 * self.degree))))
            n_new = int(math.ceil(len(sol.kappa) * factor))
            if n_new > MAX_SEGMENTS:
                break
            history.append(_summary(sol))
            run.stage(f"direct: mesh refinement to {n_new} segments")
            finer = replace(self, segments=n_new, ipopt_options={**REFINE_IPOPT, **self.ipopt_options})
            x_guess, u_guess, c_guess = _guess_from_solution(sol, n_new, self.degree)
            finer = finer._solve_retrying(problem, x_guess, u_guess, c_guess)
            finer.info.update({"revs": sol.info.get("revs"), "warm_start": "solution (finer mesh)"})
            if not finer.converged:
                history.append(_summary(finer))
                break
            sol = finer
            if sol.verified:
                break
        sol.info["mesh_refinements"] = history
        return sol

    def _solve_retrying(self, problem, x_guess, u_guess, c_guess, stall_iter: int = REFINE_STALL_ITER,
                        verify: bool = True) -> Solution:
        """:meth:`solve_from_guess` in attempts of at most ``stall_iter`` iterations: one that
        has not converged is retried from the same guess with the next barrier of
        ``RETRY_BARRIERS`` (those its own settings already are skipped), within ``max_iter`` in
        all; the best attempt (:attr:`Solution.rank`) is returned."""
        barrier_keys = ("mu_strategy", "mu_oracle", "mu_init")
        own = {k: v for k, v in self.ipopt_options.items() if k in barrier_keys}
        rest = {k: v for k, v in self.ipopt_options.items() if k not in barrier_keys}
        effective = {**BARRIER, **own}  # (solve_from_guess's default barrier under the own keys)
        settings = [None] + [b for b in RETRY_BARRIERS if not b.items() <= effective.items()]
        return _best_attempt(
            settings, own or "default", self.max_iter, stall_iter,
            lambda barrier: self if barrier is None else replace(self, ipopt_options={**rest, **barrier}),
            lambda method, n: method.solve_from_guess(problem, x_guess, u_guess, c_guess, max_iter=n,
                                                      verify=verify))

    def solve_shape_retrying(self, problem, shape, sweep: float, stall_iter: int, verify=True) -> Solution:
        """:meth:`solve_shape` with the stalled attempts retried under the other barriers
        (:meth:`_solve_retrying`): a cold start that stalls near its optimum under one barrier
        converges under another (the continuation's first circle, Earth -> Jupiter 2031-01-01 at
        2 mm/s^2 with up to 2 km/s of departure excess: 600 iterations unconverged with the
        adaptive barriers, 160 monotone, the same 421.1 d)."""
        n_seg = self.segments or self.segments_for(sweep)
        x_guess, u_guess, c_guess = _guess_from_shape(problem.sail, shape, n_seg, self.degree)
        return self._solve_retrying(problem, x_guess, u_guess, c_guess, stall_iter=stall_iter,
                                    verify=verify)

    def _forced(self, problem, sail):
        r0, v0 = problem.departure_state()
        rf, vf = problem.arrival_state(0.0)
        T = problem.tf_fixed or guesses.flight_time_estimate(r0, v0, rf, vf, sail.ac)
        rf, _ = problem.arrival_state(T)
        ph = guesses._phase(math.atan2(r0[1], r0[0]), math.atan2(rf[1], rf[0]))
        return guesses.Candidate(T, ph + guesses.TWO_PI * self.revs, self.revs)

    def solve_from_shape(self, problem, cand, max_iter=None, extra_options=None, verify=True) -> Solution:
        """One NLP solve from the cubic-shape guess of a (T, sweep) candidate."""
        r0, v0 = problem.departure_state()
        rf, vf = problem.arrival_state(cand.T)
        shape = guesses.cubic_shape(r0, v0, rf, vf, cand.T, cand.sweep)
        sol = self.solve_shape(problem, shape, cand.sweep, max_iter=max_iter,
                               extra_options=extra_options, verify=verify)
        sol.info.update({"revs": cand.revs, "tf_guess_days": cand.T * TU_DAYS})
        return sol

    def solve_shape(self, problem, shape, sweep: float, max_iter=None, extra_options=None,
                    verify=True, values=None) -> Solution:
        """One NLP solve warm-started from any shape.

        ``shape`` needs ``T`` (flight time, TU) and ``cartesian(tau) -> (r, v, a)`` with
        tau = t / T in [0, 1] and r, v, a in canonical units (ECLIPJ2000), as
        :class:`esail.methods.guess.CubicShape` and the Bezier shapes provide; ``sweep`` is its
        unwrapped azimuth change (rad), which sizes the mesh. ``values``: the boundaries'
        values the shape comes to (as ``info["boundaries"]``), which start their variables.
        """
        n_seg = self.segments or self.segments_for(sweep)
        x_guess, u_guess, c_guess = _guess_from_shape(problem.sail, shape, n_seg, self.degree)
        return self.solve_from_guess(problem, x_guess, u_guess, c_guess, max_iter=max_iter,
                                     extra_options=extra_options, verify=verify, values=values)

    def segments_for(self, sweep: float) -> int:
        """Mesh size for an azimuth sweep (rad): ``segments_per_rev`` per revolution."""
        return max(self.min_segments, int(math.ceil(self.segments_per_rev * sweep / guesses.TWO_PI)))

    def solve_from_solution(self, problem, previous: Solution, max_iter=None,
                            stall_iter: int | None = None) -> Solution:
        """Continuation: warm-start from an earlier solution (e.g. a neighbouring launch date).

        When ``previous`` is a direct solution of the same NLP structure (same mesh and
        collocation degree, departure fixed or free alike), IPOPT restarts from its exact final
        point, multipliers included (Earth -> Mars, ten dates 5 days apart: 19 iterations a
        date instead of 67). Otherwise its node states and controls are interpolated onto this
        method's mesh in the Sundman variable s, and the departure and arrival are re-imposed
        by the NLP.

        ``stall_iter``: give each attempt at most this many iterations; one that has not
        converged by then is retried from the same start with the next barrier setting of
        ``RETRY_BARRIERS``, within ``max_iter`` in all, and the best attempt
        (:attr:`Solution.rank`) is returned. A restart can stall for hundreds of iterations
        under Hessian regularisation with one barrier setting and converge in tens with
        another: Earth -> Mars 2028-09-04 from 2028-08-30, 365 iterations with the hybrid's
        monotone barrier, 30 with the adaptive one; 2030-12-21 from 2030-12-16, 400 without
        converging, then 18.
        """
        iter_cap = max_iter or self.max_iter
        if stall_iter is None or stall_iter >= iter_cap:
            return self._solve_from_solution(problem, previous, iter_cap)
        own = {**BARRIER, **{k: v for k, v in self.ipopt_options.items()
                                       if k in ("mu_strategy", "mu_oracle", "mu_init")}}
        settings = [{}] + [b for b in RETRY_BARRIERS if not b.items() <= own.items()]
        return _best_attempt(
            settings, "own", iter_cap, stall_iter,
            lambda barrier: replace(self, ipopt_options={**self.ipopt_options, **barrier}) if barrier else self,
            lambda method, n: method._solve_from_solution(problem, previous, n))

    def _solve_from_solution(self, problem, previous: Solution, max_iter) -> Solution:
        # A primal warm start: start IPOPT close to the guess rather than pushed inside the bounds.
        warm = {"warm_start_init_point": "yes", "warm_start_bound_push": 1e-9,
                "warm_start_mult_bound_push": 1e-9}
        point = previous.nlp_point
        n_seg = self.segments or len(previous.kappa)
        if (point is not None and point.get("segments") == n_seg and point.get("degree") == self.degree
                and point.get("free_departure") == (problem.depart_offset_bounds is not None)
                and point.get("lifted_controls") == uses_lifted_controls(problem, self.lifted)
                and (_layout(point.get("boundary_layout"), point.get("free_departure"))
                     == _layout(boundary_layout(problem)))):
            sol = self.solve_from_point(problem, point, max_iter=max_iter, extra_options=warm,
                                        values=_carried_values(previous, problem))
            sol.info.update({"revs": previous.info.get("revs"), "warm_start": "solution (exact point)"})
            return sol
        x_guess, u_guess, c_guess = _guess_from_solution(previous, self.segments, self.degree)
        sol = self.solve_from_guess(problem, x_guess, u_guess, c_guess, max_iter=max_iter,
                                    extra_options=warm, values=_carried_values(previous, problem))
        sol.info.update({"revs": previous.info.get("revs"), "warm_start": "solution"})
        return sol

    def solve_from_point(self, problem, point: dict, max_iter=None, extra_options=None,
                         values=None) -> Solution:
        """Solve from an NLP point (``Solution.nlp_point``) of the same structure. ``values``:
        the point's solved boundary values (``info["boundaries"]``), which start the
        boundaries' variables as this problem counts them (a stage's arrival shift is counted
        from its own ``shift_tu``); without them the point's own variables are taken as they are."""
        n_pts = point["segments"] * (self.degree + 1) + 1
        x = np.asarray(point["x"], dtype=float)
        states = x[: NX * n_pts].reshape((n_pts, NX))
        controls = x[NX * n_pts: NX * n_pts + 4 * point["segments"]].reshape((-1, 4))
        n_own = NX * n_pts + 4 * point["segments"] + 1 + (1 if point["free_departure"] else 0)
        return self.solve_from_guess(problem, states, controls, float(x[NX * n_pts + 4 * point["segments"]]),
                                     max_iter=max_iter, extra_options=extra_options,
                                     multipliers=(point["lam_x"], point["lam_g"]), nlp_controls=True,
                                     departure_shift=((point["departure_et"] - problem.et0) / TU_S
                                                      if point["free_departure"] else 0.0),
                                     boundary_guess=None if values else x[n_own:], values=values)

    def solve_from_guess(self, problem, x_guess, u_guess, c_guess, max_iter=None,
                         extra_options=None, verify=True, multipliers=None,
                         departure_shift=0.0, nlp_controls=False, values=None,
                         boundary_guess=None) -> Solution:
        """Solve from mesh-point states (N (degree+1) + 1, 7), controls (N, 4) = (kappa, d), the
        Sundman constant and (optionally) IPOPT's multipliers (lam_x, lam_g) and, with a free
        departure, the departure shift (TU). ``nlp_controls``: the controls are already in the
        NLP's own (lifted) form, as in a ``Solution.nlp_point``. The boundaries' variables
        start from ``boundary_guess`` (the NLP's own values, as in a point) or from their
        guesses given a solution's recorded ``values`` (``info["boundaries"]``), or their
        defaults."""
        t_build = time.perf_counter()
        n_seg = u_guess.shape[0]
        opts = ipopt.options(max_iter=max_iter or self.max_iter, tol=self.tol, constr_tol=self.constr_tol,
                             verbose=self.verbose, barrier=BARRIER,
                             extra={**(extra_options or {}), **self.ipopt_options})
        solver, monitor, nlp = _solver(problem, n_seg, self.degree, opts, self.lifted, self.graph)
        u0 = u_guess if nlp_controls else lift(problem, u_guess, self.lifted)
        w0 = np.concatenate([x_guess.T.ravel(order="F"), u0.T.ravel(order="F"), [c_guess]])
        free_departure = problem.depart_offset_bounds is not None
        if free_departure:
            w0 = np.append(w0, departure_shift)
        ends = _ends(problem)
        n_own = w0.size
        if boundary_guess is None:
            w0 = np.concatenate([w0, *[end.variable_guess(values.get(end.side) if values else None)
                                       for end in ends]])
        else:
            w0 = np.concatenate([w0, boundary_guess])
        # (Multipliers of another constraint layout are dropped: an orbit arrival's epoch-limit row.)
        start = ({} if multipliers is None or np.size(multipliers[1]) != np.size(nlp["lbg"])
                 else {"lam_x0": multipliers[0], "lam_g0": multipliers[1]})
        build_s = time.perf_counter() - t_build
        t_solve = time.perf_counter()
        res = budget.call_solver(solver, monitor, nlp, x0=w0, p=nlp["p"], lbx=nlp["lbx"], ubx=nlp["ubx"],
                                 lbg=nlp["lbg"], ubg=nlp["ubg"], **start)
        solve_s = time.perf_counter() - t_solve
        stats = budget.solver_stats(solver, res)
        w = np.asarray(res["x"]).ravel()
        n_pts = nlp["n_pts"]
        W = w[: NX * n_pts].reshape((n_pts, NX))
        X = W[:: self.degree + 1]  # the segment boundaries
        U = unlift(problem, w[NX * n_pts: NX * n_pts + 4 * n_seg].reshape((n_seg, 4)), self.lifted)
        c_opt = float(w[NX * n_pts + 4 * n_seg])
        # What the boundaries' variables came to (the departure excess, the arrival phase, the
        # arrival excess), recorded for the verification and the reader.
        boundaries, at = {}, n_own
        t_dep_et = problem.et0 + (float(w[n_own - 1]) * TU_S if free_departure else 0.0)
        for end in ends:
            z = w[at: at + end.variables]
            at += end.variables
            boundaries[end.side] = (end.values(z, W[-1, :6], t_dep_et + W[-1, 6] * TU_S)
                                    if end.side == "arrival" else end.values(z))
        if "departure" not in boundaries:
            boundaries["departure"] = problem.departure_boundary.values(np.zeros(0))
        if free_departure:
            # The answer is a fixed-departure problem at the optimised epoch, verified as such.
            et_opt = problem.et0 + float(w[n_own - 1]) * TU_S
            problem = problem.at_departure(et_opt)
        sol = _to_solution(problem, self, X, U, stats, build_s, solve_s)
        sol.info["boundaries"] = boundaries
        sol.nlp_point = {"segments": n_seg, "degree": self.degree, "free_departure": free_departure,
                         "lifted_controls": uses_lifted_controls(problem, self.lifted),
                         "departure_et": et_opt if free_departure else problem.et0, "x": w, "lam_x": np.asarray(res["lam_x"]).ravel(),
                         "lam_g": np.asarray(res["lam_g"]).ravel()}
        sol.nlp_point["boundary_layout"] = boundary_layout(problem)
        if free_departure:
            sol.info["departure_et"] = et_opt
            sol.info["departure_shift_days"] = float(w[n_own - 1]) * TU_DAYS
        sol.info["sundman_c"] = c_opt
        # The guess's node path (AU, TU) is kept so figures can show where the solve started.
        x_guess_nodes = x_guess[:: self.degree + 1]
        sol.info["initial_guess"] = {"t_tu": x_guess_nodes[:, 6].tolist(),
                                     "r_au": x_guess_nodes[:, :3].tolist()}
        sol.info["segments"] = n_seg
        if verify:
            sol.verify()
        return sol


def _summary(sol: Solution, **extra) -> dict:
    v = sol.verification or {}
    return {**extra, "segments": len(sol.kappa), "converged": sol.converged, "tf_days": sol.tf_days,
            "verified": sol.verified if sol.verification is not None else None, "iterations": sol.iterations, "solve_time_s": sol.solve_time_s,
            "position_miss_km": v.get("position_miss_km"), "velocity_miss_m_s": v.get("velocity_miss_m_s")}


def _to_solution(problem, method, X, U, stats, build_s, solve_s) -> Solution:
    sail = problem.sail
    n_seg = U.shape[0]
    kappa = np.zeros(n_seg)
    pitch = np.zeros(n_seg)
    clock = np.zeros(n_seg)
    for k in range(n_seg):
        rn = float(np.linalg.norm(X[k, :3]))
        a = sail.accel_rtn(U[k, 0], U[k, 1:], rn)
        kappa[k], pitch[k], clock[k] = sail.controls_from_accel(a, rn)
    status = budget.stopped_status(str(stats.get("return_status", "unknown")))
    return Solution(
        problem=problem,
        method=method.to_dict(),
        converged=bool(stats.get("success", False)),
        solver_status=status,
        iterations=int(stats.get("iter_count", -1)),
        t_nodes=X[:, 6].copy(),
        x_nodes=X[:, :6].copy(),
        kappa=kappa, pitch=pitch, clock=clock,
        build_time_s=build_s, solve_time_s=solve_s,
        kappa_raw=U[:, 0].copy(), d_raw=U[:, 1:].copy(),
    )


def _best_attempt(settings, own_label, iter_cap: int, stall_iter: int, method_for, attempt) -> Solution:
    """Attempts of at most ``stall_iter`` iterations, one per barrier setting (``method_for``
    makes the method, ``attempt(method, max_iter)`` solves), within ``iter_cap`` in all, until
    one converges or the budget is spent; the best (:attr:`Solution.rank`), which records the
    attempts in ``info["restarts"]`` and their total iterations (the solve's cost)."""
    best, spent, tried = None, 0, []
    run = budget.current()
    for barrier in settings:
        if spent >= iter_cap or (best is not None and run.expired()):
            break
        sol = attempt(method_for(barrier), min(stall_iter, iter_cap - spent))
        spent += max(sol.iterations, 0)
        tried.append({"barrier": barrier or own_label, "iterations": sol.iterations,
                      "converged": sol.converged})
        if best is None or sol.rank < best.rank:
            best = sol
        if sol.converged:
            break
    if len(tried) > 1:
        best.info["restarts"] = tried
        best.iterations = spent
    return best
