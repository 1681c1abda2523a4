"""Run chains of cases: in this process, on a local Dask cluster, or on a remote one.

The parent process owns the store. It submits one case per active chain (a chain's next case
needs the previous one's solution as its warm start, so there is never more than one case of a
chain in flight), writes each result in its own transaction as it arrives, and then submits
that chain's next case. At most ``in_flight`` chains are active, so memory stays flat however
large the survey: chains are generated lazily and no list of solutions is kept.

Workers run :func:`solve_case`, which never raises: a case that fails comes back as a result
with status ``error`` and the error text. CasADi/IPOPT solves are CPU-bound, so workers are
processes with one thread each (``dask worker --nthreads 1`` on a remote cluster).
"""

from __future__ import annotations

import collections
import contextlib
import math
import os
import socket
import sys
import time

from .. import budget
from ..budget import DEFAULT_MAX_TIME_S
from ..errors import EsailError, InputError
from .cases import Case

POLICIES = ("fallback", "both", "cold")
"""How a case with a warm start is solved. fallback: the warm start, and the method's own
guesses only if that does not verify; both: always both, keep the better; cold: ignore it."""

WARM_MAX_ITER = 400
"""IPOPT iteration cap of a warm-started solve: a neighbour's solution converges in tens of
iterations, and one that has not converged by this cap is a worse start than the method's own."""

WARM_STALL_ITER = 60
"""Iterations per attempt of a warm-started solve; one that has not converged by then is retried
from the same start with another barrier setting (:meth:`esail.Direct.solve_from_solution`).
Earth -> Mars 2028-2030, 217 warm-started dates: median 24 iterations, 90th percentile 42, 7
above 60 (of which two took 190 and 365, and one stopped at 400 unconverged)."""

CASE_MAX_TIME_S = DEFAULT_MAX_TIME_S
"""Wall-time budget of one case (s), as ``esail transfer``'s default: a case that has not
finished by then is stored with the best result it has (a failure that says it gave up), so
one pathological date cannot stall a survey."""

_ONE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


# ---------------------------------------------------------------------- worker side
def build_problem(case: Case):
    """The :class:`esail.Rendezvous` a case describes."""
    from ..problem import Rendezvous
    from ..sail import make_sail

    sail = make_sail(case.sail, ac_mm_s2=case.ac_mm_s2, throttle=case.throttle,
                     alpha_max_deg=case.alpha_max_deg)
    extra = {}
    if case.depart_between is not None:
        if not supports_free_departure():
            raise InputError("a free departure epoch needs Rendezvous(depart_between=...), "
                             "which this esail does not have yet.")
        extra["depart_between"] = tuple(case.depart_between)
    return Rendezvous(target=case.target, depart=float(case.depart_et), sail=sail,
                      departure=case.departure, max_days=case.max_days, arrive=case.arrive,
                      vinf_depart_km_s=case.vinf_depart_km_s or None, ephemeris=case.ephemeris,
                      propagation=case.propagation, **extra)


def build_method(case: Case):
    """The method a case names; the direct settings also set the hybrid's direct stage.

    The direct and hybrid methods warm-start from a neighbour's solution (continuation; the
    hybrid then runs its direct stage alone); the Bezier method starts from its own shapes.
    """
    from ..methods import Bezier, Direct, Hybrid

    options = dict(case.method_options)
    if case.method == "direct":
        return Direct(**options)
    if case.method == "hybrid":
        from ..methods.hybrid import warm_stage

        return Hybrid(direct=warm_stage(**options))
    if case.method == "bezier":
        return Bezier()
    raise InputError(f"method {case.method!r}: sweeps know direct, hybrid and bezier.")


def supports_free_departure() -> bool:
    """Whether :class:`esail.Rendezvous` takes ``depart_between`` (free departure epoch)."""
    import dataclasses

    from ..problem import Rendezvous

    return any(f.name == "depart_between" for f in dataclasses.fields(Rendezvous))


_INTERRUPT = {"requested": False}


def _interrupted() -> bool:
    """Whether Ctrl-C was pressed during an in-process solve. CasADi turns a SIGINT inside
    IPOPT into a failed solve (NonIpopt_Exception_Thrown), which must not be stored as the
    case's result; the handler of :class:`InlineExecutor` records it here."""
    return _INTERRUPT["requested"]


def _on_sigint(signum, frame):
    if not _INTERRUPT["requested"]:
        sys.stderr.write("\ninterrupt: stopping after the case being solved (press Ctrl-C again to stop now)\n")
    _INTERRUPT["requested"] = True
    raise KeyboardInterrupt


