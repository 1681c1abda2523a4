"""The phase-free continuation (esail.methods.continuation): its stage problems and its gate."""

import math

import numpy as np
import pytest

import esail
from esail.methods import continuation
from esail.problem import Rendezvous
from esail.sail import ESail
from esail.units import AU_KM, TU_DAYS, VU_KM_S

ONE_KM = 1.0 / AU_KM
ONE_MM_S = 1e-6 / VU_KM_S


@pytest.fixture(scope="module")
def jupiter():
    return Rendezvous("jupiter", depart="2031-01-01", sail=ESail(1.0))


def test_the_gate_picks_thrust_dominated_far_targets_only(jupiter):
    assert continuation.applies(jupiter)  # a_c a = 0.88 of solar gravity at 5.2 AU
    for target, depart in (("mars", "2029-02-01"), ("didymos", "2031-01-01"), ("dionysus", "2030-01-01")):
        assert not continuation.applies(Rendezvous(target, depart=depart, sail=ESail(1.0)))
    # Half the thrust: 0.44 of gravity at Jupiter, below the gate's 0.5.
    assert not continuation.applies(Rendezvous("jupiter", depart="2031-01-01", sail=ESail(0.5)))
    # A free departure epoch uses the NLP's shift variable itself: the path stands aside.
    free = Rendezvous("jupiter", depart="2031-01-01", depart_between=("2030-12-01", "2031-02-01"),
                      sail=ESail(1.0))
    assert not continuation.applies(free)


def test_radii_step_at_most_an_au_and_end_on_the_target_orbit():
    rs = continuation.radii(0.983, 5.2)
    assert rs[0] == pytest.approx(1.5 * 0.983)
    assert rs[-1] == pytest.approx(5.2)
    assert max(np.diff(rs)) <= continuation.RADIUS_STEP_AU + 1e-12
    assert min(np.diff(rs)) > 0


def test_circle_stage_is_a_circular_orbit_and_its_casadi_form_agrees(jupiter):
    normal = np.array([0.0, math.sin(0.1), math.cos(0.1)])
    view = continuation.circle_stage(jupiter, 3.0, normal, 0.4, None)
    shifted = view.with_arrival(view.arrival_boundary.with_shift(1.5))
    f = shifted.arrival_function()
    for t in (0.0, 7.3, 40.0):
        r, v = shifted.arrival_state(t)
        assert np.linalg.norm(r) == pytest.approx(3.0, abs=ONE_KM)
        assert np.linalg.norm(v) == pytest.approx(3.0 ** -0.5, abs=ONE_MM_S)
        assert abs(r @ normal) < ONE_KM and abs(v @ normal) < ONE_MM_S
        assert np.cross(r, v) @ normal > 0  # prograde
        assert np.allclose(np.asarray(f(t)).ravel(), np.concatenate([r, v]), atol=ONE_KM)
    # The shift delays the target: at t it sits where the unshifted one is at t + delta.
    assert np.allclose(shifted.arrival_state(2.0)[0], view.arrival_state(3.5)[0], atol=ONE_KM)
    # A stage is the user's problem with another arrival: the departure and sail are its own.
    assert view.departure_boundary is jupiter.departure_boundary and view.sail is jupiter.sail
    assert jupiter.arrival_boundary.source.name == "Jupiter"


def test_a_flyby_s_circle_stages_match_the_position_only():
    """A flyby's stages reach the circle's point, velocity free: matching the circular speed
    as well is a slow spiral far out (Earth -> Jupiter flyby 2029-06-01, measured 2026-12-22:
    with state-matched circles 2088 d and not converged after 101 s; position-matched 1001 d,
    verified, 21 s; 2031-01-01: the same 984.86 d in 7.9 s instead of 21.2 s)."""
    flyby = Rendezvous("jupiter", depart="2031-01-01", sail=ESail(1.0), arrive="flyby")
    assert continuation.applies(flyby)
    view = continuation.circle_stage(flyby, 3.0, np.array([0.0, 0.0, 1.0]), 0.4, 1.0)
    assert view.arrival_boundary.match == "position"
    rendezvous = continuation.circle_stage(Rendezvous("jupiter", depart="2031-01-01", sail=ESail(1.0)),
                                           3.0, np.array([0.0, 0.0, 1.0]), 0.4, 1.0)
    assert rendezvous.arrival_boundary.match == "state"


@pytest.mark.slow
def test_jupiter_flyby_through_position_matched_stages():
    sol = esail.solve(Rendezvous("jupiter", depart="2029-06-01", sail=ESail(1.0), arrive="flyby"))
    assert sol.verified and sol.tf_days < 1100  # 1000.97 d measured


