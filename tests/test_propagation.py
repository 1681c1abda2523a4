"""How bodies from orbital elements move (--propagation n-body|two-body), and the warning when
their elements are used far from their epoch."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from typer.testing import CliRunner

import esail
from esail import ESail, Rendezvous
from esail.cli.app import app
from esail.ephemeris import get_body, list_bodies
from esail.ephemeris.kepler import KeplerEphemeris
from esail.ephemeris.perturbed import PerturbedEphemeris
from esail.epochs import parse_epoch
from esail.errors import ElementsEpochWarning, InputError
from esail.problem import problem_from_dict
from esail.units import AU_KM

ROCK = """name = "Rock"
a_au = 1.30
e = 0.08
i_deg = 1.5
raan_deg = 50.0
argp_deg = 280.0
M_deg = 10.0
epoch = "{epoch}"
"""


def test_catalogue_asteroids_move_n_body_by_default_and_planets_do_not_change():
    assert isinstance(get_body("didymos"), PerturbedEphemeris)
    assert isinstance(get_body("didymos", propagation="two-body"), KeplerEphemeris)
    assert get_body("mars", propagation="two-body") is get_body("mars")
    assert "DE440" in get_body("didymos", ephemeris="de440").source
    with pytest.raises(InputError, match="n-body .* two-body"):
        get_body("didymos", propagation="three-body")
    rows = {r["name"]: r for r in list_bodies()}
    assert rows["Didymos"]["source"].startswith("N-body")
    assert list_bodies(propagation="two-body")[-1]["source"].startswith("Kepler")


def test_problems_record_their_propagation_and_old_files_read_as_two_body():
    p = Rendezvous("didymos", "2031-01-01", ESail(1.0), max_days=1500)
    assert p.propagation == "n-body" and p.to_dict()["propagation"] == "n-body"
    two = Rendezvous("didymos", "2031-01-01", ESail(1.0), max_days=1500, propagation="two-body")
    assert isinstance(two.tgt_body, KeplerEphemeris)
    again = problem_from_dict(two.to_dict())
    assert again.propagation == "two-body" and isinstance(again.tgt_body, KeplerEphemeris)
    # The two orbits part by 1e5 km within a few years of the elements' epoch (docs/ephemerides.md).
    et = parse_epoch("2033-01-01")
    gap_km = np.linalg.norm(p.tgt_body.state(et)[0] - two.tgt_body.state(et)[0]) * AU_KM
    assert 1e4 < gap_km < 1e7
    with pytest.raises(InputError, match="propagation"):
        Rendezvous("didymos", "2031-01-01", ESail(1.0), propagation="kepler")


def test_old_solution_files_load_with_two_body_asteroids():
    from esail.solution import Solution

    sol = esail.solve(Rendezvous("mars", "2029-02-01", ESail(1.0)))
    data = sol.to_dict()
    assert data["problem"]["propagation"] == "n-body"
    del data["problem"]["propagation"]  # as written before the key existed
    assert Solution.from_dict(data).problem.propagation == "two-body"


@pytest.fixture()
def old_rock(tmp_path):
    path = tmp_path / "rock.toml"
    path.write_text(ROCK.format(epoch="2008-01-01"), encoding="utf-8")
    return path


def test_elements_far_from_their_epoch_warn(old_rock):
    problem = Rendezvous(None, "2029-02-01", ESail(1.0), elements=str(old_rock), max_days=900)
    assert isinstance(problem.tgt_body, PerturbedEphemeris)  # an elements file moves N-body too
    with pytest.warns(ElementsEpochWarning, match="Rock: .* 2[12]\\.\\d years from their epoch 2008-01-01"):
        sol = esail.solve(problem)
    assert sol.converged
    assert len(sol.warnings) == 1 and "--kernel" in sol.warnings[0]


def test_elements_near_their_epoch_do_not_warn(tmp_path):
    path = tmp_path / "rock.toml"
    path.write_text(ROCK.format(epoch="2029-01-01"), encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("error", ElementsEpochWarning)
        sol = esail.solve(Rendezvous(None, "2029-02-01", ESail(1.0), elements=str(path), max_days=900))
    assert sol.warnings == []


def test_cli_prints_the_warning_and_puts_it_in_the_json(old_rock):
    result = CliRunner().invoke(app, ["transfer", "earth", "-", "--elements", str(old_rock),
                                      "--depart", "2029-02-01", "--max-days", "900", "--json", "-q",
                                      "--propagation", "two-body"])
    assert result.exit_code in (0, 3), result.output
    out = json.loads(result.stdout)
    assert out["problem"]["propagation"] == "two-body"
    assert len(out["warnings"]) == 1 and "two-body" in out["warnings"][0]
    assert "warning: Rock: its orbital elements" in result.stderr


def test_cli_refuses_propagation_beside_a_kernel():
    from esail.ephemeris.de421 import kernel_path

    result = CliRunner().invoke(app, ["state", "earth", "2029-01-01", "--kernel", str(kernel_path()),
                                      "--propagation", "two-body"])
    assert result.exit_code == 2 and "--propagation beside --kernel" in result.output


def test_state_warns_far_from_the_elements_epoch_and_names_the_model():
    runner = CliRunner()
    near = runner.invoke(app, ["state", "didymos", "2029-01-01", "--json"])
    assert near.exit_code == 0 and json.loads(near.stdout)["warnings"] == []
    assert json.loads(near.stdout)["source"].startswith("N-body (Sun + planets, JPL DE421)")
    far = runner.invoke(app, ["state", "didymos", "2029-01-01", "--json", "--propagation", "two-body"])
    assert far.exit_code == 0 and json.loads(far.stdout)["source"].startswith("Kepler")
    assert "2.6 years from their epoch" in far.stderr and "--kernel" in far.stderr


def test_a_close_planetary_encounter_is_fitted_with_nodes_packed_at_it():
    # Apophis passes 38 000 km from Earth on 2029-04-13: its N-body orbit bends there on a
    # scale of hours, which the uniform fit could follow only with 4e5 nodes and minutes (it
    # was refused at MAX_NODES). The fit packs its nodes at the pass instead (measured 2.1 s,
    # 3964 nodes, 4 bumps, 0.15 km), and the pass is real: the orbit after it is not the
    # two-body one.
    from esail.problem import _clip
    from esail.units import AU_KM

    problem = Rendezvous("apophis", "2028-01-01", ESail(1.0))
    source = problem.arrival_boundary.source
    fit = source.fit(*_clip(problem._reach_span(), source.span))
    assert fit.local_refinements >= 1 and fit.n_nodes < 10_000 and fit.max_error_km <= 1.0
    passing = parse_epoch("2029-04-13T21:46")
    assert any(abs(c - passing) < 86400.0 for c, _, _ in fit.stretch.bumps)
    et = passing + np.linspace(-2, 2, 401) * 86400.0
    got = np.asarray(fit.function.map(et.size)(et.reshape(1, -1))).T
    r_ref, _ = source.state(et)
    assert np.max(np.linalg.norm(got[:, :3] - r_ref, axis=1)) * AU_KM <= 1.0
    later = parse_epoch("2030-01-01")
    kepler = Rendezvous("apophis", "2028-01-01", ESail(1.0), propagation="two-body")
    r_two, _ = kepler.arrival_boundary.source.state(np.array([later]))
    r_n, _ = source.state(np.array([later]))
    assert np.linalg.norm(r_two - r_n) * AU_KM > 1e5  # km: the encounter moved it


def test_problem_files_hold_the_ephemeris_and_propagation(tmp_path):
    path = tmp_path / "p.json"
    path.write_text(json.dumps({"kind": "rendezvous", "target": "didymos", "depart": "2031-01-01",
                                "propagation": "two-body", "ephemeris": "de440"}), encoding="utf-8")
    from esail.problem import problem_from_file

    problem = problem_from_file(path)
    assert problem.propagation == "two-body" and "DE440" in problem.dep_body.source
    for flag, value in (("--propagation", "n-body"), ("--ephemeris", "de421")):
        result = CliRunner().invoke(app, ["transfer", "--problem", str(path), flag, value])
        assert result.exit_code == 2 and "--problem FILE replaces" in result.output, flag
