"""Benchmark: the user's path over a broad grid of problems (issue 12's robustness grid).

Every case runs as a user runs it: a fresh ``esail transfer ... --json --no-plots`` process
with the default method (the hybrid) and the default time budget, so wall times include
imports and a hung or crashing case cannot take the benchmark with it. Results land in a
SQLite file as each case finishes (re-running resumes; ``--fresh`` starts over); each row
keeps, in ``stages`` (JSON), the load when the case started, its IPOPT iterations and the
hybrid's Bezier stage (wall time, iterations, candidates) and its direct stages (each one's
kind, revolutions, iterations, wall time, outcome, and whether it was kept): what to compare
when two runs of the same code disagree, and where a case's time went.

The grid:

* rendezvous from Earth to Mercury, Venus, Mars, Jupiter, Saturn and every catalog asteroid,
  departures every ``--step-months`` over 2028-2034; at each (target, date) the sail is one
  of 12 variants (a_c 0.5, 1, 2 mm/s^2 x throttle free/on x E-sail/photon sail) in a rotating
  (Latin-square) design, so every variant meets every target and every year;
* point-to-point orbit problems (canonical states): circular to eccentric, inclination
  changes, multi-revolution spirals outward and inward, and hyperbolic and degenerate inputs
  that must be refused (exit 2) or solved;
* the mission kinds of issue 13, each a family named by its first word: ``flyby`` (arrive on
  the target's position, ``--arrive flyby``), ``orbit`` (its orbit, the phase free, ``--arrive
  orbit``), ``vinf2`` (leave with up to 2 km/s of excess, ``--vinf-depart 2``), ``rmin`` (stay
  outside a distance from the Sun the free rendezvous crosses, ``--r-min-au``) and ``impact``
  (the largest arrival speed within a flight time, ``--arrive flyby --objective max-vinf
  --max-days D``), over a subset of targets, dates and sails (``boundary_cases``);
* ``leg``: transfers that do not leave Earth, return legs (Mars, Venus, Mercury and four
  asteroids to Earth) and body to body (Mars <-> Venus, Ceres <-> Vesta, Mars -> Jupiter),
  two dates each (``leg_cases``).

Each case is classed: ``verified`` (exit 0), ``refused`` (exit 2: the tool said why),
``gave-up`` (exit 1 after the time budget), ``not-converged`` (exit 1), ``unverified``
(exit 3), ``crash`` (any other exit, or a traceback), ``timeout`` (the process outlived the
budget by more than a minute and was killed). A case expected to be refused (``expect``) that
is refused counts as correct. Printed: counts per class, the verified fraction of the cases
that are not refused, every failure with its class and message, p50/p95/max wall time.

    .venv/bin/python bench/grid.py [--workers 2] [--step-months 6] [--limit N]
                                   [--seed S] [--store bench/out/grid.sqlite] [--fresh]
                                   [--only SUBSTR] [--report] [--via cli|api]

``--only "flyby |orbit |vinf2 |rmin |impact "`` runs the mission kinds alone. ``--store A
--compare B`` prints two stores' cases side by side (an A/B of two codes run on the same
cases, e.g. with ``--limit N --workers 1`` each, side by side, so that both see the same load). ``--via api`` runs each case in a fresh process through the Python API instead
(``esail.solve(Rendezvous(..., **keywords))``, the keywords the CLI flags map onto, the same
budget, exit codes and classes): for code whose CLI does not have a case's flags yet.

``--seed S`` gives the held-out grid: the same targets and sail variants, each departure on a
random day within its step (the first-of-the-month grid is the one failures were studied on).
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import os
import random
import sqlite3
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

HERE = Path(__file__).resolve().parent
from esail.budget import DEFAULT_MAX_TIME_S  # noqa: E402  (the kill timeout below)
ESAIL = [sys.executable, "-m", "esail"]
PLANETS = ["mercury", "venus", "mars", "jupiter", "saturn"]
VARIANTS = [(ac, throttle, kind) for kind in ("esail", "photon") for throttle in ("free", "on")
            for ac in (0.5, 1.0, 2.0)]


def asteroids() -> list[str]:
    out = subprocess.run([*ESAIL, "bodies", "--json"], capture_output=True, text=True, check=True)
    return [row["name"].lower() for row in json.loads(out.stdout) if row["kind"] == "asteroid"]


def dates(step_months: int, jitter: random.Random | None = None) -> list[str]:
    """Departures every ``step_months`` over 2028-2034 (the first of the month), or with
    ``jitter`` each one moved to a random day within its step: the held-out grid, dates no
    fix was tuned on."""
    out = []
    for year in range(2028, 2035):
        for month in range(1, 13, step_months):
            if jitter is None:
                out.append(f"{year}-{month:02d}-01")
            else:
                m = month + jitter.randrange(step_months)
                out.append(f"{year}-{m:02d}-{jitter.randint(1, 28):02d}")
    return out


def rendezvous_cases(step_months: int, seed: int | None = None) -> list[dict]:
    cases = []
    targets = PLANETS + asteroids()
    jitter = None if seed is None else random.Random(seed)
    for i, target in enumerate(targets):
        for j, date in enumerate(dates(step_months, jitter)):
            ac, throttle, kind = VARIANTS[(i * 5 + j) % len(VARIANTS)]
            name = f"earth>{target} {date} {kind} ac={ac:g} throttle={throttle}"
            args = ["transfer", "earth", target, "--depart", date, "--ac", f"{ac:g}",
                    "--throttle", throttle]
            if kind != "esail":
                args += ["--sail", kind]
            expect = "bound" if beyond_bound(target, ac, kind) else "solve"
            cases.append({"name": name, "args": args, "expect": expect})
    return cases


# Rendezvous the default flight-time bound (7300 d) cannot hold, measured with a longer
# ephemeris (2026-12-25, DE440 for Earth, Saturn from its J2000 mean elements, two-body,
# --max-days 12000; the commands are in docs/robustness.md): the phase-free transfer to
# Saturn's orbit takes 8552 d with the E-sail at 2 mm/s^2 free throttle (its 8.64 AU circle
# already 7745 d) and 9834 d (verified) with the photon sail at 1 mm/s^2 free throttle; a
# rendezvous takes at least as long as a transfer to the target's orbit, and a free throttle at
# the largest a_c contains every smaller a_c and the always-on sail. Local optima, not a proof:
# such a case is correct when it is refused, reported as beyond the bound ("no feasible
# rendezvous found within the flight-time bound"), or verified (which would beat the oracle).
BEYOND_BOUND = {"saturn": {"esail": 2.0, "photon": 1.0}}


def beyond_bound(target: str, ac: float, kind: str) -> bool:
    """Whether the rendezvous to ``target`` with this sail is known to need more than the
    default flight-time bound (BEYOND_BOUND: the largest a_c measured so, per sail kind)."""
    return ac <= BEYOND_BOUND.get(target, {}).get(kind, 0.0)


# The mission kinds (issue 13) over a subset: each family's targets meet two departure years of
# the grid's (the years rotate by target) and a rotating sail. A family's CLI flags map 1:1 onto
# Rendezvous keywords (``api``), so ``--via api`` poses the same problem.
BOUNDARY_TARGETS = ["mercury", "venus", "mars", "jupiter", "didymos", "dionysus"]
BOUNDARY_VARIANTS = [(1.0, "free", "esail"), (0.5, "free", "esail"), (2.0, "free", "esail"),
                     (1.0, "free", "photon"), (1.0, "on", "esail"), (2.0, "on", "photon")]
# r_min: targets whose perihelion is outside 0.9 AU; the free rendezvous to Didymos (2029-02-01,
# E-sail 1 mm/s^2) dips to 0.77 AU and to Mars (2030-06-01) to 0.82 AU, so 0.9 AU binds on
# some of them (measured 2026-12-15).
RMIN_TARGETS = {"mars": 0.9, "jupiter": 0.9, "didymos": 0.9, "dionysus": 0.9, "eros": 0.9, "psyche": 0.9}
# max-vinf: a flight-time bound above the min-time flyby's (measured at 1 mm/s^2: Mars 281-510 d,
# Venus 279-319 d, Didymos 357-497 d, Dionysus 575 d over 2029-2031) so every case is feasible.
IMPACT_DAYS = {"venus": 450, "mars": 650, "didymos": 700, "dionysus": 800}
FAMILIES = {
    "flyby": (BOUNDARY_TARGETS, lambda t: (["--arrive", "flyby"], {"arrive": "flyby"})),
    "orbit": (BOUNDARY_TARGETS, lambda t: (["--arrive", "orbit"], {"arrive": "orbit"})),
    "vinf2": (BOUNDARY_TARGETS, lambda t: (["--vinf-depart", "2"], {"vinf_depart_km_s": 2.0})),
    "rmin": (list(RMIN_TARGETS), lambda t: (["--r-min-au", f"{RMIN_TARGETS[t]:g}"], {"r_min_au": RMIN_TARGETS[t]})),
    "impact": (list(IMPACT_DAYS), lambda t: (
        ["--arrive", "flyby", "--objective", "max-vinf", "--max-days", f"{IMPACT_DAYS[t]:g}"],
        {"arrive": "flyby", "objective": "max-vinf", "max_days": float(IMPACT_DAYS[t])})),
}


def boundary_cases(seed: int | None = None) -> list[dict]:
    """The issue-13 families: 12 cases each (8 for ``impact``), 56 in all."""
    years = dates(12, None if seed is None else random.Random(seed + 13))
    cases = []
    for f, (family, (targets, flags)) in enumerate(FAMILIES.items()):
        for i, target in enumerate(targets):
            for j in (0, 3):
                date = years[(i + j) % len(years)]
                ac, throttle, kind = BOUNDARY_VARIANTS[(f + i * 2 + j // 3) % len(BOUNDARY_VARIANTS)]
                extra, keywords = flags(target)
                cases.append(_case(family, "earth", target, date, (ac, throttle, kind), extra, keywords))
    return cases


def _case(family: str, origin: str, target: str, date: str, variant, extra=(), keywords=None) -> dict:
    """One case of a named family: its CLI arguments and the Rendezvous keywords they map onto
    (``api``; the departure body only when it is not Earth, as the CLI's default)."""
    ac, throttle, kind = variant
    name = f"{family} {origin}>{target} {date} {kind} ac={ac:g} throttle={throttle}"
    args = ["transfer", origin, target, "--depart", date, "--ac", f"{ac:g}",
            "--throttle", throttle, *(["--sail", kind] if kind != "esail" else []), *extra]
    api = {"target": target, **({"departure": origin} if origin != "earth" else {}), "depart": date,
           "sail": {"kind": kind, "ac_mm_s2": ac, "throttle": throttle}, **(keywords or {})}
    return {"name": name, "args": args, "api": api, "expect": "solve"}


def run_api(spec: str, max_time: float) -> int:
    """One case through the Python API, as ``esail transfer`` would answer it: the same exit
    codes (0 verified, 1 not converged or gave up, 2 refused, 3 not verified), an ``error:``
    line on stderr and the flight time as JSON on stdout."""
    import esail
    from esail.errors import InputError
    from esail.sail import make_sail

    data = json.loads(spec)
    sail = data.pop("sail")
    try:
        problem = esail.Rendezvous(sail=make_sail(sail.pop("kind"), **sail), **data)
        sol = esail.solve(problem, max_time_s=max_time)
    except InputError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    ends = sol.info.get("boundaries") or {}
    print(json.dumps({"tf_days": sol.tf_days, "verified": sol.verified, "status": sol.solver_status,
                      "arrival_vinf_km_s": (ends.get("arrival") or {}).get("vinf_speed_km_s"),
                      "departure_vinf_km_s": (ends.get("departure") or {}).get("vinf_speed_km_s")}))
    if not sol.converged:
        status = sol.solver_status
        reason = status if status.startswith(("infeasible", "no feasible", "gave up")) else f"the solver did not converge: {status}"
        sys.stderr.write(f"error: {reason}\n")
        return 1
    if not sol.verified:
        sys.stderr.write(f"error: {sol.verdict()}\n")
        return 3
    return 0


def _circular(r: float, inc_deg: float = 0.0, phase_deg: float = 0.0):
    i, p = math.radians(inc_deg), math.radians(phase_deg)
    pos = [r * math.cos(p), r * math.sin(p) * math.cos(i), r * math.sin(p) * math.sin(i)]
    v = r ** -0.5
    vel = [-v * math.sin(p), v * math.cos(p) * math.cos(i), v * math.cos(p) * math.sin(i)]
    return pos, vel


def _elliptic(a: float, e: float, nu_deg: float, inc_deg: float = 0.0):
    """Canonical state (mu = 1) on an orbit of semi-major axis a (AU), eccentricity e, true
    anomaly nu, inclination about the x axis, periapsis on +x."""
    nu, i = math.radians(nu_deg), math.radians(inc_deg)
    p = a * (1 - e * e)
    r = p / (1 + e * math.cos(nu))
    x, y = r * math.cos(nu), r * math.sin(nu)
    vx, vy = -math.sqrt(1 / p) * math.sin(nu), math.sqrt(1 / p) * (e + math.cos(nu))
    rot = lambda u, w: [u, w * math.cos(i), w * math.sin(i)]  # noqa: E731
    return rot(x, y), rot(vx, vy)


def point_cases() -> list[dict]:
    """Orbit problems in canonical units (AU, AU/TU, ECLIPJ2000)."""
    specs = []
    r0, v0 = _circular(1.0)
    for name, (rf, vf) in {
        "circular 1 AU -> e 0.1 a 1.2": _elliptic(1.2, 0.1, 200.0),
        "circular 1 AU -> e 0.3 a 1.5": _elliptic(1.5, 0.3, 120.0),
        "circular 1 AU -> inclined 5 deg": _circular(1.0, 5.0, 180.0),
        "circular 1 AU -> inclined 15 deg a 1.3": _circular(1.3, 15.0, 90.0),
        "spiral out 1 -> 2 AU (multi-rev)": _circular(2.0, 0.0, 30.0),
        "spiral in 1 -> 0.5 AU (multi-rev)": _circular(0.5, 0.0, 300.0),
        "spiral in 1 -> 0.3 AU": _circular(0.3, 2.0, 45.0),
    }.items():
        for ac, throttle, kind in ((1.0, "free", "esail"), (0.5, "on", "esail"), (1.0, "on", "photon")):
            specs.append((f"{name} {kind} ac={ac:g} throttle={throttle}", r0, v0, rf, vf,
                          {"ac_mm_s2": ac, "throttle": throttle, "sail": kind}, "solve"))
    # Inputs that have no answer to give, or none worth giving: each must be refused (exit 2)
    # with a reason, or (hyperbolic but feasible) solved.
    rf, vf = _circular(1.5, 0.0, 150.0)
    specs += [
        ("degenerate rf == r0, vf == v0", r0, v0, r0, v0, {}, "refuse"),
        ("hyperbolic v0 (2x escape)", r0, [0.0, 2.0 * math.sqrt(2.0), 0.0], rf, vf, {}, "either"),
        ("hyperbolic vf (2x escape)", r0, v0, rf, [0.0, -2.0 * math.sqrt(2.0 / 1.5), 0.0], {}, "either"),
        ("mildly hyperbolic v0 (1.05x escape)", r0, [0.0, 1.05 * math.sqrt(2.0), 0.0], rf, vf, {}, "either"),
        ("radial plunge vf (through the Sun)", r0, v0, [1.5, 0.0, 0.0], [-3.0, 0.0, 0.0], {}, "either"),
    ]
    cases = []
    for name, r0_, v0_, rf_, vf_, sail, expect in specs:
        problem = {"kind": "point_to_point", "name": name, "r0": r0_, "v0": v0_, "rf": rf_, "vf": vf_,
                   "max_days": 3000, **sail}
        cases.append({"name": "p2p " + name, "problem": problem, "expect": expect})
    return cases


def classify(rc: int, stdout: str, stderr: str) -> tuple[str, str]:
    last = (stderr.strip().splitlines() or [""])[-1]
    if "Traceback (most recent call last)" in stderr:
        return "crash", last
    if rc == 0:
        return "verified", ""
    if rc == 2:
        return "refused", last
    if rc == 1:
        return ("gave-up" if "gave up" in stderr else "not-converged"), last
    if rc == 3:
        return "unverified", last
    return "crash", f"exit {rc}: {last}"


BOUND_REPORT = "no feasible rendezvous found within the flight-time bound"


def is_correct(expect: str, cls: str, message: str) -> bool:
    """A case's outcome against what it should give: ``solve`` verified, ``refuse`` refused,
    ``either`` one of the two, ``bound`` (BEYOND_BOUND) refused, verified, or reported as
    beyond the flight-time bound (exit 1 with that reason, also as a time budget's best attempt)."""
    if expect == "bound":
        return cls in ("verified", "refused") or (cls in ("not-converged", "gave-up") and BOUND_REPORT in message)
    return (cls == "verified" and expect in ("solve", "either")) or (cls == "refused" and expect in ("refuse", "either"))


def run_case(case: dict, max_time: float, workdir: str, via: str = "cli") -> dict:
    args = list(case.get("args", []))
    if "problem" in case:
        path = Path(workdir) / (str(abs(hash(case["name"]))) + ".json")
        path.write_text(json.dumps(case["problem"]))
        args = ["transfer", "--problem", str(path)]
    cmd = [*ESAIL, *args, "--json", "--no-plots", "--quiet"]
    if max_time is not None:
        cmd += ["--max-time", f"{max_time:g}"]
    max_time = DEFAULT_MAX_TIME_S if max_time is None else max_time
    if via == "api" and "api" in case:
        cmd = [sys.executable, str(Path(__file__).resolve()), "--run-api", json.dumps(case["api"]),
               "--max-time", f"{max_time:g}"]
    load = round(os.getloadavg()[0], 2)
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=max_time + 60,
                              env={**os.environ, "PYTHONUNBUFFERED": "1"})
        wall = time.perf_counter() - t0
        cls, message = classify(proc.returncode, proc.stdout, proc.stderr)
        tf, stages = None, None
        try:
            out = json.loads(proc.stdout)
            tf, stages = out.get("tf_days"), _stages(out)
        except (json.JSONDecodeError, AttributeError):
            pass
    except subprocess.TimeoutExpired:
        wall, cls, message, tf, stages = (time.perf_counter() - t0, "timeout",
                                          f"killed after {max_time + 60:g} s", None, None)
    expect = case["expect"]
    correct = is_correct(expect, cls, message)
    return {"name": case["name"], "class": cls, "message": message[:300], "wall_s": wall,
            "tf_days": tf, "expect": expect, "correct": int(correct),
            "command": " ".join(cmd[3:]) if cmd[:3] == ESAIL else "api " + " ".join(cmd[3:]),
            "stages": json.dumps({**(stages or {}), "load": load})}


