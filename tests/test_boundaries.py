"""Boundaries (esail.boundaries): what each end adds to the NLP, how it checks itself, and the
inputs it refuses. No solves here (the physics of the kinds: test_boundaries_physics.py)."""

import math

import casadi as ca
import numpy as np
import pytest

from esail.boundaries import Arrival, CircularOrbit, Departure, FixedStateSource, Flyby, OrbitOf, PathLimits
from esail.errors import InputError
from esail.methods import direct
from esail.problem import PointToPoint, Rendezvous, problem_from_dict
from esail.units import AU_KM, TU_S, VU_KM_S

R0, V0 = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
RF, VF = np.array([0.0, 1.5, 0.0]), np.array([-1.5 ** -0.5, 0.0, 0.0])


def _rows(end, x, epoch=0.0, z=()):
    fn = end.source.casadi_state()
    t = ca.SX.sym("t")
    state = ca.Function("s", [t], [fn(t * TU_S)])
    rows = end.constraints(ca.DM(x), epoch, state, ca.DM(list(z)))
    return np.asarray(ca.evalf(ca.vertcat(*rows))).ravel()


def test_departure_excess_rows_vanish_on_the_excess_and_bound_its_magnitude():
    dep = Departure(FixedStateSource(R0, V0), vinf_max_km_s=3.0)
    assert dep.kind == "vinf-bounded" and dep.variables == 3 and not dep.pinned
    vinf = np.array([0.0, 2.0, 0.0]) / VU_KM_S
    g = _rows(dep, np.concatenate([R0, V0 + vinf]), z=vinf)
    lo, hi = dep.constraint_bounds()
    assert np.allclose(g[:6], 0.0, atol=1e-15)
    assert lo[-1] <= g[-1] <= hi[-1]  # |vinf|^2 within (3 km/s)^2
    assert hi[-1] == pytest.approx((3.0 / VU_KM_S) ** 2)
    assert dep.values(vinf)["vinf_speed_km_s"] == pytest.approx(2.0)
    assert dep.values(vinf)["c3_km2_s2"] == pytest.approx(4.0)
    r, v = dep.start_state(0.0, dep.values(vinf))
    assert np.allclose(v, V0 + vinf)


def test_a_given_excess_vector_has_no_variables_and_shifts_the_start_velocity():
    dep = Departure(FixedStateSource(R0, V0), vinf_km_s=(1.0, 0.0, 0.0))
    assert dep.kind == "vinf-vector" and dep.variables == 0 and not dep.pinned
    g = _rows(dep, np.concatenate([R0, V0 + np.array([1.0, 0, 0]) / VU_KM_S]))
    assert np.allclose(g, 0.0, atol=1e-15)
    with pytest.raises(InputError, match="not both"):
        Departure(FixedStateSource(R0, V0), vinf_max_km_s=1.0, vinf_km_s=(1.0, 0.0, 0.0))


def test_a_flyby_matches_the_position_only_and_checks_its_speed_bounds():
    target = FixedStateSource(RF, VF)
    fly = Flyby(target, vinf_min_km_s=5.0, vinf_max_km_s=9.0)
    assert fly.kind == "flyby" and fly.matches_velocity is False and not fly.pinned
    v_end = VF + np.array([0.0, 7.0, 0.0]) / VU_KM_S
    g = _rows(fly, np.concatenate([RF, v_end]))
    assert len(g) == 4 and np.allclose(g[:3], 0.0)
    assert g[3] == pytest.approx((7.0 / VU_KM_S) ** 2)
    ok = fly.check(np.concatenate([RF, v_end]), 0.0, None)
    assert ok["arrival_ok"] and ok["velocity_miss_m_s"] is None
    assert ok["arrival_vinf_km_s"] == pytest.approx(7.0)
    too_fast = fly.check(np.concatenate([RF, VF + np.array([0.0, 9.1, 0.0]) / VU_KM_S]), 0.0, None)
    assert not too_fast["arrival_ok"]
    miss = fly.check(np.concatenate([RF + 200.0 / AU_KM, v_end]), 0.0, None)
    assert not miss["arrival_ok"] and miss["position_miss_km"] > 100.0