def solve_with_policy(problem, method, warm, policy: str = "fallback"):
    """Solve ``problem``, warm-started from the Solution ``warm`` when given.

    Returns (solution, how) with how in {"cold", "previous", "previous+cold"}.
    """
    if warm is None or policy == "cold" or not hasattr(method, "solve_from_solution"):
        return method.solve(problem), "cold"
    first = method.solve_from_solution(problem, warm, max_iter=min(WARM_MAX_ITER, method.max_iter),
                                       stall_iter=WARM_STALL_ITER)
    if _interrupted():
        raise KeyboardInterrupt
    if policy == "fallback" and first.verified and first.converged:
        return first, "previous"
    second = method.solve(problem)
    return (first, "previous") if first.rank <= second.rank else (second, "previous+cold")


def solve_case(case: Case, warm_json: str | None = None, policy: str = "fallback") -> dict:
    """Solve one case; never raises (except KeyboardInterrupt). Returns a store row (dict)."""

    def solve() -> dict:
        from ..solution import Solution

        started = time.monotonic()  # (the budget covers building the problem, as in esail transfer)
        problem = build_problem(case)
        method = build_method(case)
        warm = Solution.from_json(warm_json) if warm_json else None
        with budget.solving(max_time_s=CASE_MAX_TIME_S, started=started):
            sol, how = solve_with_policy(problem, method, warm, policy)
        if _interrupted():
            raise KeyboardInterrupt
        return {**solution_row(sol), "warm_start": how, "solution_json": sol.to_json()}

    return recorded(case_row(case), solve)


def recorded(row: dict, work) -> dict:
    """A store row: ``row`` (the case's identity), the worker, the columns ``work()`` returns,
    and the wall time. An exception becomes status "error" with its message: a survey (a tour
    search, a robust study) records every failure and goes on; only KeyboardInterrupt passes."""
    t0 = time.perf_counter()
    row = {**row, "worker": f"{socket.gethostname()}:{os.getpid()}"}
    try:
        row.update(work())
    except EsailError as exc:
        row.update(status="error", error=str(exc))
    except Exception as exc:  # noqa: BLE001 - see above
        row.update(status="error", error=f"{type(exc).__name__}: {exc}")
    row["wall_time_s"] = time.perf_counter() - t0
    return row


def case_row(case: Case) -> dict:
    from ..epochs import et_to_iso

    lo, hi = case.depart_between or (None, None)
    return {
        "case_key": case.key(), "kind": case.kind, "departure": case.departure,
        "target": case.target, "depart_tdb": case.depart_tdb, "depart_et": case.depart_et,
        "ac_mm_s2": case.ac_mm_s2, "method": case.method,
        "sail": f"{case.sail}/{case.throttle}/pitch<={case.alpha_max_deg:g}",
        "free_from_tdb": None if lo is None else et_to_iso(lo),
        "free_to_tdb": None if hi is None else et_to_iso(hi),
    }


def solution_row(sol) -> dict:
    """Summary columns of a solution (user units)."""
    from ..epochs import et_to_iso
    from ..units import TU_S

    dep = float(sol.info.get("departure_et", sol.departure_et))
    v = sol.verification or {}
    status = ("verified" if sol.verified else "unverified") if sol.converged else "not_converged"
    return {
        "status": status, "converged": int(bool(sol.converged)), "verified": int(bool(sol.verified)),
        "tf_days": _finite(sol.tf_days),
        "departure_tdb": et_to_iso(dep), "arrival_tdb": et_to_iso(dep + sol.tf * TU_S),
        "position_miss_km": _finite(v.get("position_miss_km")),
        "velocity_miss_m_s": _finite(v.get("velocity_miss_m_s")),
        "iterations": int(sol.iterations), "solve_time_s": float(sol.solve_time_s),
        "error": None if sol.converged else f"solver: {sol.solver_status}",
    }


def _finite(x):
    return float(x) if x is not None and math.isfinite(float(x)) else None


# ---------------------------------------------------------------------- executors
class _Context:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class InlineExecutor(_Context):
    """Runs cases one at a time in this process, when they are collected (no Dask needed)."""

    slots = 1
    description = "this process (serial)"

    def __init__(self):
        import signal
        import threading

        self._queue = collections.deque()
        self._n = 0
        self._old = None
        _INTERRUPT["requested"] = False
        if threading.current_thread() is threading.main_thread() and \
                signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            self._old = signal.signal(signal.SIGINT, _on_sigint)

    def submit(self, fn, *args):
        self._n += 1
        self._queue.append((self._n, fn, args))
        return self._n

    def next_completed(self):
        token, fn, args = self._queue.popleft()
        row = fn(*args)
        if _interrupted():  # the result may be a solve cut short by Ctrl-C: do not keep it
            raise KeyboardInterrupt
        return token, row

    def close(self):
        import signal

        self._queue.clear()
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)
            self._old = None


