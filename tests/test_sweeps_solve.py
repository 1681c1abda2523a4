"""Sweeps that solve: a launch window, resuming a killed survey, the same survey on a real
Dask cluster (scheduler and two workers as separate processes), the a_c study.

Kept small (Earth -> Mars, a few dates, one initial guess per cold solve); the full synodic
window and the study's a_c finding are behind ``-m slow``.
"""

import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from esail.cli.app import app
from esail.sweeps.runner import supports_free_departure

runner = CliRunner()
SRC = str(Path(__file__).resolve().parents[1] / "src")
ONE_MINUTE_DAYS = 1.0 / 1440.0
SURVEY = ["survey", "run", "--targets", "mars", "--from", "2029-02-01", "--to", "2029-03-23",
          "--step", "25", "--chain", "2", "--candidates", "1", "--max-iter", "500"]  # 3 dates: chains [02-01, 02-26], [03-23]


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + os.pathsep + env.get("PYTHONPATH", "")
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


def _esail(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "esail", *args], env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _rows(path):
    db = sqlite3.connect(path)
    try:
        return {r[0]: r[1:] for r in db.execute(
            "SELECT case_key, status, tf_days, attempts, departure_tdb FROM results")}
    finally:
        db.close()


@pytest.fixture(scope="module")
def resumed_store(tmp_path_factory):
    """A survey killed with SIGKILL after its first stored case, then run again to the end."""
    path = tmp_path_factory.mktemp("survey") / "results.sqlite"
    args = SURVEY + ["--store", str(path), "--workers", "1"]
    proc = _esail(*args)
    deadline = time.monotonic() + 600
    first = {}
    while time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.2)
        if path.exists():
            try:
                first = _rows(path)
            except sqlite3.OperationalError:  # the schema is being created
                continue
            if first:
                break
    killed = proc.poll() is None
    if killed:
        proc.send_signal(signal.SIGKILL)
    proc.communicate()
    assert first, "the survey stored no case before the deadline"
    res = _esail(*args)
    out, err = res.communicate(timeout=900)
    assert res.returncode == 0, err
    return {"path": path, "killed_mid_run": killed and len(first) < 3, "first": first, "stderr": err}


