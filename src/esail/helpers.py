"""Helper processes the command line forks before a solve, so that imports the solve does not
need (SciPy's integrators for the verification, matplotlib for the figures) run on another CPU
meanwhile (:func:`esail.verify.start_worker`, :func:`esail.plots.render.start`).

Why processes: CasADi takes the GIL back at every IPOPT iteration, so a thread importing
beside a solve slows it instead (Earth -> Mars' direct stage: 0.50 s alone, 1.23 s beside a
busy Python thread). Why only with a spare CPU: a forked helper shares its parent's CPU
share, so on a saturated machine it only adds work (fork, copy-on-write pages): Earth -> Mars
in-process on a 2-core machine at load 4, 1.9-2.5 s with the helper against 1.2-2.0 s
without. ``ESAIL_HELPERS`` overrides: ``on`` (always, where ``fork`` exists), ``off`` (never),
``auto`` (the default: when a CPU is idle now, :func:`spare_cpus`). The results are the same
either way: the same functions run on the same inputs.
"""

from __future__ import annotations

import os
import time

MODES = ("auto", "on", "off")

SPARE_CPU = 0.5
"""Idle CPUs (:func:`spare_cpus`) from which a helper is forked in ``auto`` mode."""

SAMPLE_S = 0.05
"""The shortest interval :func:`spare_cpus` measures over (it sleeps to make one up)."""

RECENT_S = 5.0
"""How long the interval since this module's import stays the measure: a command decides
within its start-up; a notebook, minutes later, gets a fresh SAMPLE_S sample."""


def _cpu_jiffies() -> tuple[float, int, int, float] | None:
    """(monotonic time, idle and iowait jiffies, all jiffies, this process's CPU time) summed
    over the CPUs, from Linux's ``/proc/stat``; None where there is none."""
    try:
        with open("/proc/stat", "rb") as stat:
            fields = stat.readline().split()
        if fields[0] != b"cpu":
            return None
        ticks = [int(v) for v in fields[1:9]]  # user nice system idle iowait irq softirq steal
    except (OSError, IndexError, ValueError):
        return None
    return time.monotonic(), ticks[3] + ticks[4], sum(ticks), time.process_time()


_AT_IMPORT = _cpu_jiffies()


def spare_cpus() -> float | None:
    """How many CPUs were left over, on average, beside this process running on one: the idle
    CPUs plus this process's own use, minus one, since this module was imported (a command's
    own start-up, when that was under RECENT_S ago and at least SAMPLE_S long), else over a
    fresh SAMPLE_S sample (asleep: its CPU counted idle); None without ``/proc/stat``.

    Why not the load average: it is a one-minute mean, so the user's own previous command
    keeps it near one CPU for a minute after it ended, and a command run right after another
    found no CPU free and ran without helpers (Earth -> Mars 2029-02-01 with figures, 2-core
    machine, idle but for the benchmark at load 1.3: 5.95 s without them, 3.47 s with;
    ``bench/user_path.py``, 2026-12-25)."""
    start = _AT_IMPORT
    now = _cpu_jiffies()
    if start is None or now is None:
        return None
    if now[0] - start[0] > RECENT_S or now[0] - start[0] < SAMPLE_S:
        start = now
        time.sleep(SAMPLE_S)
        now = _cpu_jiffies()
    if now is None or now[2] <= start[2]:
        return None
    idle = (os.cpu_count() or 1) * (now[1] - start[1]) / (now[2] - start[2])
    own = (now[3] - start[3]) / max(now[0] - start[0], 1e-9)
    return idle + own - 1.0


def mode() -> str:
    """``ESAIL_HELPERS``, or "auto" when unset or not one of ``MODES``."""
    value = os.environ.get("ESAIL_HELPERS", "auto").strip().lower()
    return value if value in MODES else "auto"


def allowed(force: bool = False) -> bool:
    """Whether to fork helpers now: ``fork`` exists, two CPUs or more, and (unless ``force``
    or ``ESAIL_HELPERS=on``) a CPU idle (:func:`spare_cpus`; where it cannot tell, the
    1-minute load average leaving one free); never with ``off``."""
    import multiprocessing

    m = mode()
    cpus = os.cpu_count() or 1
    if m == "off" or cpus < 2 or "fork" not in multiprocessing.get_all_start_methods():
        return False
    if force or m == "on":
        return True
    spare = spare_cpus()
    if spare is not None:
        return spare >= SPARE_CPU
    try:
        return os.getloadavg()[0] <= cpus - 1
    except OSError:  # no load average on this platform
        return False


def fork_pool(workers: int, initializer):
    """A ``ProcessPoolExecutor`` of ``workers`` forked processes, started now (with fork they
    all start on the first task), each running ``initializer`` first."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"),
                               initializer=initializer)
    pool.submit(int)
    return pool


def end_pool(executor, kill: bool = False) -> None:
    """End a pool from :func:`fork_pool`: let running tasks finish (idle workers end at once),
    or with ``kill`` (Ctrl-C, an error) terminate the workers now. A helper ignores SIGINT and
    a re-integration can run for seconds, so waiting would hold up Ctrl-C (measured: a 20 s
    task kept the interrupted command alive 19 s)."""
    if not kill:
        executor.shutdown(wait=True, cancel_futures=True)
        return
    terminate = getattr(executor, "terminate_workers", None)  # Python 3.14+
    if terminate is not None:
        terminate()
        return
    for process in list((getattr(executor, "_processes", None) or {}).values()):
        process.terminate()
    executor.shutdown(wait=True, cancel_futures=True)


def ignore_sigint() -> None:
    """In a helper: Ctrl-C is the parent's to handle (it ends the helpers)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
