"""PNG figures rendered in worker processes started before the solve.

Rendering is most of the cost of ``esail transfer --out DIR`` with figures: on a quiet 2-core
machine matplotlib's import takes about 0.4 s and each of the six solution figures about
0.3 s (the constrained layout is about two thirds of it), against about 1.3 s for the whole
command without figures. CasADi holds the GIL while IPOPT runs, so a thread cannot overlap the
import with the solve; processes can. :func:`start` forks ``RENDER_WORKERS`` processes that
import matplotlib while the caller solves; :func:`esail.plots.figures.save_figures` then hands
them one figure each, as they come free, and the files are the same bytes as a serial render
(the same code draws them). Without :func:`start` (or where ``fork`` is not available),
figures render serially in the calling process, as before.
"""

from __future__ import annotations

import multiprocessing
import os

RENDER_WORKERS = 2
"""Worker processes :func:`start` forks: the six figures split into two halves of about the
same cost, one per core of the 2-core machines the command is measured on (bench/user_path.py:
3.3 s -> see docs/figures.md for the measurement)."""

_POOL = {"executor": None}


def start(workers: int = RENDER_WORKERS) -> bool:
    """Fork ``workers`` processes that import matplotlib now, for a later
    :func:`esail.plots.figures.save_figures`. Returns whether they were started (not with
    fewer than two workers, one CPU, or no ``fork``). Idempotent; :func:`stop` ends them."""
    if _POOL["executor"] is not None:
        return True
    if workers < 2 or (os.cpu_count() or 1) < 2 or "fork" not in multiprocessing.get_all_start_methods():
        return False
    from concurrent.futures import ProcessPoolExecutor

    executor = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"),
                                   initializer=_warm)
    executor.submit(_ready)  # with fork every worker starts (and imports) on the first task
    _POOL["executor"] = executor
    return True


def stop() -> None:
    """End the workers :func:`start` forked (idle ones at once)."""
    executor, _POOL["executor"] = _POOL["executor"], None
    if executor is not None:
        executor.shutdown(wait=True, cancel_futures=True)


def executor():
    """The running pool, or None."""
    return _POOL["executor"]


def _warm() -> None:
    """Worker start-up: ignore Ctrl-C (the parent handles it and ends the pool), import
    what drawing needs."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401
    import mpl_toolkits.mplot3d  # noqa: F401

    from . import figures  # noqa: F401


def _ready() -> None:
    return None


def render_one(data, name: str, path: str, dpi: int) -> str:
    """In a worker: draw solution figure ``name`` from ``data`` (PlotData) into ``path``."""
    from . import figures

    return figures.save_png(getattr(figures, name)(data), path, dpi=dpi)


__all__ = ["start", "stop", "executor", "RENDER_WORKERS"]
