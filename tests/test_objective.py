"""The largest arrival speed (max-vinf) by continuation from the minimum-time flyby
(esail.methods.objective)."""

import dataclasses

import pytest

import esail
from esail import ESail, Rendezvous
from esail.methods import objective


def test_the_min_time_view_survives_a_rebuild_of_the_problem():
    # The hybrid relaxes an always-on throttle with dataclasses.replace, which rebuilds the
    # arrival from the problem's fields: a view that only swapped the arrival lost its objective.
    problem = Rendezvous("venus", "2028-01-01", ESail(1.0, throttle="on"), arrive="flyby",
                         objective="max-vinf", max_days=450)
    view = objective.min_time_view(problem)
    assert view.arrival_boundary.objective_kind == "min-time"
    rebuilt = dataclasses.replace(view, sail=ESail(1.0))
    assert rebuilt.arrival_boundary.objective_kind == "min-time"
    assert problem.arrival_boundary.objective_kind == "max-vinf"  # the problem itself untouched


def test_an_impactor_starts_from_the_minimum_time_flyby_and_beats_its_speed():
    # Earth -> Venus 2028-01-01, E-sail 1 mm/s^2 always on, at most 450 d: the direct method's
    # own guesses ran 2000, 2000 and 1869 iterations without a feasible point (65 s); from the
    # minimum-time flyby (446.1 d) it verifies in 11 iterations (measured 447.71 d, 18.90 km/s).
    problem = Rendezvous("venus", "2028-01-01", ESail(1.0, throttle="on"), arrive="flyby",
                         objective="max-vinf", max_days=450)
    sol = esail.solve(problem)
    assert sol.verified and sol.converged, sol.solver_status
    stages = sol.info["objective_continuation"]
    assert stages[0]["stage"] == "minimum-time flyby" and stages[0]["verified"]
    assert sol.tf_days <= 450.0 + 1e-6 and sol.tf_days >= stages[0]["tf_days"] - 1e-6
    fast = esail.solve(objective.min_time_view(problem))
    speed = sol.info["boundaries"]["arrival"]["vinf_speed_km_s"]
    # the impactor's arrival speed is at least that of any feasible flyby, the fastest one's too
    assert speed >= fast.info["boundaries"]["arrival"]["vinf_speed_km_s"] - 1e-6
    assert speed == pytest.approx(18.895, abs=0.5)  # km/s


def test_the_guesses_that_rival_a_verified_answer_have_an_iteration_cap():
    # Earth -> Venus 2028-03-15 (E-sail 1 always on, at most 450 d): the warm answer verified
    # in 7 s at 415.06 d, inside the bound, and the guesses without a cap ran 100 s to the
    # budget and changed nothing (with it: 31 s, the same answer). Without a verified answer
    # they keep the method's own cap.
    from types import SimpleNamespace as NS

    problem = Rendezvous("venus", "2028-03-15", ESail(1.0, throttle="on"), arrive="flyby",
                         objective="max-vinf", max_days=450)
    caps = []

    def answer(verified, tf_days):
        return NS(converged=True, verified=verified, tf_days=tf_days, tf=tf_days / esail.units.TU_DAYS,
                  iterations=10, info={}, rank=(0 if verified else 2, 0.0))

    for warm_verified in (True, False):
        fast = NS(solve=lambda p: answer(True, 414.0))
        direct = NS(segments=30, solve_from_solution=lambda p, s, stall_iter: answer(warm_verified, 415.0),
                    refine=lambda p, s: s)
        cold = NS(solve_guesses=lambda p, max_iter=None: caps.append(max_iter) or answer(False, 300.0))
        sol = objective.solve(fast, direct, problem, cold=cold)
        assert sol.tf_days == 415.0  # the warm answer outranks the unverified guess
    assert caps == [objective.GUESS_MAX_ITER, None]
