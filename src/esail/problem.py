"""Problems: what to solve, independent of how (the method is an argument of ``solve``).

Two kinds, both exposing the same small interface to the methods, in canonical units with
time measured in TU from departure:

* :class:`Rendezvous`: leave a body's orbit (zero hyperbolic excess) at an epoch and arrive on
  a target's position *and* velocity at the arrival epoch, the target's ephemeris evaluated at
  t0 + tf inside the optimisation (MODEL.md section 4).
* :class:`PointToPoint`: given Cartesian departure and arrival states (canonical, ECLIPJ2000),
  flight time free or fixed.

Interface used by methods: ``departure_state() -> (r0, v0)``, ``arrival_state(t) -> (r, v)``
(NumPy), ``arrival_function()`` (CasADi Function of t in TU -> 6-vector), ``tf_bounds`` (TU),
``tf_fixed`` (TU or None), ``sail``, ``to_dict()``.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .epochs import et_to_iso, parse_epoch
from .errors import InputError
from .sail import ESail, SailModel, sail_from_dict
from .sail.base import is_real
from .units import DAY_S, TU_DAYS, TU_S, VU_KM_S, from_quantity, is_quantity, plain_numbers

DEFAULT_MAX_DAYS = 7300.0
"""Default upper bound on the flight time: 20 years (clipped to the ephemeris span)."""
MIN_TF_DAYS = 1.0
EPHEMERIS_MARGIN_DAYS = 1.0
"""The latest arrival a rendezvous allows lies this far inside the ephemerides' span."""

NLP_EPOCH_BLOCK_DAYS = 4 * 365.25
"""Ephemeris fits inside NLPs cover whole blocks of this many days (see
:meth:`Rendezvous.epoch_functions`)."""


CLI_FLAGS = {"max_days": "--max-days", "vinf_depart_km_s": "--vinf-depart",
             "vinf_arrive_min_km_s": "--vinf-arrive-min", "vinf_arrive_max_km_s": "--vinf-arrive-max",
             "r_min_au": "--r-min-au", "r_max_au": "--r-max-au"}
"""The CLI flags of the problems' user-unit parameters, named in errors (astropy Quantities
given for them are converted by :func:`esail.units.plain_numbers`)."""


def _epoch_et(value, name: str) -> float:
    """An epoch argument as TDB seconds past J2000: a float passes (if finite), else parse it."""
    if isinstance(value, float):
        if not math.isfinite(value):
            raise InputError(f"{name}={value!r}: TDB seconds past J2000 must be finite; or give a date.")
        return value
    return parse_epoch(value, name=name)


def departure_window(value, name: str):
    """(earliest, latest) TDB s of a ``depart_between`` pair of epochs, or None; ``name`` is
    how errors call the parameter."""
    if value is None:
        return None
    if not (isinstance(value, (tuple, list)) and len(value) == 2):
        raise InputError(f"{name} = {value!r}: give two epochs, earliest first.")
    lo, hi = (_epoch_et(v, name) for v in value)
    if not lo < hi:
        raise InputError(f"{name}: {et_to_iso(lo, seconds=False)} is not before "
                         f"{et_to_iso(hi, seconds=False)}; give the earliest departure first.")
    return lo, hi


def _check_max_days(max_days):
    if max_days is None:
        return
    if not is_real(max_days) or max_days <= MIN_TF_DAYS:
        raise InputError(
            f"max_days (--max-days) = {max_days!r}: the flight-time bound must be a number of days "
            f"above {MIN_TF_DAYS:g} (default {DEFAULT_MAX_DAYS:g})."
        )


def _period_tu(r, v, what: str) -> float:
    """The osculating orbit's period (TU) of the canonical state (r, v)."""
    energy = 0.5 * float(np.dot(v, v)) - 1.0 / float(np.linalg.norm(r))
    if energy >= 0.0:
        raise InputError(f"{what}: its orbit is not elliptic, so it has no orbit to arrive on "
                         "(arrive='orbit'); use arrive='rendezvous' or 'flyby'.")
    return 2.0 * math.pi * (-0.5 / energy) ** 1.5


def _fitted(source, lo: float, hi: float):
    """(key, CasADi Function: epoch in TU past J2000 -> state) of ``source`` fitted on [lo, hi]
    (TDB s, clipped to its span)."""
    import casadi as ca

    from .boundaries import source_key

    lo_c, hi_c = max(lo, source.span[0]), min(hi, source.span[1])
    fit = source.casadi_state(lo_c, hi_c)
    t = ca.SX.sym("t")
    fn = ca.Function("state", [t], [fit(t * TU_S)])
    if math.isfinite(source.span[0]) or math.isfinite(source.span[1]):
        return (source.name, source.source, lo_c, hi_c), fn
    return source_key(source), fn


