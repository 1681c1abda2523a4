"""The throttle homotopy (esail.methods.throttle): an always-on sail reached from the free
throttle by raising a floor on the throttle."""

import math

import pytest

import esail
from esail import budget
from esail.methods import throttle
from esail.methods.hybrid import warm_stage
from esail.problem import Rendezvous
from esail.sail import ESail, PhotonSail


def test_floored_views_span_free_to_always_on():
    on = Rendezvous("mars", depart="2029-02-01", sail=ESail(2.0, throttle="on", alpha_max_deg=70.0))
    assert throttle.floored(on, 1.0) is on
    view = throttle.floored(on, 0.4)
    sail = view.sail
    assert sail.kappa_bounds == (0.4, 1.0)
    assert not sail.lifted  # the lifted cone has no |d| floor
    assert (sail.ac_mm_s2, sail.alpha_max_deg) == (2.0, 70.0)
    dd_row = sail.nlp_constraints(1.0, [0.6, 0.0, 0.0])[0]
    assert dd_row[1:] == pytest.approx((0.16, 1.0))  # |d|^2 in [floor^2, 1]
    photon = throttle.floored(Rendezvous("mars", depart="2029-02-01",
                                         sail=PhotonSail(1.0, throttle="on")), 0.5).sail
    assert photon.kappa_bounds == (0.5, 1.0)
    # One NLP graph serves every floor, and none is mistaken for the user's free-throttle NLP.
    assert throttle.floored(on, 0.2).sail.to_dict() == sail.to_dict() != ESail(2.0, alpha_max_deg=70.0).to_dict()
    assert throttle.free_throttle(on).sail == ESail(2.0, throttle="free", alpha_max_deg=70.0)


def test_homotopy_reaches_the_always_on_optimum_of_earth_mars():
    # The hybrid's own always-on answer for this problem is 562.65 d (2026-12-15, verified);
    # the free throttle's is 503.89 d. The homotopy from the latter must land on the former.
    on = Rendezvous("mars", depart="2029-02-01", sail=ESail(1.0, throttle="on"))
    free = esail.solve(throttle.free_throttle(on))
    assert free.verified and free.tf_days == pytest.approx(503.89, abs=0.05)
    with budget.solving():
        sol = throttle.solve(warm_stage(), on, free)
    assert sol.problem is on and sol.converged and sol.verified, sol.solver_status
    assert sol.tf_days == pytest.approx(562.65, abs=0.05)
    floors = [s["floor"] for s in sol.info["throttle_homotopy"]]
    assert floors[-1] == 1.0 and all(s["converged"] for s in sol.info["throttle_homotopy"])
    # The flight time grows with the floor: a stronger floor only removes choices.
    days = [s["tf_days"] for s in sol.info["throttle_homotopy"]]
    assert all(b >= a - 0.01 for a, b in zip(days, days[1:]))


@pytest.mark.slow
def test_always_on_esail_at_psyche_stops_short_with_the_reason():
    # Earth -> Psyche 2028-01-01, E-sail 2 mm/s^2 always on: before the homotopy, 99 s of
    # Infeasible_Problem_Detected from every start. The free throttle verifies (1299 d); the
    # floors stop near 0.4 (flight time climbing: 1313 d at 0.3, 1384 d at 0.4).
    problem = Rendezvous("psyche", depart="2028-01-01", sail=ESail(2.0, throttle="on"))
    sol = esail.solve(problem, max_time_s=120)
    assert not sol.converged
    assert sol.solver_status.startswith(throttle.STOPPED_SHORT), sol.solver_status
    stages = sol.info["throttle_homotopy"]
    reached = max((s["floor"] for s in stages if s["converged"]), default=0.0)
    assert 0.25 <= reached < 1.0
    assert math.isfinite(sol.tf_days)


def test_other_guesses_leave_the_converged_guess_time_to_refine(monkeypatch):
    # Earth -> Didymos 2028, photon sail 0.5 mm/s^2: the first guess converged unverified and
    # a slow 3-revolution guess took the rest of the budget, so it was never refined. Here a
    # stub first guess converges at once and the second runs until the budget stops it.
    from types import SimpleNamespace

    import numpy as np

    from esail.methods import direct as direct_mod

    started, stopped = [], []

    def fake_shape_solve(self, problem, cand, max_iter=None, verify=True, **_):
        run = budget.current()
        started.append(run.elapsed_s())
        converged = not started[:-1]
        while not converged and not run.expired():
            pass  # IPOPT's iteration monitor asks the same question
        stopped.append(run.elapsed_s())
        return SimpleNamespace(converged=converged, tf=1.0, tf_days=58.1, kappa=np.ones(3),
                               verification=None, verified=False, iterations=5,
                               solve_time_s=0.0, info={})

    def fake_refine_best(self, problem, sols, tried):
        stopped.append(("refine", budget.current().elapsed_s()))
        return sols[0]

    monkeypatch.setattr(direct_mod.Direct, "solve_from_shape", fake_shape_solve)
    monkeypatch.setattr(direct_mod.Direct, "_refine_best", fake_refine_best)
    problem = Rendezvous("didymos", depart="2028-01-01", sail=PhotonSail(0.5))
    problem.arrival_state(problem.tf_bounds[1])  # Didymos's N-body ephemeris (the guesses' span), built outside the 1 s budget
    with budget.solving(max_time_s=1.0):
        direct_mod.Direct(candidates=3).solve_guesses(problem)
    assert len(started) == 2  # the third guess does not start once the share is spent
    assert stopped[1] == pytest.approx(direct_mod.OTHER_GUESSES_SHARE, abs=0.1)
    assert stopped[2][0] == "refine" and stopped[2][1] < 0.8  # time left to refine


