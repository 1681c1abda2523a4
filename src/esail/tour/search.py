"""The tour search: which N catalogue bodies to visit, in which order, from when.

1. **Estimate** every first leg (start -> each body) on a grid of departure dates across the
   window, with :func:`esail.tour.estimate.leg_days` (no NLP; a whole catalogue in one array operation).
2. **Beam**: extend each partial tour by every body not yet visited, leaving after the stay
   and optionally waiting longer (``waits_days``: the estimate picks the wait that arrives
   first); keep the ``beam`` partial tours with the shortest estimated duration so far (at
   most ``per_sequence`` departure dates of one sequence, so the beam is not one tour at
   several dates).
3. **Refine** the best ``finalists`` sequences (each at its best estimated departure) as
   missions (:func:`esail.mission.solve_mission`, departure free in the window), through the
   survey runner and store (:mod:`esail.tour.refine`); rank them verified first, then by
   total days.

Stages 1-2 are deterministic and cost seconds; stage 3 is the expensive part (a 3-visit
mission: tens of seconds) and is what the runner spreads over workers.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..units import DAY_S
from .catalog import TourBody, read_catalog
from .refine import EVENTS, TourCase

DEFAULT_BEAM = 200
"""Partial tours kept per visit. Estimates are cheap (the bundled catalogue, 3 visits: 37 459
in 4 s), so the beam is wide: the estimate ranks legs only roughly (docs/tour.md)."""
DEFAULT_FINALISTS = 6
"""Tours solved as missions. A 3-visit mission took 21-80 s on a worker (load ~3) and 36-188 s
(load ~5): six on 2 workers finish well inside issue 14's 10 minutes (measured 155 s, 273 s)."""
SCREEN_FACTOR = 2
"""Sequences flown leg after leg (stage 3a) per finalist solved jointly (stage 3b)."""
DEFAULT_STEP_DAYS = 10.0
DEFAULT_WAITS_DAYS = (0.0, 30.0, 60.0, 90.0, 120.0, 180.0, 240.0, 300.0, 365.0)
"""Extra days at a body beyond the minimum stay that the beam tries before the next leg: the
estimate's phasing can favour a later departure (up to about a synodic year here)."""
PER_SEQUENCE = 2
"""Departure dates of one sequence the beam keeps: neighbouring dates of one good tour would
otherwise fill it (the first level holds every body at ~37 dates)."""
MAX_VISITS = 8
"""The beam's cost grows with the visits (beam x bodies x waits per visit), and a mission of
more legs than this is beyond what the joint NLP has been measured on."""


@dataclass
class Partial:
    """A partial tour: catalogue indices visited, departure epoch, and the estimated legs
    (from, to, depart_et, days)."""

    visits: tuple
    depart_et: float
    arrive_et: float
    legs: tuple = ()

    @property
    def days(self) -> float:
        return (self.arrive_et - self.depart_et) / DAY_S


@dataclass
class TourSearch:
    """What a search found: ``tours`` ranked (dicts: sequence, departure, total days,
    verified, status, the estimate, per-leg estimates, and the refined legs), ``estimates``
    (number of leg estimates), ``counts`` (the runner's: submitted, skipped, finished, per
    status), ``wall_time_s`` and the stage times."""

    tours: list
    estimates: int
    finalists: list
    counts: dict
    wall_time_s: float
    stage_s: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"tours": self.tours, "estimates": self.estimates, "counts": self.counts,
                "wall_time_s": self.wall_time_s, "stage_s": self.stage_s, "settings": self.settings}


