"""Reading a saved solution: version, shapes and values checked, one line per mistake (issue
12, item 4). The reference file is tests/data/earth_mars_2029.json (30 segments)."""

import copy
import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from esail.cli.app import app
from esail.errors import InputError
from esail.solution import Solution

REFERENCE = Path(__file__).parent / "data" / "earth_mars_2029.json"
GOOD = json.loads(REFERENCE.read_text())


def damaged(change):
    data = copy.deepcopy(GOOD)
    change(data)
    return data


def refused(data, *words):
    with pytest.raises(InputError) as info:
        Solution.from_dict(data)
    message = str(info.value)
    assert "\n" not in message
    for word in words:
        assert word in message, message


@pytest.mark.parametrize("version", [None, 3, "1", 0, True])
def test_an_unknown_or_missing_schema_version_is_refused(version):
    def change(d):
        d.pop("schema_version")
        if version is not None:
            d["schema_version"] = version
    refused(damaged(change), "schema_version", "reads solution schema_version 1 or 2")


@pytest.mark.parametrize("key, cut, expected", [
    ("x_canonical", lambda a: a[:-1], "(31, 6)"),
    ("t_tu", lambda a: a[:-1], "(30, 6)"),  # then the states no longer match the times
    ("kappa", lambda a: a[:-2], "(30,)"),
    ("x_canonical", lambda a: [row[:5] for row in a], "(31, 6)"),
])
def test_inconsistent_raw_shapes_are_refused(key, cut, expected):
    def change(d):
        d["raw"][key] = cut(d["raw"][key])
    refused(damaged(change), "raw.", "shape", expected)


@pytest.mark.parametrize("key", ["t_tu", "x_canonical", "pitch_rad"])
@pytest.mark.parametrize("bad", [float("nan"), None])
def test_non_finite_raw_values_are_refused(key, bad):
    def change(d):
        if key == "x_canonical":
            d["raw"][key][3][1] = bad
        else:
            d["raw"][key][3] = bad
    refused(damaged(change), f"raw.{key}", "non-finite")


def test_wrong_top_level_types_are_refused():
    refused(damaged(lambda d: d.update(converged="yes")), "converged=")
    refused(damaged(lambda d: d.update(raw=[1, 2])), "raw=")
    refused([GOOD], "JSON object")


@pytest.mark.parametrize("text, word", [("[]", "an array"), ("null", "null")])
def test_cli_report_refuses_bad_files_in_one_line(tmp_path, text, word):
    path = tmp_path / "solution.json"
    path.write_text(text)
    res = CliRunner().invoke(app, ["report", str(path), "-o", str(tmp_path / "r.html")])
    assert res.exit_code == 2, res.output
    assert res.output.count("\n") == 1 and word in res.output and str(path) in res.output


def test_cli_report_refuses_a_nan_trajectory(tmp_path):
    path = tmp_path / "solution.json"
    path.write_text(json.dumps(damaged(lambda d: d["raw"]["x_canonical"][0].__setitem__(0, float("nan")))))
    res = CliRunner().invoke(app, ["report", str(path), "-o", str(tmp_path / "r.html")])
    assert res.exit_code == 2, res.output
    assert "raw.x_canonical" in res.output and "Traceback" not in res.output
    assert not (tmp_path / "r.html").exists()