def test_a_failed_continuation_stage_is_not_taken_for_the_answer(monkeypatch):
    # Earth -> Pallas 2028, photon sail 2 mm/s^2 always on: the 1.80 AU circle's stage (600
    # iterations, unconverged) verified against its circle and was returned as the answer;
    # the problem's own paths now follow (the throttle homotopy verifies it, 1338.05 d).
    from types import SimpleNamespace

    from esail.methods import continuation
    from esail.methods import direct as direct_mod

    problem = Rendezvous("pallas", depart="2028-01-01", sail=PhotonSail(2.0, throttle="on"))
    view_answer = SimpleNamespace(verified=True, converged=False, problem=object(), info={})
    guesses_answer = SimpleNamespace(verified=False, converged=False, problem=problem)
    monkeypatch.setattr(continuation, "solve", lambda method, p: view_answer)
    monkeypatch.setattr(direct_mod.Direct, "solve_guesses", lambda self, p: guesses_answer)
    assert continuation.applies(problem)
    with budget.solving():
        assert direct_mod.Direct()._solve(problem) is guesses_answer


def test_a_stopped_short_esail_homotopy_is_followed_by_the_guesses_kept_only_if_verified(monkeypatch):
    # Earth -> Dionysus 2032-01-13, E-sail 2 mm/s^2 always on: the homotopy from the 713.3 d
    # free-throttle optimum stopped at 0.75, and the first cold guess verifies 654.67 d. The
    # guesses' answer replaces the stopped-short one only if it verifies (the reason stays).
    from types import SimpleNamespace

    from esail.methods import continuation
    from esail.methods import direct as direct_mod
    from esail.methods import hybrid

    problem = Rendezvous("dionysus", depart="2032-01-13", sail=ESail(2.0, throttle="on"))
    assert continuation.applies(problem) and not continuation.is_final(problem, SimpleNamespace(info={}))
    free = SimpleNamespace(converged=True, problem=None)

    def free_continuation(method, p):
        free.problem = p  # the free-throttle view the hybrid built
        return free

    short = SimpleNamespace(verified=False, converged=False, info={}, rank=(3, 1.0),
                            solver_status=throttle.STOPPED_SHORT + ": a floor on the throttle ...")
    monkeypatch.setattr(continuation, "solve", free_continuation)
    monkeypatch.setattr(throttle, "solve", lambda method, p, start: short)
    for verified in (True, False):
        answer = SimpleNamespace(verified=verified, converged=verified, info={}, rank=(0 if verified else 3, 0.5))
        calls = []
        monkeypatch.setattr(direct_mod.Direct, "solve_guesses",
                            lambda self, p, max_iter=None: calls.append(p) or answer)
        with budget.solving(max_time_s=110):
            sol = hybrid.Hybrid()._far_target(problem)
        assert calls == [problem]
        assert sol is (answer if verified else short)


@pytest.mark.slow
def test_always_on_esail_at_dionysus_2032_verifies_from_the_guesses():
    # The real case of the test above (2026-12-25: 654.67 d in 60 s on the grid).
    problem = Rendezvous("dionysus", depart="2032-01-13", sail=ESail(2.0, throttle="on"))
    sol = esail.solve(problem, max_time_s=120)
    assert sol.verified and sol.converged, sol.solver_status
    assert sol.tf_days < 713.3  # shorter than the free-throttle optimum the homotopy started from
    assert sol.tf_days == pytest.approx(654.67, rel=0.01)


def test_hybrid_reaches_a_failed_always_on_esail_stage_through_the_free_throttle(monkeypatch):
    """When the always-on E-sail's direct stage from the best Bezier shape does not verify, the
    hybrid solves the free throttle from that same shape (the shapes are the free throttle's)
    and raises the throttle floor to 1 (hybrid._homotopy_applies), before the rivals and the
    cold fallback. The always-on stages are made to fail here (one IPOPT iteration), the
    fallback is off: the answer can only come from the homotopy."""
    from esail.methods import hybrid
    from esail.methods.direct import Direct

    real = Direct.solve_shape
    calls = []

    def failing_when_on(self, problem, *args, **kwargs):
        calls.append(problem.sail.throttle)
        if problem.sail.throttle == "on":
            kwargs["max_iter"] = 1
        return real(self, problem, *args, **kwargs)

    monkeypatch.setattr(Direct, "solve_shape", failing_when_on)
    on = Rendezvous("mars", depart="2029-02-01", sail=ESail(1.0, throttle="on"))
    sol = esail.solve(on, esail.Hybrid(fallback=False))
    assert calls[:2] == ["on", "free"]
    assert sol.verified and sol.problem is on
    assert sol.info["warm_start"] == "throttle homotopy from the free-throttle solution"
    assert sol.info["free_throttle"]["tf_days"] == pytest.approx(503.89, abs=0.05)
    assert sol.tf_days == pytest.approx(562.65, abs=0.5)  # the always-on optimum (test above)
    assert [h["floor"] for h in sol.info["throttle_homotopy"]][-1] == 1.0
    # The photon sail (it can feather to no thrust) keeps its shape stages.
    assert hybrid._homotopy_applies(on)
    assert not hybrid._homotopy_applies(Rendezvous("mars", depart="2029-02-01", sail=PhotonSail(1.0, throttle="on")))
    assert not hybrid._homotopy_applies(throttle.free_throttle(on))