def _check(visits, beam, finalists, event, stay_min_days, step_days, n_bodies):
    def whole(v, name, lo):
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise InputError(f"{name} = {v!r}: give a whole number, at least {lo}.")
    whole(visits, "visits (--visits)", 1)
    if visits > min(MAX_VISITS, n_bodies):
        raise InputError(f"visits (--visits) = {visits}: at most {min(MAX_VISITS, n_bodies)} "
                         f"({n_bodies} bodies in the catalogue; a mission has at most {MAX_VISITS} visits here).")
    whole(beam, "beam (--beam)", 1)
    whole(finalists, "finalists (--finalists)", 1)
    if event not in EVENTS:
        raise InputError(f"event (--event) = {event!r}: choose {' or '.join(EVENTS)}.")
    if not (isinstance(stay_min_days, (int, float)) and math.isfinite(stay_min_days) and stay_min_days >= 0):
        raise InputError(f"stay_min_days (--stay-min-days) = {stay_min_days!r}: give a number of days, at least 0.")
    if stay_min_days and event != "rendezvous":
        raise InputError("stay_min_days (--stay-min-days) applies to rendezvous visits; drop it with --event flyby.")
    if not (isinstance(step_days, (int, float)) and math.isfinite(step_days) and step_days > 0):
        raise InputError(f"step_days (--step) = {step_days!r}: give a positive number of days.")


def _bodies(catalog) -> list[TourBody]:
    if catalog is None or isinstance(catalog, str) or hasattr(catalog, "__fspath__"):
        return read_catalog(catalog or "bundled")
    out = [b if isinstance(b, TourBody) else TourBody(str(b)) for b in catalog]
    if not out:
        raise InputError("catalog: give at least one body.")
    return out


def beam_search(ephems, start_eph, window, visits, sail, *, event="rendezvous", stay_min_days=0.0,
                beam=DEFAULT_BEAM, step_days=DEFAULT_STEP_DAYS, waits_days=DEFAULT_WAITS_DAYS,
                max_days=None, per_sequence=PER_SEQUENCE, on_level=None) -> tuple[list, int]:
    """Stages 1-2 over the bodies ``ephems`` (their indices make the tours): (complete
    partial tours best first, number of leg estimates)."""
    from ..sweeps.cases import date_grid

    from .estimate import Fleet, leg_days_many

    flyby = event == "flyby"
    fleet = Fleet(ephems)
    count = 0

    def estimate(dep_eph, targets, et):
        nonlocal count
        count += len(targets)
        try:
            return leg_days_many(dep_eph, fleet, targets, et, sail)
        except InputError:  # beyond an ephemeris' span: no such legs
            return np.full(len(targets), math.inf)

    dates = date_grid(window[0], window[1], step_days, names=("start_between", "start_between", "step_days"))
    everyone = list(range(len(ephems)))
    level = []
    for d in dates:
        for j, T in zip(everyone, estimate(start_eph, everyone, d)):
            if math.isfinite(T):
                level.append(Partial((j,), d, d + T * DAY_S, ((None, j, d, float(T)),)))
    level = _keep(level, beam, per_sequence, max_days)
    if on_level:
        on_level(1, len(level), count)
    gap = (stay_min_days if not flyby else 0.0) * DAY_S
    for k in range(2, visits + 1):
        grown = []
        for p in level:
            here = p.visits[-1]
            todo = [j for j in everyone if j not in p.visits]
            best = np.full(len(todo), math.inf)
            dep_of, T_of = np.zeros(len(todo)), np.zeros(len(todo))
            for w in (waits_days if not flyby else (0.0,)):
                dep = p.arrive_et + gap + w * DAY_S
                T = estimate(ephems[here], todo, dep)
                arrive = dep + T * DAY_S
                better = arrive < best  # a later wait only when it arrives strictly earlier
                best[better], dep_of[better], T_of[better] = arrive[better], dep, T[better]
            for m, j in enumerate(todo):
                if math.isfinite(best[m]):
                    grown.append(Partial(p.visits + (j,), p.depart_et, float(best[m]),
                                         p.legs + ((here, j, float(dep_of[m]), float(T_of[m])),)))
        level = _keep(grown, beam, per_sequence, max_days)
        if on_level:
            on_level(k, len(level), count)
    return level, count


def _keep(partials, beam, per_sequence, max_days):
    """The ``beam`` shortest, at most ``per_sequence`` of each sequence (ties: by sequence and
    date, so the result does not depend on the input order)."""
    partials = [p for p in partials if max_days is None or p.days <= max_days]
    partials.sort(key=lambda p: (p.days, p.visits, p.depart_et))
    kept, per = [], {}
    for p in partials:
        if per.get(p.visits, 0) >= per_sequence:
            continue
        per[p.visits] = per.get(p.visits, 0) + 1
        kept.append(p)
        if len(kept) == beam:
            break
    return kept


