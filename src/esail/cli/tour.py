"""``esail tour``: search a catalogue for good sequences of N visits (estimate, beam, refine)."""

from __future__ import annotations

from typing import Optional, Tuple

import typer

from ..budget import DEFAULT_MAX_TIME_S
from .common import escape, handle_errors, print_json
from .options import AlphaMax, SailKind, Scheduler, Throttle, Workers


@handle_errors
def tour(
    catalog: str = typer.Option("bundled", "--catalog", help="Elements CSV (the columns of the bundled small_bodies.csv), or 'bundled'."),
    start_between: Tuple[str, str] = typer.Option(..., "--start-between", help="Departure window: two dates, YYYY-MM-DD (TDB)."),
    visits: int = typer.Option(..., "--visits", help="Bodies to visit, in an order the search chooses."),
    start: str = typer.Option("earth", "--start", help="Departure body."),
    ac: float = typer.Option(1.0, "--ac", help="Characteristic acceleration at 1 AU, mm/s^2."),
    throttle: Throttle = "free",
    alpha_max: AlphaMax = 90.0,
    kind: SailKind = "esail",
    event: str = typer.Option("rendezvous", "--event", help="At every visit: rendezvous (stay, then leave) or flyby."),
    stay_min_days: float = typer.Option(0.0, "--stay-min-days", help="Shortest stay at each intermediate rendezvous, days."),
    max_days: Optional[float] = typer.Option(None, "--max-days", help="Upper bound on a tour's duration, days."),
    beam: int = typer.Option(200, "--beam", help="Partial tours kept after each visit (stage 2)."),
    finalists: int = typer.Option(6, "--finalists", help="Tours solved as missions, jointly (stage 3b)."),
    screen: Optional[int] = typer.Option(None, "--screen", help="Tours first flown leg after leg to choose the finalists (stage 3a; default 2 x --finalists, 0: none)."),
    step: float = typer.Option(10.0, "--step", help="Days between the first departures the estimate tries."),
    method: Optional[str] = typer.Option(None, "--method", help="Single-leg method of the missions (default hybrid)."),
    store_path: Optional[str] = typer.Option(None, "--store", help="SQLite result store (created if missing; re-run to resume)."),
    workers: Workers = None,
    scheduler: Scheduler = None,
    max_time: Optional[float] = typer.Option(None, "--max-time", help=f"Wall-time budget of each finalist's mission solve, seconds (default {DEFAULT_MAX_TIME_S:g} s per visit)."),
    retry_failed: bool = typer.Option(False, "--retry-failed", help="Re-solve finalists stored as failed."),
    json_out: bool = typer.Option(False, "--json", help="Print the whole result as JSON."),
):
    """Find good tours of N bodies: a cheap estimate of every leg over the window, a beam of the
    best partial tours, the best of them flown leg after leg (--screen), the finalists solved
    as missions (jointly) and ranked, verified first.

    The missions go through the survey runner and store: re-running with the same --store
    resumes (finished tours are skipped); --workers / --scheduler as for surveys. Progress and
    ETA on stderr. Exit codes: 0 a verified tour, 1 none verified, 2 bad input, 130 interrupted.
    """
    from ..errors import InputError
    from ..sail import make_sail
    from ..sweeps.runner import check_executor_args
    from ..sweeps.store import check_path
    from ..tour import read_catalog, search_tours
    from . import sweeping as sw

    if store_path is not None:
        check_path(store_path)
    check_executor_args(scheduler, workers)
    sw.refuse_workers_with_scheduler(scheduler, workers is not None)
    if max_time is None:
        max_time = DEFAULT_MAX_TIME_S * max(1, visits)  # a mission's legs are each as costly as a transfer
    if not (max_time > 0):
        raise InputError(f"--max-time {max_time!r}: give a positive number of seconds.")
    sail = make_sail(kind, ac_mm_s2=ac, throttle=throttle, alpha_max_deg=alpha_max)
    bodies = read_catalog(catalog)
    err = sw.stderr_console()

    def on_level(k, kept, estimates):
        if not json_out:
            err.print(escape(f"tour: visit {k} of {visits}: {kept} partial tours kept ({estimates} leg estimates)"))

    try:
        from ..tour.search import SCREEN_FACTOR

        screened = SCREEN_FACTOR * finalists if screen is None else screen
        total = finalists + (screened if screened > finalists else 0)
        with sw.CaseProgress(total, "tour: missions", quiet=json_out) as prog:
            found = search_tours(bodies, start=start, start_between=tuple(start_between), visits=visits, sail=sail,
                                 event=event, stay_min_days=stay_min_days, beam=beam, finalists=finalists,
                                 screen=screen,
                                 step_days=step, max_days=max_days, method=method, store=store_path,
                                 workers=workers, scheduler=scheduler, max_time_s=max_time,
                                 retry_failed=retry_failed, on_event=prog.event, on_level=on_level)
    except KeyboardInterrupt:
        sw.interrupted(store_path, "tour")
    ok = any(t["verified"] for t in found.tours)
    if json_out:
        print_json(found.to_dict())
        raise typer.Exit(0 if ok else 1)
    _print(found, store_path)
    raise typer.Exit(0 if ok else 1)


def _print(found, store_path) -> None:
    from rich.table import Table

    from .common import console

    s = found.settings
    table = Table(title=escape(f"Tours of {s['visits']} from {s['start']}, departing "
                               f"{s['start_between_tdb'][0]}..{s['start_between_tdb'][1]} "
                               f"({s['bodies']} bodies, {s['event']})"))
    for col in ("#", "sequence", "departure", "total (d)", "estimate (d)", "status"):
        table.add_column(col, no_wrap=col != "sequence", justify="right" if col in ("#", "total (d)", "estimate (d)") else "left")
    for t in found.tours:
        table.add_row(str(t["rank"]), escape(" > ".join(t["sequence"])), (t["departure_tdb"] or "-")[:10],
                      "-" if t["total_days"] is None else f"{t['total_days']:.1f}", f"{t['estimate_days']:.0f}",
                      escape(t["status"]))
    c = found.counts
    table.caption = escape(f"{found.estimates} leg estimates, {c.get('finished', 0)} missions solved, "
                           f"{c.get('skipped', 0)} from the store; {found.wall_time_s:.1f} s"
                           + (f"; store {store_path}" if store_path else ""))
    console().print(table)
