"""Sweeps without solving: cases and keys, the date grid, the store, exports, bad input."""

import csv
import json
import sqlite3

import pytest
from typer.testing import CliRunner

from esail.cli.app import app
from esail.errors import InputError
from esail.sweeps import store as store_mod
from esail.sweeps.cases import (Case, date_chains, date_grid, parse_float_list, parse_targets)
from esail.sweeps.store import Store, StoreError
from esail.sweeps.window import local_minima
from esail.units import DAY_S

runner = CliRunner()
ONE_SECOND_DAYS = 1.0 / 86400.0


def test_date_grid_is_inclusive_and_in_tdb_days():
    dates = date_grid("2029-01-01", "2029-01-31", 10.0)
    assert len(dates) == 4
    assert (dates[-1] - dates[0]) / DAY_S == pytest.approx(30.0, abs=ONE_SECOND_DAYS)
    assert len(date_grid("2029-01-01", "2029-01-01", 5.0)) == 1
    assert len(date_grid("2029-01-01", "2029-01-30", 10.0)) == 3  # 2029-01-31 is past --to


@pytest.mark.parametrize("args, word", [
    (("2029-02-01", "2029-01-01", 5.0), "after"),
    (("2029-01-01", "2029-02-01", 0.0), "--step"),
    (("2029-01-01", "2029-02-01", -3.0), "--step"),
    (("someday", "2029-02-01", 5.0), "--from"),
])
def test_date_grid_rejects_bad_windows(args, word):
    with pytest.raises(InputError, match=word):
        date_grid(*args)


def test_targets_and_lists_are_checked():
    assert parse_targets("Mars, didymos,mars") == ["mars", "didymos"]
    with pytest.raises(InputError, match="empty"):
        parse_targets(" , ")
    with pytest.raises(InputError, match="Mars"):
        parse_targets("marz")
    with pytest.raises(InputError, match="one of the two"):
        parse_targets(None)
    assert parse_float_list("0.5, 0.6,1", name="--ac", unit="mm/s^2") == [0.5, 0.6, 1.0]
    for bad in ("0.5,x", "0,1", "", "-1"):
        with pytest.raises(InputError, match="--ac"):
            parse_float_list(bad, name="--ac", unit="mm/s^2")


def test_catalog_file(tmp_path):
    (tmp_path / "t.txt").write_text("# targets\nmars\n\ndidymos  # the DART target\n")
    assert parse_targets(None, str(tmp_path / "t.txt")) == ["mars", "didymos"]
    (tmp_path / "t.csv").write_text("name,note\nmars,planet\ndionysus,asteroid\n")
    assert parse_targets(None, str(tmp_path / "t.csv")) == ["mars", "dionysus"]
    (tmp_path / "empty.txt").write_text("# nothing\n")
    with pytest.raises(InputError, match="empty"):
        parse_targets(None, str(tmp_path / "empty.txt"))


def test_case_keys_are_unique_per_transfer_and_chains_are_fixed_length():
    tmpl = Case("earth", "mars", 0.0, 1.0)
    dates = date_grid("2029-01-01", "2029-03-01", 5.0)
    chains = list(date_chains(tmpl, ["mars", "didymos"], [0.5, 1.0], dates, chain_length=5))
    cases = [c for ch in chains for c in ch]
    assert len(cases) == 2 * 2 * len(dates)
    assert len({c.key() for c in cases}) == len(cases)
    assert all(len(ch) <= 5 for ch in chains) and len(chains) == 4 * 3  # 12 dates -> 5 + 5 + 2
    # what produced a case is not part of its identity; the free-departure window is
    assert tmpl.replace(kind="window").key() == tmpl.key()
    assert tmpl.replace(depart_between=(0.0, 86400.0)).key() != tmpl.key()


def _row(key, status="verified", tf=500.0, target="mars", ac=1.0, date="2029-01-01T00:00:00"):
    return {"case_key": key, "kind": "survey", "departure": "earth", "target": target,
            "depart_tdb": date, "depart_et": 0.0, "ac_mm_s2": ac, "method": "direct",
            "status": status, "converged": int(status in ("verified", "unverified")),
            "verified": int(status == "verified"), "tf_days": tf, "departure_tdb": date,
            "solution_json": "{}"}


def test_store_records_once_per_key_and_counts_attempts(tmp_path):
    path = tmp_path / "r.sqlite"
    with Store(path) as st:
        st.record(_row("a", "error", None))
        st.record(_row("a", "verified", 480.0))
        st.record(_row("b", "not_converged", None, date="2029-02-01T00:00:00"))
        st.record(_row("c", "verified", 470.0, date="2029-03-01T00:00:00"))
        st.record(_row("d", "verified", 900.0, target="didymos"))
    with Store(path, create=False) as st:
        assert st.counts() == {"verified": 3, "unverified": 0, "not_converged": 1, "error": 0, "total": 4}
        row = st.row("a")
        assert row["attempts"] == 2 and row["status"] == "verified" and row["tf_days"] == 480.0
        best = {(r["target"], r["ac_mm_s2"]): r for r in st.best_per_target()}
        assert best[("mars", 1.0)]["tf_days"] == 470.0 and best[("mars", 1.0)]["cases"] == 3
        assert best[("mars", 1.0)]["departure_tdb"].startswith("2029-03-01")
        assert best[("didymos", 1.0)]["verified"] == 1
    db = sqlite3.connect(path)
    assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"


