"""A solve's budget and its progress: the wall-time limit, Ctrl-C, and what it is doing now.

Every method reads the one :class:`Run` that :func:`solving` opens around a user's solve
(``esail.solve`` and ``esail transfer`` open it; a method called directly opens its own):

* ``max_time_s``: wall-time budget of the whole solve. IPOPT is stopped at its next iteration
  once it is spent (the :class:`IterationMonitor` every NLP solver carries), and the methods
  start no further stage; the solve then returns the best result it has, which the caller
  ranks like any other (a verified trajectory, or a failure that says it gave up). An IPOPT
  call still inside one iteration ``WATCHDOG_GRACE_S`` past the budget is cut there (a solve
  in the main thread: :func:`_watchdog`).
* Ctrl-C: CasADi turns a SIGINT inside IPOPT into a failed solve ("User_Requested_Stop") and
  carries on, so the handler installed here records the interrupt and :meth:`Run.check`
  (called after every NLP solve) raises ``KeyboardInterrupt``: the solve stops at once and
  nothing is returned or written.
* Progress: ``progress`` receives events (dicts) naming the stage, the IPOPT iteration and
  the constraint violation (canonical units); :class:`ProgressPrinter` writes them to stderr.

Nothing here is imported by the NLP code paths at import time except this module (standard
library only); CasADi is imported when the first monitor is built.
"""

from __future__ import annotations

import contextlib
import contextvars
import math
import signal
import sys
import threading
import time
from dataclasses import dataclass, field

DEFAULT_MAX_TIME_S = 110.0
"""Default wall-time budget of ``esail transfer`` (``--max-time``), chosen so that the whole
command ends within two minutes: after the budget come at most the watchdog's grace
(WATCHDOG_GRACE_S), the re-integration's (``esail.verify.VERIFY_GRACE_S``), start-up and
writing (measured: a 30 s budget on the spiral to 0.5 AU, the command done at 33.5 s)."""


@dataclass
class Run:
    """One solve's budget and progress sink (see the module docstring)."""

    max_time_s: float | None = None
    progress: object = None
    started: float = field(default_factory=time.monotonic)
    interrupted: bool = False
    exhausted: bool = False
    stage_name: str = ""
    share_deadline: float | None = None
    share_name: str = ""
    in_solver: bool = False
    cut_requested: bool = False
    cut: bool = False
    watchdog: bool = False  # whether SIGINT is ours to send (set by :func:`solving`)
    iterations: int = 0  # IPOPT iterations of every NLP solve so far (the monitors count them)
    share_iterations: int | None = None  # the iteration count at which the current share ends

    def elapsed_s(self) -> float:
        return time.monotonic() - self.started

    def expired(self) -> bool:
        """Whether the time budget is spent (then remembered in ``exhausted``), or the share
        of it that the current stage may use (:meth:`share`)."""
        if not self.exhausted and self.max_time_s is not None and self.elapsed_s() >= self.max_time_s:
            self.exhausted = True
        return self.exhausted or self.share_spent()

    def share_spent(self) -> bool:
        return ((self.share_deadline is not None and time.monotonic() >= self.share_deadline)
                or (self.share_iterations is not None and self.iterations >= self.share_iterations))

    def past(self, fraction: float, iterations: int | None = None) -> bool:
        """Whether ``fraction`` of the time budget is already spent (never without one), or the
        solve's IPOPT iteration count has reached ``iterations``: a stage that :meth:`share`
        would stop at once is not started."""
        return ((self.max_time_s is not None and self.elapsed_s() >= fraction * self.max_time_s)
                or (iterations is not None and self.iterations >= iterations))

    @contextlib.contextmanager
    def share(self, fraction: float | None, name: str, from_now: bool = False,
              iterations: int | None = None):
        """Let the stage inside run until ``fraction`` of the whole budget is spent (no limit
        when the solve has none or ``fraction`` is None; ``from_now``: for ``fraction`` of the
        budget from now on), and until the solve's IPOPT iteration count (``iterations`` of
        this Run) reaches ``iterations`` (None: no such limit): a stage that only prepares the
        next (the hybrid's Bezier shapes) must not spend what the stage that answers needs.
        Inside another share, the outer one holds (each limit separately)."""
        timed = fraction is not None and self.max_time_s is not None and self.share_deadline is None
        counted = iterations is not None and self.share_iterations is None
        if timed:
            self.share_deadline = (time.monotonic() if from_now else self.started) + fraction * self.max_time_s
        if counted:
            self.share_iterations = int(iterations)
        if timed or counted:
            self.share_name = name
        try:
            yield
        finally:
            if timed:
                self.share_deadline = None
            if counted:
                self.share_iterations = None

    def check(self) -> None:
        """Raise ``KeyboardInterrupt`` if Ctrl-C was pressed since the solve began."""
        if self.interrupted:
            raise KeyboardInterrupt

    def stop_requested(self) -> bool:
        return self.interrupted or self.expired()

    def stage(self, name: str, **details) -> None:
        """Name what the solve does next (a method's stage, candidate or refinement)."""
        self.check()
        self.stage_name = name
        self.report(event="stage", stage=name, **details)

    def report(self, **event) -> None:
        if self.progress is not None:
            self.progress({"elapsed_s": self.elapsed_s(), "stage": self.stage_name, **event})

    def gave_up_status(self) -> str:
        return (f"gave up after {self.elapsed_s():.1f} s: the time budget (--max-time, max_time_s) "
                f"of {self.max_time_s:g} s is spent")