def test_shifted_stage_reads_the_ephemeris_later_and_frees_the_phase(jupiter):
    delta = -200.0 / TU_DAYS
    view = continuation.shifted_stage(jupiter, delta, free=(-30.0, 30.0))
    assert view.arrival_boundary.kind == "orbit" and view.arrival_boundary.variables == 1
    f = view.arrival_function()
    for t in (10.0, 60.0):
        r, v = jupiter.arrival_state(t + delta)
        assert np.allclose(view.arrival_state(t)[0], r, atol=ONE_KM)
        # The CasADi fit agrees with the ephemeris to the fit's accuracy (well under 100 km).
        got = np.asarray(f(t)).ravel()
        assert np.linalg.norm(got[:3] - r) < 100 * ONE_KM
        assert np.linalg.norm(got[3:] - v) < 1e3 * ONE_MM_S
    # The NLP's ephemeris covers the shifted epochs too (the free shift's whole range).
    key, arrival, departure = view.epoch_functions()
    lo, hi = key[0][2], key[0][3]
    assert lo <= jupiter.et0 + (delta - 30.0) * esail.units.TU_S
    end = jupiter.tgt_body.span[1]  # (clipped to the ephemeris)
    assert hi >= min(jupiter.et0 + (delta + 30.0 + jupiter.tf_bounds[1]) * esail.units.TU_S, end) - 1.0
    assert departure is None  # the departure stays fixed by bounds


@pytest.mark.slow
def test_earth_jupiter_rendezvous_by_the_direct_method():
    """Earth -> Jupiter 2031-01-01, 1 mm/s^2: measured 3686 d (docs/direct.md). The bounds only
    reject a wrong family: the phase-free orbit transfer alone takes 3490 d (study: 3521 d)."""
    sol = esail.solve(Rendezvous("jupiter", depart="2031-01-01", sail=ESail(1.0)), esail.Direct())
    assert sol.verified, sol.verdict()
    assert 3300.0 < sol.tf_days < 4300.0
    stages = sol.info["continuation"]
    assert stages[-1]["stage"] == "rendezvous" and stages[-1]["converged"]


@pytest.mark.slow
@pytest.mark.parametrize("depart, stage", [
    ("2029-02-01", "target's orbit: 600 monotone iterations, adaptive converges in 14"),
    ("2030-01-01", "4.3 AU circle: 600 monotone iterations, adaptive converges in 121"),
    ("2029-04-01", "1.5 -> 2.4 AU circle fails under both barriers; halved steps converge"),
])
def test_continuation_recovers_a_stalled_stage(depart, stage):
    """Dates on which a stage used to fail, leaving the direct method to its hopeless cold
    search (a tester's runs: over 300 s and over 19 min); measured after the fix: 3627.83 d,
    3537.51 d, 4191.66 d, 15 to 26 CPU-s each (2026-12-15)."""
    problem = Rendezvous("jupiter", depart=depart, sail=ESail(1.0))
    sol = continuation.solve(esail.Direct(), problem)
    assert sol.verified, (stage, sol.verdict(), sol.info["continuation"])
    assert 3300.0 < sol.tf_days < 4300.0


@pytest.mark.slow
def test_phase_scan_stays_inside_the_ephemeris():
    """Half of Saturn's period from the arrival reaches past DE421's end (2053-10-09): the
    target's-orbit stage used to look the target up there and the whole solve ended in an
    EphemerisRangeError after 27 s (bench/grid.py, exit 2). Now the shifts stay inside."""
    problem = esail.Rendezvous("saturn", depart="2031-01-01", sail=esail.PhotonSail(ac_mm_s2=2.0, throttle="on"))
    sol = esail.solve(problem, max_time_s=300)
    assert sol.verified and sol.converged


def test_a_stage_at_the_flight_time_bound_ends_the_solve_with_the_reason():
    """The phase-free transfer to the first circle (1.47 AU) takes 517 d with a photon sail of
    1 mm/s^2 always on (measured); with a 450-day bound it runs into the bound, and the solve
    stops there with the reason instead of halving steps and running the cold search (before:
    both, to the end of the budget)."""
    problem = Rendezvous("saturn", depart="2030-01-01", max_days=450,
                         sail=esail.PhotonSail(ac_mm_s2=1.0, throttle="on"))
    sol = esail.solve(problem, esail.Direct(), max_time_s=60)
    assert not sol.converged
    assert sol.solver_status.startswith("no feasible rendezvous found within the flight-time bound of 450 days")
    assert "--max-days" in sol.solver_status and "--ac" in sol.solver_status
    assert sol.info["continuation_bound"]["bound_days"] == pytest.approx(450.0)
    assert sol.info["continuation_bound"]["lower_bound_days"] is None  # (no cone: a photon sail)
    assert sol.tf_days >= continuation.BOUND_FRACTION * 450.0
    assert "candidates" not in sol.info  # the cold search did not run
    assert len(sol.info["continuation"]) == 1


