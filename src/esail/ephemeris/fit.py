"""Smooth CasADi fits of tabulated ephemerides (DE421, SPICE kernels) over a time window.

Why a quintic B-spline of position, with velocity as its exact derivative:

* CasADi's ``bspline`` interpolant is a native node: it evaluates on SX and MX, finds the
  knot interval by a lookup (so a 15-year window costs no more per call than a month) and
  has exact derivatives of every order. IPOPT's exact Hessian of a rendezvous constraint
  needs d^2/dt^2 of [r; v], i.e. d^3 r / dt^3; a quintic spline is C^4, so those are
  continuous, where a piecewise Chebyshev fit (the form of the DE files themselves) has
  derivatives that jump at every segment boundary, and selecting the segment of a symbolic
  epoch would need a branch per segment.
* Velocity is the time derivative of the position spline, not a second independent fit, so
  the NLP sees a self-consistent state (dr/dt = v exactly). Its error against the source is
  measured and reported next to the position error.
* The spline interpolates the source at uniform nodes; the knot spacing comes from the
  body's orbital period through the interpolation-error model ``spacing_days`` below, and
  the error is then *measured* at every midpoint between nodes (where it peaks) and the
  spacing halved until it meets the tolerance.
* Where the error stays above the tolerance only locally (a close planetary encounter: N-body
  Apophis bends by kilometres per second within hours of its 2029 pass of Earth), the nodes
  are made dense there instead of everywhere: the spline is uniform in a stretched time
  u(et) = et + sum_j K_j w_j (sqrt(pi) / 2) erf((et - c_j) / w_j) (:class:`Stretch`), whose
  rate 1 + sum_j K_j exp(-((et - c_j) / w_j)^2) packs the nodes around each c_j. The map is
  smooth (C-infinity), so the fit keeps its derivatives, and the knot lookup stays uniform.
* Beyond its outermost nodes the spline continues as its second-order Taylor expansion (see
  ``_state_functions``), so an optimiser stepping seconds past the window never meets the
  B-spline's zero outside its support.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

import numpy as np

from ..epochs import et_to_iso
from ..errors import ConvergenceError, InputError
from ..units import AU_KM, DAY_S, TU_S, VU_KM_S
from .base import check_window, function_name

if TYPE_CHECKING:
    import casadi

TWO_PI = 2.0 * math.pi
DEGREE = 5
ORDER = DEGREE + 1
"""The interpolant's order: its error falls as the node spacing to this power."""
PAD_NODES = 8
"""Nodes added beyond each end of the window: the not-a-knot end conditions of the spline are
its least accurate part, so they are pushed outside the window (where the span allows)."""

TOL_KM = 1.0
"""Default bound on the fit's position error, km, at the check points."""

TOL_M_S = 0.01
"""Default bound on the fit's velocity error, m/s: a safety net; DE421 fits reach ~1e-4 m/s
inside the window and ~5e-4 m/s at a window end that coincides with the kernel's end."""

TARGET_KM = 0.01
"""Position error the initial knot spacing aims at (the tolerance is then met with margin)."""

_ERROR_CONSTANT = 1e-3
"""C in the error model err = C A (2 pi f h / P)^6, calibrated on DE421 (Mercury, Earth, Moon,
Mars, Jupiter over 2028-2043 gave C between 1e-4 and 1.7e-3)."""

_MAX_REFINEMENTS = 8
"""Global halvings of the node spacing at most."""

_MAX_LOCAL_REFINEMENTS = 8
"""Local refinements (bumps added to the :class:`Stretch`) at most."""

LOCAL_FRACTION = 0.05
"""A fit whose check points over the tolerance are at most this fraction of all, and whose
worst error is more than one halving of the spacing can mend (2^6 times the tolerance, the
quintic's order) or that was refined locally before, is refined where they are (bumps in the
:class:`Stretch`), otherwise everywhere (the spacing halved, as every fit did before: the fits
whose uniform refinement succeeds are unchanged)."""

_MAX_BUMP_GAIN = 8.0
"""A bump raises the local node density by at most this factor per refinement."""

WIDTH_FACTOR = 2.0
"""A bump's width (the Gaussian's w) over the extent of its run of failing check points and
their neighbours: the density must change over several nodes, or the spline in the stretched
time meets the map's own bend at the bump's flanks."""