_UNLIMITED = Run()
_CURRENT: contextvars.ContextVar[Run | None] = contextvars.ContextVar("esail_run", default=None)


def current() -> Run:
    """The solve in progress in this context, or an unlimited one that reports nowhere."""
    run = _CURRENT.get()
    return run if run is not None else _UNLIMITED


def active() -> bool:
    return _CURRENT.get() is not None


@contextlib.contextmanager
def solving(max_time_s: float | None = None, progress=None, started: float | None = None):
    """Open the budget of one solve; nested calls join the outermost one.

    ``max_time_s``: None for no limit. ``progress``: a callable taking event dicts, or None.
    ``started``: the ``time.monotonic()`` the budget counts from (default: now). ``esail
    transfer`` and a sweep's case pass the moment they began building the problem, whose
    ephemeris may take seconds (an asteroid's N-body propagation over the whole flight-time
    bound: Earth -> Icarus 2033-01-01, 29 years, 5 s on a loaded 2-core machine), so that the
    budget bounds the whole command: the grid's Icarus case ended at 126.9 s under a 110 s
    budget that had started after that propagation.
    In the main thread, SIGINT is recorded for :meth:`Run.check` while the solve runs.
    """
    outer = _CURRENT.get()
    if outer is not None:
        yield outer
        return
    if max_time_s is not None and not (isinstance(max_time_s, (int, float)) and not isinstance(max_time_s, bool)
                                       and math.isfinite(max_time_s) and max_time_s > 0):
        from .errors import InputError

        raise InputError(f"max_time_s (--max-time) = {max_time_s!r}: give a positive number of seconds.")
    run = Run(max_time_s=None if max_time_s is None else float(max_time_s), progress=progress)
    if started is not None:
        run.started = min(float(started), run.started)
    token = _CURRENT.set(run)
    previous = None
    if threading.current_thread() is threading.main_thread():
        def on_sigint(signum, frame):
            if run.cut_requested:  # the watchdog's signal, not the user's (see call_solver)
                run.cut_requested = False
                if not run.in_solver:
                    return  # the solver returned meanwhile: nothing to cut
                run.cut = True
                raise KeyboardInterrupt
            run.interrupted = True
            raise KeyboardInterrupt

        previous = signal.signal(signal.SIGINT, on_sigint)
        run.watchdog = run.max_time_s is not None
    try:
        yield run
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
        _CURRENT.reset(token)


def call_solver(solver, monitor, bounds: dict, keep_feasible: float | None = None, **args):
    """Run one IPOPT solve under the current budget; raise ``KeyboardInterrupt`` if Ctrl-C
    stopped it. ``bounds``: the call's lbg/ubg (for the progress report's violation).
    ``keep_feasible``: the monitor also keeps the iterate of lowest objective among those
    whose constraint violation is at most this (``monitor.best``; see the monitor)."""
    run = current()
    run.check()
    if monitor is not None:
        monitor.start(run, bounds.get("lbg"), bounds.get("ubg"), keep_feasible=keep_feasible)
    timer = _watchdog(run)
    run.in_solver = True
    try:
        res = solver(**args)
    except RuntimeError:
        if run.interrupted:
            raise KeyboardInterrupt from None
        if not run.cut:
            raise
        res = None
    finally:
        run.in_solver = False
        if timer is not None:
            timer.cancel()
        if monitor is not None:
            monitor.stop()
    run.check()
    if run.cut:
        run.cut = False
        run.exhausted = True
        if monitor is None:
            raise RuntimeError(run.gave_up_status())
        res = monitor.last_or_start(args.get("x0"))  # the last iterate IPOPT reported
        res["stats"] = {"success": False, "return_status": "User_Requested_Stop",
                        "iter_count": monitor.iterations}
    return res


