"""The Bezier shape-based method and the Bezier -> direct hybrid."""

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

import esail
from esail.methods import guess
from esail.methods.bezier import (Bezier, BezierShape, _build, _required_function, _worst_points,
                                  bernstein, bernstein_derivative, boundary_points, fit_control_points)
from esail.problem import Rendezvous
from esail.sail import ESail, PhotonSail
from esail.units import TU_DAYS

from conftest import assert_structured_derivatives_match, ONE_KM_AU, ONE_MM_S_VU

taus = st.floats(0.0, 1.0, allow_nan=False)
degrees = st.integers(1, 30)


# ------------------------------------------------------------------ Bernstein basis
@given(degrees, taus)
def test_bernstein_partition_of_unity_and_nonnegative(n, t):
    B = bernstein(n, [t])[0]
    assert np.all(B >= 0.0)
    assert B.sum() == pytest.approx(1.0, abs=1e-12)


@given(degrees, taus, st.integers(1, 2))
def test_derivatives_of_the_partition_of_unity_vanish(n, t, order):
    assert bernstein_derivative(n, [t], order)[0].sum() == pytest.approx(0.0, abs=1e-8 * n**order)


@given(degrees, taus)
def test_bernstein_symmetry(n, t):
    np.testing.assert_allclose(bernstein(n, [t])[0], bernstein(n, [1.0 - t])[0][::-1], atol=1e-14)


@given(st.integers(2, 20), taus, st.integers(1, 2))
def test_derivative_identity_matches_the_power_form(n, t, order):
    """dB_{j,n} from the identity equals the derivative of the expanded polynomial."""
    from numpy.polynomial import polynomial as Pn

    got = bernstein_derivative(n, [t], order)[0]
    for j in range(n + 1):
        # C(n,j) x^j (1-x)^(n-j) as power-series coefficients
        coeff = math.comb(n, j) * Pn.polymul([0.0] * j + [1.0], Pn.polypow([1.0, -1.0], n - j))
        want = Pn.polyval(t, Pn.polyder(coeff, order))
        assert got[j] == pytest.approx(want, abs=1e-9 * 4.0**n)


@given(st.integers(2, 20), taus, st.lists(st.floats(-5, 5), min_size=21, max_size=21))
def test_curve_derivative_is_the_degree_lowered_difference_curve(n, t, pts):
    """q'(t) = n sum_j (P_{j+1} - P_j) B_{j,n-1}(t): the control-point form of the identity."""
    P = np.array(pts[: n + 1])
    direct = bernstein_derivative(n, [t], 1)[0] @ P
    lowered = n * bernstein(n - 1, [t])[0] @ np.diff(P)
    assert direct == pytest.approx(lowered, abs=1e-9 * (1 + np.abs(P).max()) * n)


vec3 = st.lists(st.floats(-3, 3), min_size=3, max_size=3).map(np.array)


@given(st.integers(4, 30), vec3, vec3, vec3, vec3, st.integers(0, 1000))
def test_boundary_control_points_reproduce_the_boundary_states(n, q0, dq0, qf, dqf, seed):
    P = np.random.default_rng(seed).normal(size=(3, n + 1))
    P[:, 0], P[:, 1], P[:, n - 1], P[:, n] = boundary_points(q0, dq0, qf, dqf, n)
    shape = BezierShape(P, T=2.0)
    q, dq, _ = shape.coords([0.0, 1.0])
    scale = 1 + max(np.abs(v).max() for v in (q0, dq0, qf, dqf))
    np.testing.assert_allclose(q[:, 0], q0, atol=1e-12 * scale)
    np.testing.assert_allclose(q[:, 1], qf, atol=1e-12 * scale)
    np.testing.assert_allclose(dq[:, 0], dq0, atol=1e-11 * scale * n)
    np.testing.assert_allclose(dq[:, 1], dqf, atol=1e-11 * scale * n)