class _Leg:
    """What every problem offers the methods, read off its boundaries (:mod:`esail.boundaries`):
    ``departure_boundary``, ``arrival_boundary`` and ``path_limits``, plus the epoch and the
    flight-time bounds (``et0``, ``epoch_tu``, ``tf_bounds``, ``tf_fixed``,
    ``depart_offset_bounds``). docs/problems.md lists the members a method may use."""

    stage = None
    """A continuation stage's description (:meth:`with_arrival`), None for the user's problem."""

    end_hint = ""
    """Appended to a refusal caused by the ephemeris's end: how to reach further
    (:attr:`Rendezvous.end_hint`); nothing for problems without an ephemeris."""

    def __repr__(self) -> str:
        from .notebook import problem_repr

        return problem_repr(self)  # (one line; the dataclasses' own list every None field)

    def with_arrival(self, arrival, stage: str | None = None):
        """This problem with another arrival boundary (the continuation's stages: a circular
        orbit, the target read later, its phase free); ``stage`` describes it."""
        view = copy.copy(self)
        view.arrival_boundary = arrival
        view.stage = stage
        return view

    def tightened(self):
        """This problem with the rendezvous its arrival relaxes (:meth:`Arrival.tightened`),
        or None: every trajectory of the one returned also solves this one, so its optimum
        bounds this one's flight time from above and starts it."""
        arrival = self.arrival_boundary.tightened()
        if arrival is None:
            return None
        return self.with_arrival(arrival, stage=f"{self.label()}, as the rendezvous it relaxes")

    def with_objective(self, kind: str):
        """This problem with another arrival objective ("min-time", "max-vinf")."""
        arrival = dataclasses.replace(self.arrival_boundary, objective_kind=kind)
        return self.with_arrival(arrival, stage=f"{self.label()}, objective {kind}")

    def without_path_limits(self):
        """This problem without its distance limits (the start of :mod:`esail.methods.limits`)."""
        from .boundaries import PathLimits

        return self.with_path_limits(PathLimits(), stage=f"{self.label()}, without the distance limits")

    def with_path_limits(self, limits, stage: str | None = None):
        """This problem with other distance limits (``stage`` describes it)."""
        view = copy.copy(self)
        view.path_limits = limits
        view.stage = stage
        return view

    def _reach_span(self):
        """The epochs (TDB s) at which the arrival's ephemeris may be read."""
        lo, hi = self._span()
        r_lo, r_hi = self.arrival_boundary.epoch_reach_tu
        return lo + min(0.0, r_lo) * TU_S, hi + max(0.0, r_hi) * TU_S

    def arrival_function(self):
        """CasADi Function: time since ``et0`` (TU) -> the arrival's reference state [r; v]
        (canonical; the target read ``shift_tu`` later, as :meth:`arrival_state`).

        With a free departure epoch the argument is the departure shift plus the flight time.
        """
        import casadi as ca

        arrival = self.arrival_boundary
        fit = arrival.source.casadi_state(*_clip(self._reach_span(), arrival.source.span))
        t = ca.SX.sym("t")
        return ca.Function("arrival", [t], [fit(self.et0 + (t + arrival.shift_tu) * TU_S)])

    def epoch_functions(self):
        """Ephemerides for NLPs that take the epoch as a parameter, shared by nearby problems.

        Returns ``(key, arrival, departure)``: CasADi Functions of the epoch in TU past J2000
        (TDB) -> state [r; v] (canonical) of the arrival's source and (when the departure is
        not fixed by bounds: a free departure epoch, or an excess; else None) of the
        departure's. Their fits cover whole blocks of ``NLP_EPOCH_BLOCK_DAYS`` around this
        problem's span (clipped to the ephemerides'), so problems whose dates lie close
        together (a launch window, a survey) get the same Functions, and ``key`` (hashable)
        says when: one NLP then serves them all.
        """
        block = NLP_EPOCH_BLOCK_DAYS * DAY_S
        lo, hi = self._reach_span()
        lo_b, hi_b = math.floor(lo / block) * block, math.ceil(hi / block) * block
        key_a, arrival = _fitted(self.arrival_boundary.source, lo_b, hi_b)
        key, departure = (key_a,), None
        if not self.departure_fixed_by_bounds:
            w_lo, w_hi = self.departure_span()
            key_d, departure = _fitted(self.departure_boundary.source, math.floor(w_lo / block) * block - DAY_S,
                                       math.ceil(w_hi / block) * block + DAY_S)
            key = (key_a, key_d)
        return key, arrival, departure

    @property
    def departure_fixed_by_bounds(self) -> bool:
        """Whether the departure node's state is known before the solve (a fixed epoch and a
        pinned departure), so a transcription fixes it by variable bounds."""
        return self.depart_offset_bounds is None and self.departure_boundary.pinned

    def boundary_structure(self) -> tuple:
        """Everything the boundaries' NLP expressions depend on (for NLP caches). A departure
        fixed by bounds has no expressions: which body (or state) it leaves from is only in the
        bounds, so NLPs leaving from different states share one instance (a robust study's
        re-plans: 0.3 s of CasADi build each otherwise)."""
        departure = (("departure", "fixed-by-bounds") if self.departure_fixed_by_bounds
                     else self.departure_boundary.structure())
        return (departure, self.arrival_boundary.structure(), self.path_limits.active)


def _is_ephemeris(value) -> bool:
    """A body given as an ephemeris object (:class:`esail.ephemeris.base.Ephemeris`), not a name."""
    return not isinstance(value, str) and callable(getattr(value, "state", None)) and hasattr(value, "span")


def _clip(span, limits):
    return max(span[0], limits[0]), min(span[1], limits[1])


