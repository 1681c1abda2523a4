"""The E-sail thrust model (Huo, Mengali & Quarta 2018; MODEL.md section 3).

    a = (kappa a_c / 2)(r_E / r)[r_hat + (r_hat . n_hat) n_hat]

With A = a_c r_E / r this is a = kappa A (3/4 r_hat + 1/4 d), where d is the unit vector at
twice the pitch angle from r_hat, with the same clock angle. The tip of a traces the circle
of radius A/4 centred at 3A/4 r_hat; the set over kappa in [0, 1] is the convex hull of the
origin and that ball (cone half-angle asin(1/3) = 19.47 deg, reached at pitch 54.74 deg).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _math as m
from .base import SailModel

CONE_HALF_ANGLE = math.asin(1.0 / 3.0)
"""Half-angle of the E-sail's attainable cone (rad), 19.47 deg."""
PITCH_AT_CONE_EDGE = math.atan(math.sqrt(2.0))
"""Pitch angle whose thrust lies on the cone's edge (rad), 54.74 deg."""
LIFT_EPS = 1e-10
"""Smoothing of the lifted control constraint (:meth:`ESail.nlp_constraints_lifted`)."""


def thrust_angle(pitch: float) -> float:
    """Angle between the thrust and r_hat for a pitch angle (rad), kappa-independent."""
    s, c = math.sin(pitch), math.cos(pitch)
    return math.atan2(s * c, 1.0 + c * c)


def _far_radius(phi: float) -> float:
    """Distance (scale 1) from the origin to the far side of the ball along the direction phi."""
    c = math.cos(phi)
    disc = 2.25 * c * c - 2.0
    return 0.5 * (1.5 * c + math.sqrt(max(disc, 0.0)))


