"""The boundary kinds through the user's doors (issue 13, section 2): ``esail transfer``'s
options to its printed summary (table and --json), their refusals, solution.json schema 2 (and
version-1 files still read), and window/survey cases keyed by their boundaries.

Real solves are Earth -> Mars 2029-02-01 at 1 mm/s^2 (the direct method: the hybrid's Bezier
stage cannot pose these kinds). Their reference figures (API, measured by the lead): the
rendezvous 503.89 d; the flyby 280.51 d with an arrival v-infinity of 8.14 km/s; the orbit
arrival 495.90 d; a 3 km/s departure excess 488.01 d; max-vinf within 400 d 12.10 km/s.
"""

import copy
import importlib.util
import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from esail.cli.app import app
from esail.methods.hybrid import Hybrid
from esail.problem import Rendezvous
from esail.solution import SCHEMA_VERSION, Solution

FIXTURE = Path(__file__).parent / "data" / "earth_mars_2029.json"  # schema version 1
EM = ("transfer", "earth", "mars", "--depart", "2029-02-01")


def run(*args):
    return CliRunner().invoke(app, list(args))


@pytest.fixture(autouse=True)
def wide_terminal(monkeypatch):
    monkeypatch.setenv("COLUMNS", "500")  # the summaries are checked unsqueezed
    monkeypatch.delenv("ESAIL_DEBUG", raising=False)


def returning(monkeypatch, make, seen=None):
    """Make Hybrid.solve return ``make(problem)`` (the CLI code runs for real); ``seen``
    collects the problems it was given."""
    def solve(self, problem):
        if seen is not None:
            seen.append(problem)
        return make(problem)
    monkeypatch.setattr(Hybrid, "solve", solve)


def one_line_error(res, *words):
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output
    for word in words:
        assert word in res.output, res.output


# ----------------------------------------------------------------------------- real solves
def test_flyby_with_c3_and_r_min_json_then_table(tmp_path, monkeypatch):
    """One solve drives --arrive flyby, --c3, --vinf-arrive-min and --r-min-au to both
    summaries; the written schema-2 file reads back with the same boundaries and verification."""
    out = tmp_path / "fly"
    args = (*EM, "--arrive", "flyby", "--c3", "9", "--vinf-arrive-min", "5", "--r-min-au", "0.95")
    res = run(*args, "--json", "--out", str(out), "--no-plots", "--max-time", "120", "--revs", "0")
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert data["schema_version"] == SCHEMA_VERSION == 2
    b = data["boundaries"]
    assert b["departure"]["kind"] == "vinf-bounded"
    assert b["departure"]["posed"]["c3_max_km2_s2"] == pytest.approx(9.0)
    assert b["departure"]["solved"]["vinf_speed_km_s"] <= 3.0 + 1e-3  # 1 m/s: the verified slack
    assert b["arrival"]["kind"] == "flyby" and b["arrival"]["posed"]["vinf_min_km_s"] == 5.0
    assert b["arrival"]["solved"]["vinf_speed_km_s"] >= 5.0 - 1e-3
    assert b["path"]["kind"] == "distance-limits" and b["path"]["solved"]["from"] == "verification"
    assert b["path"]["solved"]["min_r_au"] >= 0.95 - 100 / 1.496e8  # 100 km, the path slack
    v = data["verification"]
    assert v["velocity_miss_m_s"] is None and v["path_ok"] and v["departure_vinf_ok"]
    # A departure excess and a flyby never take longer than the zero-excess flyby (280.51 d).
    assert 100.0 < data["tf_days"] < 280.6

    saved = Solution.from_json(out / "solution.json")
    again = Solution.from_json(saved.to_json())
    assert again.boundary_record() == saved.boundary_record() == data["boundaries"]
    assert again.verification == saved.verification == v

    returning(monkeypatch, lambda problem: saved)
    res = run(*args)
    assert res.exit_code == 0, res.output
    for words in ("Earth -> Mars (flyby)", "v-inf <= 3 km/s (C3 <= 9 km^2/s^2), direction free: ",
                  "flyby (velocity free, v-inf >= 5 km/s): arrival v-inf ", "r >= 0.95 AU: flown 0.9",
                  "n/a (flyby: velocity free)", "VERIFIED"):
        assert words in res.stdout, res.stdout