@dataclass(repr=False)
class Rendezvous(_Leg):
    """Minimum-time rendezvous from ``departure`` to ``target`` leaving at epoch ``depart``.

    ``depart``: an epoch string (TDB unless suffixed UTC), TDB seconds past J2000, a
    timezone-aware datetime or an astropy Time (:func:`esail.epochs.parse_epoch`). The
    parameters whose names state a unit (``max_days``, ``*_km_s``, ``r_*_au``) also take an
    astropy Quantity, converted to that unit (:func:`esail.units.plain_numbers`).
    ``max_days``: upper bound on the flight time in days (default 20 years, clipped so the
    latest arrival stays inside the ephemeris span). ``kernel``: optional SPICE SPK file
    holding the target. ``elements``: optional TOML/JSON orbital-elements file defining the
    target; ``target`` must then be omitted (None, "" or "-") or match the file's name, number
    or designation, and is recorded as the file's name; ``kernel`` and ``elements`` together
    are refused (docs/problems.md). ``ephemeris``: the planetary ephemeris, ``"de421"``
    (built in, 1899-2053) or ``"de440"`` (the ``de440`` extra, 1550-2650; docs/ephemerides.md).
    ``propagation``: how bodies from orbital elements (catalogue asteroids, ``elements``) move:
    ``"n-body"`` (the Sun and the planets of ``ephemeris``, the default) or ``"two-body"``.
    ``depart_between``: optional (earliest, latest) departure epochs; the departure epoch
    becomes a decision variable in that interval, with ``depart`` as its first guess.
    The solution's problem is then this problem fixed at the optimised epoch
    (:meth:`at_departure`), which keeps the interval for the record.
    """

    target: str | None
    depart: str | float
    sail: SailModel = field(default_factory=ESail)
    departure: str = "earth"
    max_days: float | None = None
    kernel: str | None = None
    elements: str | None = None
    depart_between: tuple | None = None
    arrive: str = "rendezvous"
    vinf_depart_km_s: float | None = None
    vinf_depart_vector_km_s: tuple | None = None
    vinf_arrive_min_km_s: float | None = None
    vinf_arrive_max_km_s: float | None = None
    objective: str = "min-time"
    r_min_au: float | None = None
    r_max_au: float | None = None
    ephemeris: str = "de421"
    propagation: str = "n-body"

    kind = "rendezvous"

    def __post_init__(self):
        plain_numbers(self, CLI_FLAGS)
        if not isinstance(self.sail, SailModel):
            raise InputError(f"sail={self.sail!r}: pass a sail model such as esail.sail.ESail(1.0).")
        _check_max_days(self.max_days)
        self.et0 = _epoch_et(self.depart, "depart (--depart)")
        self.window_et = departure_window(self.depart_between, "depart_between (--depart-between)")
        if self.window_et is not None:
            self.et0 = min(max(self.et0, self.window_et[0]), self.window_et[1])  # the first guess, inside
        self._resolve_bodies()
        self._make_boundaries()
        self._check_spans()

    def _make_boundaries(self):
        from .boundaries import ARRIVAL_KINDS, Arrival, Departure, PathLimits

        if self.arrive not in ARRIVAL_KINDS:
            raise InputError(f"arrive (--arrive) = {self.arrive!r}: choose one of {', '.join(ARRIVAL_KINDS)}.")
        if self.arrive != "flyby" and (self.vinf_arrive_min_km_s is not None or self.vinf_arrive_max_km_s is not None):
            raise InputError("vinf_arrive_min_km_s / vinf_arrive_max_km_s (--vinf-arrive-min/-max) bound a "
                             "flyby's arrival speed: use them with arrive='flyby' (--arrive flyby).")
        self.departure_boundary = Departure(self.dep_body, self.vinf_depart_km_s or 0.0,
                                            self.vinf_depart_vector_km_s)
        shift_bounds = None
        if self.arrive == "orbit":
            half = 0.5 * _period_tu(*self.tgt_body.state(self.et0), what=f"target {self.tgt_body.name}")
            shift_bounds = (-half, half)
        start, end = self.tgt_body.span
        self.arrival_boundary = Arrival(
            self.tgt_body, "position" if self.arrive == "flyby" else "state", shift_bounds=shift_bounds,
            vinf_min_km_s=self.vinf_arrive_min_km_s, vinf_max_km_s=self.vinf_arrive_max_km_s,
            objective_kind=self.objective,
            epoch_span_tu=((start + EPHEMERIS_MARGIN_DAYS * DAY_S) / TU_S, (end - EPHEMERIS_MARGIN_DAYS * DAY_S) / TU_S)
            if shift_bounds is not None else None)
        self.path_limits = PathLimits(self.r_min_au, self.r_max_au)
        if self.objective == "max-vinf" and self.max_days is None:
            raise InputError("objective (--objective) = 'max-vinf' maximises the arrival speed within a "
                             "flight-time bound: give max_days (--max-days) too.")

    def _resolve_bodies(self):
        from .ephemeris import check_propagation, get_body, jpl, propagated

        self.ephemeris = jpl.check_name(self.ephemeris)
        self.propagation = check_propagation(self.propagation)
        how = {"ephemeris": self.ephemeris, "propagation": self.propagation}
        if _is_ephemeris(self.departure):  # (a mission's leg from a body defined by a file)
            self.dep_body = self.departure
        elif not isinstance(self.departure, str) or not self.departure.strip():
            raise InputError(f"departure (DEPARTURE) = {self.departure!r}: give a body name such as 'earth'.")
        else:
            self.dep_body = get_body(self.departure, **how)
        if _is_ephemeris(self.target):
            self.tgt_body = self.target
        elif self.elements is not None:
            from .ephemeris.elements import check_label, load_elements_file

            if self.kernel is not None:
                raise InputError(
                    f"kernel (--kernel) = {str(self.kernel)!r} and elements (--elements) = "
                    f"{str(self.elements)!r} both define the target; give one of them."
                )
            self.tgt_body = propagated(load_elements_file(self.elements), **how)
            check_label(self.target, self.tgt_body, what="target (TARGET)")
            # The record names the body flown to, not a placeholder.
            self.target = self.tgt_body.name
        else:
            self.tgt_body = get_body(self.target, kernel=self.kernel, **how)
        if self.dep_body.name == self.tgt_body.name:
            raise InputError(
                f"departure and target are both {self.dep_body.name!r}: choose two different bodies."
            )

    @property
    def end_hint(self) -> str:
        """"; or --ephemeris de440, ..." when DE421's end is the one that binds, else ""."""
        from .ephemeris import jpl

        span_end = min(self.dep_body.span[1], self.tgt_body.span[1])
        if self.ephemeris == "de421" and span_end == jpl.planet(399, "de421").span[1]:
            return "; or --ephemeris de440, which runs to 2650"
        return ""

    def _check_spans(self):
        from .errors import EphemerisRangeError

        for body in (self.dep_body, self.tgt_body):
            start, end = body.span
            for et in (self.et0, *(self.window_et or ())):
                if not (start <= et <= end):
                    raise EphemerisRangeError(body.name, et, start, end, body.source)
        span_end = min(self.dep_body.span[1], self.tgt_body.span[1])
        latest = self.window_et[1] if self.window_et else self.et0
        # The latest arrival stays EPHEMERIS_MARGIN_DAYS inside the span: IPOPT may overstep a
        # bound by its relaxation (about 1e-8 relative) and the days -> TU -> s round trip is
        # inexact, and the verification must still find the target at the arrival epoch.
        room_days = (span_end - latest) / DAY_S - EPHEMERIS_MARGIN_DAYS
        # (Two bodies from orbital elements have no end: the text is only for a finite one.)
        end_text = f"the ephemeris ends {et_to_iso(span_end)} TDB" if math.isfinite(span_end) else ""
        if room_days <= MIN_TF_DAYS:
            first = "the latest departure" if self.window_et else "depart"
            raise InputError(
                f"{first} {et_to_iso(latest)} TDB leaves no room for a transfer: {end_text} "
                f"({room_days + EPHEMERIS_MARGIN_DAYS:.1f} days later) and arrivals must come at "
                f"least {EPHEMERIS_MARGIN_DAYS:g} day before it; choose an earlier departure"
                f"{self.end_hint}."
            )
        if self.max_days is None:
            self.max_days_used = min(DEFAULT_MAX_DAYS, room_days)
        else:
            if self.max_days > room_days:
                raise InputError(
                    f"max_days (--max-days) = {self.max_days:g}: the latest arrival "
                    f"{et_to_iso(latest + self.max_days * DAY_S)} TDB lies past {end_text} "
                    f"(less a margin of {EPHEMERIS_MARGIN_DAYS:g} day); use at most "
                    f"{math.floor(room_days)} days or an earlier departure{self.end_hint}."
                )
            self.max_days_used = float(self.max_days)
        check_path_limits(self)
        if self.window_et is None:  # (a free departure moves h0 too; not bounded here)
            check_reachable(self)

    # -------------------------------------------------------------- method interface
    @property
    def tf_bounds(self) -> tuple[float, float]:
        return (MIN_TF_DAYS / TU_DAYS, self.max_days_used / TU_DAYS)

    tf_fixed = None

    def departure_state(self):
        return self.departure_boundary.source.state(self.et0)

    def arrival_state(self, t_tu):
        return self.arrival_boundary.reference_state(self.et0 + np.asarray(t_tu) * TU_S)

    @property
    def depart_offset_bounds(self):
        """Bounds (TU) on the departure-epoch shift from ``et0``, or None when it is fixed."""
        if self.window_et is None:
            return None
        return ((self.window_et[0] - self.et0) / TU_S, (self.window_et[1] - self.et0) / TU_S)

    def _span(self):
        lo, hi = self.window_et or (self.et0, self.et0)
        return lo, hi + self.max_days_used * DAY_S

    def departure_span(self):
        """The departure epochs (TDB s) this problem allows: the window, or et0 alone."""
        return self.window_et or (self.et0, self.et0)

    @property
    def epoch_tu(self) -> float:
        """The departure epoch (the first guess, with a free departure) in TU past J2000."""
        return self.et0 / TU_S

    def at_departure(self, et: float) -> "Rendezvous":
        """This problem with the departure fixed at ``et`` (TDB s), the interval kept on record."""
        fixed = dataclasses.replace(self, depart=float(et), depart_between=None)
        fixed.depart_window = self.window_et
        return fixed

    depart_window = None

    def with_objective(self, kind: str):
        """This problem with another ``objective``, its fields rebuilt (so a later
        ``dataclasses.replace``, as the throttle relaxation does, keeps it)."""
        return dataclasses.replace(self, objective=kind)

    def label(self) -> str:
        if self.stage:
            return self.stage
        what = {"rendezvous": "", "flyby": " (flyby)", "orbit": " (orbit)"}[self.arrive]
        return f"{self.dep_body.name} -> {self.tgt_body.name}{what}, depart {et_to_iso(self.et0, seconds=False)}"

    def to_dict(self) -> dict:
        return {
            "kind": self.kind,
            "departure": getattr(self.departure, "name", self.departure),
            "target": getattr(self.target, "name", self.target),
            "depart_tdb": et_to_iso(self.et0),
            "depart_et": self.et0,
            "max_days": self.max_days,
            "kernel": self.kernel,
            "elements": self.elements,
            "ephemeris": self.ephemeris,
            "propagation": self.propagation,
            "depart_between_tdb": [et_to_iso(e) for e in self.window_et] if self.window_et else None,
            # The interval a free departure was optimised over (record only; this problem is fixed).
            "depart_window_tdb": [et_to_iso(e) for e in self.depart_window or ()] or None,
            "arrive": self.arrive,
            "vinf_depart_km_s": self.vinf_depart_km_s,
            "vinf_depart_vector_km_s": (list(self.vinf_depart_vector_km_s)
                                        if self.vinf_depart_vector_km_s is not None else None),
            "vinf_arrive_min_km_s": self.vinf_arrive_min_km_s,
            "vinf_arrive_max_km_s": self.vinf_arrive_max_km_s,
            "objective": self.objective,
            "r_min_au": self.r_min_au,
            "r_max_au": self.r_max_au,
            **({"continuation_stage": self.stage} if self.stage else {}),
            **self.sail.to_dict(),
        }


