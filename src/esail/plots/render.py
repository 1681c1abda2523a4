"""PNG figures rendered in processes forked before the solve (:mod:`esail.helpers`).

Rendering is most of the cost of ``esail transfer --out DIR`` with figures (2-core machine at
load 1-2: matplotlib's import 0.8 s, each of the six solution figures 0.35-0.65 s, of which the
constrained layout is about two thirds: 0.12-0.17 s without it), against 1.4-1.6 s for the
whole command without figures. :func:`start` has one process import matplotlib while the
caller solves (the verification's helper, :func:`esail.verify.start_worker`, when it runs, else
one forked now); :func:`run` (:func:`esail.plots.figures.save_figures` calls it) then hands
it the figures, and it forks ``RENDER_WORKERS - 1`` copies of itself, matplotlib already
imported, so that ``RENDER_WORKERS`` processes draw them (this module knows nothing of the
figures: it is the pool they are drawn in). One helper beside the solve, not three: on a 2-core
machine the renderers importing matplotlib beside the solve took CPU from it (the solve's stage
of the command ended 0.35 s later with figures than without). The files are the same
bytes as a serial render (the same code draws them). Without :func:`start`, figures render
serially in the calling process.
"""

from __future__ import annotations

RENDER_WORKERS = 2
"""Processes drawing at once (the forked one and its copies): one per core of the 2-core
machines the command is measured on; the six figures cost about the same, so each draws
three."""

_POOL = {"executor": None, "workers": RENDER_WORKERS}


def start(workers: int = RENDER_WORKERS, force: bool = False) -> bool:
    """Start the renderer for a later :func:`run` in ``workers`` processes: the helper that
    :func:`esail.verify.start_worker` forked, if one runs (it imports matplotlib after SciPy's
    integrators, one helper beside the solve, not two), else a process forked now; either
    imports matplotlib now. Returns whether it was started (not with fewer than two workers,
    nor when :func:`esail.helpers.allowed` says no: no ``fork``, one CPU, no spare CPU unless
    ``force``). Idempotent; :func:`stop` ends it."""
    if _POOL["executor"] is not None:
        return True
    from .. import helpers, verify

    if workers < 2:
        return False
    shared = verify._WORKER["executor"]
    if shared is not None:
        shared.submit(_import_matplotlib)  # queued behind the helper's own imports
        _POOL["executor"] = shared
    elif helpers.allowed(force):
        _POOL["executor"] = helpers.fork_pool(1, _warm)
    else:
        return False
    _POOL["workers"] = int(workers)
    return True


def run(fn, items: list) -> list | None:
    """``[fn(item) for item in items]`` drawn by the started renderers (None when none was
    started, or it died: the caller draws them itself). ``fn`` must pickle (a module-level
    function or a ``functools.partial`` of one); an exception it raises is raised here."""
    executor = _POOL["executor"]
    if executor is None:
        return None
    from concurrent.futures.process import BrokenProcessPool

    try:
        return executor.submit(_split, fn, list(items), _POOL["workers"]).result()
    except BrokenProcessPool:  # the renderer died (killed, out of memory)
        stop()
        return None


def stop(kill: bool = False) -> None:
    """End the renderer :func:`start` forked (at once when idle; ``kill``: when busy too, and
    its copies with it: :func:`esail.helpers.end_pool`, :func:`_split`); one shared with the
    verification ends with it too (:func:`esail.verify.stop_worker`)."""
    executor, _POOL["executor"] = _POOL["executor"], None
    if executor is not None:
        from .. import helpers, verify

        if verify._WORKER["executor"] is executor:
            verify.stop_worker(kill)
        else:
            helpers.end_pool(executor, kill)


def executor():
    """The running pool, or None."""
    return _POOL["executor"]


def _split(fn, items: list, parts: int) -> list:
    """In the renderer: ``fn`` over ``items``, dealt round-robin to this process and
    ``parts - 1`` forked copies of it; the results in the order of ``items``. A copy sends its
    results (or its exception) back pickled through a pipe and ends with ``os._exit``; a
    SIGTERM (the parent's ``stop(kill=True)``) ends the copies with their renderer."""
    import os
    import pickle
    import signal

    groups = [items[i::parts] for i in range(max(1, parts))]
    pending = {}  # the copies not reaped yet: pid -> the read end of their pipe

    def kill_pending():
        for pid in pending:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass

    def end_all(signum, frame):
        kill_pending()
        os._exit(128 + signum)

    previous = signal.signal(signal.SIGTERM, end_all)
    try:
        for group in groups[1:]:
            if not group:
                continue
            read, write = os.pipe()
            pid = os.fork()
            if pid == 0:  # the copy
                signal.signal(signal.SIGTERM, signal.SIG_DFL)
                os.close(read)
                try:
                    out = ("ok", [fn(item) for item in group])
                except BaseException as exc:  # noqa: BLE001  (sent to the parent, raised there)
                    out = ("error", exc)
                try:
                    data = pickle.dumps(out)
                except Exception:  # an exception that does not pickle
                    data = pickle.dumps(("error", RuntimeError(repr(out[1]))))
                with os.fdopen(write, "wb") as fh:
                    fh.write(data)
                os._exit(0)
            os.close(write)
            pending[pid] = read
        results = {0: [fn(item) for item in groups[0]]}
        for k, pid in enumerate(list(pending), 1):
            with os.fdopen(pending.pop(pid), "rb") as fh:
                data = fh.read()
            os.waitpid(pid, 0)
            if not data:
                raise RuntimeError("a renderer process ended without its figures")
            status, value = pickle.loads(data)
            if status == "error":
                raise value
            results[k] = value
    finally:
        # This process raised first (its own figure failed): the copies' work is moot.
        kill_pending()
        for pid, read in pending.items():
            os.close(read)
            try:
                os.waitpid(pid, 0)
            except ChildProcessError:
                pass
        signal.signal(signal.SIGTERM, previous)
    out = [None] * len(items)
    for k, values in results.items():
        out[k::parts] = values
    return out


def _warm() -> None:
    """Renderer start-up: ignore Ctrl-C (the parent handles it and ends the pool), import
    what drawing needs."""
    from .. import verify
    from ..helpers import ignore_sigint

    ignore_sigint()
    verify._WORKER["executor"] = None  # the parent's verification helper, inherited: not ours
    _import_matplotlib()


def _import_matplotlib() -> None:
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401
    import mpl_toolkits.mplot3d  # noqa: F401
    # Not esail.plots.figures: it imports this module (for the pool), and the callers that
    # fork early (esail transfer) import it before start(), so the workers inherit it.


__all__ = ["start", "stop", "run", "executor", "RENDER_WORKERS"]
