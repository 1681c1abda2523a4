"""The Bezier method's shapes for the boundary kinds they can represent (issue 13): a flyby
(the end velocity free), an orbit arrival (the phase free) and a departure v-infinity (the
start velocity free within its bound); and a clear refusal of what they cannot.

Earth -> Mars 2029-02-01, a_c = 1 mm/s^2, one revolution count (0) to stay fast: each shape
solves in about a second.
"""

import numpy as np
import pytest

import esail
from conftest import assert_structured_derivatives_match, ONE_KM_AU, ONE_M_S_VU
from esail import ESail, Rendezvous
from esail.methods.bezier import UnsupportedProblem, _build, unsupported
from esail.units import TU_S, VU_KM_S

DATE = "2029-02-01"


def _problem(**kw):
    return Rendezvous("mars", depart=DATE, sail=ESail(1.0), **kw)


def _result(problem):
    method = esail.Bezier(revs=0)
    best = method.best(method.solve_shapes(problem))
    assert best.feasible, best.status
    return method, best


def _shape(problem):
    return _result(problem)[1].shape


def _end(problem, shape):
    """The shape's end state (r, v) and its arrival epoch (TDB s)."""
    r, v, _ = shape.cartesian(np.array([0.0, 1.0]))
    return r, v, problem.et0 + shape.T * TU_S


@pytest.fixture(scope="module")
def rendezvous_tf():
    return _shape(_problem()).T


def test_a_flyby_shape_ends_on_the_target_with_its_velocity_free(rendezvous_tf):
    problem = _problem(arrive="flyby")
    shape = _shape(problem)
    r, v, et_arr = _end(problem, shape)
    r_t, v_t = problem.arrival_boundary.source.state(et_arr)
    assert np.linalg.norm(r[-1] - r_t) < ONE_KM_AU
    # The arrival velocity is free: the fast flyby arrives several km/s relative to Mars.
    vinf = np.linalg.norm(v[-1] - v_t) * VU_KM_S
    assert vinf > 3.0
    assert shape.boundaries["arrival"]["vinf_speed_km_s"] == pytest.approx(vinf, rel=1e-9)
    # The start is still pinned to the Earth's state.
    r_e, v_e = problem.departure_state()
    assert np.linalg.norm(v[0] - v_e) < ONE_M_S_VU * 1e-3
    assert shape.T <= rendezvous_tf


def test_a_bounded_flyby_shape_meets_its_arrival_speed_bound():
    problem = _problem(arrive="flyby", vinf_arrive_max_km_s=5.0)
    shape = _shape(problem)
    r, v, et_arr = _end(problem, shape)
    r_t, v_t = problem.arrival_boundary.source.state(et_arr)
    assert np.linalg.norm(r[-1] - r_t) < ONE_KM_AU
    assert np.linalg.norm(v[-1] - v_t) <= 5.0 / VU_KM_S + ONE_M_S_VU


def test_an_orbit_shape_ends_on_the_target_orbit_at_its_solved_shift(rendezvous_tf):
    problem = _problem(arrive="orbit")
    shape = _shape(problem)
    r, v, et_arr = _end(problem, shape)
    shift = shape.boundaries["arrival"]["shift_tu"]
    lo, hi = problem.arrival_boundary.shift_bounds
    assert lo <= shift <= hi
    r_t, v_t = problem.arrival_boundary.source.state(et_arr + shift * TU_S)
    assert np.linalg.norm(r[-1] - r_t) < ONE_KM_AU
    assert np.linalg.norm(v[-1] - v_t) < ONE_M_S_VU
    assert shape.T <= rendezvous_tf


def test_a_departure_excess_shape_leaves_within_its_bound(rendezvous_tf):
    problem = _problem(vinf_depart_km_s=3.0)
    method, best = _result(problem)
    shape = best.shape
    r, v, _ = _end(problem, shape)
    r_e, v_e = problem.departure_state()
    assert np.linalg.norm(r[0] - r_e) < ONE_KM_AU * 1e-3
    speed = np.linalg.norm(v[0] - v_e) * VU_KM_S
    assert speed <= 3.0 + 1e-6
    assert shape.boundaries["departure"]["vinf_speed_km_s"] == pytest.approx(speed, rel=1e-9)
    assert shape.T <= rendezvous_tf
    # The reported solution re-integrates from that excess (honestly unverified: sampling).
    sol = method.to_solution(problem, best)
    assert sol.verification["departure_vinf_km_s"] == pytest.approx(speed, rel=1e-6)
    assert sol.verification["departure_vinf_ok"]


def test_a_given_departure_excess_shifts_the_start_velocity():
    vec = np.array([1.0, 1.0, 0.0])
    problem = _problem(vinf_depart_vector_km_s=tuple(vec))
    nlp = _build(problem, 12, 40)
    assert nlp["layout"]["ns"] == 1 + 3 * 9  # no variable added: P_1 is fixed, shifted
    shape = _shape(problem)
    r, v, _ = _end(problem, shape)
    np.testing.assert_allclose((v[0] - problem.departure_state()[1]) * VU_KM_S, vec, atol=1e-9)


