"""Loose ends of the robustness work: conflicting options refused, esail report keeping the
files manifest true, escaped names, damaged stores, shared window stores, a light CLI start-up,
point-to-point epochs and the exit code of an unpropagatable elements file."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from esail.cli.app import app

FIXTURE = Path(__file__).parent / "data" / "earth_mars_2029.json"


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


@pytest.fixture(autouse=True)
def wide_terminal(monkeypatch):
    monkeypatch.setenv("COLUMNS", "500")
    monkeypatch.delenv("ESAIL_DEBUG", raising=False)


# ----------------------------------------------------------------------------- start-up
def test_cli_start_up_imports_no_numpy_nor_the_methods():
    """``esail --help`` builds every help text; NumPy and the method modules cost ~0.1 s."""
    code = ("import sys, esail.cli.app; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('numpy', 'casadi', 'scipy', 'matplotlib', 'dask') or m.startswith('esail.methods')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_default_method_has_one_source():
    import esail.defaults
    import esail.methods

    assert esail.methods.DEFAULT_METHOD == esail.defaults.DEFAULT_METHOD
    assert tuple(esail.methods.METHODS) == esail.defaults.METHOD_NAMES
    assert f"Default: {esail.defaults.DEFAULT_METHOD}." in " ".join(run("transfer", "--help").output.split())


# ----------------------------------------------------------------------------- point-to-point epochs
def _point_to_point(sol):
    from esail.problem import PointToPoint
    from esail.solution import Solution

    x = sol.x_nodes
    p2p = PointToPoint(r0=x[0, :3], v0=x[0, 3:6], rf=x[-1, :3], vf=x[-1, 3:6],
                       sail=sol.problem.sail, name="states")
    return Solution(problem=p2p, method=sol.method, converged=True, solver_status="test",
                    iterations=0, t_nodes=sol.t_nodes, x_nodes=sol.x_nodes, kappa=sol.kappa,
                    pitch=sol.pitch, clock=sol.clock)


def test_point_to_point_solution_json_has_no_placeholder_epochs(tmp_path):
    from esail.solution import Solution

    sol = _point_to_point(Solution.from_json(FIXTURE))
    sol.write(tmp_path)
    data = json.loads((tmp_path / "solution.json").read_text())
    assert data["departure_tdb"] is None and data["arrival_tdb"] is None
    assert "2000-01-01" not in json.dumps({k: data[k] for k in data if k != "raw"})
    again = Solution.from_json(tmp_path / "solution.json")
    assert again.tf_days == pytest.approx(sol.tf_days, abs=1e-9)
    # a file written before (placeholder J2000 + 0 dates) still reads back
    data["departure_tdb"], data["arrival_tdb"] = "2000-01-01T12:00:00", "2000-05-01T12:00:00"
    assert Solution.from_dict(data).problem.kind == "point_to_point"
    # a rendezvous keeps its dates
    assert Solution.from_json(FIXTURE).to_dict()["departure_tdb"].startswith("2029-02-01")


# ----------------------------------------------------------------------------- user strings through Rich
MARKUP = "[/oops] [bold]Rock[/]"


def _store_row(key, target="mars", status="verified", tf=500.0):
    return {"case_key": key, "kind": "survey", "departure": "earth", "target": target,
            "depart_tdb": "2029-01-01T00:00:00", "depart_et": 0.0, "ac_mm_s2": 1.0, "method": "direct",
            "status": status, "converged": int(status in ("verified", "unverified")),
            "verified": int(status == "verified"), "tf_days": tf,
            "departure_tdb": "2029-01-01T00:00:00", "arrival_tdb": "2030-05-16T00:00:00"}


def test_survey_summary_prints_target_names_as_text(tmp_path):
    from esail.sweeps.store import Store

    path = tmp_path / "[red]s.sqlite"
    with Store(path) as st:
        st.record(_store_row("k1", target=MARKUP))
    res = run("survey", "summary", path)
    assert res.exit_code == 0, res.output
    assert "earth->[/oops] [bold]Rock[/]" in res.output
    assert "[red]s.sqlite" in res.output


def test_case_progress_prints_target_names_as_text(capsys):
    from esail.cli.sweeping import CaseProgress

    with CaseProgress(1, "survey") as prog:
        prog.event("result", {"target": MARKUP, "depart_tdb": "2029-01-01T00:00:00",
                              "ac_mm_s2": 1.0, "status": "verified", "tf_days": 500.0})
    assert MARKUP in capsys.readouterr().err


def test_report_prints_the_problem_name_as_text(tmp_path):
    from esail.solution import Solution

    sol = _point_to_point(Solution.from_json(FIXTURE))
    sol.problem.name = MARKUP
    sol.write(tmp_path)
    res = run("report", tmp_path / "solution.json")
    assert res.exit_code == 0, res.output
    assert f"{MARKUP}: " in res.output


# ----------------------------------------------------------------------------- unpropagatable orbit
def test_an_orbit_kepler_cannot_propagate_is_bad_input_naming_the_file(tmp_path, monkeypatch):
    import esail.ephemeris.kepler as kepler
    from esail.errors import ConvergenceError

    rock = tmp_path / "rock.toml"
    rock.write_text('name = "Rock"\nnumber = 999001\na_au = 1.4\ne = 0.1\ni_deg = 3.0\n'
                    'raan_deg = 10.0\nargp_deg = 20.0\nM_deg = 30.0\nepoch = "2030-01-01"\n')

    def fails(mean_anomaly, e):
        raise ConvergenceError(f"Kepler's equation left a residual of 0.1 rad for e={e!r}.")

    monkeypatch.setattr(kepler, "solve_kepler", fails)
    res = run("state", "rock", "2030-01-01", "--elements", rock, "--json")
    assert res.exit_code == 2, res.output
    assert json.loads(res.stdout)["error"]["kind"] == "input"
    assert res.stderr.startswith("error: Kepler's equation") and f"--elements {rock}" in res.stderr
    assert res.stderr.count("\n") == 1


# ----------------------------------------------------------------------------- options that would be ignored
@pytest.fixture
def no_solving(monkeypatch):
    """Refusals come before anything is solved: a solve or a sweep fails the test."""
    import esail.sweeps.runner as runner
    from esail.methods import Bezier, Direct, Hybrid

    def solved(*args, **kwargs):
        raise AssertionError("solved although the options should have been refused")

    for cls in (Bezier, Direct, Hybrid):
        monkeypatch.setattr(cls, "solve", solved)
    monkeypatch.setattr(runner, "open_executor", solved)


@pytest.mark.parametrize("extra, flags", [
    (["--ac", "1"], "--ac"),  # the default's value, given explicitly, is refused too
    (["--throttle", "on"], "--throttle"),
    (["--sail", "photon"], "--sail"),
    (["--alpha-max", "60", "--ac", "0.5"], "--ac, --alpha-max"),
])
def test_transfer_problem_file_refuses_sail_options(tmp_path, no_solving, extra, flags):
    f = tmp_path / "p.json"
    f.write_text(json.dumps({"r0": [1, 0, 0], "v0": [0, 1, 0], "rf": [0, 1.5, 0], "vf": [-0.8, 0, 0],
                             "ac_mm_s2": 2.0}))
    res = run("transfer", "--problem", f, *extra)
    assert res.exit_code == 2, res.output
    assert res.stderr.startswith(f"error: {flags} beside --problem FILE: the file's sail keys")
    assert res.stderr.count("\n") == 1


WINDOW = ("window", "earth", "mars", "--from", "2029-01-01", "--to", "2029-01-21")
SURVEY = ("survey", "run", "--targets", "mars", "--from", "2029-01-01", "--to", "2029-01-21",
          "--step", "10")
STUDY = ("study", "ac", "earth", "mars", "--depart", "2029-02-01", "--ac", "0.9,1")


@pytest.mark.parametrize("args, word", [
    ([*WINDOW, "--method", "bezier", "--segments", "40"], "--segments with --method bezier"),
    ([*WINDOW, "--method", "bezier", "--chain", "2"], "--chain with --method bezier"),
    ([*WINDOW, "--retry-failed"], "--retry-failed re-solves"),
    ([*WINDOW, "--scheduler", "tcp://127.0.0.1:1", "--workers", "1"], "--workers sizes a local cluster"),
    ([*SURVEY, "--method", "bezier", "--candidates", "2", "--max-iter", "100"],
     "--candidates, --max-iter with --method bezier"),
    ([*SURVEY, "--method", "bezier", "--chain", "12"], "--chain with --method bezier"),
    ([*SURVEY, "--scheduler", "tcp://127.0.0.1:1", "--workers", "1"], "--workers sizes a local cluster"),
    ([*STUDY, "--method", "bezier", "--segments", "40"], "--segments with --method bezier"),
    ([*STUDY, "--scheduler", "tcp://127.0.0.1:1", "--workers", "1"], "--workers sizes a local cluster"),
])
def test_sweeps_refuse_options_no_case_would_use(tmp_path, no_solving, monkeypatch, args, word):
    if args[0] == "survey":
        args = [*args, "--store", tmp_path / "s.sqlite"]
    res = run(*args)
    assert res.exit_code == 2, res.output
    assert word in res.stderr and res.stderr.count("\n") == 1


def test_survey_bezier_options_apply_when_another_method_uses_them(tmp_path, no_solving):
    res = run(*SURVEY, "--method", "bezier,direct", "--segments", "40", "--store", tmp_path / "s.sqlite")
    assert res.exit_code == 4 and "solved although" in res.stderr  # accepted: it reached the sweep


# ----------------------------------------------------------------------------- damaged stores
def test_damage_quick_check_misses_is_a_one_line_store_error(tmp_path):
    """quick_check does not read index contents: bytes flipped in the index's cells pass it,
    then the summary's queries meet them (malformed image, or text that is not UTF-8)."""
    import sqlite3

    from esail.sweeps.store import Store

    path = tmp_path / "s.sqlite"
    with Store(path) as st:
        for i in range(5):
            st.record(_store_row(f"k{i}", tf=500.0 + i))
    db = sqlite3.connect(path)
    db.execute("PRAGMA wal_checkpoint(TRUNCATE)")  # every page in the main file
    root = db.execute("SELECT rootpage FROM sqlite_master WHERE name='results_target'").fetchone()[0]
    page = db.execute("PRAGMA page_size").fetchone()[0]
    db.close()
    good = path.read_bytes()
    damaged = []
    for offset in range(root * page - 1, root * page - 40, -1):  # the index's cells end its page
        blob = bytearray(good)
        blob[offset] ^= 0xFF
        path.write_bytes(bytes(blob))
        db = sqlite3.connect(path)
        passes = [r[0] for r in db.execute("PRAGMA quick_check")] == ["ok"]
        db.close()
        res = run("survey", "summary", path)
        if passes and res.exit_code != 0:
            damaged.append((offset, res.exit_code, res.stderr))
    assert len(damaged) > 10
    for offset, code, err in damaged:
        assert code == 2 and err.startswith(f"error: STORE {path}: the store is damaged ("), (offset, err)
        assert err.count("\n") == 1


