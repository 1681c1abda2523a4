"""Throttle homotopy: an always-on sail's rendezvous reached from the free-throttle optimum.

Why (measured 2026-12-15, Earth -> Psyche 2028-01-01, E-sail 2 mm/s^2 always on): every start
the hybrid had (the free-throttle Bezier shape, the phase-free continuation run on the
always-on problem, the cubic guesses) ended in ``Infeasible_Problem_Detected`` or 2000
iterations, 99 s in all. The free-throttle problem itself verifies in 12 s (1299 d, mean
throttle 0.41), and from its optimum a floor on the throttle, kappa >= f, raised in steps, stays
a sequence of small corrections: f = 0.1, 0.2, 0.3, 0.4 converge in 16-35 iterations each
(1300, 1302, 1313, 1384 d), while 0.5 does not (900 iterations). The flight time's climb
towards the floor where the family ends is the measured evidence that the always-on
rendezvous is out of reach there: an always-on E-sail's radial thrust is at least half its
full thrust (MODEL.md section 3), and at 2 mm/s^2 that floor is the 1 mm/s^2 sail's full
thrust, so the stronger sail cannot fly the weaker one's always-on trajectory (Psyche, Vesta,
Lutetia and Pallas verify always on at 0.5 and 1 mm/s^2 in the grid).

The stages solve views of the problem whose sail is the user's with a throttle floor
(:func:`floored`); the last stage (f = 1) is the user's always-on problem itself.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from .. import _math as m
from .. import budget
from ..sail import ESail, PhotonSail

FIRST_STEP = 0.25
"""The first floor and step. Psyche (above) takes 0.1-steps in 16-35 iterations each."""

MIN_STEP = 1.0 / 16.0
"""A failed step is halved down to this size; a floor not reached then ends the homotopy."""

MAX_FAILURES = 2
"""Failed stages allowed in all: each costs up to STAGE_MAX_ITER iterations (Psyche's floor
0.5 ran 900 without converging, 28 s), and a failure repeated at a smaller step is the
family's end, not a bad step."""

STAGE_MAX_ITER = 400
STAGE_STALL_ITER = 200
"""A stage not converged after STAGE_STALL_ITER iterations is retried with the next barrier
setting (:meth:`Direct.solve_from_solution`), within STAGE_MAX_ITER in all. The converged
stages measured took at most 35 iterations."""


STOPPED_SHORT = "no feasible always-on trajectory found"
"""How the status of a homotopy that stopped short of floor 1 begins (the CLI prints such a
status as the reason). Not a proof: the hybrid then runs the direct method's own guesses
within a share of the budget and keeps this answer unless they verify
(``hybrid.STOPPED_SHORT_SHARE``: they solved Earth -> Dionysus 2032, not Psyche, Lutetia,
Vesta or Pallas at 2 mm/s^2)."""


@dataclass(frozen=True)
class _FlooredESail(ESail):
    """The E-sail with kappa in [floor, 1] and |d| in [floor, 1]: floor 0 is the free throttle
    (unlifted form), floor 1 the always-on sail. Its NLP graph is the same for every floor (only
    the bounds move), so one IPOPT instance serves every stage."""

    floor: float = 0.0

    @property
    def kappa_bounds(self):
        return (self.floor, 1.0)

    @property
    def lifted(self) -> bool:
        return False  # the lifted cone |w| <= kappa has no |d| floor

    def nlp_constraints(self, kappa, d):
        free = super().nlp_constraints(kappa, d)
        return [(m.dot(d, d), self.floor ** 2, 1.0), *free[1:]]

    def to_dict(self) -> dict:
        return {**super().to_dict(), "throttle_floor": "homotopy"}


@dataclass(frozen=True)
class _FlooredPhoton(PhotonSail):
    """The photon sail with kappa in [floor, 1] (its direction constraint is the same in both
    throttle modes)."""

    floor: float = 0.0

    @property
    def kappa_bounds(self):
        return (self.floor, 1.0)

    def to_dict(self) -> dict:
        return {**super().to_dict(), "throttle_floor": "homotopy"}


def applies(problem) -> bool:
    """Whether the problem's sail is always on (the homotopy's target) and of a known kind."""
    return problem.sail.throttle == "on" and isinstance(problem.sail, (ESail, PhotonSail))


def free_throttle(problem):
    """The problem with the sail's throttle free (same sail otherwise)."""
    if problem.sail.throttle != "on":
        return problem
    return dataclasses.replace(problem, sail=dataclasses.replace(problem.sail, throttle="free"))


def floored(problem, floor: float):
    """A view of an always-on ``problem`` whose throttle is kept in [floor, 1]; the problem
    itself at floor 1."""
    if floor >= 1.0:
        return problem
    sail = problem.sail
    cls = _FlooredESail if isinstance(sail, ESail) else _FlooredPhoton
    view = cls(ac_mm_s2=sail.ac_mm_s2, throttle="free", alpha_max_deg=sail.alpha_max_deg, floor=floor)
    return dataclasses.replace(problem, sail=view)


def solve(direct, problem, free_sol):
    """Raise the throttle floor from ``free_sol`` (a converged free-throttle solution) to the
    always-on ``problem``; return the always-on solution (converged or not) with
    ``info["throttle_homotopy"]`` (floor, converged, iterations, tf_days per stage). When the
    floors stop short of 1, its ``solver_status`` says so and gives the highest floor reached."""
    stage_method = dataclasses.replace(direct, max_iter=min(direct.max_iter, STAGE_MAX_ITER))
    run = budget.current()
    stages, prev, reached, step, failures = [], free_sol, 0.0, FIRST_STEP, 0
    last = None
    while reached < 1.0 and not run.expired():
        floor = min(1.0, reached + step)
        run.stage(f"throttle homotopy: throttle >= {floor:.3g}")
        sol = stage_method.solve_from_solution(floored(problem, floor), prev,
                                               stall_iter=STAGE_STALL_ITER)
        stages.append({"floor": floor, "converged": sol.converged, "iterations": sol.iterations,
                       "tf_days": sol.tf_days})
        last = sol
        if sol.converged:
            prev, reached = sol, floor
            continue
        failures += 1
        step /= 2.0
        if failures >= MAX_FAILURES or step < MIN_STEP:
            break
    if reached >= 1.0:
        sol = prev
        if not sol.verified and direct.segments is None and not run.expired():
            sol = direct.refine(problem, sol)  # a mesh too coarse for the always-on control
    else:
        sol = last if last is not None and last.problem is problem else _as_failed(problem, prev, last)
        if not run.expired():
            sol.solver_status = (
                f"{STOPPED_SHORT} (not proved impossible): a floor on the throttle raised from "
                f"the free-throttle optimum ({free_sol.tf_days:.1f} d) reached {reached:.3g} "
                f"({prev.tf_days:.1f} d), not {floor:.3g}; always on is a floor of 1. "
                f"Try --throttle free")
    sol.info["throttle_homotopy"] = stages
    sol.info["warm_start"] = "throttle homotopy from the free-throttle solution"
    return sol


def _as_failed(problem, prev, last):
    """An unconverged always-on answer to report when the floors stopped short: the failed
    stage's iterate, relabelled as the user's problem (it is not a solution of it)."""
    sol = last if last is not None else prev
    sol.problem = problem
    sol.converged = False
    sol.verification = None
    sol.verify()
    return sol


__all__ = ["applies", "floored", "free_throttle", "solve"]
