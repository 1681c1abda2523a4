"""Benchmark: multi-leg missions (issue 14), E-sail 1 mm/s^2.

Prints, per case: wall time (median of --repeat runs), the chained legs' total (each leg
flown alone, one after another), the joint NLP's total and iterations, whether the answer
verified, the worst leg miss, and each event (stay, flyby excess, gravity-assist turn against
its limit). For the gravity-assist case also the direct transfer (the same arrival kind at
the same departure) to compare. The machine's load average is printed: quote medians with it.

    .venv/bin/python bench/missions.py [--repeat 3] [--cases sample-return,tour3,...]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import esail
from esail.mission import Mission, Stop, solve_mission

SAIL = esail.ESail(ac_mm_s2=1.0)

CASES = {
    # Earth -> Didymos, stay 30 to 200 days, back to an Earth rendezvous.
    "sample-return": lambda: Mission(stops=[Stop("didymos", stay_min_days=30, stay_max_days=200), Stop("earth")],
                                     depart="2029-01-01", sail=SAIL),
    # Three near-Earth asteroids, 20-day stays at the first two.
    "tour3": lambda: Mission(stops=[Stop("didymos", stay_min_days=20), Stop("ryugu", stay_min_days=20),
                                    Stop("itokawa")], depart="2029-01-01", sail=SAIL),
    # Two flybys, then a rendezvous.
    "flyby3": lambda: Mission(stops=[Stop("didymos", event="flyby"), Stop("dionysus", event="flyby"),
                                     Stop("ryugu")], depart="2029-01-01", sail=SAIL),
    # Mars gravity assist on the way to a Jupiter flyby.
    "mars-ga": lambda: Mission(stops=[Stop("mars", event="gravity-assist"), Stop("jupiter", event="flyby")],
                               depart="2030-06-01", sail=SAIL),
}
GRID_TARGETS = ("didymos", "ryugu", "itokawa", "bennu", "apophis", "eros")
GRID_DATES = ("2028-06-01", "2030-01-01")


def grid():
    """A broad set the examples do not cover: sample returns to six NEAs on two dates, flyby
    pairs, a free departure window, an 'arrival' objective, a launch excess, gravity assists."""
    out = {}
    for target in GRID_TARGETS:
        for date in GRID_DATES:
            out[f"return-{target}-{date[:4]}"] = (lambda t=target, d=date: Mission(
                stops=[Stop(t, stay_min_days=30, stay_max_days=200), Stop("earth", event="flyby")],
                depart=d, sail=SAIL))
    pairs = (("didymos", "ryugu"), ("bennu", "itokawa"), ("eros", "apophis"))
    for a, b in pairs:
        out[f"flyby-{a}-{b}"] = lambda a=a, b=b: Mission(stops=[Stop(a, event="flyby"), Stop(b)],
                                                         depart="2029-06-01", sail=SAIL)
    out["window-didymos-ryugu"] = lambda: Mission(stops=[Stop("didymos", stay_min_days=10), Stop("ryugu")],
                                                  depart="2029-03-01", depart_between=("2029-01-01", "2029-06-01"),
                                                  sail=SAIL)
    out["arrival-objective"] = lambda: Mission(stops=[Stop("bennu", stay_min_days=10), Stop("earth")],
                                               depart="2029-01-01", objective="arrival", sail=SAIL)
    out["c3-return"] = lambda: Mission(stops=[Stop("apophis", stay_min_days=30), Stop("earth", event="flyby")],
                                       depart="2029-01-01", c3_km2_s2=9.0, sail=SAIL)
    out["photon-return"] = lambda: Mission(stops=[Stop("didymos", stay_min_days=30), Stop("earth")],
                                           depart="2029-01-01", sail=esail.PhotonSail(ac_mm_s2=1.0))
    out["venus-ga-mercury"] = lambda: Mission(stops=[Stop("venus", event="gravity-assist"), Stop("mercury", event="flyby")],
                                              depart="2029-06-01", sail=SAIL)
    out["earth-ga-jupiter"] = lambda: Mission(stops=[Stop("mars", event="flyby"), Stop("earth", event="gravity-assist"),
                                                     Stop("jupiter", event="flyby")], depart="2029-06-01", sail=SAIL)
    return out


def grid_more():
    """A second grid: longer tours, binding stay limits, bounded entry speeds, orbit arrivals,
    distance limits, windows with assists, photon-sail flybys."""
    photon = esail.PhotonSail(ac_mm_s2=1.0)
    return {
        "tour4-rendezvous": lambda: Mission(stops=[Stop("apophis", stay_min_days=10), Stop("bennu", stay_min_days=10),
                                                   Stop("ryugu", stay_min_days=10), Stop("itokawa")],
                                            depart="2029-03-01", sail=SAIL),
        "tour4-flyby": lambda: Mission(stops=[Stop("kamo'oalewa", event="flyby"), Stop("apollo", event="flyby"),
                                              Stop("bennu", event="flyby"), Stop("itokawa")],
                                       depart="2029-03-01", sail=SAIL),
        "stay-max-binding": lambda: Mission(stops=[Stop("ryugu", stay_min_days=5, stay_max_days=15), Stop("earth")],
                                            depart="2030-01-01", sail=SAIL),
        "entry-bound": lambda: Mission(stops=[Stop("bennu", stay_min_days=30), Stop("earth", event="flyby", vinf_max_km_s=5.0)],
                                       depart="2029-06-01", sail=SAIL),
        "orbit-after-assist": lambda: Mission(stops=[Stop("mars", event="gravity-assist"), Stop("ceres", event="orbit")],
                                              depart="2029-09-01", sail=SAIL),
        "rmax-tour": lambda: Mission(stops=[Stop("didymos", event="flyby"), Stop("apophis")], depart="2029-06-01",
                                     sail=SAIL, r_max_au=1.8),
        "window-assist": lambda: Mission(stops=[Stop("venus", event="gravity-assist"), Stop("mercury")],
                                         depart="2029-06-01", depart_between=("2029-03-01", "2029-09-01"), sail=SAIL),
        "photon-flyby-pair": lambda: Mission(stops=[Stop("bennu", event="flyby"), Stop("ryugu")], depart="2029-06-01",
                                             sail=photon),
        "ac-0.5-return": lambda: Mission(stops=[Stop("apophis", stay_min_days=30), Stop("earth", event="flyby")],
                                         depart="2029-01-01", sail=esail.ESail(ac_mm_s2=0.5)),
        "ac-2-tour": lambda: Mission(stops=[Stop("eros", stay_min_days=20), Stop("didymos", stay_min_days=20), Stop("earth")],
                                     depart="2030-06-01", sail=esail.ESail(ac_mm_s2=2.0)),
        "max-days-tight": lambda: Mission(stops=[Stop("bennu", stay_min_days=30), Stop("earth")], depart="2029-01-01",
                                          max_days=900, sail=SAIL),
    }


DIRECT = {"mars-ga": lambda: esail.Rendezvous("jupiter", depart="2030-06-01", sail=SAIL, arrive="flyby")}


def one(name: str):
    t0 = time.perf_counter()
    try:
        sol = solve_mission(CASES[name](), max_time_s=600)
    except esail.EsailError as exc:
        return exc, time.perf_counter() - t0
    return sol, time.perf_counter() - t0


def describe(sol) -> str:
    if isinstance(sol, Exception):
        return f"refused: {sol}"
    if not sol.legs:
        return f"no legs: {sol.solver_status}"
    joint = sol.info.get("joint") or {}
    chained = sol.info.get("chained") or {}
    misses = [v.get("position_miss_km") for v in (sol.verification or {}).get("legs", [])]
    events = "; ".join(
        f"{e['body']} {e['kind']}"
        + (f" stay {e['stay_days']:.1f} d" if "stay_days" in e else "")
        + (f" vinf {e['vinf_km_s']:.2f} km/s" if "vinf_km_s" in e else "")
        + (f" turn {e['turn_deg']:.2f} of {e['turn_max_deg']:.2f} deg, vinf {e['vinf_in_km_s']:.2f} km/s"
           if "turn_deg" in e else "")
        for e in sol.events)
    return (f"{sol.total_days:9.2f} d  chained {chained.get('total_days') or float('nan'):9.2f} d  "
            f"joint {joint.get('iterations', '-')} it {joint.get('status', '-')}  kept: {sol.info.get('method')}  "
            f"{'VERIFIED' if sol.verified else 'not verified'}  worst miss {max(misses, default=float('nan')):.1f} km\n"
            f"      legs {', '.join(f'{leg.tf_days:.1f}' for leg in sol.legs)} d; {events}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--grid", action="store_true", help="the broad grid (grid()) instead of --cases")
    ap.add_argument("--grid-more", action="store_true", help="the second grid (grid_more())")
    args = ap.parse_args()
    if args.grid or args.grid_more:
        CASES.clear()
        CASES.update(grid() if args.grid else grid_more())
        args.cases = ",".join(CASES)
    print(f"load average {os.getloadavg()[0]:.2f}, {os.cpu_count()} CPUs")
    for name in args.cases.split(","):
        walls, sol = [], None
        for _ in range(args.repeat):
            sol, wall = one(name)
            walls.append(wall)
        print(f"{name:14s} {statistics.median(walls):6.1f} s  {describe(sol)}", flush=True)
        if name in DIRECT:
            t0 = time.perf_counter()
            alone = esail.solve(DIRECT[name](), max_time_s=600)
            print(f"{'  direct':14s} {time.perf_counter() - t0:6.1f} s  {alone.tf_days:9.2f} d  "
                  f"{'VERIFIED' if alone.verified else 'not verified'} (the same arrival, no assist)")


if __name__ == "__main__":
    main()