# ----------------------------------------------------------------------------- window --out
def test_a_refused_store_leaves_no_new_out_directory(tmp_path, no_solving, monkeypatch):
    import esail.sweeps.store as store
    from esail.sweeps.store import StoreError

    def refuse(directory, name, path):
        raise StoreError(f"{name} {path}: cannot create files in {directory} (test); choose a writable directory.")

    monkeypatch.setattr(store, "probe_dir", refuse)  # the Store's own check; check_out_dir passes
    for args in ([*WINDOW], [*STUDY]):
        out = tmp_path / f"new-{args[0]}"
        res = run(*args, "--out", out, "--workers", "1")
        assert res.exit_code == 2, res.output
        assert "cannot create files" in res.stderr
        assert not out.exists()


def test_window_dates_another_run_holds_are_noted_not_a_traceback(tmp_path, monkeypatch):
    """Two windows on one --out split the dates; the dates the other run holds have no row yet."""
    from esail.cli import sweeping as sw
    from esail.methods import Bezier, Direct, Hybrid
    from esail.sweeps.cases import date_grid
    from esail.sweeps.store import Store

    def solved(*args, **kwargs):
        raise AssertionError("solved a date the other run holds")

    for cls in (Bezier, Direct, Hybrid):
        monkeypatch.setattr(cls, "solve", solved)
    out = tmp_path / "w"
    out.mkdir()
    tmpl = sw.template("earth", "mars", ac=1.0, method="hybrid", sail="esail", throttle="free",
                       alpha_max=90.0, max_days=None, segments=None).replace(kind="window")
    with Store(out / "window.sqlite", name="--out") as other:  # the other run: alive, this process
        for et in date_grid("2029-01-01", "2029-01-21", 10):
            assert other.claim(tmpl.replace(depart_et=float(et)).key())[1] == "claimed"
        res = run("--debug", *WINDOW, "--out", out, "--workers", "1", "--json")
    assert res.exit_code == 1, res.output  # no date verified by this run
    result = json.loads(res.stdout)
    assert result["grid"] == [] and result["best"] is None
    assert any("3 of 3 dates left to another run" in n for n in result["notes"])
    assert "Traceback" not in res.output and "internal error" not in res.output


