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