def _canonical(key: str, value):
    """A state vector given as an astropy Quantity (positions: a length, velocities: a speed)
    in canonical units (AU, AU/TU); anything else unchanged."""
    if not is_quantity(value):
        return value
    if key.startswith("r"):
        return from_quantity(value, "AU", key)
    from .units import VU_KM_S

    return from_quantity(value, "km / s", key) / VU_KM_S


def _vector(key: str, value) -> np.ndarray:
    """Three finite real numbers as a float array. Strings ("0.5") and booleans are refused:
    NumPy would silently convert both, and either is a mistake in a canonical state."""
    if isinstance(value, np.ndarray):
        ok = value.dtype.kind in "iuf"
    else:
        ok = isinstance(value, (list, tuple)) and all(is_real(v) for v in value)
    vec = np.asarray(value, dtype=float) if ok else None
    if vec is None or vec.shape != (3,) or not np.all(np.isfinite(vec)):
        raise InputError(f"{key}={value!r}: give three finite numbers (canonical units: AU, AU/TU).")
    return vec


@dataclass(repr=False)
class PointToPoint(_Leg):
    """Transfer between two Cartesian states (canonical units: AU, AU/TU; ECLIPJ2000; or
    astropy Quantities of length and speed, converted).

    ``tf_days``: fixed flight time in days, or None for minimum time (bounded by ``max_days``).
    """

    r0: tuple
    v0: tuple
    rf: tuple
    vf: tuple
    sail: SailModel = field(default_factory=ESail)
    tf_days: float | None = None
    max_days: float | None = None
    name: str = "point-to-point"
    vinf_depart_km_s: float | None = None
    r_min_au: float | None = None
    r_max_au: float | None = None

    kind = "point_to_point"
    et0 = 0.0
    depart_offset_bounds = None

    def __post_init__(self):
        plain_numbers(self, CLI_FLAGS)
        for key in ("r0", "v0", "rf", "vf"):
            setattr(self, key, _vector(key, _canonical(key, getattr(self, key))))
        if not isinstance(self.name, str):
            raise InputError(f"name={self.name!r}: the problem's name must be a string.")
        for key in ("r0", "rf"):
            if np.linalg.norm(getattr(self, key)) < 0.01:
                raise InputError(f"{key}: the position is within 0.01 AU of the Sun; check the units (AU).")
        for r_key, v_key in (("r0", "v0"), ("rf", "vf")):
            _check_bound(r_key, getattr(self, r_key), v_key, getattr(self, v_key))
        _check_max_days(self.max_days)
        self.max_days_used = float(self.max_days) if self.max_days is not None else DEFAULT_MAX_DAYS
        if self.tf_days is not None:
            if not is_real(self.tf_days) or not (MIN_TF_DAYS < self.tf_days <= self.max_days_used):
                raise InputError(
                    f"tf_days={self.tf_days!r}: a fixed flight time must be between {MIN_TF_DAYS:g} "
                    f"and max_days={self.max_days_used:g} days."
                )
        from .boundaries import Arrival, Departure, FixedStateSource, PathLimits

        self.departure_boundary = Departure(FixedStateSource(self.r0, self.v0, "r0, v0"), self.vinf_depart_km_s or 0.0)
        self.arrival_boundary = Arrival(FixedStateSource(self.rf, self.vf, "rf, vf"))
        self.path_limits = PathLimits(self.r_min_au, self.r_max_au)
        if self.tf_days is None and _same_state(self.r0, self.v0, self.rf, self.vf):
            from .verify import POSITION_TOLERANCE_KM, VELOCITY_TOLERANCE_M_S

            raise InputError(
                f"rf, vf = r0, v0 (within {POSITION_TOLERANCE_KM:g} km and {VELOCITY_TOLERANCE_M_S:g} "
                "m/s, the verification tolerances): the minimum-time transfer is no transfer (tf = 0). "
                "Give distinct departure and arrival states, or a fixed tf_days for a return to the "
                "same state.")
        check_path_limits(self)
        check_reachable(self)

    @property
    def tf_bounds(self):
        return (MIN_TF_DAYS / TU_DAYS, self.max_days_used / TU_DAYS)

    @property
    def tf_fixed(self):
        return None if self.tf_days is None else self.tf_days / TU_DAYS

    def departure_state(self):
        return self.r0.copy(), self.v0.copy()

    def arrival_state(self, t_tu):
        return self.rf.copy(), self.vf.copy()

    epoch_tu = 0.0

    def _span(self):
        return 0.0, self.max_days_used * DAY_S

    def departure_span(self):
        return 0.0, 0.0

    def label(self) -> str:
        return self.stage or self.name

    def to_dict(self) -> dict:
        return {
            "kind": self.kind,
            "name": self.name,
            "r0": self.r0.tolist(),
            "v0": self.v0.tolist(),
            "rf": self.rf.tolist(),
            "vf": self.vf.tolist(),
            "tf_days": self.tf_days,
            "max_days": self.max_days,
            "vinf_depart_km_s": self.vinf_depart_km_s,
            "r_min_au": self.r_min_au,
            "r_max_au": self.r_max_au,
            **({"continuation_stage": self.stage} if self.stage else {}),
            **self.sail.to_dict(),
        }

    @classmethod
    def from_file(cls, path: str | Path):
        """Read a JSON problem file (either kind; see :func:`problem_from_file`)."""
        return problem_from_file(path)