def test_max_vinf_flyby_within_max_days():
    """The kinetic impactor: the largest arrival speed within 400 days, more than the
    minimum-time flyby's 8.14 km/s (measured 12.10 km/s)."""
    res = run(*EM, "--arrive", "flyby", "--objective", "max-vinf", "--max-days", "400", "--json", "--revs", "0",
              "--max-time", "120")
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    arrival = data["boundaries"]["arrival"]
    assert arrival["posed"]["objective"] == "max-vinf"
    assert arrival["solved"]["vinf_speed_km_s"] > 9.0
    assert data["verification"]["arrival_vinf_km_s"] == pytest.approx(arrival["solved"]["vinf_speed_km_s"], abs=1e-3)
    assert data["tf_days"] <= 400.0 + 1e-6


@pytest.mark.slow
def test_orbit_arrival_real_solve():
    """The orbit arrival (phase free), measured 495.90 d, below the rendezvous's 503.89 d."""
    res = run(*EM, "--arrive", "orbit", "--json", "--max-time", "200")
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert data["boundaries"]["arrival"]["kind"] == "orbit"
    assert data["tf_days"] < 503.89 + 0.1
    assert abs(data["boundaries"]["arrival"]["solved"]["shift_days"]) > 1.0


# ----------------------------------------------------------------------------- no solve
def test_options_map_onto_the_problem(tmp_path, monkeypatch):
    """--vinf-depart and --c3 (its square) bound the same excess; each option reaches
    Rendezvous(...), and a problem file's keys reach it too."""
    seen = []
    returning(monkeypatch, lambda problem: Solution.from_json(FIXTURE), seen)
    assert run(*EM, "--vinf-depart", "3").exit_code == 0
    assert run(*EM, "--c3", "9").exit_code == 0
    assert [p.departure_boundary.vinf_max_km_s for p in seen] == [3.0, 3.0]
    assert run(*EM, "--arrive", "flyby", "--vinf-arrive-min", "4", "--vinf-arrive-max", "9",
               "--r-min-au", "0.9", "--r-max-au", "1.7").exit_code in (0, 3)
    end = seen[-1].arrival_boundary
    assert (end.kind, end.vinf_min_km_s, end.vinf_max_km_s) == ("flyby", 4.0, 9.0)
    assert (seen[-1].path_limits.r_min_au, seen[-1].path_limits.r_max_au) == (0.9, 1.7)
    # With --problem FILE the file's keys pose them.
    f = tmp_path / "p.json"
    f.write_text(json.dumps({"kind": "rendezvous", "target": "mars", "depart": "2029-02-01",
                             "arrive": "flyby", "vinf_depart_km_s": 2.5, "r_min_au": 0.9}))
    assert run("transfer", "--problem", str(f)).exit_code in (0, 3)
    assert seen[-1].arrival_boundary.kind == "flyby"
    assert seen[-1].departure_boundary.vinf_max_km_s == 2.5 and seen[-1].path_limits.r_min_au == 0.9


def test_default_summary_names_its_boundaries(monkeypatch):
    returning(monkeypatch, lambda problem: Solution.from_json(FIXTURE))
    res = run(*EM)
    assert res.exit_code == 0, res.output
    assert "zero excess (leaves on Earth's orbit)" in res.stdout
    assert "rendezvous (position and velocity)" in res.stdout
    assert "distance from Sun" not in res.stdout  # no limit, no row
    assert "0.00102 m/s (tolerance 0.01)" in res.stdout


def test_orbit_summary_prints_the_phase_shift(monkeypatch):
    def orbit(problem):
        sol = Solution.from_json(FIXTURE)
        sol.problem = problem
        sol.info["boundaries"] = {"arrival": {"shift_tu": -0.36, "shift_days": -20.91}}
        return sol
    returning(monkeypatch, orbit)
    res = run(*EM, "--arrive", "orbit")
    assert res.exit_code == 0, res.output
    assert "orbit of Mars (phase free): the target's phase shift -20.91 days" in res.stdout
    res = run(*EM, "--arrive", "orbit", "--json")
    assert json.loads(res.stdout)["boundaries"]["arrival"]["solved"] == {"shift_days": -20.91}