@pytest.mark.parametrize("version", ["0", "2"])
def test_store_of_another_schema_version_is_refused_clearly(tmp_path, version):
    path = tmp_path / "old.sqlite"
    Store(path).close()
    db = sqlite3.connect(path)
    db.execute("UPDATE meta SET value=? WHERE key='schema_version'", (version,))
    db.commit()
    db.close()
    with pytest.raises(StoreError, match=f"schema version {version}.*reads version {store_mod.SCHEMA_VERSION}"):
        Store(path)
    res = runner.invoke(app, ["survey", "summary", str(path)])
    assert res.exit_code == 2 and "schema version" in res.output and "Traceback" not in res.output
    res = runner.invoke(app, ["survey", "run", "--targets", "mars", "--from", "2029-01-01", "--to",
                              "2029-01-02", "--step", "5", "--store", str(path), "--workers", "1"])
    assert res.exit_code == 2 and "schema version" in res.output


def test_store_refuses_other_files(tmp_path):
    other = tmp_path / "other.sqlite"
    db = sqlite3.connect(other)
    db.execute("CREATE TABLE x (y)")
    db.commit()
    db.close()
    with pytest.raises(StoreError, match="not an esail result store"):
        Store(other)
    junk = tmp_path / "junk.sqlite"
    junk.write_text("not a database at all" * 100)
    with pytest.raises(StoreError, match="not an esail result store"):
        Store(junk)
    with pytest.raises(StoreError, match="no such store"):
        Store(tmp_path / "missing.sqlite", create=False)


def test_export_csv_and_parquet_without_pyarrow(tmp_path):
    path = tmp_path / "r.sqlite"
    with Store(path) as st:
        st.record(_row("a"))
        st.record(_row("b", "error", None, date="2029-02-01T00:00:00"))
    out = tmp_path / "r.csv"
    res = runner.invoke(app, ["survey", "export", str(path), "--csv", str(out)])
    assert res.exit_code == 0, res.output
    rows = list(csv.DictReader(out.open()))
    assert [r["case_key"] for r in rows] == ["a", "b"] and "solution_json" not in rows[0]
    assert rows[0]["tf_days"] == "500.0" and rows[1]["tf_days"] == ""
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        res = runner.invoke(app, ["survey", "export", str(path), "--parquet", str(tmp_path / "r.parquet")])
        assert res.exit_code == 2 and "pyarrow" in res.output and "parquet" in res.output
        assert not (tmp_path / "r.parquet").exists()
    else:
        import pyarrow.parquet as pq

        res = runner.invoke(app, ["survey", "export", str(path), "--parquet", str(tmp_path / "r.parquet")])
        assert res.exit_code == 0, res.output
        assert pq.read_table(tmp_path / "r.parquet").num_rows == 2