def _check_bound(r_key: str, r, v_key: str, v) -> None:
    """Refuse a parabolic or hyperbolic state: esail handles elliptic orbits only (as its
    orbital elements do), since its guesses read a revolution count and a flight time off both
    orbits (:mod:`esail.methods.guess`) and its continuation the target's semi-major axis. (A
    tester's hyperbolic v0 and vf ran over 300 s without an answer.)"""
    from .units import VU_KM_S

    rn = float(np.linalg.norm(r))
    energy = 0.5 * float(v @ v) - 1.0 / rn
    if energy >= 0.0:
        escape = math.sqrt(2.0 / rn)
        raise InputError(
            f"{v_key}: speed {float(np.linalg.norm(v)):.4g} AU/TU ({float(np.linalg.norm(v)) * VU_KM_S:.2f} "
            f"km/s) at |{r_key}| = {rn:.4g} AU is not a bound (elliptic) orbit (specific energy "
            f"{energy:.3g} AU^2/TU^2 >= 0); esail handles elliptic orbits only: give a speed below "
            f"the local escape speed {escape:.4g} AU/TU ({escape * VU_KM_S:.2f} km/s).")


def _same_state(r0, v0, rf, vf) -> bool:
    """Whether two canonical states agree within the verification tolerances."""
    from .units import AU_KM, VU_KM_S
    from .verify import POSITION_TOLERANCE_KM, VELOCITY_TOLERANCE_M_S

    return (np.linalg.norm(np.subtract(rf, r0)) * AU_KM <= POSITION_TOLERANCE_KM
            and np.linalg.norm(np.subtract(vf, v0)) * VU_KM_S * 1e3 <= VELOCITY_TOLERANCE_M_S)


def check_path_limits(problem) -> None:
    """Refuse, before any solve, distance limits that the departure or every possible arrival
    violates: the trajectory starts on the departure's position and ends on the target's, so
    no trajectory keeps limits that exclude either (Venus with r_min 0.75 AU: its orbit lies
    between 0.718 and 0.728 AU)."""
    limits = problem.path_limits
    if not limits.active:
        return
    from .boundaries import PATH_TOLERANCE_KM
    from .units import AU_KM

    slack = PATH_TOLERANCE_KM / AU_KM  # the verification's slack
    what = (f"r_min_au (--r-min-au) = {limits.r_min_au}" if limits.r_max_au is None else
            f"r_max_au (--r-max-au) = {limits.r_max_au}" if limits.r_min_au is None else
            f"r_min_au, r_max_au = {limits.r_min_au}, {limits.r_max_au}")
    d_lo, d_hi = problem.departure_span()
    ets = np.linspace(d_lo, d_hi, 50) if d_hi > d_lo else np.array([d_lo])
    r_dep = np.linalg.norm(np.reshape(problem.departure_boundary.source.state(ets)[0], (-1, 3)), axis=1)
    if not np.any(limits.holds(r_dep, slack)):
        raise InputError(f"{what}: the departure lies at {r_dep.min():.4f} AU from the Sun"
                         + (f" (to {r_dep.max():.4f} AU over the departure window)" if r_dep.size > 1 else "")
                         + ", outside the limits; every trajectory starts there. Widen the limits.")
    arrival = problem.arrival_boundary
    t_lo, t_hi = problem.tf_bounds
    if problem.tf_fixed is not None:
        t_lo = t_hi = problem.tf_fixed
    s_lo, s_hi = arrival.epoch_reach_tu
    source = arrival.source
    start, end = source.span
    ets = np.clip(d_lo + np.linspace(t_lo + s_lo, t_hi + s_hi, 800) * TU_S, start, end)
    r_arr = np.linalg.norm(np.reshape(source.state(ets)[0], (-1, 3)), axis=1)
    if not np.any(limits.holds(r_arr, slack)):
        raise InputError(f"{what}: the arrival's target lies between {r_arr.min():.4f} and "
                         f"{r_arr.max():.4f} AU from the Sun at every arrival the flight-time bound "
                         "allows, outside the limits; every trajectory ends there. Widen the limits.")


