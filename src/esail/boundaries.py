"""The ends of a transfer leg: each boundary owns its part of the NLP.

A problem (:mod:`esail.problem`) is a leg from a departure boundary to an arrival boundary,
with an optional path limit on the distance from the Sun. A method's transcription reads the
boundaries through the members below and never asks what kind of problem it holds: adding a
boundary kind is one class here plus its tests (docs/problems.md, "Adding a boundary kind").

Units: canonical inside (AU, TU, AU/TU, mu = 1; ECLIPJ2000), epochs in TU past J2000 (TDB)
inside NLPs and TDB seconds past J2000 (``et``) in NumPy; user units (km/s) only in
``to_dict`` and in the values a solution records.

Every boundary has a **source** (where its reference state comes from: a body's ephemeris, a
fixed state, a circular orbit) with ``name``, ``source``, ``span``, ``state(et)`` and
``casadi_state(et_lo, et_hi)`` (the :class:`esail.ephemeris.base.Ephemeris` protocol), and:

* ``variables``: the number of decision variables it adds to the NLP (after the
  transcription's own), with ``variable_bounds()`` and ``variable_guess()``;
* ``constraints(x, epoch, state, z)``: CasADi expressions in the node state ``x`` (6), the
  node's epoch (TU past J2000, an expression), the source's CasADi ``state`` Function of the
  epoch in TU, and its own variables ``z``; ``constraint_bounds()`` gives their bounds;
* ``structure()``: a hashable key of everything the expressions depend on (an NLP built for
  one boundary serves another with the same key; bounds may differ);
* ``values(z)``: what the solved variables mean, for the record (canonical and km/s);
* ``check(...)``: the verification of this end against the re-integrated trajectory.

A departure boundary also has ``pinned``: its node state is the source's state itself (no
variables), so a transcription with a fixed departure epoch may fix the node by variable
bounds instead of constraints; and ``start_state(et, values)`` for the re-integration. An
arrival boundary has ``objective(x, epoch, state, z)`` (None: the leg's default, minimum time),
``reference_state(et)`` (the state guesses aim at), ``with_shift`` (the same boundary with its
target read a shifted time later, phase free or not: the continuation's stages) and
``epoch_reach_tu`` (how far from the arrival epoch its ephemeris is read).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from .errors import InputError
from .units import AU_KM, TU_DAYS, TU_S, VU_KM_S

VINF_TOLERANCE_M_S = 1.0
"""Slack of a verified v-infinity bound (m/s): IPOPT meets the bound to its constraint
tolerance, and the re-integrated arrival velocity differs from the solver's by the
verification's own velocity tolerance (0.01 m/s); 1 m/s is far below any launcher's or entry
probe's margin."""

PATH_MARGIN_KM = 1000.0
"""The transcription keeps a limited distance this far inside the limit, so that the
re-integrated path, which bulges between the transcription's points where it rides the limit,
stays within the verification's PATH_TOLERANCE_KM. Earth -> Mars 2029-02-01 with r_max 1.45 AU
(1118.78 d, 161 segments): the path passed the limit by 155 km between points with no margin.
1000 km is 7e-6 AU."""

PATH_TOLERANCE_KM = 100.0
"""Slack of a verified distance limit (km): the position tolerance of the verification."""


# ----------------------------------------------------------------------------- sources
class FixedStateSource:
    """A fixed state (canonical), whatever the epoch: the ends of a point-to-point problem."""

    source = "given state"
    span = (-math.inf, math.inf)

    def __init__(self, r, v, name: str = "state"):
        self.r, self.v, self.name = np.asarray(r, dtype=float), np.asarray(v, dtype=float), name

    def state(self, et):
        et = np.asarray(et, dtype=float)
        if et.ndim == 0:
            return self.r.copy(), self.v.copy()
        return np.tile(self.r, (et.size, 1)), np.tile(self.v, (et.size, 1))

    def casadi_state(self, et_start=-math.inf, et_end=math.inf):
        import casadi as ca

        t = ca.SX.sym("et")
        return ca.Function("state_fixed", [t], [ca.DM(np.concatenate([self.r, self.v])) + 0 * t])

    def key(self) -> tuple:
        return ("fixed", *self.r.tolist(), *self.v.tolist())


