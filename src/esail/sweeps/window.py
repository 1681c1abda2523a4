"""Launch windows: scan departure dates by continuation, then refine the best with the
departure epoch free inside the NLP.

1. Scan: the dates ``from .. to`` every ``step`` days, in chains of consecutive dates (each
   case warm-started from its neighbour; each chain starts with a cold solve).
2. Repair (free throttle only): with coasting allowed, leaving earlier can always arrive as
   early as leaving later (coast along the departure body's orbit, which a zero-excess start
   shares, then fly the later transfer). So the earliest arrival cannot decrease with the
   departure date, and a date whose arrival is later than a later date's is a worse local
   optimum (or a failed solve). Those dates are solved again, latest first, each warm-started
   from its later neighbour; a stored result is only replaced by a shorter verified flight.
3. Refine: the best few local minima of the verified flight times, each re-solved with the
   departure epoch free inside [date - step, date + step] (clipped to the window),
   warm-started from the grid solution (``Rendezvous(depart_between=...)``). A refined point
   is never worse than the grid point it started from, up to the solver tolerance, since the
   grid point is feasible for it.

Every case goes through :func:`esail.sweeps.runner.run_chains`, so a window can run on a
Dask cluster and resumes from its store like a survey.
"""

from __future__ import annotations

import math

from ..epochs import et_to_iso
from ..units import DAY_S
from .cases import DEFAULT_CHAIN_LENGTH, Case, date_chains
from .runner import Chain, run_chains, supports_free_departure

DEFAULT_REFINE = 3


def local_minima(rows: list[dict]) -> list[dict]:
    """Verified grid rows (in date order) whose flight time is no longer than either verified
    neighbour's, shortest first."""
    ok = [r for r in rows if r["status"] == "verified" and r["tf_days"] is not None]
    out = []
    for i, r in enumerate(ok):
        left = ok[i - 1]["tf_days"] if i > 0 else float("inf")
        right = ok[i + 1]["tf_days"] if i + 1 < len(ok) else float("inf")
        if r["tf_days"] <= left and r["tf_days"] <= right:
            out.append(r)
    return sorted(out, key=lambda r: r["tf_days"])


def scan(template: Case, dates: list[float], store, executor, *, chain_length: int = DEFAULT_CHAIN_LENGTH,
         policy: str = "fallback", retry_failed: bool = False, repair: bool = True,
         on_event=None) -> list[dict]:
    """Solve every grid date (then repair dominated dates, see the module docstring); return
    the grid rows in date order (store summary columns). A date another run on the same store
    is solving has no row yet: it is left out (``window`` notes how many)."""
    template = template.replace(kind="window", depart_between=None)
    run_chains(date_chains(template, [template.target], [template.ac_mm_s2], dates, chain_length),
               store, executor, policy=policy, retry_failed=retry_failed, on_event=on_event)
    keys = [template.replace(depart_et=float(et)).key() for et in dates]
    rows = [store.row(k) for k in keys]
    if repair and template.throttle == "free":
        chains = repair_chains(template, dates, rows)
        if chains:
            run_chains(chains, store, executor, policy="fallback", force=True, on_event=on_event)
            rows = [store.row(k) for k in keys]
    return [r for r in rows if r is not None]


ARRIVAL_SLACK_DAYS = 1.0
"""A date counts as dominated when it arrives this much later than a later departure does."""


def dominated(rows: list[dict]) -> list[int]:
    """Indices (date order) of rows that are not verified, or arrive later than some later
    departure's verified arrival, with a verified later date to start a repair from. A None
    row (a date another run is solving) is neither."""
    out = []
    earliest_later = float("inf")  # earliest verified arrival (TDB s) among later departures
    for i in range(len(rows) - 1, -1, -1):
        r = rows[i]
        if r is None:
            continue
        if r["status"] == "verified" and r["tf_days"] is not None:
            arrival = float(r["depart_et"]) + r["tf_days"] * DAY_S
            if arrival > earliest_later + ARRIVAL_SLACK_DAYS * DAY_S:
                out.append(i)
            earliest_later = min(earliest_later, arrival)
        elif earliest_later < float("inf"):
            out.append(i)
    return sorted(out)


