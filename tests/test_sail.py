"""Sail models: the attainable set's geometry (MODEL.md section 3) as properties."""

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from esail.errors import InputError
from esail.sail import CONE_HALF_ANGLE, PITCH_AT_CONE_EDGE, ESail, PhotonSail, make_sail

kappas = st.floats(min_value=0.0, max_value=1.0)
pitches = st.floats(min_value=0.0, max_value=math.pi / 2)
clocks = st.floats(min_value=-math.pi, max_value=math.pi)
radii = st.floats(min_value=0.2, max_value=40.0)
vectors = st.lists(st.floats(min_value=-3.0, max_value=3.0), min_size=3, max_size=3)

ESAIL = ESail(1.0)


def test_cone_geometry():
    assert math.degrees(CONE_HALF_ANGLE) == pytest.approx(19.4712, abs=1e-4)
    assert math.degrees(PITCH_AT_CONE_EDGE) == pytest.approx(54.7356, abs=1e-4)
    a = ESAIL.accel_from_angles(1.0, PITCH_AT_CONE_EDGE, 0.0, 1.0)
    assert math.atan2(a[1], a[0]) == pytest.approx(CONE_HALF_ANGLE, abs=1e-12)
    # No pitch gives a wider thrust angle than the cone edge.
    for p in np.linspace(0, math.pi / 2, 181):
        b = ESAIL.accel_from_angles(1.0, p, 0.0, 1.0)
        assert math.atan2(b[1], b[0]) <= CONE_HALF_ANGLE + 1e-12


def test_max_transverse_is_a_quarter_at_45_degrees():
    pitch = np.linspace(0, math.pi / 2, 9001)
    a_t = [ESAIL.accel_from_angles(1.0, p, 0.0, 1.0)[1] for p in pitch]
    k = int(np.argmax(a_t))
    assert math.degrees(pitch[k]) == pytest.approx(45.0, abs=0.02)
    assert a_t[k] == pytest.approx(ESAIL.ac / 4.0, rel=1e-12)
    b = ESAIL.bubble(1.0)
    assert b["max_transverse"] == pytest.approx(ESAIL.ac / 4.0, rel=1e-12)


@given(kappas, pitches, clocks, radii)
def test_thrust_scales_as_one_over_r(kappa, pitch, clock, r):
    a1 = ESAIL.accel_from_angles(kappa, pitch, clock, 1.0)
    ar = ESAIL.accel_from_angles(kappa, pitch, clock, r)
    np.testing.assert_allclose(ar * r, a1, rtol=1e-12, atol=1e-15)
    p1 = PhotonSail(1.0).accel_from_angles(kappa, pitch, clock, 1.0)
    pr = PhotonSail(1.0).accel_from_angles(kappa, pitch, clock, r)
    np.testing.assert_allclose(pr * r**2, p1, rtol=1e-12, atol=1e-15)


@given(kappas, pitches, clocks, radii)
def test_every_control_lands_in_the_set(kappa, pitch, clock, r):
    for model in (ESAIL, PhotonSail(1.0)):
        a = model.accel_from_angles(kappa, pitch, clock, r)
        assert model.contains(a, r, tol=1e-9)
        assert model.distance(a, r) <= 1e-12


@settings(max_examples=200)
@given(vectors, radii)
def test_projection_is_idempotent_and_lands_in_the_set(v, r):
    for model in (ESAIL, ESail(1.0, alpha_max_deg=30.0), ESail(1.0, throttle="on"),
                  PhotonSail(1.0)):
        a = np.array(v) * float(model.scale(r))
        p = model.project(a, r)
        assert model.contains(p, r, tol=1e-7)
        np.testing.assert_allclose(model.project(p, r), p, atol=1e-9 * float(model.scale(r)))
        # The projection is the nearest attainable point: no sampled attainable point is closer.
        samples = [model.accel_from_angles(k, pa, math.atan2(a[2], a[1]), r)
                   for k in (model.kappa_bounds[0], sum(model.kappa_bounds) / 2, 1.0) for pa in np.linspace(0, model.alpha_max, 60)]
        best = min(np.linalg.norm(s - a) for s in samples)
        assert np.linalg.norm(p - a) <= best + 1e-9 * float(model.scale(r))


