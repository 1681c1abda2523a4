"""First guesses that need nothing from the user (shared by the direct and Bezier methods).

* :func:`flight_time_estimate`: the study's eq. 4.51, the change of angular momentum over the
  sail's torque (MODEL.md section 6).
* :func:`cubic_shape`: the cubic in cylindrical coordinates (rho, theta unwrapped, z) through
  both boundary states, with tau = t / T; it is the cubic Bezier of the study's initial guess.
* :func:`candidates`: (T, sweep) pairs whose revolution count agrees with the natural angular
  rate of the two orbits. A wrong revolution count converges to a far worse local optimum,
  so methods solve a few neighbours and keep the best verified one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..units import MU

KAPPA_APP = 1.0 / 3.0
ALPHA_APP = math.radians(54.7)
TWO_PI = 2.0 * math.pi


def cylindrical(r, v):
    """(rho, theta, z) and their time derivatives from a Cartesian state (theta in (-pi, pi])."""
    x, y, z = r
    vx, vy, vz = v
    rho = math.hypot(x, y)
    theta = math.atan2(y, x)
    rho_dot = (x * vx + y * vy) / rho
    theta_dot = (x * vy - y * vx) / rho**2
    return np.array([rho, theta, z]), np.array([rho_dot, theta_dot, vz])


def flight_time_estimate(r0, v0, rf, vf, ac: float) -> float:
    """Study eq. 4.51: sqrt(mu p0 + mu pf - 2 mu sqrt(p0 pf) cos di) / (kappa a_c r_E cos a sin a), TU."""
    h0, hf = np.cross(r0, v0), np.cross(rf, vf)
    p0, pf = h0 @ h0 / MU, hf @ hf / MU
    cos_di = float(np.clip(h0 @ hf / (np.linalg.norm(h0) * np.linalg.norm(hf)), -1.0, 1.0))
    num = math.sqrt(max(MU * p0 + MU * pf - 2.0 * MU * math.sqrt(p0 * pf) * cos_di, 0.0))
    return num / (KAPPA_APP * ac * math.cos(ALPHA_APP) * math.sin(ALPHA_APP))


@dataclass
class CubicShape:
    """Cubic Hermite curves of rho, theta, z in tau in [0, 1] over a flight time T (TU)."""

    q0: np.ndarray
    qf: np.ndarray
    dq0: np.ndarray  # tau-derivatives = T * time derivatives
    dqf: np.ndarray
    T: float

    def coords(self, tau):
        """(q, q', q'') at tau, arrays of shape (3, len(tau)); primes are tau-derivatives."""
        t = np.atleast_1d(np.asarray(tau, dtype=float))
        h = [2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2]
        dh = [6 * t**2 - 6 * t, 3 * t**2 - 4 * t + 1, -6 * t**2 + 6 * t, 3 * t**2 - 2 * t]
        ddh = [12 * t - 6, 6 * t - 4, -12 * t + 6, 6 * t - 2]

        def comb(b):
            return (np.outer(self.q0, b[0]) + np.outer(self.dq0, b[1])
                    + np.outer(self.qf, b[2]) + np.outer(self.dqf, b[3]))

        return comb(h), comb(dh), comb(ddh)

    def cartesian(self, tau):
        """Position (n,3), velocity (n,3) and kinematic acceleration (n,3), canonical units."""
        q, dq, ddq = self.coords(tau)
        rho, th, z = q
        T = self.T
        rd, thd, zd = dq / T
        rdd, thdd, zdd = ddq / T**2
        c, s = np.cos(th), np.sin(th)
        r = np.stack([rho * c, rho * s, z], axis=1)
        v = np.stack([rd * c - rho * thd * s, rd * s + rho * thd * c, zd], axis=1)
        a_rho = rdd - rho * thd**2
        a_th = rho * thdd + 2 * rd * thd
        a = np.stack([a_rho * c - a_th * s, a_rho * s + a_th * c, zdd], axis=1)
        return r, v, a


def cubic_shape(r0, v0, rf, vf, T: float, sweep: float) -> CubicShape:
    """The cubic through both states; ``sweep`` is the unwrapped azimuth change theta_f - theta_0."""
    q0, d0 = cylindrical(r0, v0)
    qf, df = cylindrical(rf, vf)
    qf = qf.copy()
    qf[1] = q0[1] + sweep
    return CubicShape(q0=q0, qf=qf, dq0=d0 * T, dqf=df * T, T=T)


def _phase(theta0: float, thetaf: float) -> float:
    return (thetaf - theta0) % TWO_PI


@dataclass
class Candidate:
    T: float  # flight-time guess, TU
    sweep: float  # unwrapped azimuth change, rad
    revs: int  # whole revolutions beyond the phase angle


def candidates(problem, ac: float, count: int = 3) -> list[Candidate]:
    """Flight-time/revolution guesses, most promising first (shortest plausible first)."""
    r0, v0 = problem.departure_state()
    lo, hi = problem.tf_bounds
    if problem.tf_fixed is not None:
        rf, vf = problem.arrival_state(problem.tf_fixed)
        T = problem.tf_fixed
        n_bar = _mean_rate(r0, v0, rf, vf)
        ph = _phase(math.atan2(r0[1], r0[0]), math.atan2(rf[1], rf[0]))
        k = max(0, round((n_bar * T - ph) / TWO_PI))
        out = [Candidate(T, ph + TWO_PI * k, k)]
        if k > 0:
            out.append(Candidate(T, ph + TWO_PI * (k - 1), k - 1))
        out.append(Candidate(T, ph + TWO_PI * (k + 1), k + 1))
        return out[:count]
    rf, vf = problem.arrival_state(0.0)
    t_app = min(max(flight_time_estimate(r0, v0, rf, vf, ac), lo), hi)
    theta0 = math.atan2(r0[1], r0[0])
    found: list[Candidate] = []
    # The estimate first, with the revolution counts either side of the natural sweep,
    # then a longer flight with its nearest count.
    for factor, neighbours in ((1.0, (0, 1)), (1.5, (0,)), (0.75, (0,))):
        T = admissible_arrival(problem, min(max(factor * t_app, lo), hi))
        rf, vf = problem.arrival_state(T)
        ph = _phase(theta0, math.atan2(rf[1], rf[0]))
        natural = (_mean_rate(r0, v0, rf, vf) * T - ph) / TWO_PI
        base = math.floor(natural) if len(neighbours) > 1 else round(natural)
        for dk in neighbours:
            k = max(0, base + dk)
            if not any(c.revs == k and abs(c.T - T) < 0.2 * t_app for c in found):
                found.append(Candidate(float(T), ph + TWO_PI * k, int(k)))
    return found[:count]


LIMIT_MARGIN = 0.01
"""A guess's arrival is moved to where the target lies this fraction inside a distance limit."""


def admissible_arrival(problem, T: float) -> float:
    """The first flight time from ``T`` on (TU, within the bounds) at which the arrival's
    target lies inside the problem's distance limits (``T`` itself without limits, or where
    none does). Earth -> Mars 2029-02-01 with r_max 1.45 AU: the natural 509 d guess arrives
    where Mars is at 1.55 AU, and the direct method spent 2000 iterations (186 s) on it."""
    limits = getattr(problem, "path_limits", None)
    if limits is None or not limits.active:
        return T
    lo_r = (limits.r_min_au or 0.0) * (1.0 + LIMIT_MARGIN)
    hi_r = (limits.r_max_au or math.inf) * (1.0 - LIMIT_MARGIN)
    t = np.linspace(T, problem.tf_bounds[1], 400)
    rf, _ = problem.arrival_state(t)
    r = np.linalg.norm(np.reshape(rf, (-1, 3)), axis=1)
    r = np.broadcast_to(r, t.shape)
    inside = np.flatnonzero((r >= lo_r) & (r <= hi_r))
    return float(t[inside[0]]) if inside.size else T


def _mean_rate(r0, v0, rf, vf) -> float:
    """The mean azimuth rate (rad/TU) the natural sweep is counted at: outward, the mean of
    the two ends' rates; inward (a smaller arrival orbit), the mean of the mean motion
    a^-3/2 over a semi-major axis falling linearly from one end's to the other's. Earth ->
    Mercury (E-sail 1 mm/s^2): the verified rendezvous of 2029-02-01 sweeps 3.13 revolutions
    in 613 d, a mean rate of 1.87; this gives 1.98, the ends' mean 1.9 to 3.7 by where
    Mercury is (its rate at perihelion is 2.3 times that at aphelion), which made guesses of
    5 to 9 revolutions."""
    n0 = np.linalg.norm(np.cross(r0, v0)) / (r0 @ r0)
    nf = np.linalg.norm(np.cross(rf, vf)) / (rf @ rf)
    a0, af = semi_major_axis(r0, v0), semi_major_axis(rf, vf)
    if a0 is None or af is None or af >= a0:
        return 0.5 * (n0 + nf)
    return 2.0 * (af ** -0.5 - a0 ** -0.5) / (a0 - af) * math.sqrt(MU)


def semi_major_axis(r, v) -> float | None:
    """Semi-major axis (AU) of the osculating orbit, None if it is not bound."""
    energy = 0.5 * float(v @ v) - MU / float(np.linalg.norm(r))
    return None if energy >= 0.0 else -MU / (2.0 * energy)
