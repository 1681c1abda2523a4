"""Helper processes the command line forks before a solve, so that imports the solve does not
need (SciPy's integrators for the verification, matplotlib for the figures) run on another CPU
meanwhile (:func:`esail.verify.start_worker`, :func:`esail.plots.render.start`).

Why processes: CasADi takes the GIL back at every IPOPT iteration, so a thread importing
beside a solve slows it instead (Earth -> Mars' direct stage: 0.50 s alone, 1.23 s beside a
busy Python thread). Why only with a spare CPU: a forked helper shares its parent's CPU
share, so on a saturated machine it only adds work (fork, copy-on-write pages): Earth -> Mars
in-process on a 2-core machine at load 4, 1.9-2.5 s with the helper against 1.2-2.0 s
without. ``ESAIL_HELPERS`` overrides: ``on`` (always, where ``fork`` exists), ``off`` (never),
``auto`` (the default: when the 1-minute load average leaves a CPU free). The results are the
same either way: the same functions run on the same inputs.
"""

from __future__ import annotations

import os

MODES = ("auto", "on", "off")


def mode() -> str:
    """``ESAIL_HELPERS``, or "auto" when unset or not one of ``MODES``."""
    value = os.environ.get("ESAIL_HELPERS", "auto").strip().lower()
    return value if value in MODES else "auto"


def allowed(force: bool = False) -> bool:
    """Whether to fork helpers now: ``fork`` exists, two CPUs or more, and (unless ``force``
    or ``ESAIL_HELPERS=on``) a CPU left free by the load average; never with ``off``."""
    import multiprocessing

    m = mode()
    cpus = os.cpu_count() or 1
    if m == "off" or cpus < 2 or "fork" not in multiprocessing.get_all_start_methods():
        return False
    if force or m == "on":
        return True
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
