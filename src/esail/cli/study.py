"""``esail study``: flight time against one parameter (``study ac``: the characteristic
acceleration)."""

from __future__ import annotations

from typing import Optional

import typer

from .common import handle_errors, print_json

study_app = typer.Typer(
    name="study",
    help="Parameter studies: flight time against a_c (study ac), ...",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

STUDY_COLUMNS = ["ac_mm_s2", "tf_days", "delta_tf_days", "delta_tf_per_0p1_days", "departure_tdb",
                 "arrival_tdb", "status", "position_miss_km", "velocity_miss_m_s", "iterations",
                 "solve_time_s", "wall_time_s", "warm_start", "error"]


@study_app.command("ac")
@handle_errors
def ac_command(
    departure: str = typer.Argument(..., help="Departure body (e.g. earth)."),
    target: str = typer.Argument(..., help="Target body (e.g. mars)."),
    depart: str = typer.Option(..., "--depart", help="Departure date, YYYY-MM-DD (TDB)."),
    ac: str = typer.Option("0.5,0.6,0.8,1.0,1.1", "--ac", help="Characteristic accelerations, mm/s^2, comma-separated."),
    method: str = typer.Option("direct", "--method", help="Solution method: direct."),
    throttle: str = typer.Option("free", "--throttle", help="free (kappa in [0,1]) or on (kappa = 1)."),
    alpha_max: float = typer.Option(90.0, "--alpha-max", help="Pitch cap, degrees in (0, 90]."),
    kind: str = typer.Option("esail", "--sail", help="Sail model: esail or photon."),
    max_days: Optional[float] = typer.Option(None, "--max-days", help="Upper bound on the flight time, days."),
    segments: Optional[int] = typer.Option(None, "--segments", help="Control segments (default: sized per revolution)."),
    candidates: Optional[int] = typer.Option(None, "--candidates", help="Initial guesses tried by a cold solve (default 3)."),
    max_iter: Optional[int] = typer.Option(None, "--max-iter", help="IPOPT iterations per cold solve (default 2000; bounds the cost of hard dates)."),
    workers: Optional[int] = typer.Option(1, "--workers", help="Worker processes (default 1: the a_c values are one continuation chain)."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Run on an existing Dask cluster, tcp://HOST:PORT."),
    out: Optional[str] = typer.Option(None, "--out", help="Directory for study.csv, study.json, study.png and the store."),
    json_out: bool = typer.Option(False, "--json", help="Print the study as JSON."),
):
    """Flight time against a_c at one departure date, by continuation in a_c (each value also
    solved from scratch; the better verified solution is kept).

    Exit codes: 0 every a_c verified, 1 some did not, 2 bad input, 130 interrupted.
    """
    from ..epochs import et_to_iso, parse_epoch
    from ..errors import InputError
    from ..sweeps.cases import parse_float_list
    from ..sweeps.runner import check_executor_args, open_executor
    from ..sweeps.store import Store
    from ..sweeps.studies import ac_study
    from . import sweeping as sw

    acs = parse_float_list(ac, name="--ac", unit="mm/s^2")
    tmpl = sw.template(departure, target, ac=acs[0], method=method, sail=kind, throttle=throttle,
                       alpha_max=alpha_max, max_days=max_days, segments=segments, candidates=candidates, max_iter=max_iter)
    check_executor_args(scheduler, workers)
    et = parse_epoch(depart, name="--depart")
    tmpl = tmpl.replace(depart_et=et)
    for a in acs:  # every a_c must make a valid sail before anything runs
        sw.template(departure, target, ac=a, method=method, sail=kind, throttle=throttle,
                    alpha_max=alpha_max, max_days=max_days, segments=segments, candidates=candidates, max_iter=max_iter)
    out_dir = sw.check_out_dir(out)
    if out_dir is not None:
        out_dir.mkdir(exist_ok=True)
    store_path = str(out_dir / "study.sqlite") if out_dir is not None else ":memory:"
    with Store(store_path, name="--out") as store:
        try:
            with open_executor(scheduler=scheduler, workers=workers) as ex, \
                    sw.CaseProgress(len(acs), f"a_c study {tmpl.departure}->{tmpl.target}", quiet=json_out) as prog:
                rows = ac_study(tmpl, acs, store, ex, on_event=prog.event)
        except KeyboardInterrupt:
            sw.interrupted(store_path if out_dir is not None else None, "study ac")
        result = {"study": "ac", "departure": tmpl.departure, "target": tmpl.target,
                  "depart_tdb": et_to_iso(et), "sail": f"{kind}/{throttle}/pitch<={alpha_max:g}",
                  "rows": rows}
        if out_dir is not None:
            files = {"csv": sw.write_csv(rows, out_dir / "study.csv", STUDY_COLUMNS), "store": store_path}
            try:
                from ..sweeps.plots import study_figure

                files["plot"] = study_figure(rows, out_dir / "study.png",
                                             title=f"{tmpl.departure} -> {tmpl.target}, depart {et_to_iso(et, seconds=False)}")
            except InputError as exc:
                result["note"] = str(exc)
            result["files"] = files
            files["json"] = sw.write_json(result, out_dir / "study.json")
    if json_out:
        print_json(result)
    else:
        _print(result)
    if any(r["status"] != "verified" for r in rows):
        raise typer.Exit(1)


def _print(result: dict) -> None:
    from rich.table import Table

    from .common import console

    fmt = (lambda x, f: "" if x is None else format(x, f))
    table = Table(title=f"Flight time against a_c: {result['departure']} -> {result['target']}, "
                        f"depart {result['depart_tdb'][:10]} ({result['sail']})")
    for col in ("a_c", "tf (d)", "change", "per +0.1", "arrival", "status", "miss (km)"):
        table.add_column(col, no_wrap=True, justify="left" if col in ("arrival", "status", "start") else "right")
    table.caption = "a_c in mm/s^2; changes in days (per +0.1 mm/s^2 of a_c); dates TDB"
    for r in result["rows"]:
        table.add_row(f"{r['ac_mm_s2']:g}", fmt(r["tf_days"], ".1f"), fmt(r["delta_tf_days"], "+.1f"),
                      fmt(r["delta_tf_per_0p1_days"], "+.1f"), (r["arrival_tdb"] or "")[:10], r["status"].replace("_", " "),
                      fmt(r["position_miss_km"], ".2f"))
    c = console()
    c.print(table)
    for k, v in result.get("files", {}).items():
        c.print(f"  wrote {k}: {v}")
