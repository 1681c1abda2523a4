"""Orderings that physics fixes between the boundary kinds (issue 13, "checks that cannot fake it").

Each check solves problems that differ in one boundary only, through the user's default method
(``esail.solve``, the hybrid), where a looser problem's optimum can never be worse than a
tighter one's: a flyby (position only) or an orbit arrival (phase free) is a relaxation of the
rendezvous; a larger allowed departure excess contains every smaller one; a distance limit the
free optimum already meets changes nothing. A solver that fakes a kind (poses the rendezvous
again, drops a bound, or reports a value it did not fly) breaks one of them. Every answer must
verify (DOP853 re-integration, esail.verify).

Tolerances are physical: a "never slower" comparison allows 0.05 % of the flight time (IPOPT's
tolerance on a minimum-time optimum; the Earth -> Mars 2029 optima agree to 0.01 d between
methods), "unchanged" 0.1 %. The fast subset (Earth -> Mars 2029-02-01) is in the default
suite; the broad grid is behind ``-m slow``.
"""

import numpy as np
import pytest

import esail
from esail.budget import DEFAULT_MAX_TIME_S
from esail.boundaries import PATH_TOLERANCE_KM, VINF_TOLERANCE_M_S
from esail.problem import Rendezvous
from esail.sail import ESail, PhotonSail
from esail.units import AU_KM, TU_DAYS

NEVER_SLOWER = 5e-4
"""Relative slack of a "never slower" ordering: IPOPT's tolerance on a minimum-time optimum."""
SAME = 1e-3
"""Relative agreement of two flight times that physics says are equal."""
PATH_SLACK_AU = PATH_TOLERANCE_KM / AU_KM
VINF_SLACK_KM_S = VINF_TOLERANCE_M_S * 1e-3

MARS = ("mars", "2029-02-01")


@pytest.fixture(scope="module")
def solve():
    """``solve(target, depart, sail=("esail", 1.0), **keywords)``: the hybrid's answer, each
    problem solved once per module, within the CLI's default budget, and checked verified (a
    failure names the case, its flight time and status)."""
    cache = {}

    def run(target, depart, sail=("esail", 1.0), **keywords):
        key = (target, depart, sail, tuple(sorted(keywords.items())))
        if key not in cache:
            kind, ac = sail
            model = ESail(ac) if kind == "esail" else PhotonSail(ac)
            sol = esail.solve(Rendezvous(target, depart, sail=model, **keywords), max_time_s=DEFAULT_MAX_TIME_S)
            assert sol.verified, (f"{target} {depart} {kind} {ac:g} mm/s^2 {keywords}: not verified "
                                  f"({sol.tf_days:.2f} d, {sol.solver_status}; {sol.verdict()})")
            cache[key] = sol
        return cache[key]

    return run


def arrival(sol) -> dict:
    return sol.info["boundaries"]["arrival"]


def departure(sol) -> dict:
    return sol.info["boundaries"]["departure"]


def assert_not_slower(looser, tighter, what: str):
    assert looser.tf_days <= tighter.tf_days * (1 + NEVER_SLOWER), (
        f"{what}: {looser.tf_days:.2f} d, slower than the tighter problem's {tighter.tf_days:.2f} d")


def _flyby_and_orbit(solve, target, depart, sail=("esail", 1.0)):
    rendezvous = solve(target, depart, sail)
    flyby = solve(target, depart, sail, arrive="flyby")
    orbit = solve(target, depart, sail, arrive="orbit")
    case = f"{target} {depart} {sail}"
    assert_not_slower(flyby, rendezvous, f"{case}: flyby")
    assert_not_slower(orbit, rendezvous, f"{case}: orbit")
    # The flyby's recorded arrival speed is the one it flew (the re-integration's), and it is
    # a real flyby: a rendezvous posed again would arrive at zero relative speed.
    assert flyby.verification["velocity_miss_m_s"] is None
    assert arrival(flyby)["vinf_speed_km_s"] == pytest.approx(flyby.verification["arrival_vinf_km_s"],
                                                              abs=VINF_SLACK_KM_S)
    assert arrival(flyby)["vinf_speed_km_s"] > 1.0
    # The orbit transfer meets the target's state a free time shift later, within half a period.
    assert "shift_days" in arrival(orbit)
    return rendezvous, flyby, orbit


def _excess_ladder(solve, target, depart, speeds, sail=("esail", 1.0)):
    sols = [solve(target, depart, sail, **({"vinf_depart_km_s": v} if v else {})) for v in speeds]
    for v, sol in zip(speeds, sols):
        assert departure(sol)["vinf_speed_km_s"] <= v + VINF_SLACK_KM_S
        assert sol.verification["departure_vinf_ok"]
    for (v0, a), (v1, b) in zip(zip(speeds, sols), zip(speeds[1:], sols[1:])):
        assert_not_slower(b, a, f"{target} {depart} {sail}: v-inf {v1:g} km/s against {v0:g} km/s")
    return sols


