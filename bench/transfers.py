"""Benchmark: the study's four reference transfers (MODEL.md section 8), a_c = 1 mm/s^2.

Prints, per case and method: flight time, wall time split into build and solve (median of
--repeat runs), IPOPT iterations, and the verified terminal miss; for the Bezier method also
the worst excursion of its thrust outside the attainable set; for the hybrid the Bezier
stage's share. Not part of the test suite. The machine's load average is printed: on a
shared machine, quote medians with it.

    .venv/bin/python bench/transfers.py [--repeat 3] [--cases mars,didymos] [--candidates N]
                                        [--method direct|bezier|hybrid|all] [--degree 12]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import esail

CASES = {
    "mars": ("mars", "2029-02-01"),
    "jupiter": ("jupiter", "2031-01-01"),
    "dionysus": ("dionysus", "2030-01-01"),
    "didymos": ("didymos", "2031-01-01"),
}


def make(method, candidates, degree):
    if method == "direct":
        return esail.Direct(candidates=candidates)
    if method == "bezier":
        return esail.Bezier(degree=degree)
    return esail.Hybrid(degree=degree)


def run(target, date, method, candidates, degree):
    from esail.methods import direct

    direct._SOLVERS.clear()  # every run builds its IPOPT instances, as a fresh process would
    t0, c0 = time.perf_counter(), time.process_time()
    problem = esail.Rendezvous(target, depart=date, sail=esail.ESail(1.0))
    sol = esail.solve(problem, make(method, candidates, degree))
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return sol, wall, cpu


def note(sol) -> str:
    if sol.method["name"] == "bezier":
        f = sol.info["feasibility"]
        return (f"  violation {f['max_violation']:.1e} on {f['dense_points']} points, "
                f"{f['check_points']} check points ({f.get('refinement_rounds', 0)} rounds), "
                f"kept solve {sol.info['solve_cpu_s']:.3f} CPU-s, {len(sol.info['candidates'])} candidates")
    if sol.method["name"] == "hybrid":
        b = sol.info["bezier"]
        if b is None:
            return f"  bezier skipped, warm start: {sol.info.get('warm_start')}"
        return (f"  bezier {b['tf_days']:.1f} d revs {b['revs']} {'feasible' if b['feasible'] else 'infeasible'} "
                f"{b['wall_time_s']:.1f} s ({b['solve_cpu_s']:.2f} CPU-s in IPOPT), "
                f"warm start: {sol.info.get('warm_start')}")
    return ""


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cases", default="mars,didymos,dionysus,jupiter")
    ap.add_argument("--candidates", type=int, default=3)
    ap.add_argument("--method", default="direct", choices=["direct", "bezier", "hybrid", "all"])
    ap.add_argument("--degree", type=int, default=12)
    args = ap.parse_args()
    methods = ["bezier", "hybrid", "direct"] if args.method == "all" else [args.method]
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    # cpu: this process's CPU time for the whole solve (every candidate, builds, verification);
    # unlike wall time it barely moves with the machine's load.
    print(f"{'case':10} {'method':7} {'tf [d]':>9} {'wall [s]':>9} {'cpu [s]':>8} {'build [s]':>9} {'solve [s]':>9} "
          f"{'iter':>5} {'miss [km]':>10} {'miss [m/s]':>11}  verdict")
    for name, method in ((c, m) for c in args.cases.split(",") for m in methods):
        target, date = CASES[name]
        walls, cpus, builds, solves, last = [], [], [], [], None
        for _ in range(args.repeat):
            sol, wall, cpu = run(target, date, method, args.candidates, args.degree)
            walls.append(wall)
            cpus.append(cpu)
            builds.append(sol.build_time_s)
            solves.append(sol.solve_time_s)
            last = sol
        v = last.verification or {}
        print(f"{name:10} {method:7} {last.tf_days:9.2f} {statistics.median(walls):9.2f} "
              f"{statistics.median(cpus):8.2f} "
              f"{statistics.median(builds):9.2f} {statistics.median(solves):9.2f} "
              f"{last.iterations:5d} {v.get('position_miss_km', float('nan')):10.3f} "
              f"{v.get('velocity_miss_m_s', float('nan')):11.5f}  {last.verdict()[:40]}{note(last)}",
              flush=True)


if __name__ == "__main__":
    main()