REACH_SAMPLES = 200
"""Arrival times at which :func:`check_reachable` evaluates the target's angular momentum."""


def _arrival_samples(problem):
    """The arrival times both reachability bounds check (REACH_SAMPLES over the flight-time
    bound, or the fixed flight time) and the arrival's states there, (n, 3) each."""
    lo, hi = problem.tf_bounds
    fixed = problem.tf_fixed
    t = np.array([fixed]) if fixed is not None else np.linspace(lo, hi, REACH_SAMPLES)
    rf, vf = problem.arrival_state(t)
    return t, np.reshape(rf, (-1, 3)), np.reshape(vf, (-1, 3))


def _bound_text(problem) -> str:
    """The flight-time bound a refusal names, as the user set it (or the default, perhaps
    clipped to the ephemeris's end)."""
    hi, fixed = problem.tf_bounds[1], problem.tf_fixed
    if fixed is not None:
        return f"tf_days = {fixed * TU_DAYS:g}"
    if getattr(problem, "max_days", None) is not None:
        return f"max_days (--max-days) = {hi * TU_DAYS:g}"
    return (f"the flight-time bound of {hi * TU_DAYS:.0f} days ("
            + ("the ephemeris ends then" if _clipped(problem) else "the default") + "; --max-days)")


def _clipped(problem) -> bool:
    """The default flight-time bound, clipped to the ephemeris's end."""
    return (problem.tf_fixed is None and getattr(problem, "max_days", None) is None
            and problem.tf_bounds[1] * TU_DAYS < DEFAULT_MAX_DAYS - 1e-6)


def gravity_bound_tu(problem, samples=None) -> float | None:
    """A lower bound (TU) on every flight time of ``problem`` that no sail strength lowers, or
    None where it does not apply (no thrust cone: :meth:`~esail.sail.SailModel.cone_tangent`;
    an arrival whose velocity is free; a free departure epoch).

    Why (canonical units, mu = 1): every attainable acceleration lies in a cone of half-angle
    atan(k) about r_hat (the E-sail: k = 1/sqrt(8), a cone of 19.47 deg), so |d|h|/dt| <=
    |r x a| <= k r a_r, and the radial equation gives r a_r = d(r r_dot)/dt + g with
    g = 1/r - v^2. Hence H = |h| - k r r_dot can grow only as fast as gravity lets the
    outward thrust be absorbed: dH/dt <= k g, and g = 1/r - r_dot^2 - h^2/r^2 is at most
    (1 + k^2) / (4 H^2) (its largest value over r r_dot and then r). So d(H^3)/dt <= 3 c with
    c = k (1 + k^2) / 4, and raising H from H_0 to H_f takes at least (H_f^3 - H_0^3) / (3 c),
    however strong the sail; lowering H' = |h| + k r r_dot likewise. The arrival's H_f is
    taken as its least over the target's osculating orbit (|h| - k e sqrt(a), the largest
    r r_dot on a Kepler orbit being e sqrt(a)) at each of REACH_SAMPLES arrival times, so the
    bound holds for any arrival phase; a departure excess of at most v moves H_0 by at most
    (1 + k) |r_0| v. Earth -> Jupiter (E-sail): at least 1995 d, where 1 and 2 mm/s^2 take
    3686 and 3616 d; Earth -> Uranus: at least 15 283 d. Every verified E-sail result of the
    grid stores (95, 2026-12-25) lies at 2.1 times its bound or more (docs/problems.md).
    """
    k = problem.sail.cone_tangent()
    if k is None or not problem.arrival_boundary.matches_velocity:
        return None
    if getattr(problem, "depart_offset_bounds", None) is not None:
        return None
    c = k * (1.0 + k * k) / 4.0
    r0, v0 = problem.departure_state()
    h0 = float(np.linalg.norm(np.cross(r0, v0)))
    w0 = float(r0 @ v0)
    slack = (1.0 + k) * float(np.linalg.norm(r0)) * problem.departure_boundary.max_speed_km_s / VU_KM_S
    _, rf, vf = samples or _arrival_samples(problem)
    h = np.linalg.norm(np.cross(rf, vf), axis=1)
    dist = np.linalg.norm(rf, axis=1)
    energy = 0.5 * np.sum(vf * vf, axis=1) - 1.0 / dist
    if np.any(energy >= 0.0):
        return None  # (an unbound arrival orbit: r r_dot has no largest value)
    a = -0.5 / energy
    e = np.linalg.norm(np.cross(vf, np.cross(rf, vf)) - rf / dist[:, None], axis=1)
    swing = k * e * np.sqrt(a)
    grow = float(np.min(h - swing)), h0 - k * w0 + slack
    fall = h0 + k * w0 - slack, float(np.max(h + swing))
    best = 0.0
    for top, bottom in (grow, fall):
        if top > bottom > 0.0:
            best = max(best, (top ** 3 - bottom ** 3) / (3.0 * c))
    return best


def check_reachable(problem) -> None:
    """Refuse, before any solve, a problem no trajectory can solve within its flight-time bound:
    the sail's torque (:func:`check_torque_bound`: too weak a sail, whose message names the
    --ac that would pass), then its thrust cone (:func:`check_gravity_bound`: no --ac helps)."""
    sail = problem.sail
    bounded = sail.max_torque() is not None or sail.cone_tangent() is not None
    samples = _arrival_samples(problem) if bounded and problem.arrival_boundary.matches_velocity else None
    check_torque_bound(problem, samples)
    check_gravity_bound(problem, samples)


