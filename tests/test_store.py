"""The survey store refuses what it cannot use before writing or solving, and runs sharing a
store split its cases (issue 12)."""

import collections
import csv
import io
import json
import sqlite3
import threading
import time

import pytest
from typer.testing import CliRunner

from esail.cli.app import app
from esail.sweeps import store as store_mod
from esail.sweeps.cases import Case
from esail.sweeps.store import Store

from test_save import read_only

runner = CliRunner()

ONE_CASE = ["survey", "run", "--targets", "mars", "--from", "2029-02-01", "--to", "2029-02-01",
            "--step", "5", "--workers", "1"]


def _row(key, status="verified", tf=500.0):
    return {"case_key": key, "kind": "survey", "departure": "earth", "target": "mars",
            "depart_tdb": "2029-01-01T00:00:00", "depart_et": 0.0, "ac_mm_s2": 1.0, "method": "direct",
            "status": status, "converged": int(status in ("verified", "unverified")),
            "verified": int(status == "verified"), "tf_days": tf, "solution_json": "x" * 3000}


def _filled(path, n=300):
    with Store(path) as st:
        for i in range(n):
            st.record(_row(f"k{i:04d}", tf=400.0 + i))
    db = sqlite3.connect(path)
    db.execute("PRAGMA wal_checkpoint(TRUNCATE)")  # every page in the main file
    db.close()
    return path


def _one_line_error(res, *words):
    assert res.exit_code == 2, res.output
    assert isinstance(res.exception, SystemExit), res.exception
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.output
    for w in words:
        assert w in lines[0], res.output


def _commands(path, tmp_path):
    return {"summary": ["survey", "summary", str(path)],
            "export": ["survey", "export", str(path), "--csv", str(tmp_path / "out.csv")],
            "run": ONE_CASE + ["--store", str(path)]}


# ---------------------------------------------------------------------- foreign or damaged
def test_foreign_sqlite_file_with_our_table_names_is_refused_untouched(tmp_path):
    path = tmp_path / "theirs.sqlite"
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT)")
    db.execute("CREATE TABLE results (case_key TEXT PRIMARY KEY, status TEXT)")
    db.execute("INSERT INTO meta VALUES ('schema_version', '1')")
    db.commit()
    db.close()
    before = path.read_bytes()
    for name, args in _commands(path, tmp_path).items():
        _one_line_error(runner.invoke(app, args), "not an esail result store")
        assert path.read_bytes() == before, name  # not switched to WAL, nothing written
    assert sorted(p.name for p in tmp_path.iterdir()) == ["theirs.sqlite"]


