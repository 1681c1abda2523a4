"""Benchmark: the study's four reference transfers (MODEL.md section 8) with the direct method.

Prints, per case: flight time, wall time split into build and solve (median of --repeat runs),
IPOPT iterations, and the verified terminal miss. Not part of the test suite.

    .venv/bin/python bench/transfers.py [--repeat 3] [--cases mars,didymos] [--candidates N]
"""

from __future__ import annotations

import argparse
import statistics
import time

import esail

CASES = {
    "mars": ("mars", "2029-02-01"),
    "jupiter": ("jupiter", "2031-01-01"),
    "dionysus": ("dionysus", "2030-01-01"),
    "didymos": ("didymos", "2031-01-01"),
}


def run(target, date, candidates):
    t0 = time.perf_counter()
    problem = esail.Rendezvous(target, depart=date, sail=esail.ESail(1.0))
    sol = esail.solve(problem, esail.Direct(candidates=candidates))
    wall = time.perf_counter() - t0
    return sol, wall, sol.build_time_s


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cases", default="mars,didymos,dionysus,jupiter")
    ap.add_argument("--candidates", type=int, default=3)
    args = ap.parse_args()
    print(f"{'case':10} {'tf [d]':>9} {'wall [s]':>9} {'build [s]':>9} {'solve [s]':>9} "
          f"{'iter':>5} {'miss [km]':>10} {'miss [m/s]':>11}  verdict")
    for name in args.cases.split(","):
        target, date = CASES[name]
        walls, builds, solves, last = [], [], [], None
        for _ in range(args.repeat):
            sol, wall, build = run(target, date, args.candidates)
            walls.append(wall)
            builds.append(build)
            solves.append(sol.solve_time_s)
            last = sol
        v = last.verification or {}
        print(f"{name:10} {last.tf_days:9.2f} {statistics.median(walls):9.2f} "
              f"{statistics.median(builds):9.2f} {statistics.median(solves):9.2f} "
              f"{last.iterations:5d} {v.get('position_miss_km', float('nan')):10.3f} "
              f"{v.get('velocity_miss_m_s', float('nan')):11.5f}  {last.verdict()}", flush=True)


if __name__ == "__main__":
    main()
