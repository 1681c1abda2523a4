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