@pytest.mark.slow
def test_saturn_at_1_mm_s2_reports_the_flight_time_bound():
    """Earth -> Saturn 2033-01-01, E-sail 1 mm/s^2 (bench/grid.py): the phase-free transfers take
    490 d to the 1.47 AU circle ... 7238 d to 8.19 AU, and the 8.63 AU circle runs into the
    7300-day bound. Before: halved steps, then the cold search, given up at 120 s; now the
    reason, in 26 s on the loaded 2-core machine (2026-12-15)."""
    problem = Rendezvous("saturn", depart="2033-01-01", sail=ESail(1.0))
    sol = esail.solve(problem, max_time_s=120)
    assert not sol.converged
    assert sol.solver_status.startswith("no feasible rendezvous found within the flight-time bound of 7300 days")
    # What is proved: no E-sail flight to Saturn is shorter than the thrust cone's bound.
    assert 5000.0 < sol.info["continuation_bound"]["lower_bound_days"] < 5400.0
    assert "not proved impossible" in sol.solver_status
    assert "candidates" not in sol.info  # no cold search
    stages = sol.info["continuation"]
    assert not stages[-1]["converged"] and stages[-1]["tf_days"] >= continuation.BOUND_FRACTION * 7300.0
    # The circles reached before already took most of the bound.
    assert max(s["tf_days"] for s in stages if s["converged"]) > 6500.0


def test_only_a_nearly_circular_target_lets_a_circle_stand_for_its_orbit():
    """A circle at the bound stops the solve only where the circles stand in for the target's
    orbit: Jupiter and Saturn, not an eccentric asteroid (Toutatis, perihelion 0.94 AU) or Mars."""
    ecc = {t: continuation._target_ecc(Rendezvous(t, depart="2032-01-01", sail=ESail(2.0)))
           for t in ("jupiter", "saturn", "toutatis", "mars")}
    assert ecc["jupiter"] <= continuation.NEAR_CIRCULAR_ECC and ecc["saturn"] <= continuation.NEAR_CIRCULAR_ECC
    assert ecc["toutatis"] == pytest.approx(0.62, abs=0.01)
    assert ecc["mars"] > continuation.NEAR_CIRCULAR_ECC and ecc["toutatis"] > continuation.NEAR_CIRCULAR_ECC


def test_a_failed_continuation_to_a_giant_planet_is_the_answer(monkeypatch, jupiter):
    """Where the continuation fails on Jupiter or Saturn, the cold search after it has never
    converged (continuation.is_final): its failure, naming the stage, is the answer. The
    continuation is stubbed here; the cold search, if it ran, would call guesses.candidates."""
    from esail.methods import direct as direct_module

    def failed(method, problem):
        sol = esail.Solution.__new__(esail.Solution)
        sol.converged, sol.verification, sol.info = False, None, {}
        sol.solver_status = "Maximum_Iterations_Exceeded (the continuation's stage: circular orbit R = 1.94 AU)"
        return sol

    def no_cold_search(*args, **kwargs):
        raise AssertionError("the cold search ran")

    monkeypatch.setattr(continuation, "solve", failed)
    monkeypatch.setattr(direct_module.guesses, "candidates", no_cold_search)
    sol = esail.Direct()._solve(jupiter)
    assert not sol.converged and "circular orbit R = 1.94 AU" in sol.solver_status
    # An eccentric target keeps the cold search.
    toutatis = Rendezvous("toutatis", depart="2032-01-01", sail=ESail(2.0))
    assert continuation.applies(toutatis)
    with pytest.raises(AssertionError, match="the cold search ran"):
        esail.Direct()._solve(toutatis)


def test_a_circle_extrapolated_past_the_bound_is_reported_as_beyond_it():
    """The line through the last two converged circles (Earth -> Saturn 2034-06-18, E-sail
    2 mm/s^2 free: 5444.2 d to 6.87 AU, 6565.1 d to 7.76 AU) underestimates the next circle's
    flight time; the continuation stops with the bound's reason once it passes the bound."""
    from esail.units import TU_DAYS

    circles = [(6.870, 5444.2 / TU_DAYS), (7.761, 6565.1 / TU_DAYS)]
    assert continuation.extrapolated_tf(circles[:1], 8.2) is None
    t = continuation.extrapolated_tf(circles, 8.206) * TU_DAYS
    assert t == pytest.approx(6565.1 + 1120.9 / 0.891 * 0.445, rel=1e-9)
    assert 7050.0 < t < 7200.0  # past this date's bound (DE421 ends 2053-10), under 7300 d
    # Measured circles grow faster than linearly, so the line stays under the next one.
    measured = [(4.197, 2554.7), (5.088, 3437.0), (5.979, 4397.3), (6.870, 5444.2), (7.761, 6565.1)]
    for k in range(2, len(measured)):
        line = continuation.extrapolated_tf([(r, d / TU_DAYS) for r, d in measured[k - 2:k]], measured[k][0])
        assert line * TU_DAYS < measured[k][1]
