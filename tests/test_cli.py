"""The command line: every command's happy path and its bad-input path."""

import json

import pytest
from typer.testing import CliRunner

from esail.cli.app import app

runner = CliRunner()


def run(*args):
    return runner.invoke(app, list(args))


def test_version():
    res = run("--version")
    assert res.exit_code == 0 and res.output.startswith("esail ")


def test_bodies_lists_planets_and_the_whole_catalog():
    res = run("bodies", "--json")
    assert res.exit_code == 0, res.output
    rows = json.loads(res.stdout)
    names = {r["name"].lower() for r in rows}
    assert {"earth", "mars", "jupiter", "didymos", "dionysus", "phaethon"} <= names
    assert sum(1 for r in rows if r["kind"] == "asteroid") == 19
    assert run("bodies").exit_code == 0


def test_state_json_is_de421_in_km():
    res = run("state", "mars", "2029-02-01", "--json")
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert data["frame"] == "ECLIPJ2000" and "DE421" in data["source"]
    r = data["position_km"]
    assert 1.3 < (sum(x * x for x in r) ** 0.5) / 149597870.7 < 1.7
    assert run("state", "didymos", "2031-01-01").exit_code == 0


@pytest.mark.parametrize("args, word", [
    (("state", "marz", "2029-02-01"), "Mars"),
    (("state", "mars", "2060-01-01"), "2053"),
    (("state", "mars", "2029-02-30"), "DATE"),
    (("sail", "--ac", "0"), "ac"),
    (("sail", "--ac", "1", "--alpha-max", "120"), "alpha"),
    (("sail", "--r", "-1"), "--r"),
    (("transfer", "earth", "mars", "--depart", "2029-02-01", "--ac", "-1"), "ac"),
    (("transfer", "earth", "earth", "--depart", "2029-02-01"), "different"),
    (("transfer", "earth", "mars"), "--depart"),
    (("transfer", "earth", "mars", "--depart", "someday"), "depart"),
    (("transfer", "earth", "marz", "--depart", "2029-02-01"), "Mars"),
    (("transfer", "earth", "mars", "--depart", "2029-02-01", "--throttle", "half"), "throttle"),
    (("transfer", "earth", "mars", "--depart", "2029-02-01", "--segments", "1"), "segments"),
    (("transfer", "earth", "mars", "--depart", "2050-01-01", "--max-days", "5000"), "ephemeris"),
    (("transfer", "earth", "mars", "--depart", "2029-02-01", "--method", "magic"), "method"),
    (("transfer", "--problem", "/nonexistent/problem.json"), "no such file"),
    (("transfer", "earth", "mars", "--depart-between", "2029-03-01", "2029-02-01"), "earliest"),
    (("transfer", "earth", "mars", "--depart-between", "2029-03-01", "soon"), "depart-between"),
])
def test_bad_input_exits_nonzero_with_one_line_reason(args, word):
    res = run(*args)
    assert res.exit_code == 2, res.output
    assert word in res.output
    assert "Traceback" not in res.output


def test_sail_numbers():
    res = run("sail", "--ac", "1", "--r", "2", "--json")
    data = json.loads(res.stdout)
    assert data["max_radial_mm_s2"] == pytest.approx(0.5)
    assert data["max_transverse_mm_s2"] == pytest.approx(0.125)
    assert data["cone_half_angle_deg"] == pytest.approx(19.4712, abs=1e-4)
    capped = json.loads(run("sail", "--alpha-max", "30", "--json").output)
    assert capped["cone_half_angle_deg"] < 19.47


def test_point_to_point_problem_file(tmp_path):
    import math

    from esail.ephemeris.kepler import OrbitalElements, elements_to_state
    from esail.units import TU_DAYS

    el = dict(a_au=1.2, e=0.1, i_deg=2.0, raan_deg=0.0, argp_deg=0.0, M_deg=0.0)
    r0, v0 = elements_to_state(OrbitalElements(**el))
    dm = math.degrees(1.2**-1.5 * 120.0 / TU_DAYS)
    rf, vf = elements_to_state(OrbitalElements(**{**el, "M_deg": dm}))
    f = tmp_path / "p.json"
    f.write_text(json.dumps({"r0": list(r0), "v0": list(v0), "rf": list(rf), "vf": list(vf),
                             "tf_days": 120.0, "ac_mm_s2": 1.0}))
    res = run("transfer", "--problem", str(f), "--json", "--segments", "20")
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert data["tf_days"] == pytest.approx(120.0)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"r0": [1, 0, 0]}))
    res = run("transfer", "--problem", str(bad))
    assert res.exit_code == 2 and "lacks" in res.output