class CircularOrbit:
    """A point on the circular orbit of radius ``R`` (AU) in the plane of unit normal
    ``normal``, at angle ``phi0 + n (et - et_ref) / TU_S`` from the plane's node line
    (n = R^-1.5 rad/TU): the continuation's stand-in for a far target's orbit."""

    source = "circular orbit"
    span = (-math.inf, math.inf)

    def __init__(self, R: float, normal, phi0: float, et_ref: float):
        self.R, self.phi0, self.et_ref = float(R), float(phi0), float(et_ref)
        self.normal = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
        node = np.cross([0.0, 0.0, 1.0], self.normal)
        self.p_hat = node / np.linalg.norm(node) if np.linalg.norm(node) > 1e-9 else np.array([1.0, 0.0, 0.0])
        self.q_hat = np.cross(self.normal, self.p_hat)
        self.n = self.R ** -1.5
        self.name = f"circular orbit R = {self.R:.3f} AU"

    def angle_of(self, r) -> float:
        """Angle of position r in this circle's plane, from its node line (rad)."""
        return math.atan2(float(np.dot(r, self.q_hat)), float(np.dot(r, self.p_hat)))

    def _state(self, et, cos, sin):
        ph = self.phi0 + self.n * (et - self.et_ref) / TU_S
        vc = self.R ** -0.5
        r = [self.R * (cos(ph) * p + sin(ph) * q) for p, q in zip(self.p_hat, self.q_hat)]
        v = [vc * (-sin(ph) * p + cos(ph) * q) for p, q in zip(self.p_hat, self.q_hat)]
        return r, v

    def state(self, et):
        et = np.asarray(et, dtype=float)
        r, v = self._state(et, np.cos, np.sin)
        r, v = np.array(r, dtype=float), np.array(v, dtype=float)
        return (r, v) if et.ndim == 0 else (r.T, v.T)

    def casadi_state(self, et_start=-math.inf, et_end=math.inf):
        import casadi as ca

        t = ca.SX.sym("et")
        r, v = self._state(t, ca.cos, ca.sin)
        return ca.Function("state_circle", [t], [ca.vertcat(*r, *v)])

    def key(self) -> tuple:
        return ("circle", self.R, self.phi0, self.et_ref, *self.normal.tolist())


def source_key(source) -> tuple:
    """What identifies a source's ephemeris in an NLP's key (bodies: name and provenance)."""
    key = getattr(source, "key", None)
    return key() if callable(key) else (source.name, source.source)


def _vinf_km_s(value, name: str) -> float:
    from .sail.base import is_real

    if not is_real(value) or not math.isfinite(value) or value < 0:
        raise InputError(f"{name} = {value!r}: give a hyperbolic excess speed in km/s, 0 or more.")
    return float(value)