class DaskExecutor(_Context):
    """Cases on a Dask cluster: a new LocalCluster of ``workers`` single-threaded worker
    processes, or the existing cluster at ``scheduler`` (``tcp://HOST:PORT``)."""

    def __init__(self, scheduler: str | None = None, workers: int | None = None):
        try:
            import logging

            from distributed import Client, LocalCluster, as_completed
        except ImportError:
            raise InputError(
                "parallel runs need Dask: install the 'parallel' extra (pip install 'esail[parallel]'), "
                "or run serially with --workers 1."
            ) from None
        for k, v in _ONE_THREAD_ENV.items():
            os.environ.setdefault(k, v)  # inherited by LocalCluster's worker processes
        self.cluster = None
        if scheduler is not None:
            try:
                self.client = Client(scheduler, timeout="20s", set_as_default=False)
            except (OSError, TimeoutError) as exc:
                raise InputError(f"--scheduler {scheduler}: cannot reach a Dask scheduler there ({exc}); "
                                 "start one with 'dask scheduler' and workers with 'dask worker ADDRESS --nthreads 1'.") from None
            try:
                self.client.wait_for_workers(1, timeout=60)
            except TimeoutError:
                self.client.close()
                raise InputError(f"--scheduler {scheduler}: the scheduler has no workers; start some with "
                                 f"'dask worker {scheduler} --nthreads 1'.") from None
            nthreads = self.client.nthreads()
            many = {w: n for w, n in nthreads.items() if n > 1}
            if many:
                sys.stderr.write(f"warning: workers {sorted(many)} run more than one thread; IPOPT solves are "
                                 "CPU-bound, start workers with --nthreads 1.\n")
            self.slots = max(1, sum(nthreads.values()))
            self.description = f"Dask scheduler {scheduler} ({len(nthreads)} workers, {self.slots} threads)"
        else:
            n = workers or default_workers()
            with _workers_ignore_sigint():
                self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                            dashboard_address=None, silence_logs=logging.ERROR)
            self.client = Client(self.cluster, set_as_default=False)
            self.slots = n
            self.description = f"local Dask cluster ({n} worker processes, 1 thread each)"
        self._ac = as_completed(loop=self.client.loop)
        self._tokens = {}

    def submit(self, fn, *args):
        fut = self.client.submit(fn, *args, pure=False)
        self._tokens[fut.key] = fut
        self._ac.add(fut)
        return fut.key

    def next_completed(self):
        fut = next(self._ac)
        self._tokens.pop(fut.key, None)
        try:
            return fut.key, fut.result()
        except Exception as exc:  # noqa: BLE001 - a worker died or the task could not run
            return fut.key, {"status": "error", "error": f"{type(exc).__name__}: {exc}", "_lost": True}

    def close(self):
        try:
            for fut in list(self._tokens.values()):
                fut.cancel()
            self._tokens.clear()
            self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()


