"""``esail``: minimum-time E-sail trajectories from the command line.

Units at this boundary: dates (TDB unless suffixed UTC), days, km, km/s, mm/s^2, degrees.
States are heliocentric ecliptic J2000 (SPICE ECLIPJ2000).
"""

from __future__ import annotations

import functools

from typing import Optional, Tuple

import typer

from .. import helpers  # noqa: F401  (imported first: its import starts the measure of idle CPUs)
from .._version import __version__
from ..budget import DEFAULT_MAX_TIME_S
from ..defaults import DEFAULT_METHOD  # not esail.methods: that imports NumPy and every method
from .common import (  # noqa: F401  (EXIT_BAD_INPUT: still importable from here)
    EXIT_BAD_INPUT, EXIT_CODES_HELP, EXIT_NOT_CONVERGED, EXIT_NOT_VERIFIED, FRAME_NOTE, console,
    departure_vinf, escape, fmt, given_options, handle_errors, print_json, warn
)
from .options import Ac, AlphaMax, Arrive, C3, Ephemeris, Propagation, MaxDays, SailKind, Segments, Throttle, VinfDepart

app = typer.Typer(
    name="esail",
    help="Minimum-time interplanetary trajectories for Electric Solar Wind Sails. "
    f"States are {FRAME_NOTE}; units are days, km, km/s, mm/s^2 and degrees.\n\n"
    f"{EXIT_CODES_HELP} Under --json an error is also a JSON object on stdout: "
    '{"error": {"code", "kind", "message"}}.',
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _version(value: bool):
    if value:
        typer.echo(f"esail {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Optional[bool] = typer.Option(
        None, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
    debug: bool = typer.Option(
        False, "--debug", help="On an error, print the traceback too (also: ESAIL_DEBUG=1)."
    ),
):
    """esail: E-sail mission design."""


@app.command()
@handle_errors
def bodies(
    ephemeris: Ephemeris = "de421",
    propagation: Propagation = "n-body",
    json_out: bool = typer.Option(False, "--json", help="Machine-readable output."),
):
    """List the bodies esail knows: planets from JPL DE421 (or DE440) and the bundled asteroid catalog."""
    from ..ephemeris import list_bodies

    rows = list_bodies(ephemeris=ephemeris, propagation=propagation)
    if json_out:
        print_json(rows)
        return
    from rich.table import Table

    table = Table(title="Known bodies", caption=f"States: {FRAME_NOTE}")
    for col in ("name", "number", "kind", "source", "epoch"):
        table.add_column(col)
    for row in rows:
        table.add_row(*(escape(row.get(c) if row.get(c) is not None else "") for c in
                        ("name", "number", "kind", "source", "epoch")))
    console().print(table)


@app.command()
@handle_errors
def state(
    body: str = typer.Argument(..., help="Body name or number, e.g. mars, didymos, 65803."),
    date: str = typer.Argument(..., help="Epoch: YYYY-MM-DD[THH:MM:SS] (TDB; append ' UTC' for UTC) or JD2461802.5."),
    kernel: Optional[str] = typer.Option(None, "--kernel", help="A SPICE SPK kernel (.bsp) holding BODY."),
    elements: Optional[str] = typer.Option(None, "--elements", help="TOML/JSON orbital-elements file defining BODY (docs/ephemerides.md)."),
    ephemeris: Ephemeris = "de421",
    propagation: Propagation = "n-body",
    json_out: bool = typer.Option(False, "--json", help="Machine-readable output."),
):
    """Heliocentric position (km) and velocity (km/s) of BODY at DATE, ecliptic J2000."""
    import numpy as np

    from ..ephemeris import get_body
    from ..epochs import et_to_iso, et_to_jd, parse_epoch
    from ..units import AU_KM, VU_KM_S

    et = parse_epoch(date, name="DATE")
    flags = given_options("ephemeris", "propagation")
    if kernel is not None and flags:
        from ..errors import InputError

        raise InputError(f"{', '.join(flags)} beside --kernel: BODY's states come from the kernel "
                         f"itself; drop {' and '.join(flags)}.")
    if elements is not None:
        from ..ephemeris.elements import check_label, load_elements_file

        if kernel is not None:
            from ..errors import InputError

            raise InputError("--kernel and --elements both define BODY: give one of them.")
        from ..ephemeris import propagated

        eph = propagated(load_elements_file(elements), ephemeris=ephemeris, propagation=propagation)
        check_label(body, eph, what="BODY")
    else:
        eph = get_body(body, kernel=kernel, ephemeris=ephemeris, propagation=propagation)
    r, v = eph.state(et)
    r_km, v_km_s = np.asarray(r) * AU_KM, np.asarray(v) * VU_KM_S
    out = {
        "body": eph.name,
        "source": eph.source,
        "epoch_tdb": et_to_iso(et),
        "jd_tdb": et_to_jd(et),
        "frame": "ECLIPJ2000",
        "center": "Sun",
        "position_km": r_km,
        "velocity_km_s": v_km_s,
        "distance_au": float(np.linalg.norm(r)),
        "speed_km_s": float(np.linalg.norm(v_km_s)),
    }
    from ..ephemeris.drift import epoch_warning

    warning = epoch_warning(eph, et, et)
    out["warnings"] = [warning] if warning else []
    warn(out["warnings"])
    if json_out:
        print_json(out)
        return
    c = console()
    c.print(f"[bold]{escape(eph.name)}[/] at {out['epoch_tdb']} TDB  ({escape(eph.source)})")
    c.print(f"  frame     ECLIPJ2000, Sun-centred")
    c.print("  position  " + "  ".join(f"{x:>17,.3f}" for x in r_km) + "  km")
    c.print("  velocity  " + "  ".join(f"{x:>17.6f}" for x in v_km_s) + "  km/s")
    c.print(f"  distance  {out['distance_au']:.6f} AU, speed {out['speed_km_s']:.4f} km/s")


@app.command()
@handle_errors
def sail(
    ac: Ac = 1.0,
    r: float = typer.Option(1.0, "--r", help="Distance from the Sun, AU."),
    alpha_max: AlphaMax = 90.0,
    throttle: Throttle = "free",
    kind: SailKind = "esail",
    json_out: bool = typer.Option(False, "--json", help="Machine-readable output."),
):
    """The force bubble in numbers: the attainable thrust at distance R from the Sun."""
    import math

    from ..errors import InputError
    from ..sail import make_sail
    from ..units import acc_to_mm_s2

    if not (math.isfinite(r) and r > 0):
        raise InputError(f"--r={r!r}: the distance from the Sun must be a positive number of AU.")
    model = make_sail(kind, ac_mm_s2=ac, throttle=throttle, alpha_max_deg=alpha_max)
    b = model.bubble(r)
    out = {
        "sail": model.to_dict(),
        "r_au": r,
        "scale_mm_s2": acc_to_mm_s2(b["scale"]),
        "max_radial_mm_s2": acc_to_mm_s2(b["max_radial"]),
        "max_transverse_mm_s2": acc_to_mm_s2(b["max_transverse"]),
        "pitch_of_max_transverse_deg": b["pitch_of_max_transverse_deg"],
        "cone_half_angle_deg": b["cone_half_angle_deg"],
        "pitch_at_cone_edge_deg": b["pitch_at_cone_edge_deg"],
    }
    if json_out:
        print_json(out)
        return
    c = console()
    c.print(f"[bold]{escape(model.describe())}[/] at r = {r:g} AU")
    c.print(f"  scale a_c r_E/r{'^2' if model.kind == 'photon' else ''}   {out['scale_mm_s2']:.6f} mm/s^2")
    c.print(f"  max radial          {out['max_radial_mm_s2']:.6f} mm/s^2 (pitch 0)")
    c.print(f"  max transverse      {out['max_transverse_mm_s2']:.6f} mm/s^2 "
            f"(pitch {out['pitch_of_max_transverse_deg']:.2f} deg)")
    c.print(f"  cone half-angle     {out['cone_half_angle_deg']:.2f} deg "
            f"(reached at pitch {out['pitch_at_cone_edge_deg']:.2f} deg)")


@app.command()
@handle_errors
def transfer(
    departure: Optional[str] = typer.Argument(None, help="Departure body (e.g. earth)."),
    target: Optional[str] = typer.Argument(None, help="Target body (e.g. mars, jupiter, didymos)."),
    depart: Optional[str] = typer.Option(None, "--depart", help="Departure epoch, YYYY-MM-DD (TDB; append ' UTC' for UTC) or JD."),
    ac: Ac = 1.0,
    method: Optional[str] = typer.Option(None, "--method", help=f"Solution method: direct, bezier or hybrid (Bezier, then direct from its shape). Default: {DEFAULT_METHOD}."),
    degree: Optional[int] = typer.Option(None, "--degree", help="Bezier degree of each coordinate (bezier, hybrid; default 12)."),
    check_points: Optional[int] = typer.Option(None, "--check-points", help="Resolution m of the Bezier shape's feasibility check: S is measured on 10 m + 1 points and enforced at the worst of them (default 150)."),
    throttle: Throttle = "free",
    alpha_max: AlphaMax = 90.0,
    kind: SailKind = "esail",
    segments: Segments = None,
    revs: Optional[int] = typer.Option(None, "--revs", help="Force the number of whole revolutions (default: search)."),
    max_days: MaxDays = None,
    depart_between: Optional[Tuple[str, str]] = typer.Option(None, "--depart-between", help="Free departure epoch: EARLIEST LATEST (dates as for --depart); --depart, if given, is the first guess."),
    kernel: Optional[str] = typer.Option(None, "--kernel", help="SPICE SPK kernel holding the target."),
    elements: Optional[str] = typer.Option(None, "--elements", help="TOML/JSON orbital-elements file defining the target."),
    arrive: Arrive = "rendezvous",
    vinf_depart: VinfDepart = None,
    c3: C3 = None,
    vinf_arrive_min: Optional[float] = typer.Option(None, "--vinf-arrive-min", help="Flyby only: least arrival v-infinity, km/s."),
    vinf_arrive_max: Optional[float] = typer.Option(None, "--vinf-arrive-max", help="Flyby only: largest arrival v-infinity, km/s."),
    objective: str = typer.Option("min-time", "--objective", help="min-time, or max-vinf (a flyby's largest arrival speed within --max-days: the kinetic impactor)."),
    r_min_au: Optional[float] = typer.Option(None, "--r-min-au", help="Least distance from the Sun along the whole path, AU."),
    r_max_au: Optional[float] = typer.Option(None, "--r-max-au", help="Largest distance from the Sun along the whole path, AU."),
    ephemeris: Ephemeris = "de421",
    propagation: Propagation = "n-body",
    problem_file: Optional[str] = typer.Option(None, "--problem", help="JSON problem file: a rendezvous or a point-to-point problem (docs/problems.md)."),
    out: Optional[str] = typer.Option(None, "--out", help="Directory for solution.json, trajectory.csv and the PNG figures."),
    report: bool = typer.Option(False, "--report", help="Also write report.html (offline, interactive) into --out, or here."),
    no_plots: bool = typer.Option(False, "--no-plots", help="With --out, skip the PNG figures."),
    json_out: bool = typer.Option(False, "--json", help="Print the solution summary as JSON."),
    verbose: bool = typer.Option(False, "--verbose", help="Show IPOPT's iterations."),
    max_time: float = typer.Option(DEFAULT_MAX_TIME_S, "--max-time", help="Wall-time budget of the command, seconds, counted from its start (building the problem's ephemeris included): when it is spent the solve stops with its best result (exit 1 unless it converged and verified)."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress lines on stderr."),
):
    """Minimum-time transfer from DEPARTURE to TARGET, verified by independent integration.

    A rendezvous by default; --arrive flyby or orbit, a departure excess (--vinf-depart or
    --c3), a distance limit (--r-min-au, --r-max-au) and --objective max-vinf pose the other
    missions (docs/problems.md).

    Exit codes: 0 verified; 1 the solver did not converge or gave up;
    2 bad input; 3 converged but failed verification; 4 internal error
    ('esail --debug transfer ...' shows the traceback); 130 interrupted.

    --json prints the solution.json document plus "verdict" and "files"
    (docs/solution-schema.md), or {"error": {...}} when there is none.
    """
    import time

    from ..errors import InputError
    from ..methods import make_method
    from ..problem import PointToPoint, Rendezvous
    from ..sail import make_sail

    started = time.monotonic()  # the budget counts from here: building the problem is part of it
    if (method or DEFAULT_METHOD).lower() == "direct" and (degree is not None or check_points is not None):
        raise InputError("--degree / --check-points set the Bezier shape: use them with --method bezier or hybrid.")
    solver = make_method(method, segments=segments, revs=revs, degree=degree,
                         check_points=check_points, verbose=verbose)
    if problem_file is not None:
        if (departure or target or depart or depart_between or kernel or elements or max_days is not None
                or given_options("ephemeris", "propagation")):
            raise InputError("--problem FILE replaces DEPARTURE TARGET --depart, --depart-between, "
                             "--kernel, --elements, --max-days, --ephemeris and --propagation (the "
                             "file holds them): give one or the other.")
        sail_flags = given_options("ac", "throttle", "alpha_max", "kind")
        if sail_flags:
            raise InputError(f"{', '.join(sail_flags)} beside --problem FILE: the file's sail keys (sail, "
                             "ac_mm_s2, throttle, alpha_max_deg) are used; drop "
                             f"{'it' if len(sail_flags) == 1 else 'them'} and set the key in the file.")
        _refuse_boundaries_beside_problem(arrive, vinf_depart, c3, vinf_arrive_min, vinf_arrive_max,
                                          objective, r_min_au, r_max_au)
        problem = PointToPoint.from_file(problem_file)
    else:
        if not (departure and target):
            raise InputError("give DEPARTURE and TARGET (e.g. 'esail transfer earth mars --depart 2029-02-01'), or --problem FILE.")
        if depart is None and depart_between:
            from ..epochs import parse_epoch

            ends = [parse_epoch(e, name="--depart-between") for e in depart_between]
            depart = 0.5 * (ends[0] + ends[1])
        if depart is None:
            raise InputError("--depart DATE is required for a rendezvous (e.g. --depart 2029-02-01).")
        sail_model = make_sail(kind, ac_mm_s2=ac, throttle=throttle, alpha_max_deg=alpha_max)
        problem = Rendezvous(target=target, depart=depart, sail=sail_model, departure=departure,
                             max_days=max_days, kernel=kernel, elements=elements,
                             depart_between=tuple(depart_between) if depart_between else None,
                             arrive=arrive, vinf_depart_km_s=departure_vinf(vinf_depart, c3),
                             vinf_arrive_min_km_s=vinf_arrive_min, vinf_arrive_max_km_s=vinf_arrive_max,
                             objective=objective, r_min_au=r_min_au, r_max_au=r_max_au,
                             ephemeris=ephemeris, propagation=propagation)
    from ..solution import check_out_dir

    check_out_dir(out)  # before the solve: a bad --out must not cost one
    from .report import plot_options

    plots = plot_options(out, report, no_plots)
    from ..budget import ProgressPrinter, solving

    from .. import verify
    from ..plots import figures, render  # noqa: F401  (figures before the fork: the workers inherit it)

    # Helper processes forked now import SciPy's integrators (the verification) and, for
    # figures, matplotlib while IPOPT runs (docs/figures.md, esail.verify.start_worker).
    verify.start_worker()
    if plots:
        render.start()
    try:
        printer = None if quiet else ProgressPrinter()
        try:
            with solving(max_time_s=max_time, progress=printer, started=started):
                sol = solver.solve(problem)
        finally:
            if printer is not None:
                printer.close()
        paths = sol.write(out, plots=plots, report=report) if out is not None else {}
    except BaseException:  # Ctrl-C or an error: the helpers' work is moot, end them now
        render.stop(kill=True)
        verify.stop_worker(kill=True)
        raise
    finally:
        render.stop()
        verify.stop_worker()
    if report and out is None:
        paths["report"] = sol.report("report.html")
    summary = _summary(sol, paths)
    if json_out:
        print_json(summary)
    else:
        _print_summary(sol, paths)
    warn(summary["warnings"])
    if not sol.converged:
        import sys

        status = sol.solver_status
        reason = status if status.startswith(("infeasible", "no feasible", "gave up")) else f"the solver did not converge: {status}"
        sys.stderr.write(f"error: {reason}\n")
        raise typer.Exit(EXIT_NOT_CONVERGED)
    if not sol.verified:
        raise typer.Exit(EXIT_NOT_VERIFIED)


BOUNDARY_OPTIONS = {"arrive": "rendezvous", "vinf_depart": None, "c3": None, "vinf_arrive_min": None,
                    "vinf_arrive_max": None, "objective": "min-time", "r_min_au": None, "r_max_au": None}
"""transfer's boundary options (parameter name: default), which a problem file's keys replace."""


def _refuse_boundaries_beside_problem(*values) -> None:
    """Refuse boundary options beside --problem FILE, as the other options the file holds: given
    on the command line (even at their default), or (a command called as a function) not at
    their default."""
    from ..errors import InputError

    names = list(BOUNDARY_OPTIONS)
    flags = given_options(*names)
    flags += [f"--{n.replace('_', '-')}" for n, v in zip(names, values)
              if v != BOUNDARY_OPTIONS[n] and f"--{n.replace('_', '-')}" not in flags]
    if flags:
        raise InputError(f"{', '.join(flags)} beside --problem FILE: the file's keys (arrive, "
                         "vinf_depart_km_s, vinf_arrive_min_km_s, vinf_arrive_max_km_s, objective, "
                         "r_min_au, r_max_au; docs/problems.md) pose the boundaries; drop "
                         f"{'it' if len(flags) == 1 else 'them'} and set the key in the file.")


def _summary(sol, paths: dict) -> dict:
    """What ``transfer --json`` prints: the solution.json document (``Solution.to_dict``) plus
    "verdict", "files" and "warnings" (Solution.warnings), so that ``esail report`` reads it
    like a solution.json."""
    return sol.to_dict() | {"verdict": sol.verdict(), "files": paths, "warnings": sol.warnings}


def _has_epoch(problem) -> bool:
    return getattr(problem, "kind", None) != "point_to_point"


_fmt = functools.partial(fmt, missing="?")  # (this command's tables print "?" for what is absent)


def _method_line(sol) -> str:
    """One line: the method, its mesh, and which path it took (every method and path)."""
    info = sol.info or {}
    name = (sol.method or {}).get("name", "?")
    line = f"{name}, {_fmt(info.get('segments'), 'd')} segments, {sol.sweep_revolutions:.2f} revolutions flown"
    if info.get("revs") is not None:  # the continuation path starts from no guess
        line += f" (guess: {_fmt(info['revs'], 'd')} whole)"
    if name == "bezier":
        f = info.get("feasibility") or {}
        line += (f", degree {sol.method.get('degree')}, {sol.method.get('check_points')} check points; "
                 f"worst excursion outside the attainable set {_fmt(f.get('max_violation'), '.2e')} "
                 f"of a_c r_E/r on {_fmt(f.get('dense_points'), 'd')} points")
    stages = info.get("continuation")
    if stages:
        # The far-target path (esail.methods.continuation): no Bezier stage was run.
        line += (f"; phase-free continuation, {len(stages)} stages, "
                 f"{sum(st.get('iterations') or 0 for st in stages)} iterations")
        if name == "hybrid":
            line += " (no Bezier stage: a thrust-dominated far target)"
    elif info.get("objective_continuation"):  # (max-vinf: esail.methods.objective)
        first = info["objective_continuation"][0]
        line += (f"; from the minimum-time flyby ({_fmt(first.get('tf_days'), '.2f')} d, "
                 f"{'verified' if first.get('verified') else 'not verified'}), "
                 f"warm start: {info.get('warm_start') or 'none (own guesses)'}")
    elif name == "hybrid" and info.get("bezier_skipped"):  # (a kind the shapes cannot pose)
        line += f"; no Bezier stage ({info['bezier_skipped']}), direct from its own guesses"
    elif name == "hybrid":
        b = info.get("bezier") or {}
        line += (f"; Bezier stage {_fmt(b.get('tf_days'), '.2f')} d "
                 f"({'feasible' if b.get('feasible') else 'infeasible'}, {_fmt(b.get('iterations'), 'd')} iterations, "
                 f"{_fmt(b.get('wall_time_s'), '.2f')} s), warm start: {info.get('warm_start') or '?'}")
    return line


def _epoch_rows(sol) -> list[tuple[str, str]]:
    """The departure/arrival rows: none for a point-to-point problem (it has no epoch)."""
    if not _has_epoch(sol.problem):
        return []
    d = sol.to_dict()
    rows = [("departure / arrival", f"{d['departure_tdb']} / {d['arrival_tdb']} TDB")]
    window = d["problem"].get("depart_window_tdb")
    if window:
        rows.append(("departure window", f"free in {window[0]} .. {window[1]} TDB (optimised)"))
    return rows


def _boundary_rows(sol) -> list[tuple[str, str]]:
    """The boundary kinds and their solved values (Solution.boundary_record), with what the
    verification found where it checks them."""
    record = sol.boundary_record()
    v = sol.verification or {}
    dep, arr, path = record["departure"], record["arrival"], record["path"]
    unmet = lambda key: " (NOT met)" if v.get(key) is False else ""  # noqa: E731
    if dep["kind"] == "zero-excess":
        depart = (f"zero excess (leaves on {dep['body']}'s orbit)" if _has_epoch(sol.problem)
                  else f"zero excess (starts at {dep['body']})")
    else:
        posed = dep["posed"]
        if dep["kind"] == "vinf-bounded":
            depart = (f"v-inf <= {posed['vinf_max_km_s']:g} km/s (C3 <= {posed['c3_max_km2_s2']:.4g} "
                      "km^2/s^2), direction free")
        else:
            depart = "v-inf (" + ", ".join(f"{c:g}" for c in posed["vinf_vector_km_s"]) + ") km/s given"
        speed = dep["solved"].get("vinf_speed_km_s")
        c3 = speed**2 if isinstance(speed, (int, float)) else None
        depart += (f": {_fmt(speed, '.3f')} km/s (C3 {_fmt(c3, '.2f')} km^2/s^2)"
                   + unmet("departure_vinf_ok"))
    solved = arr["solved"]
    if arr["kind"] == "flyby":
        posed = arr["posed"]
        lo, hi = posed.get("vinf_min_km_s"), posed.get("vinf_max_km_s")
        bound = ("" if lo is None and hi is None else
                 f", v-inf in [{lo:g}, {hi:g}] km/s" if lo is not None and hi is not None else
                 f", v-inf >= {lo:g} km/s" if lo is not None else f", v-inf <= {hi:g} km/s")
        goal = ", largest v-inf sought" if posed.get("objective") == "max-vinf" else ""
        arrive = (f"flyby (velocity free{bound}{goal}): arrival v-inf "
                  f"{_fmt(solved.get('vinf_speed_km_s'), '.3f')} km/s" + unmet("arrival_ok"))
    elif arr["kind"] == "orbit":
        arrive = (f"orbit of {arr['body']} (phase free): the target's phase shift "
                  f"{_fmt(solved.get('shift_days'), '+.2f')} days")
    else:
        arrive = "rendezvous (position and velocity)"
    rows = [("departure boundary", depart), ("arrival boundary", arrive)]
    if path["kind"] != "none":
        lo, hi = path["posed"].get("r_min_au"), path["posed"].get("r_max_au")
        limit = " and ".join(t for t in (lo is not None and f"r >= {lo:g} AU",
                                         hi is not None and f"r <= {hi:g} AU") if t)
        rows.append(("distance from Sun", f"{limit}: flown {_fmt(path['solved'].get('min_r_au'), '.4f')} .. "
                                          f"{_fmt(path['solved'].get('max_r_au'), '.4f')} AU" + unmet("path_ok")))
    return rows


def _velocity_miss(sol, v: dict, tol: dict) -> str:
    if v.get("velocity_miss_m_s") is None and not sol.problem.arrival_boundary.matches_velocity:
        return "n/a (flyby: velocity free)"
    return f"{_fmt(v.get('velocity_miss_m_s'), '.5f')} m/s (tolerance {_fmt(tol.get('velocity_m_s'), 'g')})"


def _print_summary(sol, paths) -> None:
    from rich.table import Table

    c = console()
    v = sol.verification or {}
    table = Table(title=escape(f"{sol.problem.label()}  ({sol.problem.sail.describe()})"), show_header=False)
    table.add_column("quantity", style="bold", no_wrap=True)
    table.add_column("value")
    rows = [("flight time", f"{sol.tf_days:.2f} days ({sol.tf_days / 365.25:.3f} years)"),
            *_epoch_rows(sol),
            *_boundary_rows(sol),
            ("method", _method_line(sol)),
            ("solver", f"{sol.solver_status}, {sol.iterations} iterations"),
            ("time", f"build {sol.build_time_s:.2f} s, solve {sol.solve_time_s:.2f} s")]
    if v:
        tol = v.get("tolerances") or {}
        rows += [("position miss", f"{_fmt(v.get('position_miss_km'), '.3f')} km (tolerance {_fmt(tol.get('position_km'), 'g')})"),
                 ("velocity miss", _velocity_miss(sol, v, tol)),
                 ("max segment defect", f"{_fmt(v.get('max_segment_defect_km'), '.3f')} km"),
                 ("max control violation", f"{_fmt(v.get('max_control_violation'), '.2e')} of a_c r_E/r")]
    for key, value in rows:
        table.add_row(key, escape(value))
    c.print(table)
    style = "green" if sol.verified else "red"
    c.print(f"[{style}]{escape(sol.verdict())}[/]")
    for name, path in paths.items():
        c.print(f"  wrote {escape(name)}: {escape(path)}")


from .report import report as _report  # noqa: E402  (typer and the standard library only)

app.command("report")(_report)

# Sweeps and studies: each command lives in its own module (imports inside stay lazy).
from .study import study_app  # noqa: E402
from .survey import survey_app  # noqa: E402
from .window import window as _window  # noqa: E402
from .mission import mission as _mission  # noqa: E402

app.command("window")(_window)
app.command("mission")(_mission)
from .tour import tour as _tour  # noqa: E402
app.command("tour")(_tour)
from .robust import robust as _robust  # noqa: E402
app.command("robust")(_robust)
from .export import export as _export  # noqa: E402
app.command("export")(_export)
app.add_typer(study_app, name="study")
app.add_typer(survey_app, name="survey")


def main():  # console-script entry point
    app()


if __name__ == "__main__":
    main()
