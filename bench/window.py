"""Benchmark: an Earth -> Mars launch window with the default method, on 1 and 2 workers.

Prints, per worker count: wall time, CPU time of the process tree (the Dask workers included)
and of this process alone, cases per second, verified/failed counts, the number of
dates the repair pass re-solved, and the best date and flight time. Not part of the test
suite. The figures depend on the machine's load: the script prints the load average too.

    .venv/bin/python bench/window.py [--from 2028-01-01] [--to 2030-12-31] [--step 5] [--workers 1,2]
                                        [--method hybrid|direct|bezier] [--chain N]
"""

from __future__ import annotations

import argparse
import os
import time

from esail.cli.sweeping import template
from esail.sweeps.cases import date_grid
from esail.sweeps.runner import open_executor
from esail.sweeps.store import Store
from esail.sweeps.window import window


def tree_cpu_s() -> float:
    """CPU seconds (user + system) of this process and every live descendant (the Dask
    workers), from /proc: unlike wall time it barely moves with the machine's load. Linux only;
    NaN elsewhere."""
    try:
        tick = os.sysconf("SC_CLK_TCK")
        stats = {}
        for entry in os.listdir("/proc"):
            if entry.isdigit():
                try:
                    with open(f"/proc/{entry}/stat") as fh:
                        fields = fh.read().rsplit(")", 1)[1].split()
                except OSError:
                    continue
                stats[int(entry)] = (int(fields[1]), (int(fields[11]) + int(fields[12])) / tick)
    except (OSError, ValueError):
        return float("nan")
    mine, frontier = {os.getpid()}, [os.getpid()]
    while frontier:
        parent = frontier.pop()
        for pid, (ppid, _) in stats.items():
            if ppid == parent and pid not in mine:
                mine.add(pid)
                frontier.append(pid)
    return sum(stats[pid][1] for pid in mine if pid in stats)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--from", dest="start", default="2028-01-01")
    ap.add_argument("--to", dest="stop", default="2030-12-31")
    ap.add_argument("--step", type=float, default=5.0)
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("--refine", type=int, default=3)
    ap.add_argument("--method", default="hybrid", choices=["hybrid", "direct", "bezier"],
                    help="as esail window --method (default: its default, hybrid)")
    ap.add_argument("--chain", type=int, default=None, help="dates per chain (default: as esail window)")
    ap.add_argument("--store", default=None, help="SQLite file per run (suffix -wN); default in memory")
    args = ap.parse_args()
    dates = date_grid(args.start, args.stop, args.step)
    tmpl = template("earth", "mars", ac=1.0, method=args.method, sail="esail", throttle="free",
                    alpha_max=90.0, max_days=None, segments=None)
    print(f"Earth -> Mars, a_c 1 mm/s^2, {args.start} .. {args.stop} every {args.step:g} d: {len(dates)} dates; "
          f"{os.cpu_count()} cores, load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"{'workers':>7} {'wall [s]':>9} {'cases/s':>8} {'verified':>8} {'failed':>6} {'repaired':>8} "
          f"{'best departure':>15} {'tf [d]':>8}  load after")
    for n in (int(w) for w in args.workers.split(",")):
        counts = {"result": 0, "failed": 0, "repair": 0}

        def event(kind, row):
            if kind == "result":
                counts["result"] += 1
                counts["failed"] += row["status"] != "verified"
                counts["repair"] += row.get("kind") == "repair"

        t0 = time.perf_counter()
        path = ":memory:" if args.store is None else f"{args.store}-w{n}.sqlite"
        with Store(path) as store, open_executor(workers=n) as ex:
            cpu0, main0 = tree_cpu_s(), time.process_time()
            res = window(tmpl, dates, store, ex, step_days=args.step, refine_count=args.refine,
                         chain_length=args.chain, on_event=event)
            cpu = tree_cpu_s() - cpu0  # before the workers exit
            main = time.process_time() - main0  # this process: scheduler, store (and, serially, the solves)
        wall = time.perf_counter() - t0
        grid = res["grid"]
        per_case = sum(r["wall_time_s"] or 0.0 for r in grid) / max(len(grid), 1)
        ok = sum(r["status"] == "verified" for r in grid)
        best = res["best"] or {}
        print(f"{n:7d} {wall:9.1f} {counts['result'] / wall:8.2f} {ok:8d} {len(grid) - ok:6d} "
              f"{counts['repair']:8d} {str(best.get('departure_tdb'))[:16]:>15} "
              f"{best.get('tf_days', float('nan')):8.2f}  {' '.join(f'{x:.2f}' for x in os.getloadavg())}"
              f"  (mean {per_case:.1f} s per grid case on its worker; CPU {cpu:.0f} s in all, "
              f"{main:.1f} s in this process)",
              flush=True)
        for note in res["notes"]:
            print(f"        note: {note}")


if __name__ == "__main__":
    main()