MAX_NODES = 60_000
"""A fit that would need more nodes is refused (ConvergenceError) instead of built. Apophis's
2029-04-13 pass of Earth (38 000 km), N-body, inside a 2026-2036 window needed 422 161 uniform
nodes and 56-93 s; with the local refinement (:class:`Stretch`) 3 060 nodes and 1.2 s. The
ordinary windows need at most a few thousand (a 20-year DE or N-body window at 1-4 days)."""


def rate_factor(e: float) -> float:
    """Peak angular rate over mean motion for eccentricity e (at periapsis)."""
    return (1.0 + e) ** 2 / (1.0 - e * e) ** 1.5


def spacing_days(terms, target_km: float = TARGET_KM) -> float:
    """Knot spacing (days) for a quintic spline interpolant to reach about ``target_km``.

    ``terms`` lists the periodic motions in the body's heliocentric path as
    ``(period_days, amplitude_km, eccentricity)``: its own orbit, and for planets the lunar
    month (Earth about the Earth-Moon barycentre) or the Sun's reflex about the barycentre.
    A quintic interpolant of a motion of amplitude A and peak angular rate w errs by about
    C A (w h)^6, so each term allows h = (P / (2 pi f)) (target / (C A))^(1/6).
    """
    spacings = [
        period / (TWO_PI * rate_factor(e)) * (target_km / (_ERROR_CONSTANT * amp)) ** (1.0 / 6.0)
        for period, amp, e in terms
    ]
    return min(spacings)


@dataclass(frozen=True)
class Stretch:
    """The fit's stretched time u(et) (s): ``et + sum_j K_j w_j (sqrt(pi) / 2) erf((et - c_j) /
    w_j)`` for the bumps (c_j, w_j, K_j) (epoch s, width s, gain), rate
    ``1 + sum_j K_j exp(-((et - c_j) / w_j)^2)``; without bumps, u = et."""

    bumps: tuple = ()

    def _map(self, et, erf):
        u = et
        for c, w, k in self.bumps:
            u = u + k * w * (0.5 * math.sqrt(math.pi)) * erf((et - c) / w)
        return u

    def __call__(self, et):
        et = np.array(et, dtype=float)
        if not self.bumps:  # the identity (every fit without a local refinement): no SciPy import
            return et
        from scipy.special import erf

        return self._map(et, erf)

    def rate(self, et):
        et = np.asarray(et, dtype=float)
        out = np.ones_like(et)
        for c, w, k in self.bumps:
            out = out + k * np.exp(-(((et - c) / w) ** 2))
        return out

    def inverse(self, u, lo: float, hi: float):
        """et with u(et) = ``u`` (an array within [u(lo), u(hi)]): bisection, the map being
        strictly increasing, to a microsecond."""
        u = np.asarray(u, dtype=float)
        a = np.full(u.shape, float(lo))
        b = np.full(u.shape, float(hi))
        for _ in range(80):
            m = 0.5 * (a + b)
            below = self(m) < u
            a = np.where(below, m, a)
            b = np.where(below, b, m)
            if float(np.max(b - a)) < 1e-6:
                break
        return 0.5 * (a + b)

    def symbolic(self, ca, et):
        return self._map(et, ca.erf)

    def with_bump(self, c: float, w: float, k: float) -> "Stretch":
        return Stretch(self.bumps + ((float(c), float(w), float(k)),))


def _clusters(bad: np.ndarray) -> list[tuple[int, int]]:
    """Runs of consecutive True in ``bad``: (first, last) index pairs."""
    idx = np.flatnonzero(bad)
    if idx.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts = np.concatenate([[idx[0]], idx[breaks + 1]])
    ends = np.concatenate([idx[breaks], [idx[-1]]])
    return list(zip(starts.tolist(), ends.tolist()))


@dataclass(frozen=True, eq=False)
class EphemerisFit:
    """A fitted CasADi state function and its measured accuracy.

    ``function``: ``et -> [r (AU); v (AU/TU)]``, heliocentric ECLIPJ2000, valid on
    ``[et_start, et_end]`` (TDB s past J2000). ``max_error_km`` and ``max_error_m_s`` are the
    largest position and velocity deviations from the source at the ``n_check`` check points
    (every midpoint between nodes in the window, and its two ends). ``spacing_days`` is the
    final node spacing (where no bump of ``stretch`` packs them); ``refinements`` how often the
    initial spacing was halved, ``local_refinements`` how often bumps were added (the
    ``stretch`` lists them).
    """

    body: str
    source: str
    et_start: float
    et_end: float
    function: "casadi.Function"
    spacing_days: float
    n_nodes: int
    degree: int
    max_error_km: float
    max_error_m_s: float
    n_check: int
    build_time_s: float
    refinements: int
    local_refinements: int = 0
    stretch: Stretch = Stretch()