# ----------------------------------------------------------------------------- departure
@dataclass
class Departure:
    """Leave ``source`` (a body, or a fixed state) with a hyperbolic excess.

    ``vinf_max_km_s``: the excess speed is free in direction and at most this (0: leave on the
    source's own orbit, the default; a launcher's C3 is its square, km^2/s^2).
    ``vinf_km_s``: or a given excess vector (ECLIPJ2000, km/s); not with ``vinf_max_km_s``.
    """

    source: object
    vinf_max_km_s: float = 0.0
    vinf_km_s: tuple | None = None

    side = "departure"

    def __post_init__(self):
        self.vinf_max_km_s = _vinf_km_s(self.vinf_max_km_s, "vinf_depart_km_s (--vinf-depart)")
        if self.vinf_km_s is not None:
            vec = np.asarray(self.vinf_km_s, dtype=float)
            if vec.shape != (3,) or not np.all(np.isfinite(vec)):
                raise InputError(f"vinf_depart_vector_km_s = {self.vinf_km_s!r}: give three finite numbers (km/s, ECLIPJ2000).")
            if self.vinf_max_km_s > 0:
                raise InputError("vinf_depart_km_s (--vinf-depart) and vinf_depart_vector_km_s both set the "
                                 "departure excess; give a bound on its magnitude or the vector, not both.")
            self.vinf_km_s = tuple(float(c) for c in vec)

    @property
    def kind(self) -> str:
        if self.vinf_km_s is not None:
            return "vinf-vector"
        return "vinf-bounded" if self.vinf_max_km_s > 0 else "zero-excess"

    @property
    def max_speed_km_s(self) -> float:
        """The largest excess speed this end allows (km/s)."""
        return float(np.linalg.norm(self.vinf_km_s)) if self.vinf_km_s is not None else self.vinf_max_km_s

    @property
    def pinned(self) -> bool:
        """The node state is the source's own state at the departure epoch (no excess)."""
        return self.vinf_km_s is None and self.vinf_max_km_s == 0.0

    @property
    def _vinf_vector(self) -> np.ndarray:
        return np.asarray(self.vinf_km_s if self.vinf_km_s is not None else np.zeros(3)) / VU_KM_S

    @property
    def variables(self) -> int:
        return 3 if self.vinf_max_km_s > 0 else 0

    def variable_bounds(self):
        b = self.vinf_max_km_s / VU_KM_S
        return np.full(self.variables, -b), np.full(self.variables, b)

    def variable_guess(self, values: dict | None = None) -> np.ndarray:
        """Zero excess (a feasible start: the bound is on the magnitude), or a recorded one."""
        if self.variables and values and "vinf_au_tu" in values:
            return np.asarray(values["vinf_au_tu"], dtype=float)
        return np.zeros(self.variables)

    def constraints(self, x, epoch, state, z) -> list:
        import casadi as ca

        ref = state(epoch)
        if self.pinned:
            return [x[:6] - ref]
        out = [x[:3] - ref[:3], x[3:6] - ref[3:6] - (z if self.variables else ca.DM(self._vinf_vector))]
        if self.variables:
            out.append(ca.sumsqr(z))
        return out

    def constraint_bounds(self):
        n = 6 + (1 if self.variables else 0)
        lo, hi = np.zeros(n), np.zeros(n)
        if self.variables:
            lo[-1], hi[-1] = 0.0, (self.vinf_max_km_s / VU_KM_S) ** 2
        return lo, hi

    def structure(self) -> tuple:
        return ("departure", self.kind, source_key(self.source),
                tuple(self._vinf_vector) if self.vinf_km_s is not None else ())

    def values(self, z) -> dict:
        vinf = np.asarray(z, dtype=float) if self.variables else self._vinf_vector
        return {"vinf_au_tu": vinf.tolist(), "vinf_km_s": (vinf * VU_KM_S).tolist(),
                "vinf_speed_km_s": float(np.linalg.norm(vinf) * VU_KM_S),
                "c3_km2_s2": float((np.linalg.norm(vinf) * VU_KM_S) ** 2)}

    def start_state(self, et: float, values: dict | None = None):
        """The departure state (r, v) with the solved excess, for the re-integration."""
        r, v = self.source.state(et)
        vinf = (np.asarray(values["vinf_au_tu"], dtype=float) if values and "vinf_au_tu" in values
                else self._vinf_vector)
        return np.asarray(r, dtype=float), np.asarray(v, dtype=float) + vinf

    def check(self, values: dict | None) -> dict:
        """The excess against its bound (the re-integration starts from it)."""
        vinf = (np.asarray(values["vinf_au_tu"], dtype=float) if values and "vinf_au_tu" in values
                else self._vinf_vector)
        speed = float(np.linalg.norm(vinf) * VU_KM_S)
        ok = speed <= self.vinf_max_km_s + VINF_TOLERANCE_M_S * 1e-3 if self.variables else True
        return {"departure_vinf_km_s": speed, "departure_vinf_ok": bool(ok)}

    def to_dict(self) -> dict:
        return {"kind": self.kind, "vinf_max_km_s": self.vinf_max_km_s,
                "vinf_km_s": list(self.vinf_km_s) if self.vinf_km_s is not None else None}


# ----------------------------------------------------------------------------- arrival
ARRIVAL_KINDS = ("rendezvous", "flyby", "orbit")


