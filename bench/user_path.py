"""Benchmark: what a user waits for on Earth -> Mars 2029-02-01 (issue 12's speed bar).

Prints the median of --repeat runs of

* in-process: ``esail.solve(Rendezvous(...), Hybrid())`` in a warm interpreter (build, solve,
  verification; the IPOPT instances are built anew each time, as in a fresh process);
* command --no-plots: ``esail transfer earth mars --depart 2029-02-01 --out DIR --no-plots``,
  a fresh process (start-up and imports included);
* command with figures: the same without --no-plots (the six PNGs);

with the flight time and IPOPT iterations of the in-process run, the command's own CPU time
(its critical path on a quiet machine, where the helper processes it forks run on another CPU;
see esail.helpers) and the load average. Not part of the test suite; on a shared machine quote
the medians with the load. ``ESAIL_HELPERS=on|off`` in the environment forces the helpers.

    .venv/bin/python bench/user_path.py [--repeat 5] [--only inproc,noplots,figures]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

COMMAND = ["transfer", "earth", "mars", "--depart", "2029-02-01", "-q"]


def in_process(repeat: int) -> tuple[list[float], object]:
    import esail
    from esail.methods import direct

    problem = esail.Rendezvous("mars", depart="2029-02-01", sail=esail.ESail(1.0))
    esail.solve(problem, esail.Hybrid())  # imports and first-call set-up out of the timing
    walls, sol = [], None
    for _ in range(repeat):
        direct._SOLVERS.clear()
        t0 = time.perf_counter()
        problem = esail.Rendezvous("mars", depart="2029-02-01", sail=esail.ESail(1.0))
        sol = esail.solve(problem, esail.Hybrid())
        walls.append(time.perf_counter() - t0)
    return walls, sol


# ``python -m esail`` that also reports its own CPU time (all its threads, not the helper
# processes it forks) on exit: on a quiet machine the helpers run on the other CPU, so the
# command's own CPU time is its critical path, which a loaded machine's wall time hides.
_WRAPPER = ("import atexit, runpy, sys, time\n"
            "atexit.register(lambda: sys.stderr.write('\\nBENCH_CPU %.6f\\n' % time.process_time()))\n"
            "sys.argv = ['esail', *sys.argv[1:]]\n"
            "runpy.run_module('esail', run_name='__main__', alter_sys=True)\n")


def command(repeat: int, extra: list[str]) -> tuple[list[float], list[float]]:
    walls, cpus = [], []
    with tempfile.TemporaryDirectory(prefix="esail-bench-") as tmp:
        for i in range(repeat):
            out = os.path.join(tmp, f"run{i}")
            t0 = time.perf_counter()
            proc = subprocess.run([sys.executable, "-c", _WRAPPER, *COMMAND, "--out", out, *extra],
                                  capture_output=True, text=True)
            walls.append(time.perf_counter() - t0)
            if proc.returncode != 0:
                raise SystemExit(f"esail exited {proc.returncode}: {proc.stderr.strip()[-500:]}")
            cpus.append(float(proc.stderr.rsplit("BENCH_CPU", 1)[1].split()[0]))
    return walls, cpus


def show(label: str, walls: list[float], note: str = "") -> None:
    print(f"{label:22} median {statistics.median(walls):6.3f} s  "
          f"(min {min(walls):.3f}, max {max(walls):.3f}, {len(walls)} runs){note}", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--only", default="inproc,noplots,figures")
    args = ap.parse_args()
    parts = args.only.split(",")
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} on {os.cpu_count()} cores")
    if "inproc" in parts:
        walls, sol = in_process(args.repeat)
        b = sol.info.get("bezier") or {}
        show("in-process", walls, f"  {sol.tf_days:.2f} d, {'verified' if sol.verified else 'NOT verified'}, "
                                  f"Bezier {b.get('iterations')} + direct {sol.iterations} iterations")
    for part, label, extra in (("noplots", "command --no-plots", ["--no-plots"]),
                               ("figures", "command with figures", [])):
        if part in parts:
            walls, cpus = command(args.repeat, extra)
            show(label, walls, f"; its own CPU median {statistics.median(cpus):.3f} s")
    print(f"load average after {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