def _stages(out: dict) -> dict:
    """What a case's answer says about where its time went: the solve's IPOPT iterations and the
    hybrid's Bezier stage (wall time, iterations, candidates), for finding what the load moves."""
    info = out.get("info") or {}
    bez = info.get("bezier") or {}
    return {"iterations": out.get("iterations"), "wall_time_s": info.get("wall_time_s"),
            "bezier_wall_s": bez.get("wall_time_s"), "bezier_iterations": bez.get("iterations"),
            "bezier_candidates": len(bez.get("candidates") or []) or None,
            # (each direct stage from the shapes: kind, revolutions, iterations, wall s,
            # verified, flight time d, kept, revolutions flown)
            "direct_stages": [[d.get("stage"), d.get("revs"), d.get("iterations"),
                               round(d.get("wall_time_s") or 0.0, 2), d.get("verified"),
                               d.get("tf_days") and round(d["tf_days"], 2), d.get("kept"),
                               d.get("revs_flown")]
                              for d in bez.get("direct_stages") or []] or None}


def open_store(path: Path, fresh: bool) -> sqlite3.Connection:
    path.parent.mkdir(parents=True, exist_ok=True)
    if fresh and path.exists():
        path.unlink()
    db = sqlite3.connect(path, check_same_thread=False)
    db.execute("CREATE TABLE IF NOT EXISTS results (name TEXT PRIMARY KEY, class TEXT, message TEXT, "
               "wall_s REAL, tf_days REAL, expect TEXT, correct INTEGER, command TEXT, stages TEXT)")
    if "stages" not in {row[1] for row in db.execute("PRAGMA table_info(results)")}:
        db.execute("ALTER TABLE results ADD COLUMN stages TEXT")  # (a store from before the column)
    return db