def test_killed_survey_resumes_with_every_case_once(resumed_store):
    path = resumed_store["path"]
    rows = _rows(path)
    assert resumed_store["killed_mid_run"], "the survey finished before it could be killed"
    assert len(rows) == 3  # case_key is the primary key: one row per case
    assert all(a == 1 for _, _, a, _ in rows.values()), rows  # nothing solved twice
    assert all(s == "verified" for s, _, _, _ in rows.values()), rows
    for key, (s, tf, _, _) in resumed_store["first"].items():  # rows from before the kill are kept
        assert rows[key][1] == pytest.approx(tf, abs=ONE_MINUTE_DAYS)
    db = sqlite3.connect(path)
    assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    db.close()
    # once more: nothing left to do
    res = runner.invoke(app, SURVEY + ["--store", str(path), "--workers", "1", "--json"])
    assert res.exit_code == 0, res.output
    assert '"skipped": 3' in res.output and '"finished"' not in res.output


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture()
def dask_cluster(tmp_path):
    pytest.importorskip("distributed")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    procs = [subprocess.Popen(dask + ["--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                              env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for i in range(2):
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                 "--nworkers", "1", "--no-dashboard", "--host", "127.0.0.1",
                 "--local-directory", str(tmp_path / f"w{i}")],
                env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(address, timeout="60s") as client:  # both workers up before the survey starts
            client.wait_for_workers(2, timeout=120)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_survey_on_a_dask_cluster_matches_the_local_run(resumed_store, dask_cluster, tmp_path):
    path = tmp_path / "distributed.sqlite"
    proc = _esail(*SURVEY, "--store", str(path), "--scheduler", dask_cluster)
    out, err = proc.communicate(timeout=900)
    assert proc.returncode == 0, err
    assert "Dask scheduler" in err and "2 workers" in err
    local, remote = _rows(resumed_store["path"]), _rows(path)
    assert set(local) == set(remote)
    for key in local:
        assert remote[key][0] == local[key][0]
        assert remote[key][1] == pytest.approx(local[key][1], abs=ONE_MINUTE_DAYS)
    db = sqlite3.connect(path)
    workers = {w for (w,) in db.execute("SELECT worker FROM results")}
    db.close()
    assert len(workers) == 2  # two chains ran on two worker processes


def test_small_window_finds_the_2029_minimum_and_writes_its_files(tmp_path):
    out = tmp_path / "w"
    res = runner.invoke(app, ["window", "earth", "mars", "--from", "2029-01-22", "--to", "2029-04-20",
                              "--step", "22", "--workers", "1", "--candidates", "1", "--max-iter", "500",
                              "--refine", "1", "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    import json

    data = json.loads(res.stdout)
    grid = data["grid"]
    assert len(grid) == 5 and all(r["status"] == "verified" for r in grid)
    tf = [r["tf_days"] for r in grid]
    k = tf.index(min(tf))
    assert 0 < k < len(tf) - 1  # an interior minimum
    assert all(a > b for a, b in zip(tf[:k], tf[1:k + 1])) and all(a < b for a, b in zip(tf[k:], tf[k + 1:]))
    # before the minimum the arrival date hardly moves: leaving earlier only adds coasting
    assert grid[0]["arrival_tdb"][:7] == grid[k]["arrival_tdb"][:7] or tf[0] - tf[k] > 0.8 * (k * 22)
    assert 460 < min(tf) < 490  # days; study: 476 d for an unstated date at 1 mm/s^2
    best = data["best"]
    assert best["tf_days"] <= min(tf) + ONE_MINUTE_DAYS
    assert supports_free_departure()
    ref = [r for r in data["refined"] if r]
    assert ref and ref[0]["status"] == "verified"
    assert ref[0]["tf_days"] <= min(tf) + ONE_MINUTE_DAYS  # never worse than the grid point
    lo, hi = grid[k - 1]["depart_tdb"], grid[k + 1]["depart_tdb"]
    assert lo <= ref[0]["departure_tdb"] <= hi
    for name in ("window.csv", "window.json", "window.png", "window.sqlite", "best/solution.json"):
        assert (out / name).exists(), name


@pytest.mark.slow
def test_window_over_one_synodic_period_has_one_clear_minimum(tmp_path):
    import json

    res = runner.invoke(app, ["window", "earth", "mars", "--from", "2028-09-01", "--to", "2030-10-20",
                              "--step", "30", "--out", str(tmp_path / "w"), "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    ok = [r for r in data["grid"] if r["status"] == "verified"]
    assert len(ok) >= 0.9 * len(data["grid"])
    tf = [r["tf_days"] for r in ok]
    minima = [i for i in range(1, len(tf) - 1) if tf[i] <= tf[i - 1] and tf[i] <= tf[i + 1]]
    assert len(minima) == 1, tf
    assert data["best"]["tf_days"] <= min(tf) + ONE_MINUTE_DAYS


@pytest.mark.slow
def test_ac_study_reproduces_the_steep_low_ac_gain(tmp_path):
    import json

    res = runner.invoke(app, ["study", "ac", "earth", "mars", "--depart", "2029-03-13",
                              "--ac", "0.5,0.6,1.0,1.1", "--json"])
    rows = {r["ac_mm_s2"]: r for r in json.loads(res.stdout)["rows"]}
    assert all(r["status"] == "verified" for r in rows.values()), rows
    low = rows[0.5]["tf_days"] - rows[0.6]["tf_days"]
    high = rows[1.0]["tf_days"] - rows[1.1]["tf_days"]
    assert low > 0 and high > 0
    assert low > 5 * high  # the study: ~400 d against ~13 d (different, unstated launch date)
    # Measured with the default (hybrid) method: 0.5 -> 1114.8 d, 0.6 -> 608.0 d (-507 d);
    # 1.0 -> 476.0 d, 1.1 -> 463.4 d (-12.5 d). The direct method's guesses find only a
    # 4037 d family at 0.5 mm/s^2.
