"""Problems no method can solve are refused where they enter, before any solve."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from esail.cli.app import app
from esail.errors import InputError, UnreachableError
from esail.problem import PointToPoint, Rendezvous
from esail.sail import ESail, PhotonSail
from esail.units import TU_DAYS

ONE_AU_CIRCULAR = dict(r0=[1.0, 0.0, 0.0], v0=[0.0, 1.0, 0.0])


@settings(max_examples=200, deadline=None)
@given(kappa=st.floats(0.0, 1.0), pitch=st.floats(0.0, math.pi / 2), clock=st.floats(-math.pi, math.pi),
       r=st.floats(0.05, 40.0), cap=st.floats(1.0, 90.0))
def test_no_esail_control_exceeds_its_max_torque(kappa, pitch, clock, r, cap):
    """The bound behind the refusal: |r x a| = r |a_perp| <= max_torque at every distance."""
    sail = ESail(0.7, alpha_max_deg=cap)
    a = sail.accel_from_angles(kappa, min(pitch, sail.alpha_max), clock, r)
    assert r * math.hypot(a[1], a[2]) <= sail.max_torque() * (1.0 + 1e-12)


def test_photon_sail_has_no_distance_free_torque_bound():
    assert PhotonSail(1.0).max_torque() is None


def test_a_sail_too_weak_for_the_flight_time_bound_is_refused():
    """Earth -> Mars at 0.01 mm/s^2 (a tester's case: over 300 s of solving, no answer): the
    angular momentum must change by 0.232 AU^2/TU, at most a_c/4 per TU: >= 32000 days."""
    with pytest.raises(UnreachableError) as err:
        Rendezvous("mars", "2029-02-01", sail=ESail(0.01))
    e = err.value
    assert e.min_days > 30000.0 and e.max_days == pytest.approx(7300.0)
    assert 0.04 < e.ac_mm_s2_needed < 0.05
    assert "--ac" in str(e) and "--max-days" in str(e)
    # A necessary condition only: 0.05 mm/s^2 passes it (its bound is 6405 days).
    Rendezvous("mars", "2029-02-01", sail=ESail(0.05))


def test_a_fixed_flight_time_too_short_for_the_sail_is_refused():
    # 1 -> 1.5 AU circular changes h by 0.225: at 1 mm/s^2 at least 0.225 / (0.1686 / 4) TU = 311 d.
    far = dict(rf=[1.5, 0.0, 0.0], vf=[0.0, 1.5 ** -0.5, 0.0])
    with pytest.raises(UnreachableError, match="tf_days = 100"):
        PointToPoint(**ONE_AU_CIRCULAR, **far, sail=ESail(1.0), tf_days=100.0)
    PointToPoint(**ONE_AU_CIRCULAR, **far, sail=ESail(1.0), tf_days=400.0)


def test_identical_states_are_refused_unless_the_flight_time_is_fixed():
    """rf = r0, vf = v0: the minimum time is zero (the solvers ran 90 s to Infeasible)."""
    with pytest.raises(InputError, match="rf, vf = r0, v0"):
        PointToPoint(**ONE_AU_CIRCULAR, rf=[1.0, 0.0, 0.0], vf=[0.0, 1.0, 0.0])
    # 10 km away is still the same state (verification tolerance 100 km) ...
    with pytest.raises(InputError, match="tf = 0"):
        PointToPoint(**ONE_AU_CIRCULAR, rf=[1.0 + 10.0 / 1.495978707e8, 0.0, 0.0], vf=[0.0, 1.0, 0.0])
    # ... a return to the same state after a fixed time is a problem.
    p = PointToPoint(**ONE_AU_CIRCULAR, rf=[1.0, 0.0, 0.0], vf=[0.0, 1.0, 0.0], tf_days=365.25)
    assert p.tf_fixed * TU_DAYS == pytest.approx(365.25)


def test_cli_refuses_an_unreachable_target_in_one_line(tmp_path):
    res = CliRunner().invoke(app, ["transfer", "earth", "mars", "--depart", "2029-02-01", "--ac", "0.01"])
    assert res.exit_code == 2, res.output
    assert "no trajectory reaches the target" in res.output
    f = tmp_path / "same.json"
    f.write_text(json.dumps({"r0": [1, 0, 0], "v0": [0, 1, 0], "rf": [1, 0, 0], "vf": [0, 1, 0]}))
    res = CliRunner().invoke(app, ["transfer", "--problem", str(f)])
    assert res.exit_code == 2 and "no transfer" in res.output


@pytest.mark.parametrize("which", ["v0", "vf"])
def test_a_hyperbolic_state_is_refused_with_the_escape_speed(which):
    """A tester's hyperbolic v0 / vf ran over 300 s without an answer; esail handles elliptic
    orbits only. At 1 AU the escape speed is sqrt(2) AU/TU = 42.1 km/s."""
    states = dict(ONE_AU_CIRCULAR, rf=[-1.0, 0.0, 0.0], vf=[0.0, -1.0, 0.0])
    states[which] = [0.0, 1.5 if which == "v0" else -1.5, 0.0]
    with pytest.raises(InputError, match=f"^{which}: .*42.1"):
        PointToPoint(**states)
    states[which] = [0.0, 1.41 if which == "v0" else -1.41, 0.0]  # just below escape: accepted
    PointToPoint(**states)