def test_least_squares_fit_reproduces_the_cubic_guess_exactly():
    problem = Rendezvous("mars", depart="2029-02-01", sail=ESail(1.0))
    r0, v0 = problem.departure_state()
    T = 8.7
    rf, vf = problem.arrival_state(T)
    sweep = (math.atan2(rf[1], rf[0]) - math.atan2(r0[1], r0[0])) % (2 * math.pi)
    cubic = guess.cubic_shape(r0, v0, rf, vf, T, sweep)
    n = 12
    fixed = boundary_points(cubic.q0, cubic.dq0, cubic.qf, cubic.dqf, n)
    shape = BezierShape(fit_control_points(cubic, n, fixed, np.linspace(0, 1, 150)), T)
    tau = np.linspace(0, 1, 37)
    for a, b in zip(shape.cartesian(tau), cubic.cartesian(tau)):
        np.testing.assert_allclose(a, b, atol=1e-12)
    # Boundary states: the Cartesian state of the shape is the departure state and the target's.
    r, v, _ = shape.cartesian([0.0, 1.0])
    assert np.linalg.norm(r[0] - r0) < ONE_KM_AU * 1e-6 and np.linalg.norm(v[0] - v0) < ONE_MM_S_VU
    assert np.linalg.norm(r[1] - rf) < ONE_KM_AU * 1e-6 and np.linalg.norm(v[1] - vf) < ONE_MM_S_VU


def test_flight_time_estimate_reproduces_the_study_earth_mars_value():
    """MODEL.md section 6: 8.74 TU for p0 = 1, pf = 1.5104 AU, a_c = 0.1686, Mars's inclination."""
    inc = math.radians(1.85)  # Mars's orbit to the ecliptic
    r0, v0 = np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    pf = 1.5104
    rf = np.array([0.0, pf, 0.0])
    vf = np.sqrt(1.0 / pf) * np.array([-math.cos(inc), 0.0, math.sin(inc)])
    assert guess.flight_time_estimate(r0, v0, rf, vf, 0.1686) == pytest.approx(8.74, abs=0.01)


def test_mean_rate_inward_averages_the_mean_motion_over_the_semi_major_axis():
    """Inward, the natural sweep's rate is the mean of a^-3/2 over a falling linearly from the
    departure's orbit to the arrival's; outward it stays the mean of the two ends' rates."""
    r0, v0 = np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    af = 0.387
    rf, vf = np.array([0.0, af, 0.0]), np.array([-af ** -0.5, 0.0, 0.0])
    assert guess._mean_rate(r0, v0, rf, vf) == pytest.approx(2.0 * (af ** -0.5 - 1.0) / (1.0 - af), rel=1e-12)
    assert guess._mean_rate(r0, v0, rf, vf) == pytest.approx(1.98, abs=0.01)
    # Outward (Mars's distance): unchanged, the ends' mean.
    a = 1.524
    rf, vf = np.array([0.0, a, 0.0]), np.array([-a ** -0.5, 0.0, 0.0])
    assert guess._mean_rate(r0, v0, rf, vf) == pytest.approx(0.5 * (1.0 + a ** -1.5), rel=1e-12)


@pytest.mark.parametrize("date", ["2028-02-10", "2029-01-01", "2029-07-21"])
def test_guesses_to_mercury_sweep_about_as_far_as_the_verified_optima(date):
    """Earth -> Mercury (E-sail 1 mm/s^2): the verified rendezvous sweep about 3 revolutions
    (2029-02-01: 3.13 in 613 d; 2028-02-10: 2.90 in 691 d). The ends' mean rate put the first
    guesses at 6 and 7 (2028-02-10) and 7 and 8 whole revolutions (2029-01-01, Mercury near
    perihelion at the estimate's arrival), from which the rendezvous of 2028-02-10 and its flyby
    gave up at the time budget."""
    problem = Rendezvous("mercury", date, sail=ESail(ac_mm_s2=1.0))
    cands = guess.candidates(problem, problem.sail.ac, count=4)
    assert cands[0].revs <= 4  # (5 and 6 on 2029-07-21 before)
    if date != "2029-07-21":  # there the shortest guess, 661 d, had 4.03 revolutions before too
        assert min(c.sweep for c in cands) / (2 * math.pi) <= 3.6


