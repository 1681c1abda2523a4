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


# ------------------------------------------------------------------ the thrust cone's bound
@settings(max_examples=200, deadline=None)
@given(kappa=st.floats(0.0, 1.0), pitch=st.floats(0.0, math.pi / 2), clock=st.floats(-math.pi, math.pi),
       r=st.floats(0.05, 40.0), cap=st.floats(1.0, 90.0), kind=st.sampled_from(["esail", "photon"]))
def test_every_control_lies_in_the_sails_thrust_cone(kappa, pitch, clock, r, cap, kind):
    """The premise of gravity_bound_tu: |a_perp| <= cone_tangent * a_r for every control."""
    sail = ESail(0.7, alpha_max_deg=cap) if kind == "esail" else PhotonSail(0.7, alpha_max_deg=min(cap, 89.0))
    a = sail.accel_from_angles(kappa, min(pitch, sail.alpha_max), clock, r)
    assert a[0] >= 0.0
    assert math.hypot(a[1], a[2]) <= sail.cone_tangent() * a[0] * (1.0 + 1e-12) + 1e-300


def test_a_photon_sail_without_a_pitch_cap_has_no_cone():
    assert PhotonSail(1.0).cone_tangent() is None


def _random_flight(sail, seed: int, days: float = 3000.0, arcs: int = 60):
    """States along a flight from the 1 AU circular orbit under random piecewise-constant
    controls (throttle, pitch, clock), the sail's own thrust model and the Sun's gravity."""
    from scipy.integrate import solve_ivp

    from esail.dynamics import gravity, rtn_to_inertial

    rng = np.random.default_rng(seed)
    y = np.array([1.0, 0.0, 0.0, 0.0, 1.0, 0.0])
    t_arc = days / TU_DAYS / arcs
    out = [(0.0, y)]
    for j in range(arcs):
        kappa, pitch, clock = rng.uniform(0, 1), rng.uniform(0, sail.alpha_max), rng.uniform(-math.pi, math.pi)
        if 0.5 * y[3:] @ y[3:] - 1 / np.linalg.norm(y[:3]) > -0.15:
            # Near escape (a strong sail gets there within an arc): lean against the motion.
            pitch, clock = min(math.atan(math.sqrt(2.0)), sail.alpha_max), math.pi

        def rhs(_, s):
            r, v = s[:3], s[3:]
            a = rtn_to_inertial(sail.accel_from_angles(kappa, pitch, clock, float(np.linalg.norm(r))), r, v)
            return np.concatenate([v, gravity(r) + a])

        sol = solve_ivp(rhs, (0.0, t_arc), y, method="DOP853", rtol=1e-11, atol=1e-13, dense_output=True)
        for tau in np.linspace(0.0, t_arc, 9)[1:]:
            out.append((j * t_arc + tau, sol.sol(tau)))
        y = sol.y[:, -1]
        if np.linalg.norm(y[:3]) > 60.0 or 0.5 * y[3:] @ y[3:] - 1 / np.linalg.norm(y[:3]) > 0:
            break  # (escaped: the bound concerns bound orbits' arrivals, and the test needs none)
    return out


