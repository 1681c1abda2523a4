"""The ideal photon (solar) sail, for comparison (MODEL.md section 3, ESA pykep's convention).

    a = c (r_E / r)^2 cos^2(alpha) n_hat,   n_hat = cos(alpha) r_hat + sin(alpha) (...)

with cone angle alpha in [0, 90] deg between the sail normal n_hat and r_hat. esail reports
the clock angle sigma measured from t_hat towards h_hat, so that n_hat = cos(alpha) r_hat +
sin(alpha) cos(sigma) t_hat + sin(alpha) sin(sigma) h_hat; pykep's clock angle is
beta = 90 deg - sigma. The solver form uses d = n_hat. Thrust falls as 1/r^2 and can never
point sunward. ``throttle="free"`` allows kappa in [0, 1] (a furlable sail).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .. import _math as m
from .base import SailModel


@dataclass(frozen=True)
class PhotonSail(SailModel):
    """Ideal flat photon sail; thrust falls as 1/r^2."""

    kind = "photon"

    def scale(self, r):
        return self.ac / r**2

    def accel_rtn(self, kappa, d, r):
        return (kappa * self.ac / r**2) * d[0] ** 2 * d

    def d_from_angles(self, pitch, clock):
        p = np.asarray(pitch, dtype=float)
        return np.array([np.cos(p), np.sin(p) * np.cos(clock), np.sin(p) * np.sin(clock)])

    def cone_tangent(self) -> float | None:
        # The thrust lies along the sail normal, at most alpha_max from r_hat.
        return math.tan(self.alpha_max) if self.alpha_max_deg < 90.0 else None

    def d_lower_bound_radial(self) -> float:
        return max(0.0, math.cos(self.alpha_max))

    def nlp_constraints(self, kappa, d):
        return [(m.dot(d, d), 1.0, 1.0)]

    def guess_d(self) -> np.ndarray:
        # atan(1/sqrt 2) = 35.26 deg maximises the transverse thrust cos^2 a sin a.
        pitch = min(math.atan(1.0 / math.sqrt(2.0)), self.alpha_max)
        return self.d_from_angles(pitch, 0.0)

    # ---------------------------------------------------------- set geometry (NumPy)
    def _curve(self, phi):
        return _curve_xy(math.cos(phi), math.sin(phi))

    def _contains_unit(self, x, y, tol):
        rho = math.hypot(x, y)
        if rho <= tol and self.throttle == "free":
            return True
        phi = math.atan2(y, x)
        if phi > self.alpha_max + tol or x < -tol:
            return False
        outer = math.cos(min(phi, self.alpha_max)) ** 2
        if self.throttle == "on":
            return abs(rho - outer) <= tol
        return rho <= outer + tol

    def _project_unit(self, x, y):
        # The curve is not convex in general: seed the 1-D search from a dense sample, then
        # find the nearest point of the curve between the seed's neighbours.
        grid, gx, gy = _curve_sample(self.alpha_max)
        k = int(np.argmin((gx - x) ** 2 + (gy - y) ** 2))
        lo, hi = float(grid[max(k - 1, 0)]), float(grid[min(k + 1, len(grid) - 1)])
        cands = [self._curve(_nearest_angle(x, y, lo, hi))]
        if self.throttle == "free":
            ex, ey = self._curve(self.alpha_max)
            e2 = ex * ex + ey * ey
            s = min(max((x * ex + y * ey) / e2, 0.0), 1.0) if e2 > 0 else 0.0
            cands.append((s * ex, s * ey))
        return min(cands, key=lambda c: (c[0] - x) ** 2 + (c[1] - y) ** 2)

    def controls_from_accel(self, a_rtn, r):
        found = self._attainable_direction(a_rtn, r)
        if found is None:
            return 0.0, 0.0, 0.0
        size, u = found
        pitch = math.atan2(math.hypot(u[1], u[2]), u[0])
        kappa = 1.0 if self.throttle == "on" else min(size / max(math.cos(pitch) ** 2, 1e-300), 1.0)
        clock = math.atan2(u[2], u[1]) if math.hypot(u[1], u[2]) > 1e-14 else 0.0
        return kappa, pitch, clock

    def bubble(self, r):
        scale = float(self.scale(self._check_r(r)))
        pitch_t = min(math.atan(1.0 / math.sqrt(2.0)), self.alpha_max)
        return {
            "scale": scale,
            "max_radial": scale,
            "max_transverse": scale * math.cos(pitch_t) ** 2 * math.sin(pitch_t),
            "pitch_of_max_transverse_deg": math.degrees(pitch_t),
            "cone_half_angle_deg": math.degrees(self.alpha_max),
            "pitch_at_cone_edge_deg": math.degrees(self.alpha_max),
        }


@functools.lru_cache(maxsize=16)
def _curve_sample(alpha_max: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The boundary curve (cos^3 phi, cos^2 phi sin phi) at 721 cone angles from 0 to
    ``alpha_max``: the projection's seed, computed once per cone limit (before, 721 scalar
    evaluations per projection, with the Brent search after them, took 3.1 s of an Earth ->
    Didymos 2032 photon solve's 17)."""
    phi = np.linspace(0.0, alpha_max, 721)
    return (phi, *_curve_xy(np.cos(phi), np.sin(phi)))


def _curve_xy(c, s):
    """The boundary curve's point (cos^3 phi, cos^2 phi sin phi) from c = cos phi, s = sin phi
    (floats or arrays)."""
    return c**3, c * c * s


def _nearest_angle(x: float, y: float, lo: float, hi: float) -> float:
    """The cone angle in [lo, hi] whose curve point (cos^3, cos^2 sin) is nearest (x, y): a
    root of the squared distance's derivative by Newton's method kept inside a shrinking
    bracket (bisection when a step leaves it), or an end of the interval when the distance
    grows (or falls) across all of it. A whole projection takes ~0.1 ms with it against ~2.5 ms
    with SciPy's bounded Brent search, which it replaced and is never farther than
    (tests/test_sail.py); the bracket is two steps of the 721-point sample, where the distance
    has a single minimum."""

    def slope(phi):  # half the derivative of the squared distance, and its derivative
        c, s = math.cos(phi), math.sin(phi)
        X, Y = _curve_xy(c, s)
        dX, dY = -3.0 * c * c * s, c**3 - 2.0 * c * s * s
        ddX, ddY = 6.0 * c * s * s - 3.0 * c**3, 2.0 * s**3 - 7.0 * c * c * s
        return (X - x) * dX + (Y - y) * dY, dX * dX + (X - x) * ddX + dY * dY + (Y - y) * ddY

    g_lo, _ = slope(lo)
    if g_lo >= 0.0:
        return lo
    g_hi, _ = slope(hi)
    if g_hi <= 0.0:
        return hi
    phi = 0.5 * (lo + hi)
    for _ in range(100):
        g, dg = slope(phi)
        if g == 0.0:
            return phi
        if g > 0.0:
            hi = phi
        else:
            lo = phi
        step = -g / dg if dg > 0.0 else None
        if step is not None and abs(step) <= 1e-14:
            return min(max(phi + step, lo), hi)
        phi = phi + step if step is not None and lo < phi + step < hi else 0.5 * (lo + hi)
        if hi - lo <= 1e-14:
            break
    return phi