def check_torque_bound(problem, samples=None) -> None:
    """Refuse a problem whose flight-time bound is too short for the sail's largest torque.

    Gravity exerts no torque, so the angular momentum h = r x v changes only through the sail:
    |dh/dt| = |r x a| <= tau, the sail's :meth:`~esail.sail.SailModel.max_torque` (the E-sail:
    a_c r_E / 4 at every distance). A flight of time t therefore needs |h_f(t) - h_0| <= tau t.
    Checked at REACH_SAMPLES arrival times over the bound (or at the fixed flight time), each
    against the next sample's time and with 1 % to spare, so sampling cannot refuse a reachable
    target. Earth -> Mars at 0.01 mm/s^2 needs at least 32000 days (the tester's 7300-day case
    ran over 300 s before this check).
    """
    tau = problem.sail.max_torque()
    if tau is None or not problem.arrival_boundary.matches_velocity:
        return  # (a flyby's arrival velocity, hence its angular momentum, is free)
    r0, v0 = problem.departure_state()
    h0 = np.cross(r0, v0)
    hi, fixed = problem.tf_bounds[1], problem.tf_fixed
    t, rf, vf = samples or _arrival_samples(problem)
    dh = np.linalg.norm(np.cross(rf, vf) - h0, axis=1)
    # A departure excess of at most v changes h by at most |r0| v at once.
    dh = np.maximum(dh - float(np.linalg.norm(r0)) * problem.departure_boundary.max_speed_km_s / VU_KM_S, 0.0)
    dh = np.broadcast_to(dh, t.shape)
    t_next = t if fixed is not None else np.append(t[1:], hi)
    if np.any(tau * t_next >= 0.99 * dh):
        return
    from .errors import UnreachableError

    min_days = float(np.min(dh)) / tau * TU_DAYS
    ac_needed = problem.sail.ac_mm_s2 * float(np.min(dh / (tau * t_next)))
    # The default bound clipped to the ephemeris's end: an earlier departure (or a longer
    # ephemeris, end_hint) allows more.
    clipped = _clipped(problem)
    raise UnreachableError(
        f"{_bound_text(problem)}: no trajectory reaches the target in time with ac_mm_s2 (--ac) = "
        f"{problem.sail.ac_mm_s2:g}. Changing the orbit's angular momentum by {float(np.min(dh)):.3g} "
        f"AU^2/TU takes at least {min_days:.0f} days at the sail's largest torque; use --ac "
        f"{ac_needed:.3g} or more, or allow more than {min_days:.0f} days"
        + (f" (an earlier departure){problem.end_hint}." if clipped else "."),
        min_days=min_days, max_days=hi * TU_DAYS if fixed is None else fixed * TU_DAYS,
        ac_mm_s2_needed=ac_needed)


def check_gravity_bound(problem, samples=None) -> None:
    """Refuse a problem whose flight-time bound is below :func:`gravity_bound_tu` (with 1 % to
    spare): no sail strength reaches its target in time."""
    bound = gravity_bound_tu(problem, samples)
    if bound is None:
        return
    fixed = problem.tf_fixed
    hi = fixed if fixed is not None else problem.tf_bounds[1]
    if hi >= 0.99 * bound:
        return
    from .errors import UnreachableError

    min_days, max_days = bound * TU_DAYS, hi * TU_DAYS
    cone = math.degrees(math.atan(problem.sail.cone_tangent()))
    raise UnreachableError(
        f"{_bound_text(problem)}: no trajectory reaches the target in time with any sail of this kind: its thrust "
        f"leans at most {cone:.2f} deg from the Sun-sail line, so the orbit's angular momentum can "
        f"change only as fast as gravity absorbs the outward thrust, which takes at least "
        f"{min_days:.0f} days here whatever --ac (docs/problems.md, 'Refused before solving'); "
        f"allow more than {min_days:.0f} days or choose another arrival (--arrive flyby).",
        min_days=min_days, max_days=max_days, ac_mm_s2_needed=math.inf)


SAIL_KEYS = ("sail", "ac_mm_s2", "throttle", "alpha_max_deg")
VECTOR_KEYS = ("r0", "v0", "rf", "vf")
PATH_KEYS = ("r_min_au", "r_max_au")
POINT_TO_POINT_KEYS = {"kind", *VECTOR_KEYS, "tf_days", "max_days", "name", "vinf_depart_km_s",
                       *PATH_KEYS, "continuation_stage", *SAIL_KEYS}
BOUNDARY_KEYS = ("arrive", "vinf_depart_km_s", "vinf_depart_vector_km_s", "vinf_arrive_min_km_s",
                 "vinf_arrive_max_km_s", "objective", *PATH_KEYS)
"""The boundary keys of a rendezvous problem file (solution schema 2; absent in schema 1:
the defaults, a zero-excess rendezvous)."""
RENDEZVOUS_KEYS = {"kind", "departure", "target", "depart", "depart_tdb", "depart_et",
                   "depart_between", "depart_between_tdb", "depart_window_tdb", "max_days",
                   "kernel", "elements", "ephemeris", "propagation", "continuation_stage", *BOUNDARY_KEYS, *SAIL_KEYS}
MAX_JSON_BYTES = 64 * 2**20
"""Larger files are refused before parsing: no problem or solution file comes near this."""


def read_json_object(path: str | Path, what: str) -> dict:
    """Parse the JSON file ``path`` whose top level must be an object.

    ``what`` names the file in messages (e.g. ``"--problem problem.json"``). Every way a file
    can fail to be such JSON (missing, a directory, binary, malformed, nested too deeply, an
    array at the top) is one ``InputError`` line.
    """
    p = Path(path)
    if not p.exists():
        raise InputError(f"{what}: no such file.")
    if not p.is_file():
        raise InputError(f"{what}: not a regular file (a directory?); give the path of a JSON file.")
    try:
        if p.stat().st_size > MAX_JSON_BYTES:
            raise InputError(f"{what}: {p.stat().st_size} bytes is too large for a JSON input file.")
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{what}: not a text file (not UTF-8); give a JSON file.") from None
    except OSError as exc:
        raise InputError(f"{what}: cannot be read ({exc.strerror or exc}).") from None
    return parse_json_object(text, what)