def class_counts(classes) -> str:
    """"verified 12, gave-up 1, ...": how many cases of each class (sorted by name)."""
    return ", ".join(f"{k} {v}" for k, v in sorted(collections.Counter(classes).items()))


def wall_summary(walls) -> str:
    """p50, p95 (nearest rank) and max of wall times (s), for the report and the A/B alike."""
    walls = sorted(walls)
    p95 = walls[min(len(walls) - 1, int(math.ceil(0.95 * len(walls))) - 1)]
    return f"p50 {statistics.median(walls):.1f}, p95 {p95:.1f}, max {walls[-1]:.1f}"


def report(rows: list[dict]) -> None:
    print(f"\n{len(rows)} cases: " + class_counts(r["class"] for r in rows))
    should_solve = [r for r in rows if r["expect"] == "solve" and r["class"] != "refused"]
    refused = [r for r in rows if r["expect"] == "solve" and r["class"] == "refused"]
    ok = sum(r["class"] == "verified" for r in should_solve)
    if should_solve:
        print(f"verified: {ok} of {len(should_solve)} posed cases ({100.0 * ok / len(should_solve):.1f} %); "
              f"{len(refused)} refused as unsolvable with a reason")
    special = [r for r in rows if r["expect"] not in ("solve", "bound")]
    if special:
        print(f"expected refusals / either: {sum(r['correct'] for r in special)} of {len(special)} handled")
    beyond = [r for r in rows if r["expect"] == "bound"]
    if beyond:
        print(f"beyond the flight-time bound (BEYOND_BOUND): {sum(r['correct'] for r in beyond)} of "
              f"{len(beyond)} refused or reported as such")
    if rows:
        print(f"wall time per case (s): {wall_summary(r['wall_s'] for r in rows)}")
    bad = [r for r in rows if not r["correct"]]
    if bad:
        print("\nnot verified / not as expected:")
        for r in sorted(bad, key=lambda r: (r["class"], r["name"])):
            print(f"  {r['class']:<13} {r['wall_s']:6.1f} s  {r['name']}: {r['message']}")