def radii_au(sol):
    return np.linalg.norm(np.asarray(sol.x_nodes)[:, :3], axis=1)


def _path_limit_binds(solve, target, depart, limit: dict, sail=("esail", 1.0)):
    free = solve(target, depart, sail)
    # The free optimum must cross the limit, or the check below proves nothing.
    assert radii_au(free).min() < limit.get("r_min_au", 0.0) or radii_au(free).max() > limit.get("r_max_au", 1e9)
    limited = solve(target, depart, sail, **limit)
    v = limited.verification
    if "r_min_au" in limit:
        assert v["min_r_au"] >= limit["r_min_au"] - PATH_SLACK_AU
    if "r_max_au" in limit:
        assert v["max_r_au"] <= limit["r_max_au"] + PATH_SLACK_AU
    assert v["path_ok"]
    # The free optimum violated it, so the limited one must take longer (not merely as long).
    assert limited.tf_days > free.tf_days * (1 + SAME), (
        f"{target} {depart} {limit}: {limited.tf_days:.2f} d, not longer than the free {free.tf_days:.2f} d")
    return free, limited


# ----------------------------------------------------------------------------- fast subset
def test_a_flyby_and_an_orbit_transfer_are_never_slower_than_the_rendezvous(solve):
    rendezvous, flyby, orbit = _flyby_and_orbit(solve, *MARS)
    # Measured 2026-12-15 (API): 503.89 d, flyby 280.51 d at 8.14 km/s, orbit 495.90 d.
    assert flyby.tf_days < 0.6 * rendezvous.tf_days
    assert orbit.tf_days < rendezvous.tf_days - 1.0


def test_a_larger_departure_excess_never_slows_the_flight(solve):
    zero, one = _excess_ladder(solve, *MARS, (0.0, 1.0))
    # The bound is used (1 km/s, 503.89 -> 497.06 d measured): the excess is in the NLP.
    assert departure(one)["vinf_speed_km_s"] == pytest.approx(1.0, abs=VINF_SLACK_KM_S)
    assert one.tf_days < zero.tf_days - 1.0


def test_an_r_min_the_free_flight_already_meets_changes_nothing(solve):
    free = solve(*MARS)
    # The free flight's closest approach is its departure, 0.985 AU (Earth near perihelion).
    limited = solve(*MARS, r_min_au=0.95)
    assert limited.tf_days == pytest.approx(free.tf_days, rel=SAME)
    assert limited.verification["min_r_au"] >= 0.95 - PATH_SLACK_AU and limited.verification["path_ok"]


def test_an_r_min_the_free_flight_crosses_lengthens_it_and_holds_everywhere(solve):
    # Earth -> Didymos 2029-02-01 (E-sail 1 mm/s^2) dips to 0.77 AU on its way (862.67 d).
    _path_limit_binds(solve, "didymos", "2029-02-01", {"r_min_au": 0.9})


def test_max_vinf_flyby_is_at_least_the_min_time_flyby_and_grows_with_the_bound(solve):
    flyby = solve(*MARS, arrive="flyby")
    speeds = []
    for days in (350.0, 400.0):
        assert days >= flyby.tf_days
        sol = solve(*MARS, arrive="flyby", objective="max-vinf", max_days=days)
        assert sol.tf_days <= days * (1 + 1e-9)
        speeds.append(arrival(sol)["vinf_speed_km_s"])
        assert speeds[-1] == pytest.approx(sol.verification["arrival_vinf_km_s"], abs=VINF_SLACK_KM_S)
    # Measured 2026-12-15: 8.14 km/s at the min-time 280.5 d; 10.88 km/s within 350 d, 12.10 within 400.
    assert speeds[0] >= arrival(flyby)["vinf_speed_km_s"] - VINF_SLACK_KM_S
    assert speeds[1] >= speeds[0] - VINF_SLACK_KM_S


# ----------------------------------------------------------------------------- the broad grid
# E-sail 1 mm/s^2 unless named; departures spread over three synodic phases.
GRID = [("mars", "2030-06-01"), ("mars", "2031-10-01"), ("venus", "2029-02-01"), ("venus", "2030-06-01"),
        ("didymos", "2029-02-01"), ("didymos", "2030-06-01"), ("dionysus", "2031-10-01")]