@pytest.mark.parametrize("ac, seed", [(0.1, 1), (1.0, 2), (5.0, 3), (20.0, 4), (50.0, 5)])
def test_angular_momentum_grows_no_faster_than_gravity_allows(ac, seed):
    """Along any flight, H = |h| - k r r_dot obeys d(H^3)/dt <= 3 c, and H' = |h| + k r r_dot
    obeys d(H'^3)/dt >= -3 c (c = k (1 + k^2) / 4): integrated here under random controls at
    0.1 to 50 mm/s^2 (the bound is a_c-free, so a strong sail is where it would fail), checked
    between every pair of samples."""
    sail = ESail(ac)
    k = sail.cone_tangent()
    c = k * (1 + k * k) / 4
    flight = _random_flight(sail, seed, days=3000.0 / max(1.0, ac) ** 0.5, arcs=120)
    assert len(flight) > 20
    t = np.array([f[0] for f in flight])
    ys = np.array([f[1] for f in flight])
    h = np.linalg.norm(np.cross(ys[:, :3], ys[:, 3:]), axis=1)
    w = np.sum(ys[:, :3] * ys[:, 3:], axis=1)
    up, down = h - k * w, h + k * w
    # (the inequalities hold while H and H' stay positive: up to the first sample where either is not)
    n = int(np.argmax((up <= 0) | (down <= 0))) if np.any((up <= 0) | (down <= 0)) else len(t)
    assert n > 20
    t, up, down = t[:n], up[:n], down[:n]
    assert np.ptp(up) > 0.01  # (the controls did move h)
    for i in range(len(t)):
        later = slice(i + 1, None)
        assert np.all(up[later] ** 3 - up[i] ** 3 <= 3 * c * (t[later] - t[i]) * (1 + 1e-9) + 1e-12)
        assert np.all(down[later] ** 3 - down[i] ** 3 >= -3 * c * (t[later] - t[i]) * (1 + 1e-9) - 1e-12)


def test_a_target_no_esail_reaches_in_time_is_refused_whatever_ac():
    """Earth -> Uranus (E-sail, 5 mm/s^2): the torque bound allows 150 d, the cone 15 283 d, past
    the default 7300-day bound: refused at once, as no --ac would help."""
    from esail.problem import gravity_bound_tu

    with pytest.raises(UnreachableError) as err:
        Rendezvous("uranus", "2030-01-01", sail=ESail(5.0))
    e = err.value
    assert 15000.0 < e.min_days < 16000.0 and e.max_days == pytest.approx(7300.0)
    assert e.ac_mm_s2_needed == math.inf
    assert "whatever --ac" in str(e) and "--arrive flyby" in str(e)
    # A shorter bound on a nearer target; a flyby (free arrival velocity) and an uncapped photon
    # sail have no such bound.
    with pytest.raises(UnreachableError, match="max_days"):
        Rendezvous("jupiter", "2031-01-01", sail=ESail(10.0), max_days=1500)
    Rendezvous("jupiter", "2031-01-01", sail=ESail(10.0), max_days=2100)
    Rendezvous("uranus", "2030-01-01", sail=ESail(5.0), arrive="flyby")
    Rendezvous("uranus", "2030-01-01", sail=PhotonSail(5.0))
    p = Rendezvous("jupiter", "2031-01-01", sail=ESail(1.0))
    # Below the flight times found: 3685.93 d (the study's case, 1 mm/s^2), 3615.76 d (2 mm/s^2).
    assert 1900.0 < gravity_bound_tu(p) * TU_DAYS < 2000.0


def test_the_cone_bound_lies_below_a_verified_flight():
    """The bound against the solver: Earth -> Mercury 2030-01-01 at 2 mm/s^2 (E-sail) is one of
    the grid's closest to its bound (353.0 d against 140.3 d); here Earth -> Mars, solved."""
    import esail
    from esail.problem import gravity_bound_tu

    p = Rendezvous("mars", "2029-02-01", sail=ESail(1.0))
    sol = esail.solve(p)
    assert sol.verified
    assert sol.tf_days > gravity_bound_tu(p) * TU_DAYS > 100.0


def test_a_sail_too_weak_and_too_coned_hears_of_its_torque_first():
    """Earth -> Jupiter at 0.1 mm/s^2 within 1500 d fails both bounds (torque: about 17 600 d;
    cone: 1995 d): the torque's message comes first, naming the --ac that passes it."""
    with pytest.raises(UnreachableError) as err:
        Rendezvous("jupiter", "2031-01-01", sail=ESail(0.1), max_days=1500)
    assert err.value.ac_mm_s2_needed < math.inf and err.value.min_days > 15000.0
    assert "largest torque" in str(err.value)
