"""The solve budget: a wall-time limit, Ctrl-C and progress reports (esail.budget)."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest

import esail
from esail import budget


@pytest.fixture(scope="module")
def mars():
    return esail.Rendezvous("mars", depart="2029-02-01", sail=esail.ESail(ac_mm_s2=1.0))


def test_progress_names_stages_and_iterations(mars):
    events = []
    sol = esail.solve(mars, esail.Direct(candidates=1), progress=events.append)
    assert sol.verified and sol.converged
    stages = [e["stage"] for e in events if e.get("event") == "stage"]
    assert stages and stages[0].startswith("direct: guess 1")
    its = [e for e in events if e.get("event") == "iteration"]
    # One event per IPOPT iteration, the starting point as iteration 0, with the violation.
    assert [e["iteration"] for e in its] == list(range(sol.iterations + 1))
    assert all(e["inf_pr"] >= 0 for e in its)
    assert its[-1]["inf_pr"] < 1e-9  # converged: constraints met (canonical units)


def test_spent_budget_gives_up_with_a_reason(mars):
    # A budget spent before the first iteration: every stage stops at once.
    sol = esail.solve(mars, esail.Hybrid(), max_time_s=1e-6)
    assert not sol.converged
    assert sol.solver_status.startswith("gave up after")
    assert "--max-time" in sol.solver_status
    assert sol.iterations <= 1


def test_ctrl_c_inside_ipopt_raises_instead_of_carrying_on(mars, default_sigint):
    """CasADi turns SIGINT into a failed IPOPT solve; the hybrid used to carry on to its
    fallback and return another answer. Now the solve raises KeyboardInterrupt."""
    sent = []

    def press_ctrl_c(event):
        if event.get("event") == "iteration" and event["iteration"] == 3 and not sent:
            sent.append(event["stage"])
            os.kill(os.getpid(), signal.SIGINT)

    stages = []
    with pytest.raises(KeyboardInterrupt):
        esail.solve(mars, esail.Hybrid(), progress=lambda e: (stages.append(e["stage"]), press_ctrl_c(e)))
    assert sent and sent[0].startswith("bezier")
    assert not any(s.startswith("hybrid") for s in stages)  # no later stage ran
    # The handler is restored and no solve is left open.
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert not budget.active()


def test_budget_rejects_nonsense():
    for bad in (0, -1.0, float("nan"), float("inf"), True, "10"):
        with pytest.raises(esail.InputError, match="max-time"):
            with budget.solving(max_time_s=bad):
                pass


def test_nested_solves_share_the_outer_budget():
    with budget.solving(max_time_s=50.0) as outer:
        with budget.solving(max_time_s=1.0) as inner:
            assert inner is outer
            assert inner.max_time_s == 50.0


def test_progress_printer_plain_lines(capsys):
    import io

    stream = io.StringIO()
    printer = budget.ProgressPrinter(stream=stream, every_s=1.0)
    printer({"elapsed_s": 0.0, "stage": "direct: guess 1 of 3", "event": "stage"})
    printer({"elapsed_s": 0.1, "stage": "direct: guess 1 of 3", "event": "iteration", "iteration": 1, "inf_pr": 0.5})
    printer({"elapsed_s": 1.5, "stage": "direct: guess 1 of 3", "event": "iteration", "iteration": 9, "inf_pr": 1e-3})
    lines = stream.getvalue().splitlines()
    # Not a terminal: plain lines, iterations thinned to one a second.
    assert lines == ["[   0.0 s] direct: guess 1 of 3",
                     "[   1.5 s] direct: guess 1 of 3: iteration 9, infeasibility 1.0e-03"]


def test_a_cut_short_search_says_it_gave_up_first(mars):
    """The returned attempt's own status (say an earlier stage's) comes after the reason."""
    with budget.solving(max_time_s=1e-6) as run:
        run.expired()
        sol = esail.Direct(candidates=1).solve(mars)
    assert sol.solver_status.startswith("gave up after")


def test_a_runaway_reintegration_fails_instead_of_hanging(monkeypatch):
    """An unconverged iterate can steer DOP853 into the Sun, where it crawls for minutes; the
    re-integration has an evaluation budget and the verification then fails with the reason."""
    from pathlib import Path

    from esail import verify

    sol = esail.Solution.from_json(Path(__file__).parent / "data" / "earth_mars_2029.json")
    assert sol.verify()["passed"]  # within the real budget (about 36 evaluations a segment)
    monkeypatch.setattr(verify, "MIN_CALLS", 10)
    monkeypatch.setattr(verify, "CALLS_PER_SEGMENT", 1)
    v = sol.verify()
    assert not v["passed"] and not sol.verified
    assert "re-integration stopped after" in v["error"]
    assert v["position_miss_km"] == float("inf")


def test_the_re_integration_stops_soon_after_the_budget():
    """A user's budget is for the whole solve: an iterate re-integrated after it (the spiral to
    0.5 AU, 300+ segments: 5 s past a 30 s budget) stops VERIFY_GRACE_S later, a failed
    verification saying why."""
    import time
    from pathlib import Path

    from esail import verify

    sol = esail.Solution.from_json(Path(__file__).parent / "data" / "earth_mars_2029.json")
    with budget.solving(max_time_s=10.0) as run:
        run.started = time.monotonic() - 10.0 - verify.VERIFY_GRACE_S  # budget and grace spent
        v = sol.verify()
    assert not v["passed"] and "time budget" in v["error"]
    with budget.solving(max_time_s=1000.0):
        assert sol.verify()["passed"]  # inside the budget: the same answer as ever


def test_the_forked_verification_helper_gives_the_same_numbers_and_failures(monkeypatch):
    """esail.verify.start_worker (esail transfer forks it before the solve): the re-integration
    runs in the helper, with the same numbers, and its evaluation budget still stops it there."""
    from pathlib import Path

    from esail import verify

    sol = esail.Solution.from_json(Path(__file__).parent / "data" / "earth_mars_2029.json")
    here = dict(sol.verify())
    if not verify.start_worker(force=True):
        pytest.skip("no fork or a single CPU: the verification runs in this process")
    try:
        def not_here(self, t, y):
            raise AssertionError("the re-integration ran in the parent")

        monkeypatch.setattr(verify._Rhs, "__call__", not_here)  # after the fork: the parent's only
        assert sol.verify() == here
        monkeypatch.setattr(verify, "MIN_CALLS", 10)
        monkeypatch.setattr(verify, "CALLS_PER_SEGMENT", 1)
        v = sol.verify()
    finally:
        verify.stop_worker()
    assert not v["passed"] and "re-integration stopped after" in v["error"]


def test_ctrl_c_ends_a_busy_helper_at_once_not_after_its_task():
    """esail transfer ends its helpers with kill=True on Ctrl-C or an error: a helper ignores
    SIGINT, so waiting for its task (a re-integration can run for seconds) held the
    interrupted command up (a 20 s task: 19 s)."""
    import time

    from esail import verify

    if not verify.start_worker(force=True):
        pytest.skip("no fork or a single CPU")
    executor = verify._WORKER["executor"]
    task = executor.submit(time.sleep, 60)
    while not task.running():
        time.sleep(0.01)
    processes = list(executor._processes.values())
    verify.stop_worker(kill=True)
    assert processes and not any(p.is_alive() for p in processes)
    assert not task.done() or task.exception() is not None  # never ran to its end


def test_helpers_fork_only_with_a_spare_cpu_unless_told(monkeypatch):
    # A forked helper shares its parent's CPU: on a saturated machine it only adds work.
    import multiprocessing

    from esail import helpers

    if (os.cpu_count() or 1) < 2 or "fork" not in multiprocessing.get_all_start_methods():
        pytest.skip("helpers need fork and two CPUs")
    cpus = os.cpu_count()
    monkeypatch.delenv("ESAIL_HELPERS", raising=False)
    monkeypatch.setattr(helpers, "spare_cpus", lambda: 0.2)
    monkeypatch.setattr(os, "getloadavg", lambda: (0.0, 0.0, 0.0))  # a free CPU by the load average
    assert not helpers.allowed() and helpers.allowed(force=True)
    monkeypatch.setattr(helpers, "spare_cpus", lambda: 0.9)
    monkeypatch.setattr(os, "getloadavg", lambda: (cpus + 3.0, 0.0, 0.0))  # none by it
    assert helpers.allowed()
    # Where the idle CPUs cannot be measured, the 1-minute load average decides.
    monkeypatch.setattr(helpers, "spare_cpus", lambda: None)
    assert not helpers.allowed()
    monkeypatch.setattr(os, "getloadavg", lambda: (0.3, 0.0, 0.0))
    assert helpers.allowed()
    monkeypatch.setenv("ESAIL_HELPERS", "off")
    assert not helpers.allowed() and not helpers.allowed(force=True)
    monkeypatch.setenv("ESAIL_HELPERS", "on")
    monkeypatch.setattr(helpers, "spare_cpus", lambda: 0.0)
    assert helpers.allowed()


def test_spare_cpus_counts_idle_cpus_beside_this_process(monkeypatch):
    # /proc/stat's jiffies since the module's import (the command's start-up): this process
    # busy on one CPU, the others idle -> cpus - 1 spare; every CPU busy -> none. The load
    # average (a minute's mean) would still count the user's previous command.
    from esail import helpers

    monkeypatch.setattr(os, "cpu_count", lambda: 4)

    def clock(t, idle, total, own):
        monkeypatch.setattr(helpers, "_cpu_jiffies", lambda: (t, idle, total, own))

    monkeypatch.setattr(helpers, "_AT_IMPORT", (100.0, 1000, 4000, 2.0))
    clock(100.5, 1000 + 150, 4000 + 200, 2.5)   # 0.5 s: 3 of 4 CPUs idle, this process on one
    assert helpers.spare_cpus() == pytest.approx(3.0)
    clock(100.5, 1000, 4000 + 200, 2.5)         # no CPU idle
    assert helpers.spare_cpus() == pytest.approx(0.0)
    # Long after the import (a notebook): a fresh sample, asleep, so its own CPU counts idle.
    samples = iter([(200.0, 5000, 8000, 3.0), (200.05, 5000 + 15, 8000 + 20, 3.0)])
    monkeypatch.setattr(helpers, "_cpu_jiffies", lambda: next(samples))
    monkeypatch.setattr(helpers.time, "sleep", lambda s: None)
    assert helpers.spare_cpus() == pytest.approx(2.0)
    monkeypatch.setattr(helpers, "_cpu_jiffies", lambda: None)  # no /proc/stat
    assert helpers.spare_cpus() is None


def test_a_stage_share_stops_that_stage_only():
    import time

    with budget.solving(max_time_s=100.0) as run:
        run.started = time.monotonic() - 50.0  # half the budget gone: a 10 % share is spent
        with run.share(0.1, "the Bezier stage"):
            assert run.expired() and not run.exhausted
            assert budget.stopped_status("User_Requested_Stop").startswith(
                "stopped: the Bezier stage used its share")
        assert not run.expired()
        # A share counted from now (a later stage's Bezier shapes: the hybrid's tighter
        # problem) still has its 10 s; inside it, a nested share changes nothing.
        with run.share(0.1, "the Bezier stage", from_now=True):
            assert not run.expired()
            with run.share(0.0, "inner"):
                assert not run.expired()
            run.share_deadline -= 10.0
            assert run.expired() and not run.exhausted
        assert not run.expired()
    with budget.solving() as run:  # no budget, no share
        with run.share(0.1, "x"):
            assert not run.expired()


def test_an_iteration_share_stops_ipopt_at_that_count_with_or_without_a_time_budget():
    """The hybrid's rival rule counts IPOPT iterations (reproducible on any load): a share of
    ``iterations`` stops the solve inside it when the run's count reaches them, and no other
    stage; the count goes on across solves."""
    import casadi as ca

    x = ca.SX.sym("x", 2)
    nlp = {"x": x, "f": (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2}  # Rosenbrock: ~20 iterations

    def rosenbrock():
        monitor = budget.iteration_monitor(2, 0, 0)
        solver = ca.nlpsol("r", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": False,
                                                 "ipopt.sb": "yes", "iteration_callback": monitor})
        res = budget.call_solver(solver, monitor, {}, x0=[-1.2, 1.0])
        return solver.stats(), res

    for max_time_s in (None, 100.0):
        with budget.solving(max_time_s=max_time_s) as run:
            stats, _ = rosenbrock()
            assert stats["success"] and run.iterations == stats["iter_count"] > 10
            first = run.iterations
            with run.share(None, "the other shapes", iterations=first + 5):
                stats, _ = rosenbrock()
                assert not stats["success"] and stats["return_status"] == "User_Requested_Stop"
                assert run.iterations == first + 5 and run.expired() and not run.exhausted
                assert budget.stopped_status("User_Requested_Stop") == (
                    f"stopped: the other shapes used its share of the iterations ({first + 5})")
            assert not run.expired()
            stats, _ = rosenbrock()  # outside the share: to convergence again
            assert stats["success"] and run.iterations == 2 * first + 5


def test_hybrid_answers_when_its_bezier_stage_gets_no_time(mars, monkeypatch):
    """The Bezier stage only starts the direct stage: cut short, the answer still verifies."""
    from esail.methods import hybrid

    monkeypatch.setattr(hybrid, "BEZIER_TIME_NET", 0.0)
    sol = esail.solve(mars, esail.Hybrid(), max_time_s=600.0)
    assert sol.verified and sol.converged
    assert abs(sol.tf_days - 503.89) < 0.5  # the reference family (503.89 d, docs/direct.md), within 0.1 %
    stage = sol.info["bezier"]
    assert stage is None or stage["iterations"] <= 2 * len(stage["candidates"])


def test_the_bezier_stage_ends_at_its_iteration_count_with_or_without_a_budget(mars, monkeypatch):
    """The Bezier stage's limit is a count of IPOPT iterations (the load cannot move it), and
    it holds without a time budget too; the direct stage from the cut shape still verifies."""
    from esail.methods import hybrid

    monkeypatch.setattr(hybrid, "BEZIER_ITERATIONS", 12)
    for max_time_s in (None, 600.0):
        sol = esail.solve(mars, esail.Hybrid(), max_time_s=max_time_s)
        assert sol.verified and sol.converged
        stage = sol.info["bezier"]
        assert 12 <= stage["iterations"] <= 12 + len(stage["candidates"]), stage["iterations"]


def _slow_nlp(stall_s: float):
    """x^2 + y^2 subject to x + y = 1, whose objective evaluation stalls for ``stall_s``
    seconds from its sixth call on: an IPOPT iteration that outlasts any budget."""
    import time

    import casadi as ca

    class Slow(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.calls = 0
            self.construct("slow", {"enable_fd": True})

        def get_n_in(self):
            return 1

        def get_n_out(self):
            return 1

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense(2, 1)

        def eval(self, arg):
            self.calls += 1
            if self.calls >= 6:
                time.sleep(stall_s)
            x = arg[0]
            return [x[0] ** 2 + x[1] ** 2]

    slow = Slow()
    x = ca.MX.sym("x", 2)
    nlp = {"x": x, "f": slow(x), "g": x[0] + x[1]}
    monitor = budget.iteration_monitor(2, 1, 0)
    solver = ca.nlpsol("slow", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": False,
                                               "ipopt.sb": "yes", "ipopt.hessian_approximation":
                                               "limited-memory", "iteration_callback": monitor})
    return slow, solver, monitor


def test_an_iteration_that_outlasts_the_budget_is_cut():
    # The iteration monitor acts only between iterations: a stalled evaluation inside one
    # ran to its end (the spiral to 0.5 AU: one 28 s iteration, killed at 180 s).
    import time

    slow, solver, monitor = _slow_nlp(stall_s=10.0)
    t0 = time.monotonic()
    with budget.solving(max_time_s=0.5) as run:
        res = budget.call_solver(solver, monitor, {"lbg": [1.0], "ubg": [1.0]},
                                 x0=[0.3, 0.2], lbg=1.0, ubg=1.0)
        stats = budget.solver_stats(solver, res)
        assert run.expired()
        assert budget.stopped_status(stats["return_status"]).startswith("gave up after")
    assert time.monotonic() - t0 < 0.5 + budget.WATCHDOG_GRACE_S + 5.0
    assert slow.calls >= 6
    assert not stats["success"]
    assert res["x"].shape == (2, 1)  # an iterate (the last reported, or the start) to return


def test_ctrl_c_is_still_the_users_after_the_watchdog(mars):
    # The watchdog's SIGINT is told apart from the user's: a real Ctrl-C still raises.
    with budget.solving(max_time_s=60.0) as run:
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
        assert run.interrupted and not run.cut


def test_the_monitor_keeps_the_best_feasible_iterate_when_asked():
    """With ``keep_feasible`` the monitor keeps the iterate of lowest objective among those
    within that constraint violation: from a feasible start on the unit circle, two IPOPT
    iterations of min -x0 leave the circle (the start is the only feasible iterate and is
    kept); to convergence the kept iterate is the optimum; without it nothing is kept."""
    import casadi as ca

    x = ca.SX.sym("x", 2)
    nlp = {"x": x, "f": -x[0], "g": x[0] ** 2 + x[1] ** 2 - 1}
    bounds = {"lbg": [0.0], "ubg": [0.0]}

    def solve(max_iter, keep):
        monitor = budget.iteration_monitor(2, 1, 0)
        solver = ca.nlpsol("c", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": False,
                                                 "ipopt.sb": "yes", "ipopt.max_iter": max_iter,
                                                 "iteration_callback": monitor})
        with budget.solving():
            res = budget.call_solver(solver, monitor, bounds, keep_feasible=keep, x0=[0.0, 1.0], **bounds)
        return solver.stats(), res, monitor

    stats, res, monitor = solve(2, 1e-8)
    assert not stats["success"] and abs(float(res["g"])) > 1e-3  # the end left the circle
    assert monitor.best_iteration == 0 and monitor.best_violation == 0.0
    assert np.allclose(np.asarray(monitor.best["x"]).ravel(), [0.0, 1.0])
    stats, res, monitor = solve(100, 1e-8)
    assert stats["success"] and float(monitor.best["f"]) == pytest.approx(-1.0, abs=1e-8)
    assert monitor.best_iteration == stats["iter_count"]
    _, _, monitor = solve(2, None)
    assert monitor.best is None


def test_the_transfer_budget_counts_building_the_problem(tmp_path, monkeypatch):
    """``esail transfer --max-time`` bounds the command, not only the solve after the problem
    is built: an asteroid's N-body propagation over the flight-time bound takes seconds (the
    grid's Earth -> Icarus 2033-01-01 ended at 126.9 s under a 110 s budget). Here building
    is made to take 3 s against a 2.5 s budget: the solve must start with nothing left."""
    import time

    from typer.testing import CliRunner

    from esail import problem as problem_module
    from esail.cli.app import app

    real = problem_module.check_reachable
    monkeypatch.setattr(problem_module, "check_reachable", lambda p: (time.sleep(3.0), real(p))[1])
    result = CliRunner().invoke(app, ["transfer", "earth", "mars", "--depart", "2029-02-01", "--quiet",
                                      "--max-time", "2.5", "--out", str(tmp_path / "out")])
    assert result.exit_code == 1, result.output
    said = result.output + (result.stderr if result.stderr_bytes is not None else "")
    assert "gave up after" in said
    seconds = float(said.split("gave up after", 1)[1].split()[0])
    assert seconds >= 3.0  # the clock started before the problem was built


def test_a_budget_may_count_from_an_earlier_start():
    import time

    with budget.solving(max_time_s=5.0, started=time.monotonic() - 6.0) as run:
        assert run.expired() and run.elapsed_s() >= 6.0
    with budget.solving(max_time_s=5.0, started=time.monotonic() + 60.0) as run:  # (never later than now)
        assert not run.expired() and run.elapsed_s() < 1.0