@dataclass(frozen=True)
class ESail(SailModel):
    """Electric solar wind sail; thrust falls as 1/r."""

    kind = "esail"

    @property
    def cone_angle(self) -> float:
        """Half-angle (rad) of the cone of thrust directions allowed by the pitch cap."""
        if self.alpha_max >= PITCH_AT_CONE_EDGE:
            return CONE_HALF_ANGLE
        return thrust_angle(self.alpha_max)

    def scale(self, r):
        return self.ac / r

    def accel_rtn(self, kappa, d, r):
        e_r = m.vec(1.0, 0.0, 0.0) if m.is_symbolic(d) else np.array([1.0, 0.0, 0.0])
        return (kappa * self.ac / r) * (0.75 * e_r + 0.25 * d)

    def d_from_angles(self, pitch, clock):
        two = 2.0 * np.asarray(pitch, dtype=float)
        return np.array([np.cos(two), np.sin(two) * np.cos(clock), np.sin(two) * np.sin(clock)])

    def d_lower_bound_radial(self) -> float:
        if self.throttle == "on" and self.alpha_max_deg < 90.0:
            return math.cos(2.0 * self.alpha_max)
        return -1.0

    def nlp_constraints(self, kappa, d):
        dd = m.dot(d, d)
        if self.throttle == "on":
            return [(dd, 1.0, 1.0)]
        out = [(dd, 0.0, 1.0)]
        if self.alpha_max < PITCH_AT_CONE_EDGE:
            # The cap narrows the cone: |a_perp| <= tan(gamma) a_R, written in d (kappa cancels).
            t2 = math.tan(self.cone_angle) ** 2
            out.append((d[1] ** 2 + d[2] ** 2 - t2 * (3.0 + d[0]) ** 2, -math.inf, 0.0))
        return out

    @property
    def lifted(self) -> bool:
        return self.throttle == "free"

    def accel_rtn_lifted(self, kappa, w, r):
        e_r = m.vec(1.0, 0.0, 0.0) if m.is_symbolic(w) else np.array([1.0, 0.0, 0.0])
        return (self.ac / r) * (0.75 * kappa * e_r + 0.25 * w)

    def nlp_constraints_lifted(self, kappa, w):
        """|w| <= kappa (and the pitch cap's narrower cone), as convex second-order cones.

        Written sqrt(|w|^2 + LIFT_EPS) <= kappa, a cone shrunk inwards so it is smooth where
        the sail coasts: the throttle keeps kappa >= 1e-5 (a thrust of 1e-5 a_c, which the
        verification integrates like any other) and |d| = |w| / kappa stays below 1, so the
        controls never leave S. (Exact coasting, kappa = 0, needs the unlifted form: see
        :func:`esail.methods.direct.uses_lifted_controls`.)
        """
        out = [(m.sqrt(m.dot(w, w) + LIFT_EPS) - kappa, -math.inf, 0.0)]
        if self.alpha_max < PITCH_AT_CONE_EDGE:
            t = math.tan(self.cone_angle)
            out.append((m.sqrt(w[1] ** 2 + w[2] ** 2 + LIFT_EPS) - t * (3.0 * kappa + w[0]),
                        -math.inf, 0.0))
        return out

    def accel_constraints(self, a_rtn, r):
        """a in S (free throttle), in x = a_R / A, y^2 = (a_T^2 + a_N^2) / A^2, A = a_c r_E / r:

        * x >= 0 and y^2 <= tan^2(gamma) x^2: the cone (gamma = 19.47 deg, or the capped cone);
        * (x - 3/4)^2 + y^2 - 1/16 <= (9/8) max(0, 2/3 - x)^2: the ball where x >= 2/3. On the
          cone's edge the left side equals the right side exactly (the edge is tangent to the
          ball at x = 2/3), so for x < 2/3 this adds nothing to the cone: the set is exactly
          the convex hull of the origin and the ball, and the constraint is C^1.

        None for the always-on throttle (a must lie on a circle: no interior to work in).
        """
        if self.throttle == "on":
            return None
        s = r / self.ac
        x = a_rtn[0] * s
        y2 = (a_rtn[1] ** 2 + a_rtn[2] ** 2) * s * s
        t2 = math.tan(self.cone_angle) ** 2
        gap = m.fmax(2.0 / 3.0 - x, 0.0)
        return [
            (x, 0.0, math.inf),
            (y2 - t2 * x * x, -math.inf, 0.0),
            ((x - 0.75) ** 2 + y2 - 0.0625 - 1.125 * gap * gap, -math.inf, 0.0),
        ]

    def guess_d(self) -> np.ndarray:
        pitch = min(math.radians(45.0), self.alpha_max)
        return self.d_from_angles(pitch, 0.0)

    # ---------------------------------------------------------- set geometry (NumPy)
    def _contains_unit(self, x, y, tol):
        if self.throttle == "on":
            ang = math.atan2(y, x - 0.75)
            return abs(math.hypot(x - 0.75, y) - 0.25) <= tol and ang <= 2 * self.alpha_max + tol
        if x < -tol:
            return False
        rho = math.hypot(x, y)
        if rho <= tol:
            return True
        phi = math.atan2(y, x)
        if phi > self.cone_angle + tol:
            return False
        return rho <= _far_radius(min(phi, self.cone_angle)) + tol

    def _project_unit(self, x, y):
        ang = math.atan2(y, x - 0.75)
        if self.throttle == "on":
            ang = min(max(ang, 0.0), 2.0 * self.alpha_max)
            return 0.75 + 0.25 * math.cos(ang), 0.25 * math.sin(ang)
        # The set is convex with a boundary made of a segment from the origin along the
        # cone edge and an arc of the ball: the projection is the nearer of the two.
        gamma = self.cone_angle
        tip = _far_radius(gamma)
        tx, ty = tip * math.cos(gamma), tip * math.sin(gamma)
        s = min(max((x * tx + y * ty) / (tip * tip), 0.0), 1.0)
        cands = [(s * tx, s * ty)]
        bx, by = 0.75 + 0.25 * math.cos(ang), 0.25 * math.sin(ang)
        if math.atan2(by, bx) <= gamma + 1e-12:
            cands.append((bx, by))
        return min(cands, key=lambda c: (c[0] - x) ** 2 + (c[1] - y) ** 2)

    def controls_from_accel(self, a_rtn, r):
        found = self._attainable_direction(a_rtn, r)
        if found is None:
            return 0.0, 0.0, 0.0
        size, u = found
        reach = _far_radius(math.atan2(math.hypot(u[1], u[2]), u[0]))
        if self.throttle == "on":
            reach = size  # already on the circle: kappa = 1
        kappa = min(size / reach, 1.0)
        d = (reach * u - np.array([0.75, 0.0, 0.0])) * 4.0
        # atan2, not acos: acos loses half the digits near zero pitch.
        pitch = 0.5 * math.atan2(math.hypot(d[1], d[2]), d[0])
        clock = math.atan2(d[2], d[1]) if math.hypot(d[1], d[2]) > 1e-14 else 0.0
        return kappa, pitch, clock

    def cone_tangent(self) -> float:
        # 1/sqrt(8) with the pitch free (the cone of half-angle asin(1/3)), less with a cap.
        return math.tan(self.cone_angle)

    def max_torque(self) -> float:
        # The thrust falls as 1/r, so r |a_perp| <= r max_transverse(r) is the same at every
        # distance: a_c r_E / 4 with the pitch free (the photon sail's grows as 1/r: no bound).
        return float(self.bubble(1.0)["max_transverse"])

    def bubble(self, r):
        scale = float(self.scale(self._check_r(r)))
        pitch_t = min(math.radians(45.0), self.alpha_max)
        return {
            "scale": scale,
            "max_radial": scale,
            "max_transverse": scale * math.sin(pitch_t) * math.cos(pitch_t) / 2.0,
            "pitch_of_max_transverse_deg": math.degrees(pitch_t),
            "cone_half_angle_deg": math.degrees(self.cone_angle),
            "pitch_at_cone_edge_deg": math.degrees(min(PITCH_AT_CONE_EDGE, self.alpha_max)),
        }