# Legs that do not leave Earth (issue 12: "build the grid broadly"): the return legs of sample
# returns and tours, and transfers between two other bodies. Mars -> Earth 2030-08-18 (E-sail
# 1 mm/s^2, measured 2026-12-22): no Bezier shape feasible, the hybrid took 62 s to 1051.99 d
# where the direct method alone verified 816.77 d in 14 s.
LEG_PAIRS = [("mars", "earth"), ("venus", "earth"), ("mercury", "earth"), ("didymos", "earth"),
             ("dionysus", "earth"), ("ceres", "earth"), ("psyche", "earth"), ("mars", "venus"),
             ("venus", "mars"), ("ceres", "vesta"), ("vesta", "ceres"), ("mars", "jupiter")]


def compare(store_a: Path, store_b: Path) -> None:
    """An A/B of two stores (two codes run on the same cases): each one's classes and times
    over the cases both hold, the cases whose class changed, the flight times that moved by
    more than 0.1 % where both verified, and the median ratio of their wall times."""
    def load(path):
        if not path.exists():
            sys.exit(f"error: --store/--compare {path}: no such store")
        db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        return {n: (c, w, tf) for n, c, w, tf in db.execute("SELECT name, class, wall_s, tf_days FROM results")}

    a, b = load(store_a), load(store_b)
    common = sorted(set(a) & set(b))
    print(f"{len(common)} cases in both ({store_a.name}: A, {store_b.name}: B)")
    if not common:
        return
    for label, rows in (("A", a), ("B", b)):
        wall = [rows[n][1] for n in common]
        print(f"{label}: {class_counts(rows[n][0] for n in common)}; wall {wall_summary(wall)}, "
              f"sum {sum(wall):.0f} s, over 30 s {sum(w > 30 for w in wall)}")
    print("class changed:")
    for n in common:
        if a[n][0] != b[n][0]:
            print(f"  {n}: {a[n][0]} {a[n][1]:.0f} s -> {b[n][0]} {b[n][1]:.0f} s")
    both = [n for n in common if a[n][0] == b[n][0] == "verified" and a[n][2] and b[n][2]]
    moved = [n for n in both if abs(b[n][2] - a[n][2]) > 1e-3 * a[n][2]]
    print(f"flight time moved by more than 0.1 % ({sum(b[n][2] < a[n][2] for n in moved)} shorter, "
          f"{sum(b[n][2] > a[n][2] for n in moved)} longer):")
    for n in moved:
        print(f"  {n}: {a[n][2]:.2f} -> {b[n][2]:.2f} d ({a[n][1]:.0f} -> {b[n][1]:.0f} s)")
    if both:
        print(f"wall B / A where both verified: median {statistics.median(b[n][1] / a[n][1] for n in both):.2f} "
              f"({len(both)} cases)")


