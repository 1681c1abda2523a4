"""CasADi fits of DE421 over a 15-year window (2028-2043): accuracy, derivatives, consistency."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from esail.ephemeris import get_body
from esail.ephemeris.fit import fit_state
from esail.epochs import parse_epoch
from esail.errors import EphemerisRangeError, InputError
from esail.units import AU_KM, TU_S, VU_KM_S

ONE_KM_AU = 1.0 / AU_KM
ONE_MM_S_VU = 1e-6 / VU_KM_S
ONE_UM_S2_CANONICAL = 1e-9 / VU_KM_S * TU_S  # 1 um/s^2 in AU/TU^2

START, END = parse_epoch("2028-01-01"), parse_epoch("2043-01-01")
BODIES = ["Earth", "Mars", "Jupiter", "Mercury"]


def off_node_epochs(fit, count=3000, seed=7):
    """Random epochs in the window, pushed away from the nodes (at a + k h)."""
    rng = np.random.default_rng(seed)
    et = np.sort(rng.uniform(fit.et_start, fit.et_end, count))
    h = fit.spacing_days * 86400.0
    phase = ((et - fit.et_start) / h) % 1.0
    return et[(phase > 0.05) & (phase < 0.95)]


@pytest.mark.parametrize("name", BODIES)
def test_fit_within_a_kilometre_off_nodes(name):
    body = get_body(name)
    f = body.casadi_state(START, END)
    fit = f.fit
    assert fit.max_error_km <= 1.0 and f.max_error_km == fit.max_error_km
    assert f.name() == f"state_{name.lower()}"
    et = off_node_epochs(fit)
    out = np.asarray(f.map(len(et))(et.reshape(1, -1))).T
    r, v = body.state(et)
    assert np.max(np.linalg.norm(out[:, :3] - r, axis=1)) < ONE_KM_AU
    assert np.max(np.linalg.norm(out[:, 3:] - v, axis=1)) < ONE_MM_S_VU
    # the reported figure is a faithful measurement, not an underestimate
    assert np.max(np.linalg.norm(out[:, :3] - r, axis=1)) * AU_KM <= 1.5 * fit.max_error_km


@pytest.mark.parametrize("sym", [ca.SX, ca.MX])
@pytest.mark.parametrize("name", BODIES)
def test_fit_derivatives(name, sym):
    body = get_body(name)
    f = body.casadi_state(START, END)
    et = sym.sym("et")
    state = f(et)
    jac = ca.jacobian(state, et)
    hess = ca.hessian(state[1], et)[0]  # d^2 y / d et^2, as IPOPT's exact Hessian needs
    g = ca.Function("g", [et], [state, jac, hess])
    for t in np.random.default_rng(3).uniform(START, END, 12):
        s, j, h = (np.asarray(z).ravel() for z in g(t))
        # consistency: the velocity output is the time derivative of the position output
        assert np.max(np.abs(j[:3] * TU_S - s[3:])) < 1e-9 * ONE_MM_S_VU
        assert h[0] * TU_S == pytest.approx(j[4], rel=1e-9)
        # against central differences of DE421 (10 s: truncation and rounding both < 1 um/s)
        dt = 10.0
        (rp, vp), (rm, vm) = body.state(t + dt), body.state(t - dt)
        assert np.max(np.abs(j[:3] - (rp - rm) / (2 * dt))) * TU_S < ONE_MM_S_VU
        acc_fd = (vp - vm) / (2 * dt) * TU_S
        assert np.max(np.abs(j[3:] * TU_S - acc_fd)) < 0.1 * ONE_UM_S2_CANONICAL


@pytest.mark.parametrize("name", ["Earth", "Mars"])
def test_reported_error_is_that_of_the_returned_function(name):
    body = get_body(name)
    f = body.casadi_state(START, END)
    fit = f.fit
    h = fit.spacing_days * 86400.0
    check = np.concatenate([[START], START + h * (np.arange(fit.n_check - 2) + 0.5), [END]])
    out = np.asarray(f.map(len(check))(check.reshape(1, -1))).T
    r, v = body.state(check)
    err_km = np.max(np.linalg.norm(out[:, :3] - r, axis=1)) * AU_KM
    err_m_s = np.max(np.linalg.norm(out[:, 3:] - v, axis=1)) * VU_KM_S * 1e3
    assert err_km == pytest.approx(fit.max_error_km, rel=1e-9)
    assert err_m_s == pytest.approx(fit.max_error_m_s, rel=1e-9)


def test_fit_is_cached():
    body = get_body("Mars")
    assert body.casadi_state(START, END) is body.casadi_state(START, END)


def test_fit_records_its_build():
    fit = get_body("Earth").fit(START, END)
    assert fit.degree == 5 and fit.n_check > 1000
    assert 0.5 < fit.spacing_days < 3.0  # set by the lunar month
    assert fit.build_time_s > 0.0


def test_refinement_meets_tolerance_from_a_coarse_start():
    earth = get_body("Earth")
    fit = fit_state(
        "Earth", earth.source, earth.state, earth.span,
        START, START + 2 * 365.25 * 86400, initial_spacing_days=40.0, tol_km=0.1,
    )  # fmt: skip
    assert fit.refinements >= 2
    assert fit.max_error_km <= 0.1


def test_fit_near_the_span_end():
    # the padding nodes are clipped to the kernel; the error is still measured and met
    mars = get_body("Mars")
    fit = mars.fit(parse_epoch("2052-01-01"), mars.span[1])
    assert fit.max_error_km <= 1.0


def test_short_window():
    # a one-day window still gets enough nodes for a quintic spline
    a = parse_epoch("2031-05-05")
    fit = get_body("Earth").fit(a, a + 86400.0)
    assert fit.max_error_km <= 1.0 and fit.n_nodes >= 10


def test_window_outside_span_raises():
    with pytest.raises(EphemerisRangeError, match="2053-10-09"):
        get_body("Mars").casadi_state(START, parse_epoch("2060-01-01"))


def test_window_must_be_ordered():
    with pytest.raises(InputError, match="must be after"):
        get_body("Mars").casadi_state(END, START)


def test_fit_continues_smoothly_past_the_span_end():
    # a window ending at the kernel's end has no padding nodes; an optimiser overshooting by
    # seconds must still see a sane state, not CasADi's zero outside the B-spline
    mars = get_body("Mars")
    end = mars.span[1]
    f = mars.casadi_state(parse_epoch("2050-01-01"), end)
    r_end, v_end = mars.state(end)
    acc_end = -r_end / np.linalg.norm(r_end) ** 3  # two-body: planetary pulls are negligible here
    for overshoot_s in (1.0, 60.0, 3600.0):
        out = np.asarray(f(end + overshoot_s)).ravel()
        dt = overshoot_s / TU_S
        assert np.max(np.abs(out[:3] - (r_end + v_end * dt + 0.5 * acc_end * dt**2))) < ONE_KM_AU
        assert np.max(np.abs(out[3:] - (v_end + acc_end * dt))) < ONE_MM_S_VU


def _kinked_orbit(t_kink: float, tau_s: float, dv_vu: float):
    """A circular 1 AU orbit whose velocity turns by ``dv_vu`` (AU/TU, along the radius) over
    ``tau_s`` seconds at ``t_kink``, like a close planetary pass: smooth, but bending on a
    scale of hours inside a window of years."""

    def state(et):
        et = np.asarray(et, dtype=float)
        t = et / TU_S
        x = (et - t_kink) / tau_s
        # position offset: dv * tau * log(cosh(x)) / TU_S integrates dv * (1 + tanh) / 2
        soft = 0.5 * (x + np.logaddexp(x, -x) - np.log(2.0)) * tau_s / TU_S
        rate = 0.5 * (1.0 + np.tanh(x))
        r = np.stack([np.cos(t) + dv_vu * soft, np.sin(t), 0.0 * t], axis=1)
        v = np.stack([-np.sin(t) + dv_vu * rate, np.cos(t), 0.0 * t], axis=1)
        return r, v

    return state


def test_a_sharp_local_bend_is_fitted_with_nodes_packed_there():
    # A bend of 3 km/s over two hours in ten years: the uniform halvings would need the hours'
    # spacing everywhere (over 10^5 nodes, refused at MAX_NODES); local bumps pack them at it.
    from esail.ephemeris.fit import MAX_NODES

    a = parse_epoch("2028-01-01")
    b = a + 10 * 365.25 * 86400.0
    kink = a + 1234.5 * 86400.0
    state = _kinked_orbit(kink, 7200.0, 3.0 / VU_KM_S)
    fit = fit_state("Kinked", "synthetic", state, (a - 1e8, b + 1e8), a, b, initial_spacing_days=2.0)
    assert fit.local_refinements >= 1 and fit.refinements == 0
    assert fit.n_nodes < 10_000 < MAX_NODES
    assert all(abs(c - kink) < 3 * 86400.0 for c, _, _ in fit.stretch.bumps)
    # measured independently of the fit's own check points: random epochs, dense at the bend
    rng = np.random.default_rng(3)
    et = np.concatenate([rng.uniform(a, b, 2000), kink + rng.uniform(-2, 2, 2000) * 86400.0])
    got = np.asarray(fit.function.map(et.size)(et.reshape(1, -1))).T
    r_ref, v_ref = state(et)
    assert np.max(np.linalg.norm(got[:, :3] - r_ref, axis=1)) * AU_KM <= 1.0  # km
    assert np.max(np.linalg.norm(got[:, 3:] - v_ref, axis=1)) * VU_KM_S * 1e3 <= 0.01  # m/s
    # the velocity is the position's derivative through the stretched time
    d = 10.0
    slope = (np.asarray(fit.function(kink + d)).ravel()[:3] - np.asarray(fit.function(kink - d)).ravel()[:3]) / (2 * d)
    assert np.allclose(slope * TU_S, np.asarray(fit.function(kink)).ravel()[3:], atol=1e-9)


def test_a_discontinuous_source_is_refused_not_fitted_for_ever():
    from esail.errors import ConvergenceError

    a = parse_epoch("2028-01-01")
    b = a + 2 * 365.25 * 86400.0

    def jumpy(et):
        r, v = _kinked_orbit(a, 1.0, 0.0)(et)
        r[np.asarray(et) > a + 300.5 * 86400.0, 1] += 1e-3  # a 150 000 km jump
        return r, v

    with pytest.raises(ConvergenceError, match="could not fit"):
        fit_state("Jumpy", "synthetic", jumpy, (a - 1e8, b + 1e8), a, b, initial_spacing_days=2.0)