def solver_stats(solver, res) -> dict:
    """IPOPT's statistics of the call that gave ``res`` (:func:`call_solver`): a call cut inside
    an iteration raised, so the solver's own may be an earlier call's."""
    return res.get("stats") or solver.stats()


WATCHDOG_GRACE_S = 2.0
"""Seconds past the budget after which an IPOPT call still running is cut inside its
iteration. The iteration monitor stops IPOPT between iterations, but one iteration of the
spiral to 0.5 AU on 250+ segments took 28 s (inertia corrections and line-search trials), and
that case outlived its 120 s budget by a minute. The cut sends this process a SIGINT that the
handler of :func:`solving` tells from the user's Ctrl-C; CasADi checks for it at every
function evaluation and aborts the solve (the last iterate the monitor saw is returned)."""


def _watchdog(run):
    """A timer that cuts the current IPOPT call WATCHDOG_GRACE_S past the budget (main thread
    solves with a budget only: elsewhere SIGINT is not ours to send)."""
    if not run.watchdog or run.max_time_s is None:
        return None
    import os

    def fire():
        if run.in_solver:
            run.cut_requested = True
            os.kill(os.getpid(), signal.SIGINT)

    delay = max(run.max_time_s - run.elapsed_s(), 0.0) + WATCHDOG_GRACE_S
    timer = threading.Timer(delay, fire)
    timer.daemon = True
    timer.start()
    return timer


def settle(sol):
    """A method's final answer under the budget: a solve the budget cut short says so first,
    whatever attempt its status came from (an earlier stage's "Infeasible_Problem_Detected"
    would hide that the search was not finished)."""
    run = current()
    if run.exhausted and not sol.converged and not sol.solver_status.startswith("gave up"):
        sol.solver_status = f"{run.gave_up_status()} (best attempt: {sol.solver_status})"
    return sol


def stopped_status(status: str) -> str:
    """IPOPT's status, or why the budget stopped it."""
    run = current()
    if status == "User_Requested_Stop" and run.exhausted:
        return run.gave_up_status()
    if status == "User_Requested_Stop" and run.share_spent():
        if run.share_iterations is not None and run.iterations >= run.share_iterations:
            return f"stopped: {run.share_name} used its share of the iterations ({run.share_iterations})"
        return f"stopped: {run.share_name} used its share of the time budget ({run.elapsed_s():.1f} s)"
    return status


class ProgressPrinter:
    """Progress on a stream (stderr): one rewritten line on a terminal, plain lines otherwise
    (each stage, and an iteration line at most every ``every_s`` seconds)."""

    def __init__(self, stream=None, every_s: float = 2.0):
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every_s = every_s if not self.tty else 0.1
        self._last = -math.inf
        self._width = 0

    def due(self, elapsed_s: float) -> bool:
        """Whether an iteration line at this time would be printed (the monitor skips
        measuring the constraint violation otherwise)."""
        return elapsed_s - self._last >= self.every_s

    def __call__(self, event: dict) -> None:
        if event.get("event") == "iteration" and not self.due(event["elapsed_s"]):
            return
        text = self.format(event)
        self._last = event["elapsed_s"]
        if self.tty:
            line = text[:max(20, _columns() - 1)]
            self.stream.write("\r" + line + " " * max(0, self._width - len(line)))
            self._width = len(line)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.tty and self._width:
            self.stream.write("\r" + " " * self._width + "\r")
            self.stream.flush()
            self._width = 0

    @staticmethod
    def format(event: dict) -> str:
        head = f"[{event['elapsed_s']:6.1f} s] {event.get('stage') or 'solve'}"
        if event.get("event") == "iteration":
            return f"{head}: iteration {event['iteration']}, infeasibility {event['inf_pr']:.1e}"
        extra = ", ".join(f"{k} {v}" for k, v in event.items() if k not in ("elapsed_s", "stage", "event"))
        return head + (f" ({extra})" if extra else "")


