"""PNG figures rendered in worker processes forked before the solve (:mod:`esail.helpers`).

Rendering is most of the cost of ``esail transfer --out DIR`` with figures (2-core machine at
load 1-2: matplotlib's import 0.8 s, each of the six solution figures 0.35-0.65 s, of which the
constrained layout is about two thirds: 0.12-0.17 s without it), against 1.4-1.6 s for the
whole command without figures. :func:`start` forks ``RENDER_WORKERS`` processes that import
matplotlib while the caller solves; :func:`esail.plots.figures.save_figures` then hands them
one figure each, as they come free (this module knows nothing of the figures: it is the
pool they are drawn in). The files are the same bytes as a serial render (the same
code draws them). Without :func:`start`, figures render serially in the calling process.
"""

from __future__ import annotations

RENDER_WORKERS = 2
"""Worker processes :func:`start` forks: one per core of the 2-core machines the command is
measured on; the six figures cost about the same, so each draws about three."""

_POOL = {"executor": None}


def start(workers: int = RENDER_WORKERS, force: bool = False) -> bool:
    """Fork ``workers`` processes that import matplotlib now, for a later
    :func:`esail.plots.figures.save_figures`. Returns whether they were started (not with
    fewer than two workers, nor when :func:`esail.helpers.allowed` says no: no ``fork``, one
    CPU, no spare CPU unless ``force``). Idempotent; :func:`stop` ends them."""
    if _POOL["executor"] is not None:
        return True
    from .. import helpers

    if workers < 2 or not helpers.allowed(force):
        return False
    _POOL["executor"] = helpers.fork_pool(workers, _warm)
    return True


def stop(kill: bool = False) -> None:
    """End the workers :func:`start` forked (idle ones at once; ``kill``: busy ones too,
    :func:`esail.helpers.end_pool`)."""
    executor, _POOL["executor"] = _POOL["executor"], None
    if executor is not None:
        from .. import helpers

        helpers.end_pool(executor, kill)


def executor():
    """The running pool, or None."""
    return _POOL["executor"]


def _warm() -> None:
    """Worker start-up: ignore Ctrl-C (the parent handles it and ends the pool), import
    what drawing needs."""
    from .. import verify
    from ..helpers import ignore_sigint

    ignore_sigint()
    verify._WORKER["executor"] = None  # the parent's verification helper, inherited: not ours
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401
    import mpl_toolkits.mplot3d  # noqa: F401
    # Not esail.plots.figures: it imports this module (for the pool), and the callers that
    # fork early (esail transfer) import it before start(), so the workers inherit it.


__all__ = ["start", "stop", "executor", "RENDER_WORKERS"]