# ------------------------------------------------------------------ the attainable set
@given(st.floats(-0.3, 1.3), st.floats(0.0, 0.6), st.floats(0.0, 2 * math.pi),
       st.sampled_from([90.0, 50.0, 30.0]))
def test_acceleration_constraints_describe_the_attainable_set(x, y, clock, cap):
    """The witness-free constraints hold exactly where the sail's own geometry says "inside",
    except within 1e-6 of the boundary (where either answer is right)."""
    sail = ESail(1.0, alpha_max_deg=cap)
    r = 1.7
    A = sail.ac / r

    def accel(xx, yy):
        return A * np.array([xx, yy * math.cos(clock), yy * math.sin(clock)])

    def holds(a):
        return all(lo <= float(e) <= hi for e, lo, hi in sail.accel_constraints(a, r))

    a = accel(x, y)
    if holds(a) != sail.contains(a, r, tol=0.0):
        eps = 1e-6
        near = {sail.contains(accel(x + dx, y + dy), r, tol=0.0)
                for dx in (-eps, 0.0, eps) for dy in (-eps, 0.0, eps)}
        assert near == {True, False}, (x, y, cap)


def test_acceleration_constraints_on_the_boundary_and_off_it():
    sail = ESail(1.0)
    r = 1.0
    A = sail.ac
    full = sail.accel_from_angles(1.0, math.radians(30.0), 0.4, r)  # on the ball
    edge = 0.5 * sail.accel_from_angles(1.0, math.atan(math.sqrt(2.0)), 1.0, r)  # on the cone
    for a in (full, edge, np.zeros(3)):
        assert all(lo - 1e-12 <= float(e) <= hi + 1e-12 for e, lo, hi in sail.accel_constraints(a, r))
    for a in (1.01 * full, np.array([-0.01 * A, 0, 0]), np.array([0.3 * A, 0.2 * A, 0.0])):
        assert not all(lo <= float(e) <= hi for e, lo, hi in sail.accel_constraints(a, r))
    assert ESail(1.0, throttle="on").accel_constraints(full, r) is None


# ------------------------------------------------------------------ the NLP
def test_structured_derivatives_equal_casadis_own():
    problem = Rendezvous("mars", depart="2029-02-01", sail=ESail(1.0))
    nlp = _build(problem, 7, 15)
    x, g = nlp["nlp"]["x"], nlp["nlp"]["g"]
    rng = np.random.default_rng(3)
    w0 = np.concatenate([[8.7], 1.0 + 0.3 * rng.normal(size=x.numel() - 1)])
    ref = [3.0, 8.7, 0.5]
    lam = rng.normal(size=g.numel())
    assert_structured_derivatives_match(nlp, w0, ref, lam)


@pytest.mark.parametrize("kw", [{}, {"arrive": "orbit"}, {"arrive": "flyby"}, {"vinf_depart_km_s": 2.0},
                                {"r_min_au": 0.9}], ids=["rendezvous", "orbit", "flyby", "vinf", "r_min"])
def test_structured_derivatives_with_witness_controls_equal_casadis_own(kw):
    """The photon sail's NLP (a witness control per check point) assembles its derivatives
    like the E-sail's, the witnesses entering through the identity: CasADi's own agree."""
    problem = Rendezvous("mars", depart="2029-02-01", sail=PhotonSail(1.0), **kw)
    nlp = _build(problem, 7, 15)
    assert nlp["witness"] and "hess_lag" in nlp["options"]
    x, g = nlp["nlp"]["x"], nlp["nlp"]["g"]
    rng = np.random.default_rng(3)
    w0 = np.concatenate([[8.7], 1.0 + 0.3 * rng.normal(size=x.numel() - 1)])
    assert_structured_derivatives_match(nlp, w0, [3.0, 8.7, 0.5], rng.normal(size=g.numel()))


@given(st.lists(st.floats(-2.0, 2.0), min_size=9, max_size=9), st.floats(0.4, 3.0), st.floats(2.0, 30.0),
       st.floats(0.2, 3.0))