@dataclass
class Arrival:
    """Arrive at ``source`` (a body, a fixed state, a circular orbit) at the arrival epoch.

    ``match``: "state" (position and velocity: a rendezvous) or "position" (a flyby: the
    arrival velocity free, its excess over the target's reported and optionally bounded by
    ``vinf_min_km_s`` / ``vinf_max_km_s``).
    ``shift_tu``: the target is read this many TU after the arrival epoch;
    ``shift_bounds``: (lo, hi) TU, a further shift that is a decision variable (the phase on
    the target's orbit free: an orbit transfer), None to keep it fixed.
    ``objective``: "min-time" (the default) or "max-vinf" (a flyby's largest arrival excess,
    the flight time bounded: the kinetic impactor).
    """

    source: object
    match: str = "state"
    shift_tu: float = 0.0
    shift_bounds: tuple | None = None
    vinf_min_km_s: float | None = None
    vinf_max_km_s: float | None = None
    objective_kind: str = "min-time"
    epoch_span_tu: tuple | None = None
    """With the phase free: the target epochs (TU past J2000) its ephemeris covers, which the
    NLP then keeps the shifted epoch within (a constraint row)."""

    side = "arrival"

    def __post_init__(self):
        if self.match not in ("state", "position"):
            raise InputError(f"match={self.match!r}: choose 'state' (rendezvous, orbit) or 'position' (flyby).")
        for name in ("vinf_min_km_s", "vinf_max_km_s"):
            if getattr(self, name) is not None:
                if self.match != "position":
                    raise InputError(f"{name} (--{name.replace('_km_s', '').replace('_', '-').replace('vinf-', 'vinf-arrive-')}) "
                                     "bounds a flyby's arrival excess: use it with --arrive flyby.")
                setattr(self, name, _vinf_km_s(getattr(self, name), name))
        if (self.vinf_min_km_s is not None and self.vinf_max_km_s is not None
                and self.vinf_min_km_s > self.vinf_max_km_s):
            raise InputError(f"vinf_min_km_s = {self.vinf_min_km_s:g} is above vinf_max_km_s = "
                             f"{self.vinf_max_km_s:g}: give the smaller bound first.")
        if self.objective_kind not in ("min-time", "max-vinf"):
            raise InputError(f"objective (--objective) = {self.objective_kind!r}: choose 'min-time' or 'max-vinf'.")
        if self.objective_kind == "max-vinf" and self.match != "position":
            raise InputError("objective (--objective) = 'max-vinf' maximises a flyby's arrival speed: "
                             "use it with --arrive flyby (a rendezvous arrives at zero relative speed).")
        if self.shift_bounds is not None:
            lo, hi = (float(b) for b in self.shift_bounds)
            if not lo <= 0.0 <= hi:
                raise InputError(f"shift_bounds = {self.shift_bounds!r}: the interval must contain 0.")
            self.shift_bounds = (lo, hi)
        self.shift_tu = float(self.shift_tu)

    @property
    def described(self) -> str:
        """The kind with its article, for messages ("a flyby arrival")."""
        return f"{'an' if self.kind[0] in 'aeiou' else 'a'} {self.kind} arrival"

    @property
    def kind(self) -> str:
        if self.match == "position":
            return "flyby"
        return "orbit" if self.shift_bounds is not None else "rendezvous"

    @property
    def matches_velocity(self) -> bool:
        return self.match == "state"

    @property
    def pinned(self) -> bool:
        """The node state is the target's state at the arrival epoch (what a shape method can
        represent by fixing its end points)."""
        return self.match == "state" and self.shift_bounds is None

    @property
    def variables(self) -> int:
        return 1 if self.shift_bounds is not None else 0

    def variable_bounds(self):
        if not self.variables:
            return np.zeros(0), np.zeros(0)
        return np.array([self.shift_bounds[0]]), np.array([self.shift_bounds[1]])

    def variable_guess(self, values: dict | None = None) -> np.ndarray:
        if self.variables and values and "shift_tu" in values:
            return np.array([min(max(float(values["shift_tu"]) - self.shift_tu, self.shift_bounds[0]),
                                 self.shift_bounds[1])])
        return np.zeros(self.variables)

    def _epoch(self, epoch, z):
        return epoch + self.shift_tu + (z[0] if self.variables else 0.0)

    def constraints(self, x, epoch, state, z) -> list:
        import casadi as ca

        target_epoch = self._epoch(epoch, z)
        ref = state(target_epoch)
        if self.match == "state":
            out = [x[:6] - ref]
        else:
            out = [x[:3] - ref[:3]]
            if self._vinf_bounded:
                out.append(ca.sumsqr(x[3:6] - ref[3:6]))
        if self._epoch_limited:
            out.append(target_epoch)
        return out

    @property
    def _vinf_bounded(self) -> bool:
        return self.vinf_min_km_s is not None or self.vinf_max_km_s is not None

    @property
    def _epoch_limited(self) -> bool:
        return self.variables > 0 and self.epoch_span_tu is not None

    def constraint_bounds(self):
        n = 6 if self.match == "state" else 3
        lo, hi = [0.0] * n, [0.0] * n
        if self.match == "position" and self._vinf_bounded:
            lo.append(((self.vinf_min_km_s or 0.0) / VU_KM_S) ** 2)
            hi.append(((self.vinf_max_km_s / VU_KM_S) ** 2) if self.vinf_max_km_s is not None else math.inf)
        if self._epoch_limited:
            lo.append(self.epoch_span_tu[0])
            hi.append(self.epoch_span_tu[1])
        return np.array(lo), np.array(hi)

    def objective(self, x, epoch, state, z):
        """The NLP objective this end sets, or None (the leg's minimum flight time)."""
        if self.objective_kind != "max-vinf":
            return None
        import casadi as ca

        ref = state(self._epoch(epoch, z))
        return -ca.sumsqr(x[3:6] - ref[3:6])

    def structure(self) -> tuple:
        keys = (self.match, self.shift_tu, self.variables, self.objective_kind, self._vinf_bounded,
                self._epoch_limited)
        return ("arrival", *keys, source_key(self.source))

    @property
    def epoch_reach_tu(self) -> tuple[float, float]:
        """The range of (target epoch - arrival epoch), TU, this end reads its ephemeris at."""
        lo, hi = self.shift_bounds or (0.0, 0.0)
        return self.shift_tu + lo, self.shift_tu + hi

    def reference_state(self, et):
        """The target's state the guesses aim at: read ``shift_tu`` after ``et``."""
        return self.source.state(np.asarray(et, dtype=float) + self.shift_tu * TU_S)

    def tightened(self) -> "Arrival | None":
        """The rendezvous this end relaxes, whose every trajectory also meets this end (None:
        there is none, or this end is one). An orbit arrival (its phase free around 0) relaxes
        the rendezvous at ``shift_tu``; a minimum-time flyby with no lower bound on its arrival
        speed relaxes the rendezvous (zero relative speed is within any upper bound)."""
        if self.objective_kind != "min-time":
            return None
        if self.match == "position":
            if self.vinf_min_km_s:
                return None
            return replace(self, match="state", vinf_min_km_s=None, vinf_max_km_s=None)
        if self.shift_bounds is not None:
            return replace(self, shift_bounds=None, epoch_span_tu=None)
        return None

    def with_shift(self, shift_tu: float, bounds: tuple | None = None, source=None) -> "Arrival":
        """This end with its target read ``shift_tu`` later (``bounds``: phase free around it)."""
        return replace(self, shift_tu=shift_tu, shift_bounds=bounds,
                       source=self.source if source is None else source)

    def values(self, z, x_end=None, et_arr=None) -> dict:
        out = {}
        if self.variables:
            out["shift_tu"] = self.shift_tu + float(np.asarray(z, dtype=float)[0])
            out["shift_days"] = out["shift_tu"] * TU_DAYS
        elif self.shift_tu:
            out["shift_tu"] = self.shift_tu
        if x_end is not None and et_arr is not None:
            from .errors import EphemerisRangeError

            try:
                _, v_t = self.target_state(et_arr, out)
            except EphemerisRangeError:  # (an unconverged iterate's arrival past the ephemeris)
                return out
            vinf = np.asarray(x_end[3:6], dtype=float) - v_t
            out["vinf_km_s"] = (vinf * VU_KM_S).tolist()
            out["vinf_speed_km_s"] = float(np.linalg.norm(vinf) * VU_KM_S)
        return out

    def target_state(self, et_arr: float, values: dict | None = None):
        """The target's state this end meets, at arrival epoch ``et_arr`` (the solved shift)."""
        shift = (values or {}).get("shift_tu", self.shift_tu)
        return self.source.state(et_arr + float(shift) * TU_S)

    def check(self, x_end, et_arr: float, values: dict | None) -> dict:
        """Misses of the re-integrated arrival state ``x_end`` against this end."""
        from .verify import POSITION_TOLERANCE_KM, VELOCITY_TOLERANCE_M_S

        r_t, v_t = self.target_state(et_arr, values)
        pos = float(np.linalg.norm(np.asarray(x_end[:3]) - r_t) * AU_KM)
        vinf = float(np.linalg.norm(np.asarray(x_end[3:6]) - v_t) * VU_KM_S)
        out = {"position_miss_km": pos, "arrival_vinf_km_s": vinf}
        ok = pos <= POSITION_TOLERANCE_KM
        if self.match == "state":
            out["velocity_miss_m_s"] = vinf * 1e3
            ok = ok and vinf * 1e3 <= VELOCITY_TOLERANCE_M_S
        else:
            out["velocity_miss_m_s"] = None  # a flyby's arrival velocity is free
            slack = VINF_TOLERANCE_M_S * 1e-3
            if self.vinf_min_km_s is not None:
                ok = ok and vinf >= self.vinf_min_km_s - slack
            if self.vinf_max_km_s is not None:
                ok = ok and vinf <= self.vinf_max_km_s + slack
        out["arrival_ok"] = bool(ok)
        return out

    def to_dict(self) -> dict:
        out = {"kind": self.kind}
        if self.match == "position":
            out.update({"vinf_min_km_s": self.vinf_min_km_s, "vinf_max_km_s": self.vinf_max_km_s,
                        "objective": self.objective_kind})
        return out