def parse_json_object(text: str, what: str) -> dict:
    """``text`` parsed as JSON whose top level must be an object; InputError otherwise."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{what}: not valid JSON ({exc}).") from None
    except RecursionError:
        raise InputError(f"{what}: JSON nested too deeply to be an esail file.") from None
    if not isinstance(data, dict):
        raise InputError(f"{what}: the JSON is {_json_type(data)}; an esail file is one object {{...}}.")
    return data


def _json_type(value) -> str:
    names = {dict: "an object", list: "an array", str: "a string", bool: "a boolean",
             int: "a number", float: "a number", type(None): "null"}
    return names.get(type(value), type(value).__name__)


def problem_from_file(path: str | Path):
    """Read a JSON problem file (``"kind"``: ``"point_to_point"`` or ``"rendezvous"``).

    Every error names the file: ``--problem FILE: key=value ...; fix``.
    """
    where = f"--problem {path}"
    data = read_json_object(path, where)
    try:
        return problem_from_dict(data)
    except InputError as exc:
        # Keep the error's type and data (EphemerisRangeError, UnknownBodyError); add the file.
        exc.args = (f"{where}: {exc}", *exc.args[1:])
        raise


def _check_types(data: dict, kind: str, types: dict) -> None:
    """Refuse a present, non-null key whose value is not of the type ``types[key]`` names."""
    for key, (check, wanted) in types.items():
        if data.get(key) is not None and not check(data[key]):
            raise InputError(f"{kind} problem: {key}={data[key]!r} must be {wanted}.")


def _is_str(v):
    return isinstance(v, str)


def _is_pair_of_str(v):
    return isinstance(v, (list, tuple)) and len(v) == 2 and all(isinstance(e, str) for e in v)


def _is_vector(v):
    return isinstance(v, (list, tuple)) and len(v) == 3 and all(is_real(e) for e in v)


_RENDEZVOUS_TYPES = {
    "departure": (_is_str, "a body name such as \"earth\""),
    "target": (_is_str, "a body name such as \"mars\""),
    "depart": (_is_str, "a date string such as \"2029-02-01\" (TDB)"),
    "depart_tdb": (_is_str, "a date string such as \"2029-02-01T00:00:00\" (TDB)"),
    "depart_et": (is_real, "a finite number of TDB seconds past J2000"),
    "depart_between": (_is_pair_of_str, "two date strings, earliest first"),
    "depart_between_tdb": (_is_pair_of_str, "two date strings, earliest first"),
    "depart_window_tdb": (_is_pair_of_str, "two date strings, earliest first"),
    "max_days": (is_real, "a number of days"),
    "kernel": (_is_str, "the path of an SPK kernel"),
    "elements": (_is_str, "the path of a TOML or JSON elements file"),
    "ephemeris": (_is_str, "\"de421\" or \"de440\""),
    "propagation": (_is_str, "\"n-body\" or \"two-body\""),
    "arrive": (_is_str, "one of \"rendezvous\", \"flyby\", \"orbit\""),
    "objective": (_is_str, "\"min-time\" or \"max-vinf\""),
    "vinf_depart_vector_km_s": (_is_vector, "three numbers (km/s, ECLIPJ2000)"),
    **{k: (is_real, "a number") for k in ("vinf_depart_km_s", "vinf_arrive_min_km_s",
                                          "vinf_arrive_max_km_s", *PATH_KEYS)},
}
_POINT_TO_POINT_TYPES = {
    **{k: (_is_vector, "three numbers (canonical units: AU, AU/TU)") for k in VECTOR_KEYS},
    "tf_days": (is_real, "a number of days, or null for minimum time"),
    "max_days": (is_real, "a number of days"),
    "name": (_is_str, "a string"),
    **{k: (is_real, "a number") for k in ("vinf_depart_km_s", *PATH_KEYS)},
}


def _check_keys(data: dict, kind: str, known: set, required: tuple) -> None:
    unknown = sorted(set(data) - known)
    if unknown:
        raise InputError(f"{kind} problem: unknown keys {unknown}; known: {sorted(known)}.")
    missing = [k for k in required if data.get(k) is None]
    if missing:
        raise InputError(f"{kind} problem lacks {', '.join(missing)}; see docs/problems.md.")


def problem_from_dict(data: dict):
    """Rebuild a problem from :meth:`to_dict` output (or a hand-written JSON problem file).

    Keys, required keys and value types are checked for both kinds (docs/problems.md); a
    typo or a string where a number belongs is an ``InputError`` naming the key.
    """
    if not isinstance(data, dict):
        raise InputError(f"problem: got {_json_type(data)}; a problem is an object of keys (docs/problems.md).")
    kind = data.get("kind", "point_to_point" if "r0" in data else "rendezvous")
    if kind == "rendezvous":
        return _rendezvous_from_dict(data)
    if kind == "point_to_point":
        _check_keys(data, "point-to-point", POINT_TO_POINT_KEYS, VECTOR_KEYS)
        _check_types(data, "point-to-point", _POINT_TO_POINT_TYPES)
        sail = sail_from_dict({k: data[k] for k in SAIL_KEYS if k in data})
        args = {k: v for k, v in data.items() if k not in SAIL_KEYS and k not in ("kind", "continuation_stage")}
        return PointToPoint(sail=sail, **args)
    raise InputError(f"problem kind={kind!r}: choose 'rendezvous' or 'point_to_point'.")


def _rendezvous_from_dict(data: dict) -> Rendezvous:
    _check_keys(data, "rendezvous", RENDEZVOUS_KEYS, ())
    _check_types(data, "rendezvous", _RENDEZVOUS_TYPES)
    if data.get("target") is None and data.get("elements") is None:
        raise InputError("rendezvous problem lacks target; give a body name (\"target\": \"mars\") "
                         "or an \"elements\" file defining it.")
    et = data.get("depart_et")
    depart = data.get("depart_tdb") or data.get("depart")
    between = data.get("depart_between_tdb") or data.get("depart_between")
    if et is None and depart is None and not between:
        raise InputError("rendezvous problem lacks depart; give \"depart\": \"2029-02-01\" (TDB) "
                         "or \"depart_between\": [earliest, latest].")
    if depart is None and et is None:
        ends = [parse_epoch(e, name="depart_between") for e in between]
        et = 0.5 * (ends[0] + ends[1])  # as the CLI does: the middle is the first guess
    sail = sail_from_dict({k: data[k] for k in SAIL_KEYS if k in data})
    problem = Rendezvous(
        target=data.get("target"),
        depart=float(et) if et is not None else depart,
        depart_between=tuple(between) if between else None,
        sail=sail,
        departure=data.get("departure") or "earth",
        max_days=data.get("max_days"),
        kernel=data.get("kernel"),
        elements=data.get("elements"),
        ephemeris=data.get("ephemeris") or "de421",
        propagation=data.get("propagation") or "n-body",
        **{k: (tuple(data[k]) if k == "vinf_depart_vector_km_s" else data[k])
           for k in BOUNDARY_KEYS if data.get(k) is not None},
    )
    window = data.get("depart_window_tdb")
    if window:
        problem.depart_window = tuple(parse_epoch(e, name="depart_window_tdb") for e in window)
    return problem