@pytest.mark.parametrize("args, words", [
    (("--c3", "9", "--vinf-depart", "3"), ["--vinf-depart 3 and --c3 9", "give one of them"]),
    (("--c3", "-1"), ["--c3 -1", "0 or more"]),
    (("--vinf-depart", "-2"), ["--vinf-depart", "0 or more"]),
    (("--vinf-arrive-min", "5"), ["--vinf-arrive-min", "--arrive flyby"]),
    (("--arrive", "flyby", "--objective", "max-vinf"), ["max-vinf", "--max-days"]),
    (("--objective", "max-vinf", "--max-days", "400"), ["max-vinf", "--arrive flyby"]),
    (("--arrive", "landing"), ["--arrive", "rendezvous, flyby, orbit"]),
    (("--r-min-au", "1.2", "--r-max-au", "1.1"), ["r_min_au = 1.2", "r_max_au = 1.1"]),
])
def test_bad_boundary_options_are_refused(monkeypatch, args, words):
    returning(monkeypatch, lambda problem: pytest.fail("solved a refused problem"))
    one_line_error(run(*EM, *args), *words)


@pytest.mark.parametrize("flags", [("--vinf-depart", "3"), ("--arrive", "rendezvous"),
                                   ("--c3", "4"), ("--r-min-au", "0.9"),
                                   ("--objective", "min-time", "--arrive", "flyby")])
def test_boundary_options_beside_a_problem_file_are_refused(tmp_path, flags):
    f = tmp_path / "p.json"
    f.write_text(json.dumps({"kind": "rendezvous", "target": "mars", "depart": "2029-02-01"}))
    one_line_error(run("transfer", "--problem", str(f), *flags), "beside --problem FILE",
                   flags[0], "set the key in the file")


# ----------------------------------------------------------------------------- schema
def test_version_1_files_load_with_their_default_boundaries(tmp_path):
    """tests/data holds version-1 files: they read (and esail report draws them) as the
    zero-excess rendezvous they are, and rewrite as version 2."""
    data = json.loads(FIXTURE.read_text())
    assert data["schema_version"] == 1 and "boundaries" not in data
    sol = Solution.from_dict(data)
    record = sol.boundary_record()
    assert [record[s]["kind"] for s in ("departure", "arrival", "path")] == ["zero-excess", "rendezvous", "none"]
    assert record["arrival"]["solved"]["vinf_speed_km_s"] < 1e-5  # 1 cm/s: the rendezvous met
    rewritten = json.loads(sol.to_json())
    assert rewritten["schema_version"] == 2 and rewritten["boundaries"] == record
    assert Solution.from_dict(rewritten).boundary_record() == record
    if importlib.util.find_spec("plotly") is not None:
        old = tmp_path / "solution.json"
        old.write_text(FIXTURE.read_text())
        res = run("report", str(old), "-o", str(tmp_path / "r.html"), "--json")
        assert res.exit_code == 0, res.output
        assert (tmp_path / "r.html").stat().st_size > 10_000


def test_a_boundaries_record_that_disagrees_with_its_problem_is_refused():
    data = json.loads(Solution.from_json(FIXTURE).to_json())
    data["boundaries"]["arrival"]["kind"] = "flyby"
    with pytest.raises(Exception) as info:
        Solution.from_dict(data)
    assert "boundaries.arrival.kind='flyby'" in str(info.value) and "rendezvous" in str(info.value)
    bad = copy.deepcopy(data)
    bad["boundaries"] = ["departure"]
    with pytest.raises(Exception, match="boundaries"):
        Solution.from_dict(bad)


