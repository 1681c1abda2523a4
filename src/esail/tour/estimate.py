"""Stage 1 of the tour search: a cheap estimate of one leg's minimum flight time.

The study's eq. 4.51 (:func:`esail.methods.guess.flight_time_estimate`) gives the time the
sail needs to turn its orbit's angular momentum from the departure body's into the target's,
T_h; it ignores where the target is on its orbit. The phasing correction: flying for T, the
sail sweeps about the mean of the two orbits' angular rates, n T; the earliest T >= T_h at
which the target's longitude at t0 + T is within ``PHASE_SLACK * (T - T_h) / T_h`` radians
of the sail's is the estimate (time beyond T_h buys the phase change: a longer flight can
dive inside or climb outside for a while). No Lambert problem is solved; one call costs a
vector of Kepler states (~0.5 ms; :func:`leg_days_many` does a whole catalogue at once).

Measured against the default method's verified single-leg optima on 22 legs (10 Earth ->
asteroid in 2029, 12 asteroid -> asteroid in 2030-2032, a_c = 1 mm/s^2; bench/tour_estimate.py):
Spearman rank correlation 0.73 (eq. 4.51 alone: 0.67), median estimate/optimum 1.11, but
from 0.28 (Earth -> Apophis) to 1.87 (Eros -> Apophis). That is a pruning estimate, not a
ranking: the search keeps a wide beam and refines several finalists with the real NLP.
Estimates tried and dropped on the same sample (docs/tour.md): a double integrator closing the
state gap to the target (Spearman <= 0.45), the same linearised about the departure orbit with
a Kepler state-transition Gramian (<= 0.38), and a Bezier solve of degree 8 (0.9 s a leg, 10
of 17 legs not converged). Units: epochs TDB s past J2000, days.
"""

from __future__ import annotations

import math

import numpy as np

from ..units import DAY_S, TU_DAYS

PHASE_SLACK = 2.0
"""Radians of phase the sail can make up per T_h of extra flight time. On the sample above,
0.5, 1, 2, 4, 8 gave rank correlations 0.68, 0.69, 0.73, 0.73, 0.70 and median
estimate/optimum 1.50, 1.35, 1.11, 0.92, 0.75: 2 ranks as well as any and errs long, so the
next leg's departure date is not taken too early."""

MIN_LEG_DAYS = 30.0
SEARCH_DAYS = 2000.0
GRID_STEP_DAYS = 5.0
"""The flight times tried (days): from T_h (at least MIN_LEG_DAYS) for up to SEARCH_DAYS more
(longer than any synodic period of the catalogue's near-Earth bodies), every GRID_STEP_DAYS,
well below the scatter of the estimate itself."""


def leg_days(dep_body, tgt_body, et0: float, sail, *, flyby: bool = False) -> float:
    """Estimated minimum flight time (days) from ``dep_body`` at ``et0`` (TDB s) to
    ``tgt_body`` (a rendezvous; ``flyby``: the same estimate, the arrival velocity being
    free only shortens a real flight); ``inf`` when no phasing is found within SEARCH_DAYS."""
    return float(leg_days_many(dep_body, Fleet([tgt_body]), [0], et0, sail)[0])


def leg_days_many(dep_body, fleet: "Fleet", targets, et0: float, sail) -> np.ndarray:
    """:func:`leg_days` from ``dep_body`` at ``et0`` to each body ``targets`` (indices into
    ``fleet``), in one array operation: a catalogue of hundreds of rows costs milliseconds."""
    targets = np.asarray(targets, dtype=int)
    r0, v0 = dep_body.state(et0)
    rf, vf = fleet.states(targets, et0)
    Th = np.maximum(_eq_4_51_tu(r0, v0, rf, vf, sail.ac) * TU_DAYS, MIN_LEG_DAYS)
    T = Th[:, None] + np.arange(0.0, SEARCH_DAYS, GRID_STEP_DAYS)[None, :]
    rb = fleet.positions(targets, et0 + T * DAY_S)
    rate_f = np.linalg.norm(np.cross(rf, vf), axis=1) / np.einsum("ij,ij->i", rf, rf)
    n_mean = 0.5 * (_rate(r0, v0) + rate_f) / TU_DAYS  # rad/day
    sail_long = math.atan2(r0[1], r0[0]) + n_mean[:, None] * T
    miss = np.abs((np.arctan2(rb[..., 1], rb[..., 0]) - sail_long + math.pi) % (2.0 * math.pi) - math.pi)
    ok = miss <= PHASE_SLACK * (T - Th[:, None]) / Th[:, None]
    first = np.argmax(ok, axis=1)
    out = T[np.arange(len(targets)), first]
    out[~ok.any(axis=1)] = math.inf
    return out


