"""What happens at an intermediate stop of a mission, each event owning its link rows.

A mission (:mod:`esail.mission.model`) is a chain of legs; between leg k (arriving) and leg
k + 1 (departing) sits an event. Like a boundary (:mod:`esail.boundaries`), an event supplies
its part of the joint NLP and of the verification, and the NLP never asks its kind:

* ``arrival_match``: what leg k's arrival matches at the body ("state" or "position");
* ``departure_excess``: whether leg k + 1 leaves the body with a free excess vector (its
  departure boundary's variables) or on the body's own orbit;
* ``gap_bounds_tu()``: bounds on (leg k + 1's departure epoch) - (leg k's arrival epoch);
* ``link_rows(v_in, v_out, vinf_out)``: extra rows tying the legs' end and start velocities
  (canonical), with ``link_bounds()``;
* ``values(...)`` and ``check(...)``: what the solve made of the event, and its verification
  from the re-integrated legs.

Units: canonical inside (AU, TU, AU/TU, mu_sun = 1); the record in days, km and km/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..boundaries import VINF_TOLERANCE_M_S
from ..errors import InputError
from ..units import AU_KM, GM_SUN_M3_S2, TU_DAYS, VU_KM_S

FLYBY_EXCESS_BOUND_KM_S = 60.0
"""Bound on each component of a flyby's or a gravity assist's outgoing excess variable (km/s):
the joint NLP needs finite variable bounds; an E-sail leg arrives at a few km/s to a few tens."""

STAY_TOLERANCE_DAYS = 1e-3
"""Slack of a verified stay bound (days, 86 s): the NLP meets it to its constraint tolerance."""

TURN_TOLERANCE_DEG = 0.01
"""Slack of a verified turn-angle limit (degrees)."""


@dataclass(frozen=True)
class Planet:
    """What a gravity assist needs of a planet: GM (km^3/s^2) and the default minimum
    periapsis radius (km)."""

    name: str
    gm_km3_s2: float
    radius_km: float

    @property
    def rp_min_default_km(self) -> float:
        return RP_MIN_FACTOR * self.radius_km


RP_MIN_FACTOR = 1.1
"""Default minimum periapsis radius of a gravity assist, in equatorial radii: a flyby altitude
of a tenth of the radius (640 km at Earth, 340 km at Mars, 7150 km at Jupiter), a usual floor in
preliminary design; give ``rp_min_km`` for a mission's own (Jupiter's radiation belts, say)."""

PLANETS = {p.name.lower(): p for p in (
    # GM: NAIF generic kernel gm_de431.tpc (BODY199_GM, BODY299_GM, BODY399_GM and the system
    # barycentres BODY4_GM ... BODY8_GM, which DE421 places for the outer planets too).
    # Radii: equatorial, IAU WGCCRE 2015 (Archinal et al. 2018, Celest. Mech. Dyn. Astr. 130:22).
    Planet("Mercury", 22031.78, 2440.53),
    Planet("Venus", 324858.592, 6051.8),
    Planet("Earth", 398600.435436, 6378.1366),
    Planet("Mars", 42828.375214, 3396.19),
    Planet("Jupiter", 126712764.8, 71492.0),
    Planet("Saturn", 37940585.2, 60268.0),
    Planet("Uranus", 5794548.6, 25559.0),
    Planet("Neptune", 6836527.10058, 24764.0),
)}

_GM_SUN_KM3_S2 = GM_SUN_M3_S2 * 1e-9
EVENT_KINDS = ("rendezvous", "flyby", "gravity-assist")
FINAL_KINDS = ("rendezvous", "flyby", "orbit")


def max_turn_rad(vinf_au_tu: float, mu_canonical: float, rp_au: float) -> float:
    """The largest turn of a hyperbolic excess of speed ``vinf_au_tu`` past a body of
    gravitational parameter ``mu_canonical`` (mu_sun = 1) at periapsis radius ``rp_au``:
    2 asin(1 / (1 + rp vinf^2 / mu)) (patched conic)."""
    return 2.0 * math.asin(1.0 / (1.0 + rp_au * vinf_au_tu**2 / mu_canonical))


@dataclass
class Stay:
    """A rendezvous with the body, staying ``min_days`` to ``max_days`` (None: up to the
    mission's bound) before the next leg leaves it on its own orbit."""

    min_days: float = 0.0
    max_days: float | None = None

    kind = "rendezvous"
    arrival_match = "state"
    departure_excess = False
    link_count = 0

    def gap_bounds_tu(self, limit_days: float) -> tuple[float, float]:
        hi = limit_days if self.max_days is None else self.max_days
        return self.min_days / TU_DAYS, hi / TU_DAYS

    def link_rows(self, v_in, v_out, vinf_out) -> list:
        return []

    def link_bounds(self):
        return np.zeros(0), np.zeros(0)

    def values(self, gap_tu, v_in, v_out, body_v) -> dict:
        return {"stay_days": gap_tu * TU_DAYS}

    def check(self, gap_tu, v_in, v_out, body_v) -> dict:
        stay = gap_tu * TU_DAYS
        hi = math.inf if self.max_days is None else self.max_days
        ok = self.min_days - STAY_TOLERANCE_DAYS <= stay <= hi + STAY_TOLERANCE_DAYS
        return {"stay_days": stay, "stay_ok": bool(ok)}

    def to_dict(self) -> dict:
        return {"kind": self.kind, "stay_min_days": self.min_days, "stay_max_days": self.max_days}


@dataclass
class Flyby:
    """Pass the body (its gravity neglected: an asteroid) without stopping: the position
    matches, the velocity is continuous, the next leg starts at once."""

    kind = "flyby"
    arrival_match = "position"
    departure_excess = True
    link_count = 3

    def gap_bounds_tu(self, limit_days: float) -> tuple[float, float]:
        return 0.0, 0.0

    def link_rows(self, v_in, v_out, vinf_out) -> list:
        return [v_out - v_in]

    def link_bounds(self):
        return np.zeros(3), np.zeros(3)

    def values(self, gap_tu, v_in, v_out, body_v) -> dict:
        return {"vinf_km_s": float(np.linalg.norm(np.asarray(v_in) - body_v) * VU_KM_S)}

    def check(self, gap_tu, v_in, v_out, body_v) -> dict:
        jump = float(np.linalg.norm(np.asarray(v_out) - np.asarray(v_in)) * VU_KM_S * 1e3)
        return {"vinf_km_s": float(np.linalg.norm(np.asarray(v_in) - body_v) * VU_KM_S),
                "velocity_jump_m_s": jump, "continuity_ok": bool(jump <= VINF_TOLERANCE_M_S),
                "gap_ok": bool(abs(gap_tu) * TU_DAYS <= STAY_TOLERANCE_DAYS)}

    def to_dict(self) -> dict:
        return {"kind": self.kind}


@dataclass
class GravityAssist:
    """An unpowered planetary flyby (patched conic): the excess keeps its magnitude and turns
    by at most the angle a periapsis of ``rp_min_km`` allows the planet's GM."""

    planet: Planet
    rp_min_km: float

    kind = "gravity-assist"
    arrival_match = "position"
    departure_excess = True
    link_count = 2

    def __post_init__(self):
        if not (math.isfinite(self.rp_min_km) and self.rp_min_km > 0):
            raise InputError(f"rp_min_km = {self.rp_min_km!r}: give the minimum periapsis radius in km, above 0.")
        if self.rp_min_km < self.planet.radius_km:
            raise InputError(f"rp_min_km = {self.rp_min_km:g} lies inside {self.planet.name} (equatorial "
                             f"radius {self.planet.radius_km:g} km): give at least that.")

    @property
    def mu(self) -> float:
        return self.planet.gm_km3_s2 / _GM_SUN_KM3_S2

    @property
    def rp_au(self) -> float:
        return self.rp_min_km / AU_KM

    def gap_bounds_tu(self, limit_days: float) -> tuple[float, float]:
        return 0.0, 0.0

    def link_rows(self, v_in, v_out, vinf_out) -> list:
        import casadi as ca

        # The departure excess vinf_out = v_out - v_planet, so vinf_in = vinf_out + v_in - v_out
        # with no second ephemeris read.
        vinf_in = vinf_out + v_in - v_out
        v2 = ca.sumsqr(vinf_out)
        # cos(turn) >= cos(turn_max) = 1 - 2 / (1 + rp v^2 / mu)^2, times v^2 (smooth at v = 0).
        cos_floor = 1.0 - 2.0 / (1.0 + self.rp_au * v2 / self.mu) ** 2
        return [ca.sumsqr(vinf_in) - v2, ca.dot(vinf_in, vinf_out) - v2 * cos_floor]

    def link_bounds(self):
        return np.array([0.0, 0.0]), np.array([0.0, np.inf])

    def _geometry(self, v_in, v_out, body_v):
        vin, vout = np.asarray(v_in) - body_v, np.asarray(v_out) - body_v
        s_in, s_out = float(np.linalg.norm(vin)), float(np.linalg.norm(vout))
        cos_t = float(np.clip(vin @ vout / max(s_in * s_out, 1e-300), -1.0, 1.0))
        turn = math.degrees(math.acos(cos_t))
        turn_max = math.degrees(max_turn_rad(0.5 * (s_in + s_out), self.mu, self.rp_au))
        # The periapsis the turn needs: sin(turn / 2) = 1 / (1 + rp v^2 / mu).
        half = math.sin(math.radians(turn) / 2.0)
        v = 0.5 * (s_in + s_out)
        rp = (1.0 / half - 1.0) * self.mu / v**2 * AU_KM if half > 0 else math.inf
        return s_in * VU_KM_S, s_out * VU_KM_S, turn, turn_max, rp

    def values(self, gap_tu, v_in, v_out, body_v) -> dict:
        s_in, s_out, turn, turn_max, rp = self._geometry(v_in, v_out, body_v)
        return {"vinf_in_km_s": s_in, "vinf_out_km_s": s_out, "turn_deg": turn,
                "turn_max_deg": turn_max, "periapsis_km": rp, "rp_min_km": self.rp_min_km}

    def check(self, gap_tu, v_in, v_out, body_v) -> dict:
        out = self.values(gap_tu, v_in, v_out, body_v)
        out["vinf_match_ok"] = bool(abs(out["vinf_in_km_s"] - out["vinf_out_km_s"]) * 1e3 <= VINF_TOLERANCE_M_S)
        out["turn_ok"] = bool(out["turn_deg"] <= out["turn_max_deg"] + TURN_TOLERANCE_DEG)
        out["gap_ok"] = bool(abs(gap_tu) * TU_DAYS <= STAY_TOLERANCE_DAYS)
        return out

    def to_dict(self) -> dict:
        return {"kind": self.kind, "planet": self.planet.name, "gm_km3_s2": self.planet.gm_km3_s2,
                "rp_min_km": self.rp_min_km}


def planet_for_assist(name: str, where: str) -> Planet:
    """The planet a gravity assist flies past, or an error naming the stop."""
    planet = PLANETS.get(str(name).strip().lower())
    if planet is None:
        raise InputError(f"{where}: a gravity assist needs a planet's GM; {name!r} is not one of "
                         f"{', '.join(p.name for p in PLANETS.values())} (use event = 'flyby' for a small body).")
    return planet