# ----------------------------------------------------------------------------- sweeps
def fake_cases(monkeypatch):
    """Replace the runner's solve of a case: build its problem (so the boundaries reach
    Rendezvous), record it, and store a verified row."""
    from esail.sweeps import runner

    built = []

    def solve_case(case, warm_json=None, policy="fallback"):
        built.append(runner.build_problem(case))
        return {**runner.case_row(case), "status": "verified", "converged": 1, "verified": 1,
                "tf_days": 480.0, "departure_tdb": case.depart_tdb, "arrival_tdb": case.depart_tdb}
    monkeypatch.setattr(runner, "solve_case", solve_case)
    return built


def test_survey_cases_are_keyed_by_their_boundaries(tmp_path, monkeypatch):
    """Two surveys that differ only in --vinf-depart or --arrive share no stored case; the
    default case's key is the one stores written before the boundaries hold."""
    import sqlite3

    built = fake_cases(monkeypatch)
    store = tmp_path / "s.sqlite"
    base = ("survey", "run", "--targets", "mars", "--from", "2029-02-01", "--to", "2029-02-01",
            "--step", "10", "--store", str(store), "--workers", "1", "--json")
    for extra in ((), ("--vinf-depart", "3"), ("--c3", "9"), ("--arrive", "flyby")):
        res = run(*base, *extra)
        assert res.exit_code == 0, res.output
    keys = sorted(k for (k,) in sqlite3.connect(store).execute("SELECT case_key FROM results"))
    assert keys == sorted([
        "earth>mars|2029-02-01T00:00:00|ac=1|direct|esail/free/pitch<=90|max_days=auto",
        "earth>mars|2029-02-01T00:00:00|ac=1|direct|esail/free/pitch<=90|max_days=auto|vinf_depart=3",
        "earth>mars|2029-02-01T00:00:00|ac=1|direct|esail/free/pitch<=90|max_days=auto|arrive=flyby"])
    # --c3 9 is the --vinf-depart 3 case: found in the store, not solved again
    assert len(built) == 3
    assert [(p.arrival_boundary.kind, p.departure_boundary.vinf_max_km_s) for p in built] == [
        ("rendezvous", 0.0), ("rendezvous", 3.0), ("flyby", 0.0)]


def test_window_passes_its_boundaries_to_every_case(monkeypatch):
    built = fake_cases(monkeypatch)
    res = run("window", "earth", "mars", "--from", "2029-02-01", "--to", "2029-02-21", "--step", "10",
              "--refine", "0", "--workers", "1", "--method", "direct", "--arrive", "orbit",
              "--vinf-depart", "2", "--json")
    assert res.exit_code == 0, res.output
    assert len(built) == 3
    assert all(p.arrival_boundary.kind == "orbit" and p.departure_boundary.vinf_max_km_s == 2.0 for p in built)
    case = json.loads(res.stdout)["case"]
    assert (case["arrive"], case["vinf_depart_km_s"]) == ("orbit", 2.0)
    assert all("|arrive=orbit|vinf_depart=2" in r["case_key"] for r in json.loads(res.stdout)["grid"])


@pytest.mark.parametrize("args, words", [
    (("--arrive", "landing"), ["--arrive 'landing'", "rendezvous, flyby, orbit"]),
    (("--vinf-depart", "1", "--c3", "1"), ["give one of them"]),
    (("--vinf-depart", "-1"), ["--vinf-depart", "0 or more"]),
])
def test_window_refuses_bad_boundaries(args, words):
    res = run("window", "earth", "mars", "--from", "2029-02-01", "--to", "2029-02-21", *args)
    one_line_error(res, *words)


@pytest.mark.slow
def test_window_with_a_departure_excess_real_solves(tmp_path):
    """Two dates with a 3 km/s excess, the second warm-started from the first (measured
    488.01 and 479.76 days, against 503.89 d for the first date's zero-excess rendezvous)."""
    res = run("window", "earth", "mars", "--from", "2029-02-01", "--to", "2029-02-11", "--step", "10",
              "--refine", "0", "--workers", "1", "--method", "direct", "--vinf-depart", "3", "--json")
    assert res.exit_code == 0, res.output
    grid = json.loads(res.stdout)["grid"]
    assert [r["status"] for r in grid] == ["verified", "verified"]
    assert grid[0]["tf_days"] == pytest.approx(488.01, abs=0.5)
    assert grid[1]["warm_start"] == "previous"