def test_the_velocity_free_frame_gives_the_same_constraints_as_rtn(y, rho, tf, cap):
    """The NLP checks S in (r_hat, theta_hat, r_hat x theta_hat); RTN differs from it by a
    rotation about r_hat, which leaves a_R and |a_perp| and so every constraint unchanged."""
    import casadi as ca

    assume(abs(y[3]) > 1e-2)  # RTN needs an angular momentum
    sail = ESail(cap)
    q = np.array([rho, y[0], 0.3 * y[1]])
    dq, ddq = np.array(y[2:5]), np.array(y[5:8])
    a_rtn, r = (np.asarray(v, dtype=float).ravel() for v in _required_function(sail)(q, dq, ddq, tf))
    a_rad, r2 = (np.asarray(v, dtype=float).ravel() for v in _required_function(sail, "radial")(q, dq, ddq, tf))
    assert a_rad[0] == pytest.approx(a_rtn[0], rel=1e-12, abs=1e-15)
    assert np.hypot(*a_rad[1:]) == pytest.approx(np.hypot(*a_rtn[1:]), rel=1e-10, abs=1e-15)
    for (e1, _, _), (e2, _, _) in zip(sail.accel_constraints(ca.DM(a_rtn), float(r[0])),
                                      sail.accel_constraints(ca.DM(a_rad), float(r2[0]))):
        assert float(e1) == pytest.approx(float(e2), rel=1e-9, abs=1e-12)


def test_refinement_adds_the_peaks_of_each_excursion_above_the_threshold():
    dist = np.array([0, 0, 2e-4, 5e-4, 3e-4, 0, 0, 2e-4, 2e-4, 0, 5e-5, 0, 9e-4])
    assert _worst_points(dist, 1e-4, np.array([0, 6])).tolist() == [3, 8, 12]
    assert _worst_points(dist, 1e-4, np.array([3])).tolist() == [8, 12]  # enforced: not again
    assert _worst_points(dist, 1e-3, np.array([0])).size == 0


def test_bad_settings_are_named():
    with pytest.raises(esail.InputError, match="degree"):
        Bezier(degree=3)
    with pytest.raises(esail.InputError, match="check_points"):
        Bezier(degree=20, check_points=12)
    with pytest.raises(esail.InputError, match="revs"):
        Bezier(revs=-1)
    with pytest.raises(esail.InputError, match="initial_points"):
        Bezier(initial_points=5)
    with pytest.raises(esail.InputError, match="refine_tol"):
        Bezier(refine_tol=0.01)
    problem = Rendezvous("mars", depart="2029-02-01", sail=ESail(1.0, throttle="on"))
    with pytest.raises(esail.InputError, match="hybrid"):
        Bezier().solve(problem)


# ------------------------------------------------------------------ Earth -> Mars
@pytest.fixture(scope="module")
def mars():
    return Rendezvous("mars", depart="2029-02-01", sail=ESail(1.0))


@pytest.fixture(scope="module")
def direct_mars(mars):
    sol = esail.solve(mars, esail.Direct(candidates=1))
    assert sol.verified, sol.verification
    return sol


@pytest.fixture(scope="module")
def bezier_run(mars):
    # The revolution count is forced to keep the suite fast; the hybrid test below runs the
    # Bezier method's own candidate search.
    method = esail.Bezier(degree=12, revs=0)
    best = method.best(method.solve_shapes(mars))
    return method, best


@pytest.fixture(scope="module")
def bezier_mars(mars, bezier_run):
    method, best = bezier_run
    return method.to_solution(mars, best)


def test_bezier_earth_mars_is_feasible_and_within_one_percent_of_the_direct_optimum(bezier_mars, direct_mars):
    sol = bezier_mars
    assert sol.converged, sol.solver_status
    f = sol.info["feasibility"]
    assert f["feasible"] and f["max_violation"] <= 1e-3 and f["dense_points"] >= 10 * 150
    assert sol.tf_days == pytest.approx(direct_mars.tf_days, rel=0.01)
    # A shape obeys the same dynamics with a continuous control; it cannot beat the optimum
    # of the piecewise-constant problem by more than the discretisations differ.
    assert sol.tf_days > direct_mars.tf_days * (1 - 2e-3)
    assert sol.method["name"] == "bezier" and sol.method["degree"] == 12
    assert len(sol.info["initial_guess"]["t_tu"]) == len(sol.t_nodes)
    v = sol.verification
    assert v is not None and v["position_miss_km"] > 0 and v["max_control_violation"] == 0.0