def _state_functions(ca, name: str, spline, a: float, h: float, lo: float, hi: float,
                     stretch: Stretch = Stretch()):
    """``et -> [r; v]`` from the position spline in node units ``u = (g(et) - g(a)) / h``
    (g the ``stretch``; without bumps ``u = (et - a) / h``).

    Returns (the state function, a lean twin valid inside the nodes only). CasADi's B-spline is
    zero outside its nodes. When the window ends at the kernel's end there are no padding
    nodes, and IPOPT's bound relaxation (~1e-8 relative) can step a few seconds past it; so
    beyond the nodes the spline is continued by its second-order Taylor expansion at the end
    node, which is C^2 there and exact to far below a metre for such steps. Inside the nodes
    the extension terms are multiplied by an exact zero, so both functions give the same
    numbers there; the twin, three times cheaper, is what the accuracy check evaluates.
    """
    w = ca.SX.sym("w")
    value = spline(w)
    slope = ca.jacobian(value, w)
    taylor = ca.Function(f"{name}_taylor", [w], [value, slope, ca.jacobian(slope, w)])
    et = ca.SX.sym("et")
    u = (stretch.symbolic(ca, et) - float(stretch(a))) / h
    inside = ca.fmin(ca.fmax(u, lo), hi)
    beyond = u - inside  # 0 inside the nodes
    r0, r1, r2 = taylor(inside)
    r = r0 + beyond * (r1 + 0.5 * beyond * r2)
    v = ca.jacobian(r, et) * TU_S  # AU/s -> AU/TU
    state = ca.Function(name, [et], [ca.vertcat(r, v)], ["et"], ["state"])
    r_in = spline(u)
    lean = ca.Function(f"{name}_lean", [et], [ca.vertcat(r_in, ca.jacobian(r_in, et) * TU_S)])
    return state, lean


