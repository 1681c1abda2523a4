"""Benchmark: a tour search of 3 visits over the bundled catalogue (issue 14's check: at most
10 minutes on 2 cores). Earth departure 2029-01-01 .. 2029-12-31, ESail 1 mm/s^2, rendezvous
with a 30-day stay at each intermediate asteroid.

    PYTHONPATH=src .venv/bin/python bench/tour_search.py [--workers 2] [--finalists 6] [--store PATH]

Prints the wall time, the number of leg estimates and of mission solves, and the ranked
finalists (sequence, total days, verified). Without --store the store is a fresh temporary
file (so the missions are solved, not read back)."""

from __future__ import annotations

import argparse
import os
import tempfile
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--finalists", type=int, default=6)
    ap.add_argument("--screen", type=int, default=None)
    ap.add_argument("--beam", type=int, default=200)
    ap.add_argument("--visits", type=int, default=3)
    ap.add_argument("--stay-min-days", type=float, default=30.0)
    ap.add_argument("--store", default=None)
    args = ap.parse_args()

    from esail.sail import ESail
    from esail.tour import search_tours

    store = args.store or os.path.join(tempfile.mkdtemp(prefix="esail-tour-"), "tours.sqlite")
    load = os.getloadavg()
    t0 = time.perf_counter()
    found = search_tours("bundled", start_between=("2029-01-01", "2029-12-31"), visits=args.visits,
                         sail=ESail(ac_mm_s2=1.0), stay_min_days=args.stay_min_days, beam=args.beam,
                         finalists=args.finalists, screen=args.screen, store=store, workers=args.workers,
                         on_level=lambda k, kept, n: print(f"  visit {k}: {kept} partial tours kept, "
                                                           f"{n} leg estimates so far ({time.perf_counter() - t0:.1f} s)", flush=True),
                         on_event=lambda kind, row: kind == "result" and print(
                             f"  solved {row['target']}: {row['status']}, "
                             f"{row.get('tf_days') or float('nan'):.1f} d, {row.get('wall_time_s', 0):.0f} s on its worker", flush=True))
    wall = time.perf_counter() - t0
    c = found.counts
    print(f"\n{args.visits} visits over the bundled catalogue ({found.settings['bodies']} bodies), "
          f"{args.workers} workers, {os.cpu_count()} cores, load average before: "
          f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}, after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"wall {wall:.1f} s (estimate + beam {found.stage_s['estimate_and_beam']:.1f} s, "
          f"refine {found.stage_s['refine']:.1f} s); {found.estimates} leg estimates; "
          f"{c.get('finished', 0)} missions solved, {c.get('skipped', 0)} read from the store {store}")
    print(f"{'#':>2} {'sequence':<40} {'departure':<11} {'total d':>8} {'estim. d':>8}  status")
    for t in found.tours:
        total = "-" if t["total_days"] is None else f"{t['total_days']:.1f}"
        print(f"{t['rank']:>2} {' > '.join(t['sequence']):<40} {(t['departure_tdb'] or '-')[:10]:<11} "
              f"{total:>8} {t['estimate_days']:>8.0f}  {t['status']}")


if __name__ == "__main__":
    main()
