"""Multi-leg missions (esail.mission): the model's refusals, the events' physics, and one real
sample return solved jointly and verified leg by leg (slower cases: -m slow)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import esail
from esail.errors import InputError
from esail.mission import Mission, Stop, solve_mission
from esail.mission.events import PLANETS, Flyby, GravityAssist, Stay, max_turn_rad
from esail.units import AU_KM, TU_DAYS, VU_KM_S

SAIL = esail.ESail(ac_mm_s2=1.0)


# ----------------------------------------------------------------------------- the model
@pytest.mark.parametrize("stops, message", [
    ([], "at least one stop"),
    ([Stop("didymos", event="orbit"), Stop("earth")], "stop 1 (leg 1's target): event = 'orbit'"),
    ([Stop("didymos", event="impact")], "stop 1 (leg 1's target): event = 'impact'"),
    ([Stop("didymos", event="gravity-assist"), Stop("earth")], "stop 1 (leg 1's target): a gravity assist needs a planet"),
    ([Stop("didymos", stay_min_days=10)], "stop 1 (leg 1's target): stay_min_days / stay_max_days apply to an intermediate"),
    ([Stop("didymos", stay_min_days=50, stay_max_days=10), Stop("earth")], "stay_max_days = 10 is below stay_min_days = 50"),
    ([Stop("didymos", stay_min_days=-1), Stop("earth")], "stop 1 (leg 1's target): stay_min_days = -1"),
    ([Stop("didymos", event="flyby", stay_min_days=5), Stop("earth")], "apply to an intermediate rendezvous"),
    ([Stop("didymos", rp_min_km=7000), Stop("earth")], "rp_min_km bounds a gravity assist"),
    ([Stop("mars", event="gravity-assist", rp_min_km=100), Stop("jupiter")], "lies inside Mars"),
    ([Stop("didymos", vinf_max_km_s=5), Stop("earth")], "vinf_max_km_s bounds the final flyby"),
    ([Stop("didymos"), Stop("didymos")], "Didymos follows itself"),
    ([Stop("earth")], "Earth follows itself"),
    ([Stop("nowhere-body")], "stop 1 (leg 1's target)"),
    ([{"body": "didymos", "stay": 3}], "stop 1 (leg 1's target): unknown key(s) stay"),
])
def test_mission_refuses_bad_stops_naming_the_stop(stops, message):
    with pytest.raises(InputError) as err:
        Mission(stops=stops, depart="2029-01-01", sail=SAIL)
    assert message in str(err.value)


def test_mission_refuses_conflicting_excess_and_objective():
    with pytest.raises(InputError, match="vinf_depart_km_s and c3_km2_s2 both"):
        Mission(stops=["mars"], depart="2029-01-01", vinf_depart_km_s=2.0, c3_km2_s2=4.0)
    with pytest.raises(InputError, match="objective = 'fastest'"):
        Mission(stops=["mars"], depart="2029-01-01", objective="fastest")
    assert Mission(stops=["mars"], depart="2029-01-01", c3_km2_s2=9.0).vinf_depart_km_s == pytest.approx(3.0)


def test_leg_between_two_element_bodies_has_no_span_end():
    # Both bodies from orbital elements: the ephemeris has no end (formatting it crashed).
    problem = esail.Rendezvous("ryugu", departure="didymos", depart="2030-01-01")
    assert problem.max_days_used == 7300.0


# ----------------------------------------------------------------------------- events
def test_max_turn_matches_the_patched_conic_formula():
    # Earth, v_inf 5 km/s, periapsis 7000 km: sin(turn/2) = 1 / (1 + 7000 * 25 / 398600.435).
    earth = PLANETS["earth"]
    ga = GravityAssist(earth, 7000.0)
    turn = max_turn_rad(5.0 / VU_KM_S, ga.mu, 7000.0 / AU_KM)
    expected = 2 * math.asin(1 / (1 + 7000 * 25 / 398600.435436))
    assert math.degrees(turn) == pytest.approx(math.degrees(expected), abs=1e-9)
    assert 85.0 < math.degrees(turn) < 90.0


def _turned(vinf, angle_deg):
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    return np.array([c * vinf[0] - s * vinf[1], s * vinf[0] + c * vinf[1], vinf[2]])


def test_gravity_assist_check_and_rows_agree_on_the_turn_limit():
    import casadi as ca

    mars = PLANETS["mars"]
    ga = GravityAssist(mars, mars.rp_min_default_km)
    v_body = np.array([0.0, 0.8, 0.0])
    vin = np.array([0.3, 0.1, 0.02])  # 0.32 AU/TU ~ 9.5 km/s
    limit = math.degrees(max_turn_rad(float(np.linalg.norm(vin)), ga.mu, ga.rp_au))
    for angle, ok in ((0.9 * limit, True), (1.1 * limit, False)):
        vout = _turned(vin, angle)
        check = ga.check(0.0, v_body + vin, v_body + vout, v_body)
        assert check["turn_ok"] is ok and check["vinf_match_ok"]
        assert check["turn_max_deg"] == pytest.approx(limit, rel=1e-9)
        rows = [float(r) for r in ga.link_rows(ca.DM(v_body + vin), ca.DM(v_body + vout), ca.DM(vout))]
        lo, hi = ga.link_bounds()
        assert abs(rows[0]) < 1e-14  # equal magnitudes
        assert bool(lo[1] <= rows[1] <= hi[1]) is ok
    # A magnitude change of 2 m/s is an unmatched excess.
    vout = vin * (1 + 2e-3 / (np.linalg.norm(vin) * VU_KM_S))
    assert not ga.check(0.0, v_body + vin, v_body + vout, v_body)["vinf_match_ok"]


def test_flyby_and_stay_checks():
    v = np.array([0.1, 0.9, 0.0])
    assert Flyby().check(0.0, v, v, np.zeros(3))["continuity_ok"]
    assert not Flyby().check(0.0, v, v + 2e-3 / VU_KM_S, np.zeros(3))["continuity_ok"]
    stay = Stay(30.0, 60.0)
    assert stay.check(45.0 / TU_DAYS, v, v, v)["stay_ok"]
    assert not stay.check(29.0 / TU_DAYS, v, v, v)["stay_ok"]
    assert not stay.check(61.0 / TU_DAYS, v, v, v)["stay_ok"]
    assert stay.gap_bounds_tu(1000.0) == pytest.approx((30.0 / TU_DAYS, 60.0 / TU_DAYS))


# ----------------------------------------------------------------------------- solved
@pytest.fixture(scope="module")
def sample_return():
    """Mars and back (a 30-200 d stay), 2029-01-01: 1357.21 d jointly against 1621.03 d chained,
    about 50 s; the Didymos sample return (the test below, -m slow) takes about 190 s."""
    mission = Mission(stops=[Stop("mars", stay_min_days=30, stay_max_days=200), Stop("earth")],
                      depart="2029-01-01", sail=SAIL)
    return solve_mission(mission, max_time_s=300)


@pytest.mark.slow
def test_an_asteroid_sample_return_is_verified_and_no_worse_than_its_legs_in_turn():
    mission = Mission(stops=[Stop("didymos", stay_min_days=30, stay_max_days=200), Stop("earth")],
                      depart="2029-01-01", sail=SAIL)
    sol = solve_mission(mission, max_time_s=300)
    assert sol.complete and sol.converged and sol.verified, sol.verdict()
    assert sol.total_days <= sol.info["chained"]["total_days"] + 1e-3
    assert 30.0 - 1e-3 <= sol.events[0]["stay_days"] <= 200.0 + 1e-3


def test_sample_return_is_verified_and_no_worse_than_its_legs_in_turn(sample_return):
    sol = sample_return
    assert sol.complete and sol.converged and sol.verified, sol.verdict()
    chained = sol.info["chained"]
    assert chained["complete"] and chained["verified"]
    assert sol.total_days <= chained["total_days"] + 1e-3
    # Each leg re-integrated alone reaches its body (position and velocity: rendezvous).
    for v in sol.verification["legs"]:
        assert v["passed"] and v["position_miss_km"] < 100.0 and v["velocity_miss_m_s"] < 0.01
    stay = sol.events[0]["stay_days"]
    assert 30.0 - 1e-3 <= stay <= 200.0 + 1e-3
    # The legs join: leg 2 leaves Didymos the stay after leg 1 arrived.
    assert (sol.legs[1].departure_et - sol.legs[0].arrival_et) / 86400.0 == pytest.approx(stay, abs=1e-6)
    assert sol.total_days == pytest.approx(sol.legs[0].tf_days + stay + sol.legs[1].tf_days, abs=1e-6)


def test_mission_verification_catches_a_broken_link(sample_return):
    import copy

    from esail.mission.verify import verify_mission

    sol = copy.copy(sample_return)
    sol.mission = copy.copy(sample_return.mission)
    sol.mission.events = [Stay(60.0, 200.0)]  # the solved stay (about 30 d) is now too short
    check = verify_mission(sol)
    assert not check["passed"] and check["events"][0]["stay_ok"] is False


def test_mission_json_round_trip_of_the_record(sample_return, tmp_path):
    import json

    paths = sample_return.write(tmp_path)
    data = json.loads((tmp_path / "mission.json").read_text())
    assert data["schema"] == "esail-mission" and data["verified"] is True
    assert [row["to"] for row in data["table"]] == ["Mars", "Earth"]
    assert len(data["legs"]) == 2 and "leg-2" in paths
    lines = (tmp_path / "leg-1.csv").read_text().splitlines()
    assert lines[0].startswith("t_days") and len(lines) == len(sample_return.legs[0].kappa) + 2


@pytest.mark.slow
def test_gravity_assist_shortens_the_transfer_within_its_turn_limit():
    mission = Mission(stops=[Stop("mars", event="gravity-assist"), Stop("jupiter", event="flyby")],
                      depart="2030-06-01", sail=SAIL)
    sol = solve_mission(mission, max_time_s=600)
    assert sol.verified, sol.verdict()
    event = sol.verification["events"][0]
    assert event["turn_ok"] and event["turn_deg"] <= event["turn_max_deg"] + 0.01
    assert abs(event["vinf_in_km_s"] - event["vinf_out_km_s"]) < 1e-3
    alone = esail.solve(esail.Rendezvous("jupiter", depart="2030-06-01", sail=SAIL, arrive="flyby"), max_time_s=600)
    assert alone.verified
    assert sol.total_days < alone.tf_days - 1.0


@pytest.mark.slow
def test_three_asteroid_flyby_tour_beats_its_chained_legs():
    mission = Mission(stops=[Stop("didymos", event="flyby"), Stop("dionysus", event="flyby"), Stop("ryugu")],
                      depart="2029-01-01", sail=SAIL)
    sol = solve_mission(mission, max_time_s=900)
    assert sol.verified, sol.verdict()
    assert sol.total_days < sol.info["chained"]["total_days"] - 1.0
    for e in sol.verification["events"]:
        assert e["continuity_ok"] and e["velocity_jump_m_s"] < 1.0


def test_orbit_is_a_final_kind_and_limits_reach_every_leg():
    mission = Mission(stops=[Stop("didymos", stay_min_days=30), Stop("mars", event="orbit")],
                      depart="2029-01-01", sail=SAIL, r_min_au=0.95)
    from esail.mission.legs import chain_leg, joint_leg

    last = joint_leg(mission, 1, mission.et0 + 900 * 86400.0)
    assert last.arrival_boundary.kind == "orbit" and last.path_limits.r_min_au == 0.95
    assert chain_leg(mission, 0, mission.et0).path_limits.r_min_au == 0.95
    with pytest.raises(InputError, match="stop 1 .*event = 'orbit'"):
        Mission(stops=[Stop("didymos", event="orbit"), Stop("earth")], depart="2029-01-01")


@pytest.mark.slow
def test_chain_waits_at_a_rendezvous_for_an_earlier_arrival():
    # Didymos -> Ryugu leaving after the 20-day stay takes 1762.70 d; a month later, ~780 d.
    from esail import budget
    from esail.mission.solve import solve_chain

    mission = Mission(stops=[Stop("didymos", stay_min_days=20), Stop("ryugu", stay_min_days=20), Stop("itokawa")],
                      depart="2029-01-01", sail=SAIL)
    cache = {}
    with budget.solving(max_time_s=600):
        shortest = solve_chain(mission, esail.Hybrid(), waits=(0.0,), cache=cache)
        waited = solve_chain(mission, esail.Hybrid(), cache=cache)
    assert shortest.verified and waited.verified
    assert waited.total_days < shortest.total_days - 300.0
    assert all(e["stay_days"] >= 20.0 - 1e-6 for e in waited.events)
    # The legs both chains share were flown once.
    assert waited.legs[0] is shortest.legs[0]