@settings(max_examples=1000)
@example(1.0, 1e-8, 0.0, 1.0)
@example(1.0, 0.0, 0.0, 1.0)
@example(0.0, 0.3, 0.3, 1.0)
@given(kappas, pitches, clocks, radii)
def test_controls_round_trip_through_the_acceleration(kappa, pitch, clock, r):
    a = ESAIL.accel_from_angles(kappa, pitch, clock, r)
    k2, p2, c2 = ESAIL.controls_from_accel(a, r)
    np.testing.assert_allclose(ESAIL.accel_from_angles(k2, p2, c2, r), a,
                               atol=1e-12 * float(ESAIL.scale(r)))


def test_pitch_cap_narrows_the_free_cone():
    capped = ESail(1.0, alpha_max_deg=30.0)
    expected = math.atan(math.sin(math.radians(30)) * math.cos(math.radians(30))
                         / (1 + math.cos(math.radians(30)) ** 2))
    assert capped.cone_angle == pytest.approx(expected, rel=1e-12)
    assert ESail(1.0, alpha_max_deg=65.0).cone_angle == CONE_HALF_ANGLE  # a cap >= 54.74 changes nothing
    wide = ESAIL.accel_from_angles(1.0, math.radians(50), 0.0, 1.0)
    assert not capped.contains(wide, 1.0)


def test_on_mode_excludes_coasting():
    on = ESail(1.0, throttle="on")
    assert not on.contains(np.zeros(3), 1.0)
    assert on.kappa_bounds == (1.0, 1.0)


@pytest.mark.parametrize("kwargs, word", [
    ({"ac_mm_s2": 0.0}, "ac_mm_s2"), ({"ac_mm_s2": -1.0}, "ac_mm_s2"),
    ({"ac_mm_s2": float("nan")}, "ac_mm_s2"), ({"throttle": "half"}, "throttle"),
    ({"alpha_max_deg": 0.0}, "alpha_max"), ({"alpha_max_deg": 95.0}, "alpha_max"),
])
def test_bad_sail_parameters_are_named(kwargs, word):
    with pytest.raises(InputError, match=word):
        make_sail("esail", **kwargs)


def test_unknown_sail_kind():
    with pytest.raises(InputError, match="esail, photon"):
        make_sail("magsail")


def test_one_definition_serves_numpy_and_casadi():
    import casadi as ca

    d = ca.SX.sym("d", 3)
    k = ca.SX.sym("k")
    f = ca.Function("a", [k, d], [ESAIL.accel_rtn(k, d, 2.0)])
    dn = ESAIL.d_from_angles(0.7, 0.3)
    np.testing.assert_allclose(np.asarray(f(0.6, dn)).ravel(), ESAIL.accel_rtn(0.6, dn, 2.0), rtol=1e-15)


@pytest.mark.parametrize("sail", [PhotonSail(1.0), PhotonSail(1.0, throttle="on"), PhotonSail(1.0, alpha_max_deg=50.0)],
                         ids=["free", "on", "cone-50"])
def test_photon_projection_is_as_near_as_a_bounded_brent_search(sail):
    """The photon sail's projection onto its boundary curve (a safeguarded Newton search
    between the neighbours of the nearest of 721 samples) is never farther than SciPy's
    bounded Brent search over the same bracket (what it replaced), at points all around
    the set."""
    from scipy.optimize import minimize_scalar

    def reference(x, y):
        def dist2(phi):
            cx, cy = sail._curve(phi)
            return (cx - x) ** 2 + (cy - y) ** 2

        grid = np.linspace(0.0, sail.alpha_max, 721)
        k = int(np.argmin([dist2(p) for p in grid]))
        lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
        best = minimize_scalar(dist2, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12})
        return min(dist2(float(best.x)), dist2(lo), dist2(hi)) ** 0.5

    rng = np.random.default_rng(7)
    for x, y in rng.uniform(-0.5, 1.5, size=(400, 2)):
        px, py = sail._project_unit(x, y)
        got = math.hypot(px - x, py - y)
        ref = reference(x, y)
        if sail.throttle == "free":  # the segment along the cone edge is attainable too
            ex, ey = sail._curve(sail.alpha_max)
            s = min(max((x * ex + y * ey) / (ex * ex + ey * ey), 0.0), 1.0)
            ref = min(ref, math.hypot(s * ex - x, s * ey - y))
        assert got <= ref + 1e-12, (x, y, got, ref)
