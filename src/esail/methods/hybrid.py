"""The Bezier -> direct hybrid: an instant shape-based answer, then the direct method from it.

The Bezier method (:mod:`esail.methods.bezier`) picks the revolution count and gives a
feasible-or-nearly shape in a fraction of the direct method's time; the direct method
(:mod:`esail.methods.direct`) then starts from that shape's states, projected implied
controls and flight time (:meth:`Direct.solve_shape`) and solves the true problem, which
the independent verification accepts or not like any direct solution. If the warm start
fails to verify, the direct method's own cold candidate search runs as a fallback, so the
hybrid is never less robust than the direct method alone, only (when it helps) faster.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

from ..solution import Solution
from ..units import TU_DAYS
from .bezier import DEFAULT_DEGREE, Bezier
from .direct import Direct


WARM_START_IPOPT = {"mu_strategy": "monotone", "mu_init": 1e-4}
"""IPOPT settings for the direct stage. The default adaptive barrier update starts from
mu ~ 30 at this near-optimal point and walks away from it first (Earth -> Mars: 140
iterations from the Bezier shape against 41 from the cubic guess); a monotone barrier from
1e-4 keeps the warm start (26 iterations). Only the warm start uses them: the fallback's
cold search runs with the direct method's own defaults."""


HYBRID_CHECK_POINTS = 50
"""Check points of the Bezier stage: its shape is only a warm start (the direct stage enforces
the attainable set on its own mesh), and IPOPT's cost grows with the number of constraint rows
(Earth -> Mars, n = 12: 43 iterations and 0.2 CPU-s at m = 50 against 69 and 1.0 at m = 150,
for flight times 0.01 d apart)."""


@dataclass
class Hybrid:
    """Bezier first (``degree``, ``check_points``, ``revs``), then :class:`Direct`
    (``segments``: its mesh, None to size it from the Bezier shape's sweep).

    ``bezier`` / ``direct``: full settings objects, when given, override the shortcuts.
    ``fallback``: run the direct method's cold search when the warm start does not verify.
    """

    degree: int = DEFAULT_DEGREE
    check_points: int = HYBRID_CHECK_POINTS
    revs: int | None = None
    segments: int | None = None
    verbose: bool = False
    fallback: bool = True
    bezier: Bezier | None = None
    direct: Direct | None = None

    name = "hybrid"

    def __post_init__(self):
        if self.bezier is None:
            self.bezier = Bezier(degree=self.degree, check_points=self.check_points, revs=self.revs,
                                 verbose=self.verbose)
        if self.direct is None:
            self.direct = Direct(segments=self.segments, revs=self.revs, verbose=self.verbose,
                                 ipopt_options=dict(WARM_START_IPOPT))

    def to_dict(self) -> dict:
        return {"name": self.name, "bezier": self.bezier.to_dict(), "direct": self.direct.to_dict(),
                "fallback": self.fallback}

    def solve(self, problem) -> Solution:
        t0 = time.perf_counter()
        from . import continuation

        if self.revs is None and self.direct.segments is None and continuation.applies(problem):
            # A thrust-dominated far target: no Bezier shape is a usable warm start there
            # (Earth -> Jupiter's is infeasible and the direct stage from it does not converge);
            # the direct method's phase-free continuation is the path (docs/direct.md).
            own = {k: v for k, v in self.direct.ipopt_options.items() if k not in WARM_START_IPOPT}
            sol = dataclasses.replace(self.direct, ipopt_options=own).solve(problem)
            sol.method = self.to_dict()
            sol.info["bezier"] = None
            sol.info["wall_time_s"] = time.perf_counter() - t0
            return sol
        shape_problem = _free_throttle(problem)
        results = self.bezier.solve_shapes(shape_problem)
        best = self.bezier.best(results)
        bez_build = self.bezier._nlp(shape_problem)["build_s"]
        bez_solve = sum(r.solve_time_s for r in results)
        bez_wall = time.perf_counter() - t0
        stage = {
            "tf_days": best.shape.T * TU_DAYS, "revs": best.revs, "converged": best.converged,
            "feasible": best.feasible, "max_violation": best.feasibility["max_violation"],
            "iterations": sum(r.iterations for r in results), "build_time_s": bez_build,
            "solve_time_s": bez_solve, "wall_time_s": bez_wall,
            "relaxed_throttle": shape_problem is not problem,
            "candidates": [{"revs": r.revs, "tf_days": r.shape.T * TU_DAYS, "feasible": r.feasible,
                            "iterations": r.iterations} for r in results],
        }
        sol = self.direct.solve_shape(problem, best.shape, best.shape.sweep)
        sol.info.update({"revs": best.revs, "warm_start": "bezier"})
        if sol.converged and not sol.verified and self.direct.segments is None:
            sol = self.direct.refine(problem, sol)  # a mesh too coarse for the transcription error
            sol.info["warm_start"] = "bezier"
        if not sol.verified and self.fallback:
            own = {k: v for k, v in self.direct.ipopt_options.items() if k not in WARM_START_IPOPT}
            cold = dataclasses.replace(self.direct, ipopt_options=own).solve(problem)
            cold.info["warm_start"] = "none (fallback: the Bezier warm start did not verify)"
            cold.info["warm_attempt"] = {"converged": sol.converged, "verified": sol.verified,
                                         "tf_days": sol.tf_days, "iterations": sol.iterations,
                                         "status": sol.solver_status}
            if _better(cold, sol):
                sol = cold
        sol.method = self.to_dict()
        sol.info["bezier"] = stage
        sol.build_time_s += bez_build
        sol.solve_time_s += bez_solve
        sol.info["wall_time_s"] = time.perf_counter() - t0
        return sol


def _better(a: Solution, b: Solution) -> bool:
    """Order: verified before converged before failed; then the shorter flight."""
    rank = lambda s: (0 if s.verified else 1 if s.converged else 2, s.tf)  # noqa: E731
    return rank(a) < rank(b)


def _free_throttle(problem):
    """The problem itself, or for an always-on sail a copy with a free throttle (same cap):
    a Bezier shape can only be a warm start there, and the direct stage restores the mode."""
    if problem.sail.throttle != "on":
        return problem
    return dataclasses.replace(problem, sail=dataclasses.replace(problem.sail, throttle="free"))


__all__ = ["Hybrid"]