def test_transfer_writes_files_and_never_overwrites_a_good_result(tmp_path):
    out = tmp_path / "em"
    res = run("transfer", "earth", "mars", "--depart", "2029-02-01", "--out", str(out), "--json")
    assert res.exit_code == 0, res.output
    data = json.loads((out / "solution.json").read_text())
    for key in ("esail_version", "problem", "method", "converged", "solver_status", "iterations",
                "solve_time_s", "tf_days", "departure_tdb", "arrival_tdb", "verification",
                "trajectory"):
        assert key in data
    for key in ("position_miss_km", "velocity_miss_m_s", "max_segment_defect_km", "max_control_violation"):
        assert key in data["verification"]
    good = (out / "solution.json").read_text()
    # A solve that cannot converge (one iteration allowed) must not replace the good one.
    from esail.methods import Direct
    from esail.problem import Rendezvous

    failed = Direct(max_iter=1, candidates=1).solve(Rendezvous("mars", depart="2029-02-01"))
    assert not failed.converged
    paths = failed.write(out)
    assert paths["solution"].endswith("solution.failed.json")
    assert (out / "solution.json").read_text() == good
    assert json.loads((out / "solution.failed.json").read_text())["converged"] is False


def test_user_elements_file_for_state_and_transfer_validation(tmp_path):
    f = tmp_path / "rock.toml"
    f.write_text('name = "Rock"\na_au = 1.4\ne = 0.1\ni_deg = 3.0\nraan_deg = 10.0\n'
                 'argp_deg = 20.0\nM_deg = 30.0\nepoch = "2030-01-01"\n')
    res = run("state", "rock", "2030-06-01", "--elements", str(f), "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["body"] == "Rock"
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "Bad"\na_au = 1.4\ne = 1.5\ni_deg = 3.0\nraan_deg = 10.0\n'
                   'argp_deg = 20.0\nM_deg = 30.0\nepoch = "2030-01-01"\n')
    res = run("state", "bad", "2030-06-01", "--elements", str(bad))
    assert res.exit_code == 2 and "e" in res.output
    res = run("transfer", "earth", "rock", "--depart", "2030-01-01", "--elements", str(bad))
    assert res.exit_code == 2


@pytest.mark.parametrize("args, word", [
    (("transfer", "earth", "mars", "--depart", "2029-02-01", "--method", "bezier", "--degree", "3"), "degree"),
    (("transfer", "earth", "mars", "--depart", "2029-02-01", "--method", "bezier", "--check-points", "5"), "check_points"),
    (("transfer", "earth", "mars", "--depart", "2029-02-01", "--method", "direct", "--degree", "10"), "--degree"),
    (("transfer", "earth", "mars", "--depart", "2029-02-01", "--method", "bezier", "--throttle", "on"), "hybrid"),
    (("study", "degree", "earth", "mars", "--depart", "2029-02-01", "--degrees", "6:x"), "--degrees"),
    (("study", "degree", "earth", "mars", "--depart", "2029-02-01", "--degrees", "2:8"), "--degrees"),
])
def test_bezier_bad_input_is_named(args, word):
    res = run(*args)
    assert res.exit_code == 2, res.output
    assert word in res.output and "Traceback" not in res.output


def test_bezier_infeasible_request_is_reported_not_solved():
    """2 mm/s^2 does not reach Mars within 200 days (though the angular-momentum bound, 160 d,
    allows it): no shape, exit code 1, a clear reason. 0.05 mm/s^2 fails that bound (6405 d):
    refused before any solve, exit code 2."""
    shape = ("--max-days", "200", "--method", "bezier", "--revs", "0", "--check-points", "40",
             "--degree", "8", "--json")
    res = run("transfer", "earth", "mars", "--depart", "2029-02-01", "--ac", "2", *shape)
    assert res.exit_code == 1, res.output
    assert "no feasible shape" in res.output or "infeasible" in res.output
    assert "Traceback" not in res.output
    res = run("transfer", "earth", "mars", "--depart", "2029-02-01", "--ac", "0.05", *shape)
    assert res.exit_code == 2 and "no trajectory reaches the target" in res.output, res.output


def test_study_degree_json_rows():
    res = runner.invoke(app, ["study", "degree", "earth", "mars", "--depart", "2029-02-01",
                              "--degrees", "6:8:2", "--revs", "0", "--check-points", "40", "--json"])
    assert res.exit_code == 0, res.output
    rows = json.loads(res.stdout)["rows"]
    assert [r["degree"] for r in rows] == [6, 8]
    for r in rows:
        assert 400.0 < r["tf_days"] < 700.0
        # Feasibility is what the dense check says (degree 6 on 40 points sits right at it).
        assert r["feasible"] == (r["max_violation"] <= 1e-3)
        assert r["position_miss_km"] > 0.0 and r["iterations"] > 0
    assert rows[1]["feasible"] and rows[1]["tf_days"] < rows[0]["tf_days"]