def _columns() -> int:
    import shutil

    return shutil.get_terminal_size((80, 24)).columns


_MONITOR_CLASS = None


def iteration_monitor(nx: int, ng: int, np_: int):
    """An IPOPT iteration callback for an NLP of these sizes (see :class:`Run`)."""
    global _MONITOR_CLASS
    if _MONITOR_CLASS is None:
        _MONITOR_CLASS = _monitor_class()
    return _MONITOR_CLASS(nx, ng, np_)


def _monitor_class():
    import casadi as ca
    import numpy as np

    class IterationMonitor(ca.Callback):
        """Called by IPOPT after every iteration: stops the solve when the budget is spent or
        Ctrl-C was pressed, and reports the iteration and the constraint violation."""

        def __init__(self, nx, ng, np_):
            ca.Callback.__init__(self)
            self._sizes = {"x": nx, "lam_x": nx, "g": ng, "lam_g": ng, "p": np_, "lam_p": np_, "f": 1}
            self._run, self._lbg, self._ubg, self._k = None, None, None, 0
            self.last = None
            self.best, self.best_iteration, self.best_violation = None, None, None
            self._keep = None
            self.construct("iteration_monitor", {})

        def start(self, run, lbg, ubg, keep_feasible=None):
            """Watch one solve. ``keep_feasible``: also keep, as ``best`` (a dict like an
            nlpsol result; ``best_iteration``, ``best_violation``), the iterate of lowest
            objective among those whose largest constraint violation is at most this (the
            variable bounds IPOPT keeps itself): an interior-point path can pass through
            feasible points and leave them again (the spiral to 0.5 AU's Bezier guesses:
            1e-12 on the way, 0.8 to 17 at the iteration cap)."""
            self._run, self._k = run, -1  # IPOPT reports its starting point as iteration 0
            self.last = None
            self.best, self.best_iteration, self.best_violation = None, None, None
            self._keep = keep_feasible
            self._lbg = None if lbg is None else np.asarray(lbg, dtype=float).ravel()
            self._ubg = None if ubg is None else np.asarray(ubg, dtype=float).ravel()

        def _violation(self, g) -> float:
            if self._lbg is None or not self._lbg.size:
                return math.nan
            g = np.asarray(g).ravel()
            return float(np.max(np.maximum(self._lbg - g, g - self._ubg), initial=0.0))

        def stop(self):
            self._run = None

        def last_or_start(self, x0) -> dict:
            """The last iterate reported (a dict like an nlpsol result), else the start."""
            if self.last is not None:
                return dict(self.last)
            out = {name: ca.DM.zeros(size, 1) for name, size in self._sizes.items()}
            if x0 is not None:
                out["x"] = ca.DM(np.asarray(x0, dtype=float).reshape((-1, 1)))
            return out

        @property
        def iterations(self) -> int:
            return max(self._k, 0)

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "stop"

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense(self._sizes[ca.nlpsol_out(i)], 1)

        def eval(self, arg):
            run = self._run
            if run is None:
                return [0]
            self._k += 1
            if self._k > 0:  # (iteration 0 is the starting point)
                run.iterations += 1
            snapshot = None  # this iterate as a dict like an nlpsol result, made at most once
            if run.watchdog:  # what a cut inside the next iteration returns
                self.last = snapshot = {name: ca.DM(arg[i]) for i, name in enumerate(ca.nlpsol_out())}
            inf = None
            if self._keep is not None:
                inf = self._violation(arg[2])
                f = float(arg[1])
                if inf <= self._keep and (self.best is None or f < float(self.best["f"])):
                    self.best = snapshot or {name: ca.DM(arg[i]) for i, name in enumerate(ca.nlpsol_out())}
                    self.best_iteration, self.best_violation = self._k, inf
            if run.stop_requested():
                return [1]
            due = getattr(run.progress, "due", None)
            if run.progress is not None and (due is None or due(run.elapsed_s())):
                run.report(event="iteration", iteration=self._k,
                           inf_pr=self._violation(arg[2]) if inf is None else inf)
            return [0]

    return IterationMonitor


__all__ = ["DEFAULT_MAX_TIME_S", "ProgressPrinter", "Run", "current", "solving"]
