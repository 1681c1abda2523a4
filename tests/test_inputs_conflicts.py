"""Conflicting target inputs are refused, never silently resolved (issue 12, item 1).

With ``--elements FILE`` the file defines the target: TARGET / BODY must be omitted (``-``)
or name the file's body, and ``--kernel`` beside it is an error.
"""

import json

import pytest
from typer.testing import CliRunner

from esail.cli.app import app
from esail.errors import InputError
from esail.problem import Rendezvous

runner = CliRunner()

ROCK = ('name = "Rock"\nnumber = 999001\na_au = 1.4\ne = 0.1\ni_deg = 3.0\nraan_deg = 10.0\n'
        'argp_deg = 20.0\nM_deg = 30.0\nepoch = "2030-01-01"\n')


@pytest.fixture
def rock(tmp_path):
    path = tmp_path / "rock.toml"
    path.write_text(ROCK)
    return str(path)


def test_a_target_the_elements_file_does_not_define_is_refused(rock):
    with pytest.raises(InputError, match=r"target \(TARGET\)='jupiter' does not match .*Rock"):
        Rendezvous("jupiter", "2030-01-01", elements=rock)


@pytest.mark.parametrize("label", [None, "", "-"])
def test_an_omitted_target_is_recorded_as_the_files_body(rock, label):
    problem = Rendezvous(label, "2030-01-01", elements=rock)
    assert problem.tgt_body.name == "Rock"
    assert problem.to_dict()["target"] == "Rock"


@pytest.mark.parametrize("label", ["rock", "ROCK", "999001"])
def test_the_files_name_or_number_is_accepted(rock, label):
    assert Rendezvous(label, "2030-01-01", elements=rock).to_dict()["target"] == "Rock"


def test_kernel_beside_elements_is_refused(rock, tmp_path):
    with pytest.raises(InputError, match=r"kernel \(--kernel\).*elements \(--elements\).*give one"):
        Rendezvous("rock", "2030-01-01", elements=rock, kernel=str(tmp_path / "any.bsp"))


def test_cli_state_refuses_a_body_the_file_does_not_define(rock):
    res = runner.invoke(app, ["state", "mars", "2030-01-01", "--elements", rock])
    assert res.exit_code == 2, res.output
    assert "BODY='mars' does not match" in res.output and "Traceback" not in res.output
    res = runner.invoke(app, ["state", "-", "2030-01-01", "--elements", rock, "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["body"] == "Rock"


def test_cli_state_refuses_kernel_with_elements(rock, tmp_path):
    res = runner.invoke(app, ["state", "rock", "2030-01-01", "--elements", rock,
                              "--kernel", str(tmp_path / "any.bsp")])
    assert res.exit_code == 2, res.output
    assert "--kernel and --elements" in res.output


def test_cli_transfer_refuses_a_target_the_file_does_not_define(rock):
    res = runner.invoke(app, ["transfer", "earth", "jupiter", "--depart", "2030-01-01",
                              "--elements", rock])
    assert res.exit_code == 2, res.output
    assert "does not match" in res.output


@pytest.mark.parametrize("extra", [["--kernel", "x.bsp"], ["--elements", "rock.toml"],
                                   ["--max-days", "300"],
                                   ["--depart-between", "2029-01-01", "2029-03-01"]])
def test_cli_transfer_problem_file_refuses_options_it_would_ignore(tmp_path, extra):
    path = tmp_path / "p.json"
    path.write_text(json.dumps({"kind": "rendezvous", "target": "mars", "depart": "2029-02-01"}))
    res = runner.invoke(app, ["transfer", "--problem", str(path), *extra])
    assert res.exit_code == 2, res.output
    assert "--problem FILE replaces" in res.output


@pytest.mark.parametrize("content, word", [(b"\xff\xfe\x00binary", "not a text file"),
                                           (("[" * 100_000 + "]" * 100_000).encode(), "nested too deeply")])
def test_unreadable_elements_files_are_one_line_errors(tmp_path, content, word):
    path = tmp_path / "rock.json"
    path.write_bytes(content)
    with pytest.raises(InputError, match=word):
        Rendezvous("-", "2030-01-01", elements=str(path))