# Both once failed (2026-12-15), while the hybrid could not pose these kinds with its Bezier
# shapes and the direct method started from its own guesses: the Mercury 2029 flyby had not
# finished after 400 s, and Didymos 2029 with a 1 km/s excess landed on a slower family
# (955.49 d against 862.67 d with none). With the Bezier stage for flybys, orbits and a
# departure excess both pass (36 s for the three). Mercury failed again from 25af1f0 (measured
# 2026-12-22): the rendezvous gave up at 132 s (all four shapes infeasible, the least infeasible
# one's direct stage Infeasible_Problem_Detected), and the orbit arrival's 625.69 d was slower
# than the rendezvous the other shapes reach (613.03 d). With every shape a rival and the orbit
# solved from its rendezvous (hybrid._unranked, Hybrid._relaxed): 613.03, 588.38 and 612.87 d,
# 99 s for the three.
MERCURY = ("mercury", "2029-02-01")
PHOTON = ("photon", 1.0)


@pytest.mark.slow
@pytest.mark.parametrize("target, depart", [*GRID, MERCURY])
def test_grid_flyby_and_orbit_never_slower(solve, target, depart):
    _flyby_and_orbit(solve, target, depart)


@pytest.mark.slow
def test_grid_flyby_and_orbit_never_slower_photon_sail(solve):
    _flyby_and_orbit(solve, *MARS, PHOTON)


EXCESS_LADDER = (0.0, 1.0, 2.0, 4.0)


@pytest.mark.slow
@pytest.mark.parametrize("target, depart", [MARS, *GRID])
def test_grid_departure_excess_never_slows_the_flight(solve, target, depart):
    _excess_ladder(solve, target, depart, EXCESS_LADDER)


@pytest.mark.slow
def test_a_large_departure_excess_shortens_the_flight_a_lot(solve):
    # Earth -> Mars 2031-10-01: 713.48 d with none, 514.55 d with 8 km/s (measured 2026-12-15,
    # -28 %); the bound is active (a launcher's C3 of 64 km^2/s^2 is all used).
    zero, four, eight = _excess_ladder(solve, "mars", "2031-10-01", (0.0, 4.0, 8.0))
    assert eight.tf_days < 0.8 * zero.tf_days
    assert departure(eight)["vinf_speed_km_s"] == pytest.approx(8.0, abs=VINF_SLACK_KM_S)


@pytest.mark.slow
@pytest.mark.parametrize("target, depart, limit", [
    ("mars", "2030-06-01", {"r_min_au": 0.9}),  # the free flight dips to 0.82 AU
    ("venus", "2029-02-01", {"r_max_au": 1.05}),  # the free flight climbs to 1.15 AU first
])
def test_grid_path_limits_the_free_flight_crosses(solve, target, depart, limit):
    _path_limit_binds(solve, target, depart, limit)


@pytest.mark.slow
@pytest.mark.parametrize("target, depart, r_min", [("venus", "2029-02-01", 0.7), ("didymos", "2030-06-01", 0.95)])
def test_grid_path_limits_the_free_flight_meets(solve, target, depart, r_min):
    free = solve(target, depart)
    assert radii_au(free).min() > r_min
    limited = solve(target, depart, r_min_au=r_min)
    assert limited.tf_days == pytest.approx(free.tf_days, rel=SAME)
    assert limited.verification["min_r_au"] >= r_min - PATH_SLACK_AU


@pytest.mark.slow
@pytest.mark.parametrize("target, depart, days", [("venus", "2029-02-01", (300.0, 350.0, 450.0)),
                                                  ("didymos", "2030-06-01", (400.0, 500.0, 700.0))])
def test_grid_max_vinf_grows_with_the_flight_time_bound(solve, target, depart, days):
    # Measured 2026-12-15: Venus 11.44 km/s within 300 and 350 d (both flying 280.79 d: the bound
    # inactive), 20.07 within 450 d; Didymos 21.56 km/s within 400, 500 and 700 d alike (357.60 d,
    # the min-time flyby 356.90 d at 21.50): local maxima near the min-time flyby, the bound unused.
    flyby = solve(target, depart, arrive="flyby")
    last = arrival(flyby)["vinf_speed_km_s"]
    for d in days:
        assert d >= flyby.tf_days
        sol = solve(target, depart, arrive="flyby", objective="max-vinf", max_days=d)
        speed = arrival(sol)["vinf_speed_km_s"]
        assert speed >= last - VINF_SLACK_KM_S, f"{target} {depart} max_days {d:g}: {speed:.3f} km/s < {last:.3f}"
        last = speed


@pytest.mark.slow
def test_the_study_orbit_to_orbit_earth_jupiter_transfer(solve):
    # MODEL.md section 8: 60.59 TU for the orbit transfer; the continuation's free-phase stage
    # gives 60.04 TU (3490 d, docs/direct.md), which the user-facing orbit arrival reproduces.
    sol = solve("jupiter", "2031-01-01", arrive="orbit")
    assert sol.tf_days / TU_DAYS == pytest.approx(60.04, abs=0.06)