def test_repair_skips_dates_another_run_holds():
    from esail.sweeps.cases import Case
    from esail.sweeps.window import dominated, repair_chains
    from esail.units import DAY_S

    def row(i, status, tf):
        return {"case_key": f"k{i}", "depart_et": i * 10 * DAY_S, "status": status, "tf_days": tf}

    # date 0 arrives 35 days after date 3 does: dominated; dates 1 and 2 are the other run's
    rows = [row(0, "verified", 400.0), None, None, row(3, "verified", 335.0)]
    assert dominated(rows) == [0]
    tmpl = Case(departure="earth", target="mars", depart_et=0.0, ac_mm_s2=1.0, method="direct",
                sail="esail", throttle="free", alpha_max_deg=90.0)
    chains = repair_chains(tmpl, [r["depart_et"] if r else i * 10 * DAY_S for i, r in enumerate(rows)], rows)
    assert [c.warm_key for c in chains] == ["k3"] and len(chains[0]) == 1


# ----------------------------------------------------------------------------- esail report and the manifest
def _sha(path):
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _manifest_is_true(directory):
    data = json.loads((directory / "solution.json").read_text())
    for name, entry in data["files"].items():
        assert entry["sha256"] == _sha(directory / name), name
    return data


def test_report_beside_the_solution_joins_its_manifest(tmp_path):
    from esail.solution import STAGING_PREFIX, Solution

    Solution.from_json(FIXTURE).write(tmp_path)
    before = json.loads((tmp_path / "solution.json").read_text())
    (tmp_path / "report.html").write_text("an older report")  # replaced, not trusted
    res = run("report", tmp_path / "solution.json", "--png", tmp_path, "--dpi", "40", "--json")
    assert res.exit_code == 0, res.output
    after = _manifest_is_true(tmp_path)
    assert set(after["files"]) == {"trajectory.csv", "report.html", "trajectory_3d.png", "top_view.png",
                                   "controls.png", "states.png", "thrust.png", "force_bubble.png"}
    assert {k: v for k, v in after.items() if k != "files"} == {k: v for k, v in before.items() if k != "files"}
    assert not list(tmp_path.glob(STAGING_PREFIX + "*")) and not list(tmp_path.glob(".*.png.*"))
    assert set(json.loads(res.stdout)) == {"report", "trajectory_3d", "top_view", "controls",
                                           "states", "thrust", "force_bubble"}
    # written elsewhere: the solution.json is left as it is
    text = (tmp_path / "solution.json").read_bytes()
    (tmp_path / "elsewhere").mkdir()
    res = run("report", tmp_path / "solution.json", "-o", tmp_path / "elsewhere" / "r.html")
    assert res.exit_code == 0, res.output
    assert (tmp_path / "elsewhere" / "r.html").stat().st_size > 1000
    assert (tmp_path / "solution.json").read_bytes() == text