def test_adaptive_check_points_stay_few_and_are_measured_on_the_dense_grid(bezier_mars):
    f = bezier_mars.info["feasibility"]
    # far fewer constraint rows than the 150 uniform points of the study's scheme, and the
    # excursion between them measured on 1501 points, below the refinement target
    assert 40 <= f["check_points"] < 150 and f["dense_points"] == 1501
    assert f["max_violation"] <= 1e-4


def test_a_shape_that_leaves_the_set_between_check_points_is_reported_infeasible(mars):
    """20 check points without refinement: IPOPT meets S at every one of them, the dense grid
    shows the excursions between them, and the Solution says so instead of claiming a flight."""
    method = esail.Bezier(degree=12, revs=0, initial_points=20, max_rounds=0)
    best = method.best(method.solve_shapes(mars))
    assert best.converged and not best.feasible
    f = best.feasibility
    assert f["check_points"] == 20 and f["dense_points"] == 1501
    assert f["max_violation"] > 1e-3 and f["points_outside"] > 0
    sol = method.to_solution(mars, best)
    assert not sol.converged and "infeasible shape" in sol.solver_status


def test_bezier_miss_is_limited_by_piecewise_constant_sampling(mars, bezier_run, bezier_mars):
    """More segments of the same shape's projected controls: the miss falls steeply."""
    method, best = bezier_run
    fine = method.to_solution(mars, best, segments=600)
    coarse = bezier_mars.verification
    assert fine.verification["position_miss_km"] < coarse["position_miss_km"] / 5.0
    assert fine.verification["max_segment_defect_km"] < coarse["max_segment_defect_km"] / 20.0


def test_bezier_solution_round_trips_through_json(bezier_mars, tmp_path):
    paths = bezier_mars.write(tmp_path)
    back = esail.Solution.from_json(paths["solution"])
    assert back.method["name"] == "bezier"
    assert back.info["feasibility"]["max_violation"] == pytest.approx(bezier_mars.info["feasibility"]["max_violation"])
    assert back.tf_days == pytest.approx(bezier_mars.tf_days, abs=1e-9)


def test_hybrid_equals_direct_on_earth_mars(mars, direct_mars):
    sol = esail.solve(mars, esail.Hybrid())
    assert sol.verified, sol.verification
    assert sol.method["name"] == "hybrid"
    assert sol.info["warm_start"] == "bezier"
    assert sol.info["bezier"]["feasible"]
    assert sol.tf_days == pytest.approx(direct_mars.tf_days, rel=1e-3)


def test_a_candidate_already_outrun_by_a_feasible_shape_is_not_refined(mars):
    """Earth -> Mars 2029: the revs-0 shape (504 d) is feasible; the revs-1 candidate's first
    solve gives about 1140 d, which more check points could only lengthen, so it is neither
    refined nor tried again from a second flight-time guess."""
    results = Bezier(degree=12).solve_shapes(mars)
    first, *others = results
    assert first.revs == 0 and first.feasible and first.shape.T * TU_DAYS < 510
    assert [r.revs for r in others] == [1]
    outrun = others[0]
    assert outrun.outrun and outrun.converged and not outrun.feasible and "not refined" in outrun.status
    assert outrun.shape.T > first.shape.T * 1.05
    assert outrun.feasibility["refinement_rounds"] == 0