def Rendezvous(source) -> Arrival:  # noqa: N802 (a boundary kind, named as the docs name it)
    """Arrive on the target's position and velocity (zero relative speed)."""
    return Arrival(source)


def Flyby(source, vinf_min_km_s=None, vinf_max_km_s=None, objective="min-time") -> Arrival:  # noqa: N802
    """Arrive on the target's position; the relative speed is reported, optionally bounded."""
    return Arrival(source, "position", vinf_min_km_s=vinf_min_km_s, vinf_max_km_s=vinf_max_km_s,
                   objective_kind=objective)


def OrbitOf(source, half_range_tu: float) -> Arrival:  # noqa: N802
    """Arrive on the target's orbit, the phase free: the target read up to ``half_range_tu``
    TU before or after the arrival epoch (half its period covers every phase)."""
    return Arrival(source, shift_bounds=(-half_range_tu, half_range_tu))


# ----------------------------------------------------------------------------- path limits
@dataclass
class PathLimits:
    """The distance from the Sun stays within [``r_min_au``, ``r_max_au``] (either may be None)
    at every mesh point of a transcription and along the verified trajectory."""

    r_min_au: float | None = None
    r_max_au: float | None = None

    def __post_init__(self):
        from .sail.base import is_real

        for name in ("r_min_au", "r_max_au"):
            value = getattr(self, name)
            if value is not None and (not is_real(value) or not math.isfinite(value) or value <= 0.0):
                raise InputError(f"{name} (--{name.replace('_', '-')[:-3]}-au) = {value!r}: give a distance from the Sun in AU above 0.")
        if self.r_min_au is not None and self.r_max_au is not None and self.r_min_au >= self.r_max_au:
            raise InputError(f"r_min_au = {self.r_min_au:g} is not below r_max_au = {self.r_max_au:g}.")

    @property
    def active(self) -> bool:
        return self.r_min_au is not None or self.r_max_au is not None

    def constraints(self, positions) -> list:
        """|r|^2 of each column of the (3, n) ``positions``."""
        import casadi as ca

        return [ca.sum1(positions**2).T]

    def constraint_bounds(self, n: int):
        """Bounds on |r|^2, PATH_MARGIN_KM inside the limits."""
        margin = PATH_MARGIN_KM / AU_KM
        lo = (self.r_min_au + margin) ** 2 if self.r_min_au is not None else 0.0
        hi = (self.r_max_au - margin) ** 2 if self.r_max_au is not None else math.inf
        return np.full(n, lo), np.full(n, hi)

    def holds(self, radii_au, slack_au: float = 0.0) -> np.ndarray:
        """Whether each distance (AU) lies within the limits, widened by ``slack_au``."""
        r = np.asarray(radii_au, dtype=float)
        ok = np.ones(r.shape, dtype=bool)
        if self.r_min_au is not None:
            ok &= r >= self.r_min_au - slack_au
        if self.r_max_au is not None:
            ok &= r <= self.r_max_au + slack_au
        return ok

    def check(self, radii_au) -> dict:
        r = np.asarray(radii_au, dtype=float)
        ok = bool(np.all(self.holds(r, PATH_TOLERANCE_KM / AU_KM)))
        return {"min_r_au": float(r.min()), "max_r_au": float(r.max()), "path_ok": ok}

    def to_dict(self) -> dict:
        return {"r_min_au": self.r_min_au, "r_max_au": self.r_max_au}


__all__ = ["Departure", "Arrival", "Rendezvous", "Flyby", "OrbitOf", "PathLimits",
           "FixedStateSource", "CircularOrbit", "ARRIVAL_KINDS", "source_key"]