def test_an_orbit_arrival_frees_the_phase_and_keeps_the_target_epoch_inside_the_ephemeris():
    circle = CircularOrbit(2.0, [0.0, 0.0, 1.0], 0.3, 0.0)
    orbit = OrbitOf(circle, 4.0)
    assert orbit.kind == "orbit" and orbit.variables == 1
    lo, hi = orbit.variable_bounds()
    assert lo[0] == -4.0 and hi[0] == 4.0
    # The end state equals the circle's state 1.5 TU after the arrival epoch: rows vanish at z = 1.5.
    r, v = circle.state(1.5 * TU_S)
    assert np.allclose(_rows(orbit, np.concatenate([r, v]), z=[1.5]), 0.0, atol=1e-12)
    limited = Arrival(circle, shift_bounds=(-4.0, 4.0), epoch_span_tu=(-10.0, 10.0))
    g = _rows(limited, np.concatenate([r, v]), epoch=2.0, z=[1.5])
    assert len(g) == 7 and g[-1] == pytest.approx(3.5)  # the target epoch row
    assert limited.values([1.5])["shift_tu"] == pytest.approx(1.5)
    assert limited.check(np.concatenate(circle.state(3.5 * TU_S)), 2.0 * TU_S, {"shift_tu": 1.5})["arrival_ok"]


def test_path_limits_bound_the_distance_at_every_point_and_check_it_with_the_position_tolerance():
    limits = PathLimits(r_min_au=0.8, r_max_au=2.0)
    lo, hi = limits.constraint_bounds(5)
    margin = 1000.0 / AU_KM  # boundaries.PATH_MARGIN_KM inside the limits
    assert np.allclose(lo, (0.8 + margin) ** 2, rtol=1e-12) and np.allclose(hi, (2.0 - margin) ** 2, rtol=1e-12)
    assert limits.check([0.8 - 50.0 / AU_KM, 1.9])["path_ok"]
    assert not limits.check([0.8 - 500.0 / AU_KM, 1.9])["path_ok"]
    assert not limits.check([0.9, 2.01])["path_ok"]
    with pytest.raises(InputError, match="r_min_au"):
        PathLimits(r_min_au=-1.0)
    with pytest.raises(InputError, match="not below"):
        PathLimits(r_min_au=2.0, r_max_au=1.0)


@pytest.mark.parametrize("kwargs, match", [
    (dict(arrive="landing"), "arrive"),
    (dict(vinf_depart_km_s=-1.0), "vinf_depart_km_s"),
    (dict(vinf_depart_km_s=float("nan")), "vinf_depart_km_s"),
    (dict(vinf_arrive_min_km_s=2.0), "flyby"),
    (dict(arrive="flyby", vinf_arrive_min_km_s=5.0, vinf_arrive_max_km_s=2.0), "smaller bound first"),
    (dict(objective="max-vinf", max_days=400), "flyby"),
    (dict(arrive="flyby", objective="max-vinf"), "max_days"),
    (dict(objective="fastest"), "objective"),
    (dict(r_min_au=1.2, r_max_au=1.1), "not below"),
])
def test_conflicting_or_invalid_boundary_inputs_are_refused_naming_the_parameter(kwargs, match):
    with pytest.raises(InputError, match=match):
        Rendezvous("mars", "2029-02-01", **kwargs)


def test_the_nlp_has_the_boundaries_rows_and_variables():
    """The direct transcription's NLP reads the boundaries: a rendezvous is the NLP it always
    was (departure fixed by bounds, 6 arrival rows); each kind adds only its own block."""
    def sizes(problem):
        _, *eph = problem.epoch_functions()
        nlp = direct._symbolic(problem, 4, 2, eph)["nlp"]
        return nlp["x"].numel(), nlp["g"].numel()

    base = Rendezvous("mars", "2029-02-01")
    nx, ng = sizes(base)
    assert direct.boundary_layout(base) == (("arrival", 0, 6),)
    assert sizes(Rendezvous("mars", "2029-02-01", arrive="flyby")) == (nx, ng - 3)
    assert sizes(Rendezvous("mars", "2029-02-01", arrive="orbit")) == (nx + 1, ng + 1)  # shift, epoch row
    assert sizes(Rendezvous("mars", "2029-02-01", vinf_depart_km_s=2.0)) == (nx + 3, ng + 7)
    n_pts = 4 * 3 + 1
    assert sizes(Rendezvous("mars", "2029-02-01", r_min_au=0.9)) == (nx, ng + n_pts)
    # The bounds line up with the expressions for every kind.
    for kw in (dict(), dict(arrive="flyby", vinf_arrive_max_km_s=9.0), dict(arrive="orbit"),
               dict(vinf_depart_km_s=2.0), dict(r_max_au=2.0)):
        problem = Rendezvous("mars", "2029-02-01", **kw)
        b = direct._bounds(problem, 4, 2)
        assert (len(b["lbx"]), len(b["lbg"])) == sizes(problem), kw