def test_damaged_store_is_refused_with_one_line_and_not_modified(tmp_path):
    path = _filled(tmp_path / "s.sqlite")
    size = path.stat().st_size
    with open(path, "r+b") as fh:  # a torn page in the middle of the results
        fh.seek((size // 2) // 4096 * 4096)
        fh.write(bytes(range(256)) * 16)
    before = path.read_bytes()
    for name, args in _commands(path, tmp_path).items():
        _one_line_error(runner.invoke(app, args), str(path), "damaged")
        assert path.read_bytes() == before, name
    assert not (tmp_path / "out.csv").exists()


def test_a_store_without_its_marker_but_written_by_esail_is_still_ours(tmp_path):
    """Stores made before the application id: accepted, and marked on the first write."""
    path = tmp_path / "old.sqlite"
    with Store(path) as st:
        st.record(_row("a"))
    db = sqlite3.connect(path)
    db.execute("PRAGMA application_id=0")
    db.execute("DROP TABLE claims")
    db.commit()
    db.close()
    with Store(path, create=False) as st:
        assert st.counts()["verified"] == 1
    with Store(path) as st:
        assert st.claim("b") == (None, "claimed")
    assert sqlite3.connect(path).execute("PRAGMA application_id").fetchone()[0] == store_mod.APPLICATION_ID


# ---------------------------------------------------------------------- read-only stores
@pytest.fixture()
def no_solving(monkeypatch):
    """Fail the test if any case reaches a solver."""
    from esail.sweeps import runner as runner_mod

    def solve_case(*args, **kwargs):
        raise AssertionError("a case was solved: the input should have been refused first")

    monkeypatch.setattr(runner_mod, "solve_case", solve_case)


@pytest.mark.parametrize("what", ["file", "directory"])
def test_read_only_store_is_refused_before_solving(tmp_path, what, no_solving):
    folder = tmp_path / "d"
    folder.mkdir()
    path = folder / "s.sqlite"
    with Store(path) as st:
        st.record(_row("a"))
    before = path.read_bytes()
    with read_only(path if what == "file" else folder):
        res = runner.invoke(app, ONE_CASE + ["--store", str(path), "--json"])
        _one_line_error(res, str(path), "cannot")
        res = runner.invoke(app, ["survey", "summary", str(path), "--json"])
        assert res.exit_code == 0 and json.loads(res.output)["counts"]["verified"] == 1
    assert path.read_bytes() == before


# ---------------------------------------------------------------------- two runs, one store
class _FakeExecutor:
    """Cases "solved" in the calling thread after a short sleep; every solve is counted."""

    slots = 1

    def __init__(self, solves, lock):
        self.queue = collections.deque()
        self.n = 0
        self.solves, self.lock = solves, lock

    def submit(self, fn, case, warm, policy):
        self.n += 1
        self.queue.append((self.n, case))
        return self.n

    def next_completed(self):
        from esail.sweeps.runner import case_row

        token, case = self.queue.popleft()
        time.sleep(0.02)
        with self.lock:
            self.solves[case.key()] += 1
        return token, case_row(case) | {"status": "verified", "converged": 1, "verified": 1, "tf_days": 300.0}


def test_two_runs_on_one_store_solve_each_case_once(tmp_path):
    from esail.sweeps.runner import run_chains

    path = tmp_path / "s.sqlite"
    Store(path).close()
    base = Case(departure="earth", target="mars", depart_et=0.0, ac_mm_s2=1.0)
    chains = [[base.replace(depart_et=float(86400 * (10 * c + d))) for d in range(3)] for c in range(6)]
    solves, lock = collections.Counter(), threading.Lock()
    barrier = threading.Barrier(2)
    stats = []

    def one_run():
        with Store(path) as st:  # its own connection, as a second process would have
            barrier.wait()
            stats.append(run_chains(iter(chains), st, _FakeExecutor(solves, lock)))

    threads = [threading.Thread(target=one_run) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert len(stats) == 2
    keys = {c.key() for chain in chains for c in chain}
    assert set(solves) == keys and set(solves.values()) == {1}, solves
    assert all(s.get("finished", 0) > 0 for s in stats), stats  # split, not all done by one
    with Store(path, create=False) as st:
        assert st.counts()["verified"] == len(keys)
        assert {r["attempts"] for r in st.rows()} == {1}
        assert st.db.execute("SELECT COUNT(*) FROM claims").fetchone()[0] == 0


def test_claims_of_a_killed_run_are_taken_over(tmp_path):
    import subprocess
    import socket

    path = tmp_path / "s.sqlite"
    first, second = Store(path), Store(path)
    assert first.claim("k") == (None, "claimed")
    assert second.claim("k") == (None, "taken")  # its owner is alive and its lease runs
    first.db.execute("UPDATE claims SET owner=? WHERE case_key='k'", ("elsewhere:1:ab",))
    assert second.claim("k") == (None, "taken")  # another host: the lease decides
    first.db.execute("UPDATE claims SET expires_unix=? WHERE case_key='k'", (time.time() - 1,))
    assert second.claim("k") == (None, "claimed")  # expired
    proc = subprocess.Popen(["true"])
    proc.wait()
    second.db.execute("UPDATE claims SET owner=? WHERE case_key='k'", (f"{socket.gethostname()}:{proc.pid}:ab",))
    assert first.claim("k") == (None, "claimed")  # its owner process is gone
    second.record(_row("k"))
    assert second.claim("k") == ("verified", "solved")
    first.close()  # an interrupted run leaves nothing held
    assert second.db.execute("SELECT COUNT(*) FROM claims").fetchone()[0] == 0
    second.close()


# ---------------------------------------------------------------------- export and JSON
def test_export_csv_to_stdout_and_with_the_umask_mode(tmp_path, monkeypatch):
    from esail.solution import default_file_mode

    path = tmp_path / "s.sqlite"
    with Store(path) as st:
        st.record(_row("a"))
        st.record(_row("b", "not_converged", None))
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(app, ["survey", "export", str(path), "--csv", "-"])
    assert res.exit_code == 0, res.output
    assert not (tmp_path / "-").exists()
    rows = list(csv.DictReader(io.StringIO(res.stdout)))
    assert [r["case_key"] for r in rows] == ["a", "b"] and [r["verified"] for r in rows] == ["1", "0"]
    out = tmp_path / "e.csv"
    assert runner.invoke(app, ["survey", "export", str(path), "--csv", str(out)]).exit_code == 0
    assert out.stat().st_mode & 0o777 == default_file_mode()


def test_rows_read_back_real_booleans(tmp_path):
    with Store(tmp_path / "s.sqlite") as st:
        st.record(_row("a"))
        st.record(_row("b", "unverified"))
        assert st.row("a")["verified"] is True and st.row("b")["verified"] is False
        assert [r["converged"] for r in st.rows()] == [True, True]
        assert json.dumps(st.row("b")["converged"]) == "true"


def test_window_past_the_ephemeris_is_refused_before_solving(tmp_path, no_solving):
    res = runner.invoke(app, ["window", "earth", "mars", "--from", "2051-01-01", "--to", "2054-06-01",
                              "--step", "30", "--workers", "1", "--out", str(tmp_path / "w")])
    _one_line_error(res, "--to", "outside the ephemeris")
    res = runner.invoke(app, ["survey", "run", "--targets", "mars", "--from", "1890-01-01", "--to", "1900-01-01",
                              "--step", "100", "--workers", "1", "--store", str(tmp_path / "s.sqlite")])
    _one_line_error(res, "--from", "outside the ephemeris")


def test_window_json_says_window(tmp_path):
    out = tmp_path / "w"
    res = runner.invoke(app, ["window", "earth", "mars", "--from", "2029-02-01", "--to", "2029-02-01",
                              "--method", "direct", "--refine", "0", "--workers", "1", "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    saved = json.loads((out / "window.json").read_text())
    assert saved["case"]["kind"] == "window"
    assert saved["grid"][0]["verified"] is True and saved["grid"][0]["converged"] is True