def fit_state(
    body: str,
    source: str,
    state: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    span: tuple[float, float],
    et_start: float,
    et_end: float,
    initial_spacing_days: float,
    *,
    tol_km: float = TOL_KM,
    tol_m_s: float = TOL_M_S,
) -> EphemerisFit:
    """Fit ``state`` (et array -> (r AU, v AU/TU), ECLIPJ2000) on ``[et_start, et_end]``.

    The error is measured at every midpoint between nodes and at both window ends (where the
    spline's end conditions bite if the kernel allows no padding). Until the position error is
    at most ``tol_km`` and the velocity error at most ``tol_m_s``, the nodes are made denser:
    where the error is, when few check points fail (LOCAL_FRACTION; bumps of the
    :class:`Stretch`), else everywhere (the spacing halved); raises
    ``EphemerisRangeError`` if the window leaves ``span`` and ``ConvergenceError`` if the
    tolerance cannot be met.
    """
    import casadi as ca

    started = time.perf_counter()
    if not (tol_km > 0.0 and tol_m_s > 0.0):
        raise InputError(
            f"tol_km={tol_km!r}, tol_m_s={tol_m_s!r}: fit tolerances must be positive (km, m/s)."
        )
    a, b = check_window(et_start, et_end, span, body, source)
    spacing_s = float(initial_spacing_days) * DAY_S
    stretch, halvings, local, failed = Stretch(), 0, 0, False
    while True:
        ua, ub = float(stretch(a)), float(stretch(b))
        n = max(int(math.ceil((ub - ua) / spacing_s)), 2 * DEGREE)
        if (halvings or local) and n > MAX_NODES:
            failed = True
            break
        h = (ub - ua) / n
        below = min(PAD_NODES, int(math.floor((ua - float(stretch(span[0]))) / h)))
        above = min(PAD_NODES, int(math.floor((float(stretch(span[1])) - ub) / h)))
        nodes = np.arange(-below, n + above + 1, dtype=float)  # node k sits at u = u(a) + k h
        mids = np.arange(n) + 0.5
        if stretch.bumps:
            # (u grows at least as fast as et, so PAD_NODES + 1 spacings of et hold the padding)
            lo = max(span[0], a - (PAD_NODES + 1) * h)
            hi = min(span[1], b + (PAD_NODES + 1) * h)
            et_nodes = stretch.inverse(ua + h * nodes, lo, hi)
            et_nodes[nodes == 0], et_nodes[nodes == n] = a, b
            et_mids = stretch.inverse(ua + h * mids, a, b)
        else:
            et_nodes, et_mids = a + h * nodes, a + h * mids
        r_nodes, _ = state(et_nodes)
        spline = ca.interpolant(
            f"{function_name(body)}_r",
            "bspline",
            [nodes],
            r_nodes.ravel(),
            # csparse solves the banded collocation system about 4x faster than the default
            {"degree": [DEGREE], "linear_solver": "csparse"},
        )
        function, lean = _state_functions(
            ca, function_name(body), spline, a, h, nodes[0], nodes[-1], stretch
        )

        check = np.concatenate([[a], et_mids, [b]])
        fitted = np.asarray(lean.map(len(check))(check.reshape(1, -1))).T
        r_ref, v_ref = state(check)
        e_km = np.linalg.norm(fitted[:, :3] - r_ref, axis=1) * AU_KM
        e_m_s = np.linalg.norm(fitted[:, 3:] - v_ref, axis=1) * VU_KM_S * 1e3
        err_km, err_m_s = float(np.max(e_km)), float(np.max(e_m_s))
        if err_km <= tol_km and err_m_s <= tol_m_s:
            break
        ratio = np.maximum(e_km / tol_km, e_m_s / tol_m_s)
        bad = ratio > 1.0
        sharp = local > 0 or float(np.max(ratio)) > 2.0 ** ORDER
        if (sharp and np.count_nonzero(bad) <= LOCAL_FRACTION * len(check)
                and local < _MAX_LOCAL_REFINEMENTS and np.all(np.isfinite(ratio))):
            # Dense nodes where the error is, a bump per run of failing check points: centred
            # on its worst, as wide as the run and its neighbours, gaining by the error's sixth
            # root (the quintic's order) with margin.
            for first, last in _clusters(bad):
                worst = first + int(np.argmax(ratio[first:last + 1]))
                left, right = check[max(first - 1, 0)], check[min(last + 1, len(check) - 1)]
                width = max(WIDTH_FACTOR * (right - left), 1.0)
                gain = min(_MAX_BUMP_GAIN, max(2.0, 2.0 * float(ratio[worst]) ** (1.0 / ORDER)))
                c = float(check[worst])
                stretch = stretch.with_bump(c, width, float(stretch.rate(c)) * (gain - 1.0))
            local += 1
        elif halvings < _MAX_REFINEMENTS:
            spacing_s = h / 2.0
            halvings += 1
        else:
            failed = True
            break
    if failed or err_km > tol_km or err_m_s > tol_m_s:
        raise ConvergenceError(
            f"could not fit the ephemeris of {body} ({source}) from {et_to_iso(a, seconds=False)} "
            f"to {et_to_iso(b, seconds=False)} to {tol_km} km and {tol_m_s} m/s: the error is "
            f"still {err_km:.3g} km, {err_m_s:.3g} m/s at a node spacing of {h / DAY_S:.3g} days"
            f"{f' ({local} local refinements)' if local else ''}. "
            "The orbit bends too sharply somewhere in that window (a close planetary encounter, "
            "or a discontinuous source): pose a departure whose ephemeris window avoids it, or "
            "--propagation two-body, which ignores planetary encounters."
        )
    fit = EphemerisFit(
        body=body,
        source=source,
        et_start=a,
        et_end=b,
        function=function,
        spacing_days=h / DAY_S,
        n_nodes=len(nodes),
        degree=DEGREE,
        max_error_km=err_km,
        max_error_m_s=err_m_s,
        n_check=len(check),
        build_time_s=time.perf_counter() - started,
        refinements=halvings,
        local_refinements=local,
        stretch=stretch,
    )
    # casadi.Function accepts attributes: expose the accuracy where the solver code holds it
    function.max_error_km = err_km
    function.max_error_m_s = err_m_s
    function.fit = fit
    return fit