def test_summary_json(tmp_path):
    path = tmp_path / "r.sqlite"
    with Store(path) as st:
        st.record(_row("a", tf=510.0))
        st.record(_row("b", tf=490.0, date="2029-02-01T00:00:00"))
    res = runner.invoke(app, ["survey", "summary", str(path), "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert data["best"][0]["tf_days"] == 490.0 and data["counts"]["total"] == 2
    assert runner.invoke(app, ["survey", "summary", str(path)]).exit_code == 0


def test_local_minima_ignores_failed_dates():
    rows = [{"status": s, "tf_days": tf} for s, tf in
            [("verified", 520), ("verified", 500), ("error", None), ("verified", 480), ("verified", 490),
             ("verified", 470), ("not_converged", 300.0)]]
    assert [r["tf_days"] for r in local_minima(rows)] == [470, 480]


@pytest.mark.parametrize("args, word", [
    (["survey", "run", "--targets", ",", "--from", "2029-01-01", "--to", "2029-02-01", "--step", "5"], "empty"),
    (["survey", "run", "--targets", "mars", "--from", "2029-03-01", "--to", "2029-02-01", "--step", "5"], "after"),
    (["survey", "run", "--targets", "mars", "--from", "2029-01-01", "--to", "2029-02-01", "--step", "0"], "--step"),
    (["survey", "run", "--targets", "mars,earth", "--from", "2029-01-01", "--to", "2029-02-01", "--step", "5"], "departure"),
    (["survey", "run", "--targets", "mars", "--from", "2029-01-01", "--to", "2029-02-01", "--step", "5",
      "--ac", "0"], "--ac"),
    (["survey", "run", "--targets", "mars", "--from", "2029-01-01", "--to", "2029-02-01", "--step", "5",
      "--method", "magic"], "--method"),
    (["survey", "run", "--targets", "mars", "--from", "2029-01-01", "--to", "2029-02-01", "--step", "5",
      "--scheduler", "localhost:8786"], "tcp://"),
    (["survey", "run", "--targets", "mars", "--from", "2029-01-01", "--to", "2029-02-01", "--step", "5",
      "--workers", "0"], "--workers"),
    (["window", "earth", "mars", "--from", "2029-03-01", "--to", "2029-02-01"], "after"),
    (["window", "earth", "earth", "--from", "2029-01-01", "--to", "2029-02-01"], "different"),
    (["window", "earth", "mars", "--from", "2029-01-01", "--to", "2029-02-01", "--report"], "--out"),
    (["study", "ac", "earth", "mars", "--depart", "2029-02-01", "--ac", "0.5,-1"], "--ac"),
    (["study", "ac", "earth", "mars", "--depart", "soon"], "--depart"),
])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, args, word):
    store = tmp_path / "results.sqlite"
    if args[0] == "survey":
        args = args + ["--store", str(store)]
    res = runner.invoke(app, args)
    assert res.exit_code == 2, res.output
    assert word in res.output and "Traceback" not in res.output
    assert list(tmp_path.iterdir()) == []


def test_store_in_a_missing_directory(tmp_path):
    missing = tmp_path / "nope" / "results.sqlite"
    res = runner.invoke(app, ["survey", "run", "--targets", "mars", "--from", "2029-01-01", "--to",
                              "2029-02-01", "--step", "5", "--store", str(missing)])
    assert res.exit_code == 2 and "does not exist" in res.output
    assert not (tmp_path / "nope").exists()
    res = runner.invoke(app, ["window", "earth", "mars", "--from", "2029-01-01", "--to", "2029-02-01",
                              "--out", str(tmp_path / "nope" / "w")])
    assert res.exit_code == 2 and "does not exist" in res.output
    assert list(tmp_path.iterdir()) == []


def _solution(converged, verification_passed, tf):
    import numpy as np

    import esail

    return esail.Solution(problem=None, method={}, converged=converged, solver_status="",
                          iterations=0, t_nodes=np.array([0.0, tf]), x_nodes=np.zeros((2, 6)),
                          kappa=np.zeros(1), pitch=np.zeros(1), clock=np.zeros(1),
                          verification={"passed": verification_passed})


def test_a_warm_start_stopped_before_convergence_still_gets_the_cold_solve():
    """A warm-started solve that hit its iteration cap may still pass verification (a feasible
    trajectory, not a proven optimum): the fallback must then solve cold too and keep the better
    (found on Earth -> Mars 2030-12-31: 586.7 d at the cap, 585.8 d cold)."""
    from types import SimpleNamespace

    from esail.sweeps.runner import solve_with_policy

    capped, cold = _solution(False, True, 10.1), _solution(True, True, 10.0)
    method = SimpleNamespace(max_iter=2000, solve_from_solution=lambda p, w, **kw: capped,
                             solve=lambda p: cold)
    sol, how = solve_with_policy(None, method, object(), "fallback")
    assert sol is cold and how == "previous+cold"
    done = _solution(True, True, 10.2)
    asked = {}

    def warm(p, w, **kw):
        asked.update(kw)
        return done

    method.solve_from_solution = warm
    assert solve_with_policy(None, method, object(), "fallback") == (done, "previous")
    # the warm start is capped, and retried with another barrier when it stalls
    from esail.sweeps.runner import WARM_MAX_ITER, WARM_STALL_ITER

    assert asked == {"max_iter": WARM_MAX_ITER, "stall_iter": WARM_STALL_ITER}


def test_solution_rank_orders_verified_optima_first():
    sol = _solution
    ranked = sorted([sol(False, False, 1.0), sol(True, False, 2.0), sol(False, True, 3.0),
                     sol(True, True, 5.0), sol(True, True, 4.0)], key=lambda s: s.rank)
    assert [(s.converged, s.verified, s.tf) for s in ranked] == [
        (True, True, 4.0), (True, True, 5.0), (False, True, 3.0), (True, False, 2.0), (False, False, 1.0)]


def test_local_cluster_workers_ignore_a_terminal_ctrl_c(default_sigint):
    # A terminal's Ctrl-C reaches the whole process group: the workers must leave it to this
    # process (which stops the run, exit 130, and closes the cluster) instead of each printing
    # a KeyboardInterrupt traceback.
    import signal

    from esail.sweeps.runner import DaskExecutor

    with DaskExecutor(workers=1) as executor:
        handlers = executor.client.run(lambda: signal.getsignal(signal.SIGINT) == signal.SIG_IGN)
        assert list(handlers.values()) == [True]
    assert signal.getsignal(signal.SIGINT) is not signal.SIG_IGN  # this process's own is back