def test_boundary_keys_round_trip_through_the_problem_dict_and_old_files_load():
    problem = Rendezvous("mars", "2029-02-01", arrive="flyby", vinf_depart_km_s=2.5,
                         vinf_arrive_max_km_s=9.0, r_min_au=0.9)
    back = problem_from_dict(problem.to_dict())
    assert back.arrival_boundary.kind == "flyby" and back.arrival_boundary.vinf_max_km_s == 9.0
    assert back.departure_boundary.vinf_max_km_s == 2.5 and back.path_limits.r_min_au == 0.9
    old = {k: v for k, v in Rendezvous("mars", "2029-02-01").to_dict().items()
           if k not in ("arrive", "vinf_depart_km_s", "vinf_depart_vector_km_s", "vinf_arrive_min_km_s",
                        "vinf_arrive_max_km_s", "objective", "r_min_au", "r_max_au")}
    assert problem_from_dict(old).arrival_boundary.kind == "rendezvous"
    p2p = PointToPoint(R0, V0, RF, VF, vinf_depart_km_s=1.0, r_max_au=2.0)
    again = problem_from_dict(p2p.to_dict())
    assert again.departure_boundary.vinf_max_km_s == 1.0 and again.path_limits.r_max_au == 2.0


def test_a_departure_excess_widens_what_the_reachability_check_allows():
    """|dh| <= tau t, less what the excess changes at once (|r0| v_inf): Earth -> Mars at
    0.05 mm/s^2 within 600 days is refused with zero excess; the check stands aside once the
    excess alone can supply the change (the solver then decides)."""
    from esail.errors import UnreachableError
    from esail.sail import ESail

    with pytest.raises(UnreachableError):
        Rendezvous("mars", "2029-02-01", sail=ESail(0.05), max_days=600)
    Rendezvous("mars", "2029-02-01", sail=ESail(0.05), max_days=600, vinf_depart_km_s=8.0)
    # A flyby's arrival velocity is free: no angular-momentum bound applies.
    Rendezvous("mars", "2029-02-01", sail=ESail(0.05), max_days=600, arrive="flyby")
    assert math.isfinite(Rendezvous("mars", "2029-02-01", arrive="orbit").arrival_boundary.shift_bounds[1])


def test_an_orbit_and_a_min_time_flyby_tighten_to_the_rendezvous_they_relax():
    """``tightened``: the rendezvous whose every trajectory also meets this end (the hybrid
    solves it first when no Bezier shape is feasible). A rendezvous, a flyby with a lower
    bound on its speed (zero relative speed is below it) and a max-vinf flyby have none."""
    target = FixedStateSource(RF, VF)
    assert OrbitOf(target, 2.0).tightened() == Arrival(target)
    orbit = Arrival(target, shift_tu=0.5, shift_bounds=(-2.0, 3.0), epoch_span_tu=(-10.0, 10.0))
    tight = orbit.tightened()
    assert tight.kind == "rendezvous" and tight.pinned and tight.variables == 0
    assert tight.shift_tu == 0.5 and tight.epoch_span_tu is None  # the phase the orbit starts from
    for fly in (Flyby(target), Flyby(target, vinf_max_km_s=4.0), Flyby(target, vinf_min_km_s=0.0)):
        assert fly.tightened().kind == "rendezvous"
        assert fly.tightened().vinf_max_km_s is None and fly.tightened().constraint_bounds()[0].size == 6
    assert Flyby(target, vinf_min_km_s=5.0).tightened() is None
    assert Arrival(target, match="position", objective_kind="max-vinf").tightened() is None
    assert Arrival(target).tightened() is None

    mars = Rendezvous("mars", "2029-02-01", arrive="orbit")
    view = mars.tightened()
    assert view.arrival_boundary.kind == "rendezvous" and view.stage.endswith("as the rendezvous it relaxes")
    assert view.boundary_structure() == Rendezvous("mars", "2029-02-01").boundary_structure()
    assert mars.arrival_boundary.kind == "orbit"  # a view: the user's problem is unchanged
    assert Rendezvous("mars", "2029-02-01").tightened() is None