def _eq_4_51_tu(r0, v0, rf, vf, ac: float) -> np.ndarray:
    """:func:`esail.methods.guess.flight_time_estimate` (TU) from one state to each of the
    states ``rf``, ``vf`` (k, 3), as arrays (tests/test_tour.py checks that they agree)."""
    from ..methods.guess import ALPHA_APP, KAPPA_APP

    h0, hf = np.cross(r0, v0), np.cross(rf, vf)
    p0, pf = h0 @ h0, np.einsum("ij,ij->i", hf, hf)  # mu = 1
    cos_di = np.clip(hf @ h0 / (np.linalg.norm(h0) * np.linalg.norm(hf, axis=1)), -1.0, 1.0)
    num = np.sqrt(np.maximum(p0 + pf - 2.0 * np.sqrt(p0 * pf) * cos_di, 0.0))
    return num / (KAPPA_APP * ac * math.cos(ALPHA_APP) * math.sin(ALPHA_APP))


def _rate(r, v) -> float:
    """Angular rate |r x v| / r^2 (rad/TU)."""
    r, v = np.asarray(r, dtype=float), np.asarray(v, dtype=float)
    return float(np.linalg.norm(np.cross(r, v)) / (r @ r))


class Fleet:
    """Many bodies' positions at many epochs at once: two-body (Kepler) bodies as arrays of
    elements, Kepler's equation solved for all of them together (the Halley steps of
    :mod:`esail.ephemeris.kepler`); any other ephemeris body by body."""

    def __init__(self, ephems):
        from ..ephemeris.kepler import KeplerEphemeris, halley_iterations

        self.ephems = list(ephems)
        self.kepler = np.array([isinstance(b, KeplerEphemeris) for b in self.ephems])
        kep = [b for b in self.ephems if isinstance(b, KeplerEphemeris)] or [None]
        get = (lambda f: np.array([f(b) for b in kep])) if kep[0] is not None else (lambda f: np.zeros(1))
        self._a = get(lambda b: b.elements.a_au)
        self._e = get(lambda b: b.elements.e)
        self._n = get(lambda b: b.mean_motion)
        self._m0 = get(lambda b: b._m0)
        self._t0 = get(lambda b: b.epoch_et)
        self._p = np.array([b._p for b in kep]) if kep[0] is not None else np.zeros((1, 3))
        self._q = np.array([b._q for b in kep]) if kep[0] is not None else np.zeros((1, 3))
        self._row = np.cumsum(self.kepler) - 1  # body index -> row of the element arrays
        self._steps = max((halley_iterations(float(e)) for e in self._e), default=1)

    def states(self, idx, et: float):
        """Positions (k, 3) AU and velocities (k, 3) AU/TU of bodies ``idx`` at ``et``."""
        r, v = self._states(idx, np.full((len(idx), 1), float(et)), velocity=True)
        return r[:, 0], v[:, 0]

    def positions(self, idx, ets) -> np.ndarray:
        """Positions (k, m, 3), AU, of bodies ``idx`` at epochs ``ets`` (k, m), TDB s."""
        return self._states(idx, ets, velocity=False)[0]

    def _states(self, idx, ets, velocity: bool):
        from ..ephemeris.kepler import _NP, _halley_step, _reduce_anomaly, _starter
        from ..units import TU_S

        idx = np.asarray(idx, dtype=int)
        r = np.empty(ets.shape + (3,))
        v = np.empty(ets.shape + (3,)) if velocity else None
        kep = self.kepler[idx]
        if kep.any():
            rows = self._row[idx[kep]]
            e, a = self._e[rows][:, None], self._a[rows][:, None]
            mean = self._m0[rows][:, None] + self._n[rows][:, None] * (ets[kep] - self._t0[rows][:, None]) / TU_S
            m_red, _ = _reduce_anomaly(_NP, mean)
            E = _starter(_NP, m_red, e)
            for _ in range(self._steps):
                E = _halley_step(_NP, E, m_red, e)
            s, c, root = np.sin(E), np.cos(E), np.sqrt(1.0 - e * e)
            P, Q = self._p[rows][:, None, :], self._q[rows][:, None, :]
            r[kep] = (a * (c - e))[..., None] * P + (a * root * s)[..., None] * Q
            if velocity:  # mu = 1: speed factor sqrt(a) / radius
                k = np.sqrt(a) / (a * (1.0 - e * c))
                v[kep] = (-k * s)[..., None] * P + (k * root * c)[..., None] * Q
        for k in np.flatnonzero(~kep):
            rk, vk = self.ephems[idx[k]].state(ets[k])
            r[k] = rk
            if velocity:
                v[k] = vk
        return r, v
