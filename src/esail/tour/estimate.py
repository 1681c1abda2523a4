"""Stage 1 of the tour search: a cheap estimate of one leg's minimum flight time.

The study's eq. 4.51 (:func:`esail.methods.guess.flight_time_estimate`) gives the time the
sail needs to turn its orbit's angular momentum from the departure body's into the target's,
T_h; it ignores where the target is on its orbit. The phasing correction: flying for T, the
sail sweeps about the mean of the two orbits' angular rates, n T; the earliest T >= T_h at
which the target's longitude at t0 + T is within ``PHASE_SLACK * (T - T_h) / T_h`` radians
of the sail's is the estimate (time beyond T_h buys the phase change: a longer flight can
dive inside or climb outside for a while). No Lambert problem is solved; one call costs a
vector of Kepler states (~0.3 ms).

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
    from ..methods.guess import flight_time_estimate

    r0, v0 = dep_body.state(et0)
    rf, vf = tgt_body.state(et0)
    Th = max(flight_time_estimate(r0, v0, rf, vf, sail.ac) * TU_DAYS, MIN_LEG_DAYS)
    T = np.arange(Th, Th + SEARCH_DAYS, GRID_STEP_DAYS)
    rb, _ = tgt_body.state(et0 + T * DAY_S)
    n_mean = 0.5 * (_rate(r0, v0) + _rate(rf, vf)) / TU_DAYS  # rad/day
    sail_long = math.atan2(r0[1], r0[0]) + n_mean * T
    miss = np.abs((np.arctan2(rb[:, 1], rb[:, 0]) - sail_long + math.pi) % (2.0 * math.pi) - math.pi)
    ok = miss <= PHASE_SLACK * (T - Th) / Th
    return float(T[np.argmax(ok)]) if ok.any() else math.inf


def _rate(r, v) -> float:
    """Angular rate |r x v| / r^2 (rad/TU)."""
    r, v = np.asarray(r, dtype=float), np.asarray(v, dtype=float)
    return float(np.linalg.norm(np.cross(r, v)) / (r @ r))