@contextlib.contextmanager
def _workers_ignore_sigint():
    """Start a local cluster's worker processes ignoring SIGINT (an ignored signal stays ignored
    in a spawned process): a terminal's Ctrl-C reaches the whole process group, and each Dask
    worker then printed a KeyboardInterrupt traceback while this process stopped the run
    (exit 130) and closed the cluster, which ends the workers anyway."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def check_executor_args(scheduler: str | None = None, workers: int | None = None) -> None:
    """Validate --scheduler and --workers before anything is created."""
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise InputError(f"--workers {workers!r}: use a whole number of worker processes, at least 1.")
    if scheduler is not None:
        if workers is not None and workers != 1:
            raise InputError("--workers sizes a local cluster; with --scheduler the cluster's own workers run the cases.")
        if not str(scheduler).startswith(("tcp://", "tls://", "ws://", "wss://", "inproc://", "ucx://")):
            raise InputError(f"--scheduler {scheduler!r}: give the scheduler's address as tcp://HOST:PORT.")


def open_executor(scheduler: str | None = None, workers: int | None = None):
    """Choose where cases run. ``workers=1`` without a scheduler: this process. Otherwise a
    Dask cluster (local with ``workers`` processes, default one per core, or ``scheduler``).
    Without Dask installed and no explicit choice, fall back to this process."""
    check_executor_args(scheduler, workers)
    if scheduler is not None:
        return DaskExecutor(scheduler=scheduler)
    n = workers or default_workers()
    if n == 1:
        return InlineExecutor()
    if workers is None:
        try:
            import distributed  # noqa: F401
        except ImportError:
            sys.stderr.write("note: Dask is not installed (extra 'parallel'); running serially.\n")
            return InlineExecutor()
    return DaskExecutor(workers=n)


# ---------------------------------------------------------------------- the loop
class Chain(list):
    """Cases solved in order, each warm-started from the last verified solution before it.
    ``warm_key``: the store key of a solution to warm-start the first case from."""

    def __init__(self, cases, warm_key: str | None = None):
        super().__init__(cases)
        self.warm_key = warm_key


class _Active:
    __slots__ = ("cases", "i", "warm_key", "warm_json")

    def __init__(self, chain):
        self.cases = chain
        self.i = 0
        self.warm_key = getattr(chain, "warm_key", None)
        self.warm_json = None


def run_chains(chains, store, executor, *, policy: str = "fallback", retry_failed: bool = False,
               force: bool = False, in_flight: int | None = None, on_event=None) -> dict:
    """Solve every case of every chain not already in ``store``, writing each result as it
    arrives (the caller closes ``executor``; use it as a context manager). ``on_event(kind, row)``: kind in {"skip", "submit", "result"}. Returns counts.

    Resume rule: a case with a row in the store is skipped; with ``retry_failed`` only
    verified rows are skipped and the others solved again. Each case is claimed in the store
    before it is submitted (:meth:`Store.claim`): when another run on the same store holds
    it, the rest of its chain is left to that run (counted as ``elsewhere``), so two surveys
    on one store split the work instead of solving every case twice. ``force``: solve every case again,
    keeping a stored verified result unless the new one is a verified, shorter flight (and
    warm-starting the chain's next case from whichever is kept).

    A case is a :class:`~esail.sweeps.cases.Case` (solved by :func:`solve_case`), or any object
    with ``key()``, ``run(warm_json, policy) -> row`` and ``identity() -> row`` (the row's
    identifying columns), such as a tour's mission (:class:`esail.tour.refine.TourCase`).
    """
    if policy not in POLICIES:
        raise InputError(f"policy={policy!r}: choose one of {', '.join(POLICIES)}.")
    limit = in_flight or max(2, 2 * executor.slots)
    chains = iter(chains)
    active: dict = {}
    stats = collections.Counter()
    emit = on_event or (lambda kind, row: None)

    def solved(status):
        return not force and status is not None and (status == "verified" or not retry_failed)

    def advance(state: _Active) -> None:
        while state.i < len(state.cases):
            case = state.cases[state.i]
            key = case.key()
            status, verdict = store.claim(key, solved=solved)
            if verdict == "solved":
                stats["skipped"] += 1
                if status == "verified":
                    state.warm_key, state.warm_json = key, None
                emit("skip", {"case_key": key, "status": status})
                state.i += 1
                continue
            if verdict == "taken":
                # Another run on this store is solving this chain (a chain goes in order):
                # leave the rest of it to that run and take another chain.
                for rest in state.cases[state.i:]:
                    stats["elsewhere"] += 1
                    emit("skip", {"case_key": rest.key(), "status": "elsewhere"})
                state.i = len(state.cases)
                return
            warm = state.warm_json
            if warm is None and state.warm_key is not None:
                warm = store.solution_json(state.warm_key)
            own = getattr(case, "run", None)  # a case that solves itself (a tour's mission)
            token = executor.submit(own, warm, policy) if own else executor.submit(solve_case, case, warm, policy)
            active[token] = state
            stats["submitted"] += 1
            emit("submit", {"case_key": key})
            return

    while True:
        while len(active) < limit:
            chain = next(chains, None)
            if chain is None:
                break
            advance(_Active(chain))
        if not active:
            break
        token, row = executor.next_completed()
        state = active.pop(token)
        case = state.cases[state.i]
        if row.pop("_lost", False):  # the worker died: keep the case's identity
            row = {**(case.identity() if hasattr(case, "identity") else case_row(case)), **row}
        written = store.record(row, keep_better=force)
        stats["finished"] += 1
        stats[row["status"]] += 1
        emit("result", row)
        if not written:
            state.warm_json, state.warm_key = None, row["case_key"]
        elif row["status"] == "verified":
            state.warm_json, state.warm_key = row.get("solution_json"), None
        state.i += 1
        advance(state)
    return dict(stats)