@pytest.mark.parametrize("kw, added", [({"arrive": "flyby"}, 3), ({"arrive": "orbit"}, 1),
                                       ({"vinf_depart_km_s": 3.0}, 3),
                                       ({"arrive": "flyby", "vinf_arrive_min_km_s": 4.0}, 3)])
def test_structured_derivatives_equal_casadis_own_for_every_boundary_kind(kw, added):
    n = 7
    nlp = _build(_problem(**kw), n, 15)
    x, g = nlp["nlp"]["x"], nlp["nlp"]["g"]
    assert x.numel() == 1 + 3 * (n - 3) + added
    rng = np.random.default_rng(5)
    w0 = np.concatenate([[8.7], 1.0 + 0.3 * rng.normal(size=x.numel() - 1)])
    if nlp["layout"]["delta"] is not None:
        w0[nlp["layout"]["delta"]] = 0.4
    ref = [3.0, 8.7, 0.5]
    lam = rng.normal(size=g.numel())
    assert_structured_derivatives_match(nlp, w0, ref, lam)


def test_what_the_shapes_cannot_pose_is_refused_by_name():
    for kind in ({}, {"arrive": "flyby"}, {"arrive": "orbit"}, {"vinf_depart_km_s": 3.0}):
        assert unsupported(_problem(**kind)) is None
    impactor = _problem(arrive="flyby", objective="max-vinf", max_days=400)
    # The reason is the objective, not the flyby the shapes now pose.
    assert unsupported(impactor) == "the objective max-vinf"
    with pytest.raises(UnsupportedProblem, match="objective max-vinf.*--method direct"):
        esail.Bezier().solve(impactor)
    # The hybrid says why it runs no Bezier stage, for that and for a distance limit.
    from esail.methods.hybrid import bezier_skipped

    assert "max-vinf" in bezier_skipped(impactor)
    assert "distance limit" in bezier_skipped(_problem(r_min_au=0.9))
    assert bezier_skipped(_problem(arrive="orbit")) is None


def test_a_distance_limit_is_posed_at_the_check_points_and_measured_between_them(rendezvous_tf):
    # Limits the free shape already meets (Earth -> Mars stays within 0.985 to 1.546 AU)
    # change nothing.
    problem = _problem(r_min_au=0.9, r_max_au=10.0)
    method, best = _result(problem)
    assert best.shape.T == pytest.approx(rendezvous_tf, rel=1e-6)
    assert best.feasibility["max_path_excess_km"] == 0.0
    # A limit the shape oversteps is measured on the dense grid, in km.
    tight = _problem(r_max_au=1.5)
    excess = method._path_excess(tight, best.shape)
    assert excess.max() == pytest.approx((1.5456 - 1.5) * 1.495978707e8, rel=1e-2)
    nlp = _build(tight, 12, 40)
    # Each point's last row: |r|^2, esail.boundaries.PATH_MARGIN_KM (1000 km) inside the limit.
    assert nlp["ubg"][nlp["nc"] - 1] == pytest.approx((1.5 - 1000.0 / 1.495978707e8) ** 2, rel=1e-12)


def test_an_orbit_phase_on_its_bound_is_resumed_a_target_period_away():
    from esail.methods.bezier import ShapeResult, BezierShape, _layout, _wrapped_phase

    problem = _problem(arrive="orbit")
    lo, hi = (float(b[0]) for b in problem.arrival_boundary.variable_bounds())
    nlp = {"layout": _layout(problem, 12)}
    rate = 2 * np.pi / (0.9 * (hi - lo))  # rad/TU: a period a little shorter than the range
    ref = [3.0, 8.7, rate]

    def result(delta):
        shape = BezierShape(np.zeros((3, 13)), 8.0, delta)
        return ShapeResult(shape, shape, 0, True, "ok", 10, 0.1, {"feasible": True, "max_violation": 0.0})

    start, ref_w = _wrapped_phase(problem, nlp, result(hi), ref)
    assert start.delta_tu == pytest.approx(hi - 2 * np.pi / rate, rel=1e-12)
    np.testing.assert_array_equal(start.P, np.zeros((3, 13)))  # the same shape
    # the unwrapping line read at the moved target epoch gives the azimuth it gave before
    line = lambda r, t: r[0] + r[2] * (t - r[1])  # noqa: E731
    assert line(ref_w, 8.0 + start.delta_tu) == pytest.approx(line(ref, 8.0 + hi), abs=1e-12)
    assert _wrapped_phase(problem, nlp, result(0.5 * hi), ref) is None  # inside: nothing to do


@pytest.mark.parametrize("kw", [{"arrive": "flyby"}, {"arrive": "orbit"}, {"vinf_depart_km_s": 3.0}])
def test_the_hybrid_starts_its_direct_stage_from_the_boundary_shape(kw):
    problem = _problem(**kw)
    sol = esail.solve(problem, esail.Hybrid(revs=0))
    assert sol.info["bezier"] is not None and sol.info["warm_start"] == "bezier"
    assert sol.verified, sol.verification
    # the shape's excess and phase started the direct NLP's: it moved them little
    shape_b = sol.info["bezier"]
    assert sol.tf_days <= shape_b["tf_days"] + 1e-6
    assert sol.iterations < 60  # direct alone, cold: 73 to 174 (Mars 2029-02-01)
