"""Problem files and sail parameters: every malformed input is one InputError line naming the
file, the key and the fix (issue 12, items 2 and 3)."""

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from esail.cli.app import app
from esail.errors import InputError
from esail.problem import PointToPoint, Rendezvous

problem_from_file = PointToPoint.from_file  # reads either kind
from esail.sail import ESail, PhotonSail, make_sail, sail_from_dict

P2P = {"kind": "point_to_point", "r0": [1.0, 0.0, 0.0], "v0": [0.0, 1.0, 0.0],
       "rf": [-0.634, 1.386, 0.0], "vf": [-0.735, -0.336, 0.0], "max_days": 2000}
RDV = {"kind": "rendezvous", "departure": "earth", "target": "mars", "depart": "2029-02-01",
       "ac_mm_s2": 0.5, "max_days": 900}


def write(tmp_path, data, name="problem.json"):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return path


def refused(path, *words):
    with pytest.raises(InputError) as info:
        problem_from_file(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message
    for word in words:
        assert word in message, message
    return message


# ------------------------------------------------------------------ rendezvous files
def test_a_rendezvous_file_refuses_a_misspelt_key(tmp_path):
    """The tester's typo: acc_mm_s2 solved at the default 1 mm/s^2."""
    refused(write(tmp_path, {**RDV, "acc_mm_s2": 0.2}), "acc_mm_s2", "unknown", "ac_mm_s2")
    problem = problem_from_file(write(tmp_path, RDV))  # spelt right, the file is read as written
    assert isinstance(problem, Rendezvous)
    assert problem.tgt_body.name == "Mars" and problem.sail.ac_mm_s2 == 0.5
    assert problem.max_days_used == 900.0


def test_a_rendezvous_file_without_a_target_is_refused(tmp_path):
    data = {k: v for k, v in RDV.items() if k != "target"}
    refused(write(tmp_path, data), "lacks target")


def test_a_rendezvous_file_without_a_departure_epoch_is_refused(tmp_path):
    data = {k: v for k, v in RDV.items() if k != "depart"}
    refused(write(tmp_path, data), "lacks depart")


@pytest.mark.parametrize("key, value", [("target", 499), ("depart_et", "917870400"), ("kernel", 5)])
def test_a_rendezvous_file_checks_value_types(tmp_path, key, value):
    refused(write(tmp_path, {**RDV, key: value}), f"{key}=")


# ------------------------------------------------------------ point-to-point files
@pytest.mark.parametrize("value", [["0.5", 0.0, 0.0], [1.0, True, 0.0]])
def test_vector_components_must_be_numbers(tmp_path, value):
    refused(write(tmp_path, {**P2P, "r0": value}), "r0=", "three")


def test_vectors_from_python_refuse_strings_too():
    with pytest.raises(InputError, match="v0="):
        PointToPoint(r0=[1, 0, 0], v0=["0", "1", "0"], rf=[-0.6, 1.4, 0], vf=[-0.7, -0.3, 0])
    ok = PointToPoint(r0=np.array([1, 0, 0]), v0=(0, 1, 0), rf=[-0.6, 1.4, 0], vf=[-0.7, -0.3, 0])
    assert ok.r0.dtype == float


@pytest.mark.parametrize("key", ["ac_mm_s2", "alpha_max_deg"])
def test_true_is_not_a_sail_parameter(tmp_path, key):
    refused(write(tmp_path, {**P2P, key: True}), key)


@pytest.mark.parametrize("text, word", [("[1, 2, 3]", "an array"), ('"r0"', "a string"),
                                        ("null", "null")])
def test_json_that_is_not_an_object_is_refused(tmp_path, text, word):
    refused(write(tmp_path, text), word)


def test_binary_file_and_directory_are_refused(tmp_path):
    binary = tmp_path / "blob.json"
    binary.write_bytes(bytes(range(256)))
    refused(binary, "not a text file")
    refused(tmp_path, "not a regular file")


def test_deep_nesting_is_refused_not_a_recursion_error(tmp_path):
    refused(write(tmp_path, "[" * 100_000 + "]" * 100_000), "nested too deeply")


def test_cli_transfer_problem_errors_are_one_line(tmp_path):
    res = CliRunner().invoke(app, ["transfer", "--problem", str(write(tmp_path, {**RDV, "acc_mm_s2": 1}))])
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert res.output.count("\n") == 1 and "acc_mm_s2" in res.output


# ------------------------------------------------------------------------ sail layer
@pytest.mark.parametrize("cls", [ESail, PhotonSail])
@pytest.mark.parametrize("kwargs", [{"ac_mm_s2": True}, {"alpha_max_deg": True}])
def test_sail_parameters_refuse_bool(cls, kwargs):
    """bool is an int to Python: True passed as 1 mm/s^2 and as a 1-degree pitch cap."""
    with pytest.raises(InputError, match=next(iter(kwargs))):
        cls(**kwargs)


def test_sail_numpy_numbers_are_accepted():
    assert ESail(ac_mm_s2=np.float32(0.5), alpha_max_deg=np.int64(60)).ac_mm_s2 == 0.5


def test_make_sail_and_sail_from_dict_refuse_unknown_keys_and_non_tables():
    with pytest.raises(InputError, match="acc_mm_s2"):
        make_sail("esail", acc_mm_s2=1.0)
    with pytest.raises(InputError, match="sail description"):
        sail_from_dict(["esail"])


@pytest.mark.parametrize("cls", [ESail, PhotonSail])
@pytest.mark.parametrize("r", [math.inf, math.nan, 0.0, -1.0, True])
def test_bubble_refuses_a_distance_that_is_not_finite_and_positive(cls, r):
    with pytest.raises(InputError, match="r="):
        cls().bubble(r)


def test_cli_sail_refuses_infinite_r():
    res = CliRunner().invoke(app, ["sail", "--r", "inf"])
    assert res.exit_code == 2, res.output
    assert "--r=" in res.output