def search_tours(catalog=None, *, start: str = "earth", start_between, visits: int = 3, sail=None,
                 event: str = "rendezvous", stay_min_days: float = 0.0, beam: int = DEFAULT_BEAM,
                 finalists: int = DEFAULT_FINALISTS, screen: int | None = None,
                 step_days: float = DEFAULT_STEP_DAYS,
                 waits_days=DEFAULT_WAITS_DAYS, max_days: float | None = None, method: str | None = None,
                 store=None, workers: int | None = None, scheduler: str | None = None,
                 max_time_s: float | None = None, retry_failed: bool = False, joint: bool = True,
                 on_event=None, on_level=None) -> TourSearch:
    """Find good tours of ``visits`` bodies of ``catalog`` (None or "bundled": the bundled
    small bodies; a CSV path, :func:`esail.tour.catalog.read_catalog`; or a list of names or
    :class:`TourBody`) from ``start``, departing within ``start_between`` (two epochs: ISO
    TDB dates or TDB s past J2000), with ``sail`` (default ``esail.ESail(1.0)``).

    ``event``: "rendezvous" (stay ``stay_min_days`` at each, the last one reached) or "flyby".
    ``beam``, ``finalists``: stage 2's width and how many tours stage 3 solves jointly;
    ``screen``: how many of the beam's sequences stage 3 first flies leg after leg (no joint
    NLP) to choose those finalists by their real chained totals (default
    ``SCREEN_FACTOR * finalists``; ``finalists`` or less: no screening); ``step_days``:
    the first departures' grid; ``max_days``: bound on a tour's duration (estimate and
    mission). ``method``: the single-leg method of the missions (default hybrid);
    ``max_time_s``: each mission's wall-time budget. ``store``: a result-store path (or a
    :class:`esail.sweeps.store.Store`; None: in memory): a re-run skips the tours stored
    (failed ones too, unless ``retry_failed``). ``workers`` / ``scheduler``: where missions
    run (:func:`esail.sweeps.runner.open_executor`). ``on_event(kind, row)``: the runner's
    progress events; ``on_level(k, kept, estimates)``: after each beam level.
    """
    from ..epochs import parse_epoch
    from ..sail import ESail, SailModel
    from ..sweeps.runner import check_executor_args, open_executor, run_chains
    from ..sweeps.store import Store

    t0 = time.perf_counter()
    sail = sail if sail is not None else ESail(ac_mm_s2=1.0)
    if not isinstance(sail, SailModel):
        raise InputError(f"sail = {sail!r}: pass a sail model such as esail.ESail(ac_mm_s2=1.0).")
    bodies = _bodies(catalog)
    from ..ephemeris import get_body
    from ..ephemeris.catalog import normalize

    start_eph = get_body(start)
    bodies = [b for b in bodies if normalize(b.name) != normalize(start_eph.name)]
    _check(visits, beam, finalists, event, stay_min_days, step_days, len(bodies))
    if not (isinstance(start_between, (tuple, list)) and len(start_between) == 2):
        raise InputError(f"start_between = {start_between!r}: give two departure epochs, earliest first.")
    window = tuple(v if isinstance(v, float) else parse_epoch(v, name="start_between") for v in start_between)
    if not window[0] < window[1]:
        raise InputError("start_between: the first epoch must be before the second (--start-between A B).")
    check_executor_args(scheduler, workers)
    ephems = [b.ephemeris() for b in bodies]

    level, n_est = beam_search(ephems, start_eph, window, visits, sail, event=event,
                               stay_min_days=float(stay_min_days), beam=beam, step_days=step_days,
                               waits_days=waits_days, max_days=max_days, on_level=on_level)
    t_beam = time.perf_counter() - t0
    screen = SCREEN_FACTOR * finalists if screen is None else screen
    if isinstance(screen, bool) or not isinstance(screen, int) or screen < 0:
        raise InputError(f"screen (--screen) = {screen!r}: give a whole number of tours, 0 or more.")
    chosen, seen = [], set()
    for p in level:  # best departure of each sequence
        if p.visits not in seen:
            seen.add(p.visits)
            chosen.append(p)
        if len(chosen) == max(finalists, screen if joint else 0):
            break
    sail_args = tuple(sorted({**{k: v for k, v in sail.to_dict().items() if k != "sail"}, "kind": sail.kind}.items()))

    def case(p, joint_nlp):
        return TourCase(start=start_eph.name.lower(), visits=tuple(bodies[j] for j in p.visits), depart_et=p.depart_et,
                        window=window, sail=sail_args, event=event, stay_min_days=float(stay_min_days),
                        max_days=max_days, method=method, max_time_s=max_time_s, joint=joint_nlp,
                        estimate_days=p.days)

    own_store = not hasattr(store, "record")
    st = Store(store if store is not None else ":memory:") if own_store else store
    try:
        counts = {}
        with open_executor(scheduler=scheduler, workers=workers) as ex:
            if joint and len(chosen) > finalists:
                # Screening: the estimate ranks tours only roughly, so more sequences are flown
                # leg after leg (cheap: no joint NLP) and the best by that real total go on.
                screened = [case(p, False) for p in chosen]
                counts = _add(counts, run_chains(([c] for c in screened), st, ex, retry_failed=retry_failed,
                                                 on_event=on_event))
                order = sorted(range(len(chosen)), key=lambda i: _rank(_tour(screened[i], chosen[i], bodies, st)))
                chosen = [chosen[i] for i in order[:finalists]]
            cases = [case(p, joint) for p in chosen]
            if cases:
                counts = _add(counts, run_chains(([c] for c in cases), st, ex, retry_failed=retry_failed,
                                                 on_event=on_event))
        tours = [_tour(c, p, bodies, st) for c, p in zip(cases, chosen)]
    finally:
        if own_store:
            st.close()
    tours.sort(key=_rank)
    for i, t in enumerate(tours, 1):
        t["rank"] = i
    wall = time.perf_counter() - t0
    settings = {"start": start_eph.name, "start_between_tdb": [_iso(e) for e in window], "visits": visits,
                "event": event, "stay_min_days": stay_min_days, "beam": beam, "finalists": finalists,
                "screen": screen,
                "step_days": step_days, "bodies": len(bodies), **sail.to_dict()}
    return TourSearch(tours=tours, estimates=n_est, finalists=cases, counts=counts, wall_time_s=wall,
                      stage_s={"estimate_and_beam": t_beam, "refine": wall - t_beam}, settings=settings)


