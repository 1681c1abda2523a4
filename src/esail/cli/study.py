"""``esail study ...``: parameter studies (a Typer sub-app; each study is one command)."""

from __future__ import annotations

from typing import Optional

import typer

from .common import console, handle_errors, print_json

study_app = typer.Typer(
    name="study",
    help="Parameter studies of the reference transfers (tables, --json, --csv).",
    no_args_is_help=True,
)


@study_app.command("degree")
@handle_errors
def degree(
    departure: str = typer.Argument(..., help="Departure body (e.g. earth)."),
    target: str = typer.Argument(..., help="Target body (e.g. dionysus)."),
    depart: str = typer.Option(..., "--depart", help="Departure epoch, YYYY-MM-DD (TDB) or JD."),
    degrees: str = typer.Option("6:40:2", "--degrees", help="Bezier degrees: FIRST:LAST[:STEP] (inclusive) or a comma list."),
    ac: float = typer.Option(1.0, "--ac", help="Characteristic acceleration at 1 AU, mm/s^2."),
    check_points: int = typer.Option(150, "--check-points", help="Check points per shape (at least the degree)."),
    revs: Optional[int] = typer.Option(None, "--revs", help="Force the number of whole revolutions (default: search)."),
    max_days: Optional[float] = typer.Option(None, "--max-days", help="Upper bound on the flight time, days."),
    json_out: bool = typer.Option(False, "--json", help="Print the rows as JSON."),
    csv_out: bool = typer.Option(False, "--csv", help="Print the rows as CSV."),
):
    """The Bezier degree sweep: flight time, solve time, iterations, feasibility and the
    re-integrated misses at each degree (the study swept n = 10..40 on Dionysus)."""
    from ..errors import InputError
    from ..problem import Rendezvous
    from ..sail import ESail
    from ..studies.degree import COLUMNS, degree_sweep, parse_degrees

    if json_out and csv_out:
        raise InputError("--json and --csv: choose one output format.")
    ns = parse_degrees(degrees)
    problem = Rendezvous(target=target, depart=depart, sail=ESail(ac_mm_s2=ac), departure=departure,
                         max_days=max_days)
    quiet = json_out or csv_out
    c = console()
    if not quiet:
        c.print(f"[bold]{problem.label()}[/] ({problem.sail.describe()}), Bezier degrees {ns}")
    rows = degree_sweep(problem, ns, check_points=check_points, revs=revs,
                        progress=None if quiet else (lambda r: c.print(
                            f"  n = {r['degree']:3d}: {r['tf_days']:9.2f} d, "
                            f"{'feasible' if r['feasible'] else 'INFEASIBLE'}, {r['wall_time_s']:.2f} s")))
    if json_out:
        print_json({"problem": problem.to_dict(), "rows": rows})
        return
    if csv_out:
        import csv
        import sys

        writer = csv.writer(sys.stdout, lineterminator="\n")
        writer.writerow(COLUMNS)
        for r in rows:
            writer.writerow(["" if r[k] is None else (f"{r[k]:.10g}" if isinstance(r[k], float) else r[k])
                             for k in COLUMNS])
        return
    from rich.table import Table

    table = Table(title=f"Bezier degree sweep: {problem.label()}",
                  caption="violation: worst excursion outside the attainable set, fraction of a_c r_E/r, "
                          "on a grid 10x denser than the check points; misses: the shape's projected "
                          "controls re-integrated (DOP853) on as many segments as check points")
    for col in ("n", "tf [d]", "revs", "feasible", "violation", "iter", "solve [s]", "wall [s]",
                "miss [km]", "miss [m/s]"):
        table.add_column(col, justify="right")
    for r in rows:
        table.add_row(str(r["degree"]), f"{r['tf_days']:.2f}", str(r["revs"]),
                      "yes" if r["feasible"] else "NO", f"{r['max_violation']:.1e}",
                      str(r["iterations"]), f"{r['solve_time_s']:.2f}", f"{r['wall_time_s']:.2f}",
                      f"{r['position_miss_km']:.0f}", f"{r['velocity_miss_m_s']:.3f}")
    c.print(table)
