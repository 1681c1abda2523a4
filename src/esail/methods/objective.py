"""The largest arrival speed (``objective="max-vinf"``, a kinetic impactor) by continuation from
the minimum-time flyby: solve the same flyby in minimum time first (its flight-time bound and
excess bounds kept), then the max-vinf NLP warm-started from that feasible answer, and the
direct method's own guesses where that fails or ends inside the flight-time bound.

Why (measured 2026-12-22, Earth -> Venus 2028-01-01, E-sail 1 mm/s^2 always on, at most 450
days): the direct method's cold guesses ran 2000, 2000 and 1869 iterations without a feasible
point (65 s, "Maximum_Iterations_Exceeded"); the max-vinf NLP has no flight-time pull towards
any one family, so from a cubic guess IPOPT wanders between them. A flyby in minimum time is
what the hybrid solves quickly (the Bezier stage poses it), and if none exists within the bound
there is no impactor trajectory either. The largest arrival speed has many local optima;
where the warm answer ends inside the flight-time bound the direct method's guesses run too
(AT_BOUND).
"""

from __future__ import annotations

from .. import budget

MIN_TIME_SHARE = 0.4
"""Share of the time budget the minimum-time flyby may use (none without a budget)."""

AT_BOUND = 0.99
"""A verified warm answer whose flight time reaches this fraction of the flight-time bound is
the answer; one that ends inside the bound is a local optimum the direct method's own guesses
may beat (the better verified one is kept). Measured 2026-12-22 (cold guesses alone -> warm
start alone): Earth -> Mars 2029-02-01 within 650 d, 13.19 km/s at 650 d -> 12.63 km/s at 468
d; Venus 2029-06-01 within 450 d, 14.22 km/s at 354 d -> 14.15 km/s at 352 d; Didymos
2031-01-01 within 700 d, 33.21 km/s at the bound both ways."""

GUESS_MAX_ITER = 400
"""Once the warm answer verified, the direct method's own guesses are rivals to it: each runs
at most this many IPOPT iterations (their mesh refinement its own). The guesses that gave the
better answers (2026-12-25: Earth -> Mars 2029-02-01 within 650 d, 13.19 km/s against the warm
12.63; Venus 2029-06-01 within 450 d) converged in 70 to 233 iterations; on Earth -> Venus
2028-03-15 (E-sail 1 mm/s^2 always on, within 450 d) the three guesses ran 100 s, to the
110 s budget, after a verified warm answer in 7 s, and changed nothing."""

WARM_STALL_ITER = 300
"""Iterations per barrier setting of the warm start from the minimum-time flyby
(:meth:`esail.methods.direct.Direct.solve_from_solution`'s ``stall_iter``)."""


def applies(problem) -> bool:
    return getattr(problem.arrival_boundary, "objective_kind", "min-time") == "max-vinf"


def min_time_view(problem):
    """``problem`` with its arrival's objective the leg's minimum flight time."""
    return problem.with_objective("min-time")


def solve(min_time_method, direct, problem, cold=None):
    """``problem`` (max-vinf) from ``min_time_method``'s minimum-time flyby of it; ``direct``
    (a :class:`esail.methods.direct.Direct`) solves the max-vinf NLP from it, ``cold`` (default
    ``direct``) from its own guesses if that fails."""
    run = budget.current()
    run.stage("max-vinf: the minimum-time flyby first")
    with run.share(MIN_TIME_SHARE, "the minimum-time flyby"):
        fast = min_time_method.solve(min_time_view(problem))
    tried = [{"stage": "minimum-time flyby", "converged": fast.converged, "verified": fast.verified,
              "tf_days": fast.tf_days}]
    best = None
    if fast.converged and not run.expired():
        run.stage("max-vinf: from the minimum-time flyby")
        warm = direct.solve_from_solution(problem, fast, stall_iter=WARM_STALL_ITER)
        if warm.converged and not warm.verified and direct.segments is None:
            warm = direct.refine(problem, warm)
        tried.append({"stage": "from the minimum-time flyby", "converged": warm.converged,
                      "verified": warm.verified, "tf_days": warm.tf_days, "iterations": warm.iterations})
        best = warm
        if warm.verified and warm.converged and warm.tf >= AT_BOUND * problem.tf_bounds[1]:
            return _done(warm, tried)
    if run.expired() and best is not None:
        return _done(best, tried)
    run.stage("max-vinf: the direct method's own guesses")
    rivals = best is not None and best.verified  # (the guesses only rival a verified answer)
    other = (cold or direct).solve_guesses(problem, max_iter=GUESS_MAX_ITER if rivals else None)
    tried.append({"stage": "the direct method's guesses", "converged": other.converged,
                  "verified": other.verified, "tf_days": other.tf_days})
    if best is None or other.rank < best.rank:
        best = other
    return _done(best, tried)


def _done(sol, tried):
    sol.info["objective_continuation"] = tried
    return sol


__all__ = ["applies", "solve", "min_time_view", "MIN_TIME_SHARE"]