def _add(a: dict, b: dict) -> dict:
    """Two stages' runner counts summed."""
    out = dict(a)
    for k, v in b.items():
        out[k] = out.get(k, 0) + v if isinstance(v, (int, float)) else v
    return out


def _iso(et):
    from ..epochs import et_to_iso

    return et_to_iso(et, seconds=False)


def _rank(t: dict):
    status_order = {"verified": 0, "unverified": 1, "not_converged": 2, "error": 3}
    days = t["total_days"] if t["total_days"] is not None else math.inf
    return (status_order.get(t["status"], 4), days, t["sequence"])


def _tour(case: TourCase, p: Partial, bodies, store) -> dict:
    """A ranked tour's record: the estimate and what the store holds for its mission."""
    import json

    row = store.row(case.key()) or {}
    legs = []
    text = store.solution_json(case.key()) if row.get("status") in ("verified", "unverified") else None
    if text:
        legs = [{k: r[k] for k in ("from", "to", "departure_tdb", "arrival_tdb", "tf_days", "verified")}
                for r in json.loads(text).get("table", [])]
    names = [bodies[j].name for j in p.visits]
    return {
        "sequence": names, "status": row.get("status", "not run"), "verified": bool(row.get("verified")),
        "total_days": row.get("tf_days"), "departure_tdb": row.get("departure_tdb"),
        "arrival_tdb": row.get("arrival_tdb"), "estimate_days": p.days,
        "estimate_departure_tdb": _iso(p.depart_et),
        "estimate_legs": [{"from": "start" if a is None else bodies[a].name, "to": bodies[b].name,
                           "departure_tdb": _iso(d), "tf_days": T} for a, b, d, T in p.legs],
        "legs": legs, "error": row.get("error"), "wall_time_s": row.get("wall_time_s"),
        "case_key": case.key(),
    }