def test_a_shape_found_again_from_another_guess_is_not_a_rival():
    """The hybrid's rivals: another count's feasible shape with the best one's flight time is
    that shape again (Earth -> Mars 2030-10-27, revs 0 and 1 at 664.5717653 d), one 3 % longer
    is a rival, one 10 % longer is not."""
    from types import SimpleNamespace

    from esail.methods.hybrid import RIVAL_MARGIN, _rivals

    def shape(revs, T, feasible=True):
        return SimpleNamespace(revs=revs, feasible=feasible, shape=SimpleNamespace(T=T))

    best = shape(1, 11.4327)
    same, close, far = shape(0, 11.4327 * (1 + 1e-12)), shape(2, 11.4327 * 1.03), shape(3, 11.4327 * 1.1)
    assert RIVAL_MARGIN == 0.05
    assert _rivals([best, same, close, far], best, RIVAL_MARGIN) == [close]


def test_with_no_feasible_shape_the_direct_stages_go_fewest_revolutions_first():
    """The hybrid's order of direct stages when no shape is feasible: per count its least
    infeasible shape, those whose Bezier NLP converged first (least infeasible first), then the
    others fewest revolutions first, the first and at most ``UNRANKED_RIVALS`` more; a count
    with no finite flight time is none. Earth -> Mercury 2029-01-01 (E-sail 1 mm/s^2), its four
    shapes as measured: only the 3-revolution one's direct stage verifies (616.03 d); the least
    infeasible (8) went first before, and the solve gave up at its budget."""
    from types import SimpleNamespace

    from esail.methods.hybrid import UNRANKED_RIVALS, _unranked

    def shape(revs, violation, converged=False, T=10.0):
        return SimpleNamespace(revs=revs, feasible=False, converged=converged, shape=SimpleNamespace(T=T),
                               feasibility={"max_violation": violation})

    seven, eight, twelve, three = shape(7, 1.21), shape(8, 0.88), shape(12, 24.5), shape(3, 1.76)
    assert _unranked([seven, eight, twelve, three]) == [three, seven, eight, twelve]

    four, four_again = shape(4, 0.51), shape(4, 0.6)
    five, six, six_worse, eight = shape(5, 0.78), shape(6, 1.77), shape(6, 2.5), shape(8, 1.03)
    stalled_nine, stalled_ten = shape(9, 3.0, converged=True), shape(10, 2.0, converged=True)
    no_time = shape(2, 0.1, T=float("nan"))
    assert UNRANKED_RIVALS == 3
    got = _unranked([six_worse, four_again, five, four, six, eight, stalled_nine, no_time, stalled_ten])
    assert got == [stalled_ten, stalled_nine, four, five]
    assert _unranked([no_time]) == []