def test_report_of_another_json_does_not_replace_the_files_of_solution_json(tmp_path):
    from esail.solution import Solution

    sol = Solution.from_json(FIXTURE)
    sol.write(tmp_path, report=True)
    (tmp_path / "copy.json").write_text(sol.to_json())
    res = run("report", tmp_path / "copy.json")  # default: report.html beside it
    assert res.exit_code == 2, res.output
    assert "report.html" in res.stderr and "belong to" in res.stderr
    _manifest_is_true(tmp_path)


def test_sweep_figures_keep_the_last_good_png_when_the_write_fails(tmp_path, monkeypatch):
    import esail.solution
    import esail.sweeps.plots as plots

    rows = [{"ac_mm_s2": a, "tf_days": t, "status": "verified"} for a, t in ((0.8, 600.0), (1.0, 500.0))]
    result = {"grid": [{"depart_tdb": "2029-01-01T00:00:00", "departure_tdb": "2029-01-01T00:00:00",
                        "tf_days": 500.0, "status": "verified"}], "refined": [], "best": None}
    monkeypatch.setattr(plots, "_shared", lambda: None)  # the module's own figures
    for write, name in ((lambda p, tf: plots.study_figure([{**rows[0], "tf_days": tf}, rows[1]], p), "study.png"),
                        (lambda p, tf: plots.window_figure({**result, "grid": [{**result["grid"][0], "tf_days": tf}]}, p),
                         "window.png")):
        path = tmp_path / name
        write(path, 600.0)
        good = path.read_bytes()
        assert good.startswith(b"\x89PNG")

        def full_disk(src, dst):
            raise OSError(28, "No space left on device")

        with monkeypatch.context() as m:
            m.setattr(esail.solution.os, "replace", full_disk)
            with pytest.raises(OSError):
                write(path, 450.0)  # another figure: it must not replace the good one half-way
        assert path.read_bytes() == good
        assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