def repair_chains(template: Case, dates: list[float], rows: list[dict]) -> list[Chain]:
    """Runs of dominated dates, each a chain solved latest first from the next later date."""
    bad = set(dominated(rows))
    chains = []
    i = len(rows) - 1
    while i >= 0:
        if i in bad:
            j = i
            while j - 1 in bad:
                j -= 1
            cases = [template.replace(kind="repair", depart_et=float(dates[k])) for k in range(i, j - 1, -1)]
            # the nearest later verified date starts it (one exists by construction)
            start = next(rows[k]["case_key"] for k in range(i + 1, len(rows))
                         if rows[k] is not None and rows[k]["status"] == "verified")
            chains.append(Chain(cases, warm_key=start))
            i = j - 1
        else:
            i -= 1
    return chains


def refine(template: Case, grid: list[dict], window: tuple[float, float], step_days: float, store,
           executor, *, count: int = DEFAULT_REFINE, retry_failed: bool = False,
           on_event=None) -> list[dict]:
    """Re-solve the ``count`` best local minima of ``grid`` with a free departure epoch inside
    [date - step, date + step] clipped to ``window`` (TDB s past J2000). Returns their rows."""
    if count <= 0 or not supports_free_departure():
        return []
    lo_w, hi_w = window
    chains, keys = [], []
    for r in local_minima(grid)[:count]:
        et = float(r["depart_et"])
        lo, hi = max(lo_w, et - step_days * DAY_S), min(hi_w, et + step_days * DAY_S)
        if hi <= lo:
            continue
        case = template.replace(kind="refine", depart_et=et, depart_between=(lo, hi))
        chains.append(Chain([case], warm_key=r["case_key"]))
        keys.append(case.key())
    run_chains(chains, store, executor, policy="fallback", retry_failed=retry_failed, on_event=on_event)
    return [r for r in (store.row(k) for k in keys) if r is not None]  # None: another run's


WINDOW_CHAINS = 4
"""Chains a window's dates are split into by default (see :func:`auto_chain_length`)."""


def auto_chain_length(dates: int) -> int:
    """Dates per chain: the window in ``WINDOW_CHAINS`` chains, at least ``DEFAULT_CHAIN_LENGTH``
    dates each. Each chain starts with a cold solve, which costs tens of warm-started dates
    (Earth -> Mars 2028, direct: 19-63 s cold against 0.4-1 s warm), and the repair pass
    re-solves dates a chain carried into a worse family. The length depends on the dates
    only, never on the workers, so a window gives the same numbers wherever it runs; four
    chains keep two workers busy (the runner has up to two chains per worker in flight)."""
    return max(DEFAULT_CHAIN_LENGTH, math.ceil(dates / WINDOW_CHAINS))


def best_row(*groups) -> dict | None:
    """The verified row with the shortest flight across the given row lists."""
    rows = [r for g in groups for r in g if r and r["status"] == "verified" and r["tf_days"] is not None]
    return min(rows, key=lambda r: r["tf_days"]) if rows else None


def window(template: Case, dates: list[float], store, executor, *, step_days: float,
           refine_count: int = DEFAULT_REFINE, chain_length: int | None = None,
           retry_failed: bool = False, on_event=None) -> dict:
    """Scan then refine. Returns {"grid", "refined", "best", "notes"} (rows are dicts).

    ``chain_length`` None: :func:`auto_chain_length`.
    """
    if chain_length is None:
        chain_length = auto_chain_length(len(dates))
    grid = scan(template, dates, store, executor, chain_length=chain_length,
                retry_failed=retry_failed, on_event=on_event)
    notes = []
    if len(grid) < len(dates):
        notes.append(f"{len(dates) - len(grid)} of {len(dates)} dates left to another run on this "
                     "store (not solved yet); run this command again when it is done to include them")
    refined = []
    if refine_count > 0:
        if supports_free_departure():
            refined = refine(template, grid, (dates[0], dates[-1]), step_days, store, executor,
                             count=refine_count, retry_failed=retry_failed, on_event=on_event)
        else:
            notes.append("free-departure refinement skipped: this esail's Rendezvous has no "
                         "depart_between (the grid optimum is reported)")
    best = best_row(grid, refined)
    if best is None:
        notes.append("no date in the window gave a verified solution")
    return {"grid": grid, "refined": refined, "best": best, "notes": notes,
            "window": {"from_tdb": et_to_iso(dates[0]), "to_tdb": et_to_iso(dates[-1]),
                       "step_days": step_days, "dates": len(dates)}}