def leg_cases(seed: int | None = None) -> list[dict]:
    """``leg`` family: each pair at two departure years of the grid's, a rotating sail, 24 in all."""
    years = dates(12, None if seed is None else random.Random(seed + 17))
    cases = []
    for i, (origin, target) in enumerate(LEG_PAIRS):
        for j in (1, 4):
            date = years[(i + j) % len(years)]
            variant = BOUNDARY_VARIANTS[(i + j // 4) % len(BOUNDARY_VARIANTS)]
            cases.append(_case("leg", origin, target, date, variant))
    return cases


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--step-months", type=int, default=6)
    ap.add_argument("--max-time", type=float, default=None,
                    help="each case's --max-time, s (default: esail's own, as a user runs it)")
    ap.add_argument("--limit", type=int, default=None, help="run only the first N cases (after --only)")
    ap.add_argument("--only", default=None,
                    help="run only cases whose name contains this (or one of A|B|...: 'flyby |orbit ')")
    ap.add_argument("--seed", type=int, default=None,
                    help="held-out grid: each departure moved to a random day within its step")
    ap.add_argument("--store", default=None, help="default bench/out/grid.sqlite (grid-seedS.sqlite with --seed)")
    ap.add_argument("--fresh", action="store_true", help="forget stored results")
    ap.add_argument("--report", action="store_true", help="print the stored results only")
    ap.add_argument("--compare", default=None, metavar="OTHER_STORE",
                    help="print the cases of --store and OTHER_STORE side by side (an A/B) and exit")
    ap.add_argument("--via", choices=("cli", "api"), default="cli",
                    help="run the mission-kind cases through the CLI (default) or the Python API")
    ap.add_argument("--run-api", default=None, help=argparse.SUPPRESS)  # one case (--via api's child)
    args = ap.parse_args()
    if args.run_api is not None:
        sys.exit(run_api(args.run_api, DEFAULT_MAX_TIME_S if args.max_time is None else args.max_time))

    if args.store is None:
        args.store = str(HERE / "out" / ("grid.sqlite" if args.seed is None else f"grid-seed{args.seed}.sqlite"))
    if args.compare is not None:
        compare(Path(args.store), Path(args.compare))
        return
    cases = (rendezvous_cases(args.step_months, args.seed) + point_cases() + boundary_cases(args.seed)
             + leg_cases(args.seed))
    # A fixed shuffle: a run stopped part-way (or --limit) still samples every target and kind.
    random.Random(0).shuffle(cases)
    if args.only:
        cases = [c for c in cases if any(part in c["name"] for part in args.only.split("|"))]
    if args.limit:
        cases = cases[: args.limit]
    db = open_store(Path(args.store), args.fresh)
    done = {row[0] for row in db.execute("SELECT name FROM results")}
    names = {c["name"] for c in cases}
    todo = [c for c in cases if c["name"] not in done]
    print(f"{len(cases)} cases, {len(cases) - len(todo)} stored, {len(todo)} to run on {args.workers} workers "
          f"(load {os.getloadavg()[0]:.2f})", flush=True)
    t0 = time.perf_counter()
    if not args.report and todo:
        with tempfile.TemporaryDirectory() as workdir, ThreadPoolExecutor(args.workers) as pool:
            futures = [pool.submit(run_case, c, args.max_time, workdir, args.via) for c in todo]
            for n, fut in enumerate(as_completed(futures), 1):
                r = fut.result()
                db.execute("INSERT OR REPLACE INTO results VALUES (?,?,?,?,?,?,?,?,?)",
                           tuple(r[k] for k in ("name", "class", "message", "wall_s", "tf_days", "expect",
                                                "correct", "command", "stages")))
                db.commit()
                elapsed = time.perf_counter() - t0
                eta = elapsed / n * (len(todo) - n)
                print(f"[{n}/{len(todo)} {elapsed:5.0f} s, ETA {eta:5.0f} s] {r['class']:<13} {r['wall_s']:6.1f} s  "
                      f"{r['name']}" + (f": {r['message'][:120]}" if r["class"] != "verified" else ""), flush=True)
    cols = ("name", "class", "message", "wall_s", "tf_days", "expect", "correct", "command")
    rows = [dict(zip(cols, row)) for row in db.execute(f"SELECT {', '.join(cols)} FROM results")]
    # Judged by today's expectations (a store written before BEYOND_BOUND holds "solve").
    expects = {c["name"]: c["expect"] for c in cases}
    rows = [{**r, "expect": expects[r["name"]],
             "correct": int(is_correct(expects[r["name"]], r["class"], r["message"] or ""))}
            for r in rows if r["name"] in names]
    report(rows)


if __name__ == "__main__":
    main()