def test_an_infeasible_shape_that_ran_off_starts_the_direct_stage_from_its_guess(monkeypatch):
    """With no feasible shape, a shape whose sweep ran to more than ``RAN_OFF_SWEEP`` times its
    guess's (Mars -> Earth 2030-08-18: 1.0 -> 12.1 revolutions, 509 -> 4556 d) is no warm start:
    the direct stage starts from that guess's (T, sweep), as the direct method's own candidate,
    with the direct method's cold settings. A shape whose flight time alone ran off (Earth ->
    Apollo 2030-01-01 always on: 244 -> 1117 d, 1.6 -> 3.1 revolutions, the better start), or any
    shape while one is feasible, starts the warm stage itself."""
    import math
    from types import SimpleNamespace

    from esail.methods import Direct
    from esail.methods.hybrid import RAN_OFF_START, RAN_OFF_SWEEP, WARM_START_IPOPT, Hybrid, _ran_off

    rev = 2.0 * math.pi

    def shape(T, sweep, guess_T=8.76, guess_sweep=1.0 * rev, feasible=False):
        return SimpleNamespace(revs=1, feasible=feasible, converged=False,
                               shape=SimpleNamespace(T=T, sweep=sweep, boundaries=None),
                               guess=SimpleNamespace(T=guess_T, sweep=guess_sweep))

    assert RAN_OFF_SWEEP == 3.0
    ran, slower = shape(78.4, 12.1 * rev), shape(19.2, 3.06 * rev, guess_T=4.2, guess_sweep=1.6 * rev)
    assert _ran_off(ran) and not _ran_off(slower)
    assert not _ran_off(shape(66.6, 8.73 * rev, guess_sweep=3.39 * rev))  # (Psyche -> Earth: 2.6 times)
    assert _ran_off(shape(5.0, 1.0 * rev, guess_sweep=3.1 * rev))  # (fewer revolutions too)
    assert not _ran_off(shape(78.4, 12.1 * rev, feasible=True))
    assert _ran_off(shape(float("nan"), float("nan")))

    calls = []
    unsolved = SimpleNamespace(converged=False, verified=False, info={})

    def from_shape(self, problem, cand, max_iter=None, **kw):
        calls.append(("cubic", cand.T, cand.sweep, cand.revs, self.lifted, dict(self.ipopt_options), max_iter))
        return unsolved

    def from_any_shape(self, problem, shape, sweep, max_iter=None, **kw):
        calls.append(("shape", shape.T, sweep, None, self.lifted, dict(self.ipopt_options), max_iter))
        return unsolved

    monkeypatch.setattr(Direct, "solve_from_shape", from_shape)
    monkeypatch.setattr(Direct, "solve_shape", from_any_shape)
    hybrid = Hybrid()
    sol = hybrid._from_shape(None, ran, max_iter=600, unranked=True)
    assert calls.pop() == ("cubic", 8.76, 1.0 * rev, 1, True, {}, 600)
    assert sol.info["warm_start"] == RAN_OFF_START
    hybrid._from_shape(None, slower, max_iter=600, unranked=True)
    assert calls.pop() == ("shape", 19.2, 3.06 * rev, None, False, WARM_START_IPOPT, 600)
    hybrid._from_shape(None, ran, unranked=False)  # (a feasible shape exists)
    assert calls.pop()[:2] == ("shape", 78.4)


def test_with_no_feasible_shape_the_rivals_stop_at_an_iteration_count_not_a_time(monkeypatch):
    """Once a direct stage has verified after n iterations of direct stages, the other
    shapes' stages run RIVAL_ITERATIONS_FACTOR * n iterations more (inside a share that stops
    IPOPT at that count), with or without a time budget: a count, so the answer is the same on
    any load (with a floor of RIVAL_MIN_ITERATIONS). Scripted stages: the first verifies 900 d
    after 100 iterations (the rivals may run to 400); the next verifies 800 d after 250 more; the third starts at 350 and is stopped at
    400 by its share; the fourth does not start."""
    from types import SimpleNamespace

    from esail import budget
    from esail.methods import Bezier
    from esail.methods.hybrid import RIVAL_ITERATIONS_FACTOR, RIVAL_MIN_ITERATIONS, Hybrid, _rival_iterations

    assert (RIVAL_ITERATIONS_FACTOR, RIVAL_MIN_ITERATIONS) == (3.0, 300)
    assert _rival_iterations(1237, 1000) == 1237 + 711  # (Icarus 2028 photon 1: its rival ended at +336)
    assert _rival_iterations(1039, 1000) == 1039 + 300  # the floor (Icarus 2029 photon 2: +199)

    def shape(revs, violation):
        return SimpleNamespace(revs=revs, feasible=False, converged=True, status="", iterations=10,
                               solve_time_s=0.0, solve_cpu_s=0.0,
                               shape=SimpleNamespace(T=10.0 + revs, sweep=6.3 * revs, boundaries=None),
                               guess=SimpleNamespace(T=10.0 + revs, sweep=6.3 * revs),
                               feasibility={"max_violation": violation, "check_points": 10})

    shapes = [shape(1, 0.1), shape(2, 0.2), shape(3, 0.3), shape(4, 0.4)]
    monkeypatch.setattr(Bezier, "solve_shapes", lambda self, problem: shapes)
    monkeypatch.setattr(Bezier, "build_time", lambda self, problem: 0.0)
    script = {1: (100, True, 900.0), 2: (250, True, 800.0), 3: (100, False, 700.0), 4: (50, True, 100.0)}

    for max_time_s in (None, 1000.0):
        seen = []

        def from_shape(self, problem, result, max_iter=None, unranked=False):
            run = budget.current()
            seen.append((result.revs, run.iterations, run.share_iterations, unranked))
            spend, verified, tf = script[result.revs]
            stop = run.share_iterations
            run.iterations = min(run.iterations + spend, stop) if stop is not None else run.iterations + spend
            ok = verified and (stop is None or run.iterations < stop)
            return SimpleNamespace(verified=ok, converged=ok, rank=(0 if ok else 3, tf), tf_days=tf,
                                   iterations=spend, solver_status="", info={}, build_time_s=0.0,
                                   solve_time_s=0.0, warnings=[])

        monkeypatch.setattr(Hybrid, "_from_shape", from_shape)
        problem = esail.Rendezvous("mars", depart="2029-02-01", sail=esail.ESail(1.0))
        sol = esail.solve(problem, Hybrid(fallback=False), max_time_s=max_time_s)
        assert seen == [(1, 0, None, True), (2, 100, 400, True), (3, 350, 400, True)]
        assert sol.tf_days == 800.0
        # Each stage's outcome and its own iterations, the kept one marked.
        got = [(s["stage"], s["revs"], s["iterations"], s["verified"], s["tf_days"], s["kept"])
               for s in sol.info["bezier"]["direct_stages"]]
        assert got == [("shape", 1, 100, True, 900.0, False), ("rival", 2, 250, True, 800.0, True),
                       ("rival", 3, 50, False, 700.0, False)]


def test_a_guess_that_passes_a_feasible_shape_and_leaves_it_returns_that_shape():
    """The spiral 1 -> 0.5 AU (photon sail 1 mm/s^2, 3000-day bound; the grid's, throttle
    freed as the hybrid's Bezier stage frees it): IPOPT's path for the 2-revolution guess
    passes below a 3e-9 constraint violation by iteration 25 and ends at its cap far from it
    (before 2026-12-24 the guess came back unconverged; the hybrid then gave up after 115 s).
    Now the kept shape is converged and within the kept violation at its check points."""
    r0, v0 = [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]
    phase = math.radians(300.0)
    rf = [0.5 * math.cos(phase), 0.5 * math.sin(phase), 0.0]
    vf = [-(0.5 ** -0.5) * math.sin(phase), (0.5 ** -0.5) * math.cos(phase), 0.0]
    problem = esail.problem_from_dict({"kind": "point_to_point", "r0": r0, "v0": v0, "rf": rf,
                                       "vf": vf, "max_days": 3000, "ac_mm_s2": 1.0,
                                       "throttle": "free", "sail": "photon"})
    method = Bezier()
    cand = [c for c in guess.candidates(problem, problem.sail.ac, count=method.candidates)
            if c.revs == 2][0]
    res = method.solve_candidate(problem, cand)
    assert res.converged and "kept the feasible iterate" in res.status, res.status
    assert 300 < res.shape.T * TU_DAYS < 700


def test_leaving_earlier_never_arrives_later_with_a_free_throttle():
    """With a free throttle, leaving Earth earlier can always arrive as early as leaving later
    (coast along Earth's orbit, then fly the later transfer): the arrival epoch cannot decrease
    with the departure date. Earth -> Mars 2028-05-20 (E-sail 1 mm/s^2) arrived 1057.90 d later,
    2031-04-11, while leaving 2028-07-29 arrives 690.71 d later, 2030-06-19: its later guess (762
    d, 1 revolution), capped at twice the first shape's iterations, had run off to 3572 d and
    was never a direct stage's start (``SHORTER_GUESS_FULL_CAP``; 753.86 d now)."""
    from esail.units import DAY_S

    sail = ESail(ac_mm_s2=1.0)
    early = esail.solve(Rendezvous("mars", depart="2028-05-20", sail=sail), esail.Hybrid())
    late = esail.solve(Rendezvous("mars", depart="2028-07-29", sail=sail), esail.Hybrid())
    assert early.verified and late.verified
    arrival = lambda sol: sol.problem.et0 + sol.tf_days * DAY_S  # noqa: E731
    assert arrival(early) <= arrival(late) + DAY_S, (early.tf_days, late.tf_days)
