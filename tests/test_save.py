"""Nothing saved is lost: what may replace a saved solution, the files that belong to it, and
--out checked before the solve (issue 12)."""

import contextlib
import copy
import hashlib
import json
import os
import subprocess
from pathlib import Path

import pytest
from typer.testing import CliRunner

import esail
from esail.cli.app import app
from esail.errors import InputError

DATA = Path(__file__).parent / "data"
FIXTURE = DATA / "earth_mars_2029.json"  # verified Earth -> Mars 2029-02-01 (tests/data/README.md)

runner = CliRunner()


def _solution(grade: str):
    """The fixture as a verified, verified-only (feasible, solver stopped early),
    converged-but-unverified or failed result: the grades of Solution.rank, best first."""
    sol = esail.Solution.from_json(FIXTURE)
    sol.verification = copy.deepcopy(sol.verification)
    sol.verification["passed"] = grade in ("verified", "verified_only")
    sol.converged = grade in ("verified", "unverified")
    sol.solver_status = "Solve_Succeeded" if sol.converged else "Maximum_Iterations_Exceeded"
    return sol


@contextlib.contextmanager
def read_only(path: Path):
    """Make ``path`` unwritable, for root too (root ignores permission bits: the immutable
    attribute binds it). Skips the test where neither works."""
    mode = path.stat().st_mode
    os.chmod(path, 0o555 if path.is_dir() else 0o444)
    immutable = False
    if os.geteuid() == 0:
        immutable = subprocess.run(["chattr", "+i", str(path)], capture_output=True).returncode == 0
        if not immutable:
            os.chmod(path, mode)
            pytest.skip("running as root without chattr: cannot make a path read-only")
    try:
        yield path
    finally:
        if immutable:
            subprocess.run(["chattr", "-i", str(path)], check=True)
        os.chmod(path, mode)


def _hidden(out: Path) -> list[str]:
    return sorted(p.name for p in out.iterdir() if p.name.startswith("."))


# ---------------------------------------------------------------------- what may replace what
def test_only_an_equal_or_better_grade_replaces_a_saved_solution(tmp_path):
    grades = ["verified", "verified_only", "unverified", "failed"]
    for old in grades:
        for new in grades:
            out = tmp_path / f"{old}-{new}"
            _solution(old).write(out)
            before = {p.name: p.read_bytes() for p in out.iterdir()}
            paths = _solution(new).write(out)
            replaces = grades.index(new) <= grades.index(old)
            if replaces:
                assert paths["solution"] == str(out / "solution.json"), (old, new)
                assert "trajectory" in paths
                assert not (out / "solution.failed.json").exists()
            else:  # the worse result is kept aside, with no CSV of its own
                assert set(paths) == {"solution"}, (old, new)
                assert paths["solution"] == str(out / "solution.failed.json")
                assert {p.name: p.read_bytes() for p in out.iterdir() if p.name != "solution.failed.json"} == before
                kept = json.loads((out / "solution.failed.json").read_text())
                assert kept["converged"] == (new == "unverified") and kept["files"] == {}
            saved = json.loads((out / "solution.json").read_text())
            assert saved["converged"] == ((new if replaces else old) in ("verified", "unverified"))


def test_unverified_cli_result_keeps_the_verified_one(tmp_path):
    """The tester's case: exit 3 (Bezier, unverified) after a verified direct solve."""
    out = tmp_path / "em"
    _solution("verified").write(out)
    good = (out / "solution.json").read_bytes()
    res = runner.invoke(app, ["transfer", "earth", "mars", "--depart", "2029-02-01", "--method", "direct",
                              "--segments", "4", "--out", str(out), "--no-plots", "--json"])
    assert res.exit_code in (1, 3), res.output  # 4 segments cannot meet the verification tolerance
    assert (out / "solution.json").read_bytes() == good
    assert json.loads((out / "solution.failed.json").read_text())["verification"]["passed"] is False


# ---------------------------------------------------------------------- the files that belong to it
def test_manifest_lists_every_companion_with_its_sha256(tmp_path):
    paths = _solution("verified").write(tmp_path)
    saved = json.loads((tmp_path / "solution.json").read_text())
    assert set(saved["files"]) == {"trajectory.csv"}
    digest = hashlib.sha256((tmp_path / "trajectory.csv").read_bytes()).hexdigest()
    assert saved["files"]["trajectory.csv"]["sha256"] == digest
    assert paths == {"solution": str(tmp_path / "solution.json"), "trajectory": str(tmp_path / "trajectory.csv")}
    assert _hidden(tmp_path) == []


def test_files_of_the_old_solution_that_the_new_one_lacks_are_removed(tmp_path):
    # A solution.json from before the manifest, with the figures and report of its time.
    (tmp_path / "solution.json").write_text(FIXTURE.read_text())
    for name in ("controls.png", "report.html", "trajectory.csv"):
        (tmp_path / name).write_text("old")
    (tmp_path / "notes.txt").write_text("the user's own")
    _solution("verified").write(tmp_path)  # no plots, no report this time
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "solution.json", "trajectory.csv"]
    from esail.plots.figures import SOLUTION_FIGURES
    from esail.solution import LEGACY_FILES

    assert {f"{n}.png" for n in SOLUTION_FIGURES} <= set(LEGACY_FILES)  # the list esail keeps by hand
    assert (tmp_path / "trajectory.csv").read_text() != "old"
    # With a manifest, exactly the files it names are the old solution's.
    saved = json.loads((tmp_path / "solution.json").read_text())
    saved["files"]["thrust.png"] = {"sha256": "0" * 64}
    (tmp_path / "solution.json").write_text(json.dumps(saved))
    (tmp_path / "thrust.png").write_text("old")
    (tmp_path / "states.png").write_text("not in the manifest")
    _solution("verified").write(tmp_path)
    assert not (tmp_path / "thrust.png").exists() and (tmp_path / "states.png").exists()


def test_interrupted_write_changes_nothing_and_leaves_no_temporary_files(tmp_path, monkeypatch):
    _solution("verified").write(tmp_path)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    import esail.plots.data

    monkeypatch.setattr(esail.plots.data, "from_solution", interrupted)
    newer = _solution("verified")
    newer.solve_time_s += 1.0  # another run: its JSON differs from the saved one
    with pytest.raises(KeyboardInterrupt):
        newer.write(tmp_path, plots=True, report=True)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_staging_left_by_a_killed_writer_is_cleaned(tmp_path):
    dead = _dead_pid()
    stale = tmp_path / f".esail-staging-{dead}-x1y2"
    stale.mkdir()
    (stale / "controls.png").write_bytes(b"")
    _solution("verified").write(tmp_path)
    assert _hidden(tmp_path) == []


def _dead_pid() -> int:
    proc = subprocess.Popen(["true"])
    proc.wait()
    return proc.pid


# ---------------------------------------------------------------------- --out, before the solve
def _transfer(out, *extra):
    return runner.invoke(app, ["transfer", "earth", "mars", "--depart", "2029-02-01", "--no-plots",
                               "--out", str(out), *extra])


def _one_line_error(res, *words):
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output and isinstance(res.exception, SystemExit)
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.output
    for w in words:
        assert w in lines[0], res.output


def test_out_that_is_a_file_or_under_a_file_is_refused_before_solving(tmp_path):
    f = tmp_path / "plain"
    f.write_text("x")
    _one_line_error(_transfer(f), "--out", "not a directory")
    _one_line_error(_transfer(f / "sub"), "--out", "not a directory")
    assert f.read_text() == "x"


def test_out_that_cannot_be_written_is_refused_before_solving(tmp_path):
    out = tmp_path / "ro"
    out.mkdir()
    with read_only(out):
        _one_line_error(_transfer(out), "--out", "cannot write")
        _one_line_error(_transfer(out / "new"), "--out", "cannot write")
        res = runner.invoke(app, ["window", "earth", "mars", "--from", "2029-01-01", "--to", "2029-01-02",
                                  "--out", str(out / "w"), "--workers", "1"])
        _one_line_error(res, "--out", "cannot write")
    assert list(out.iterdir()) == []


@pytest.mark.parametrize("content", [b"\x89PNG\r\n\x1a\n\x00\x00", b"[1, 2, 3]", b"{ half a file"])
def test_existing_solution_json_that_is_no_solution_is_refused_before_solving(tmp_path, content):
    (tmp_path / "solution.json").write_bytes(content)
    _one_line_error(_transfer(tmp_path), "--out", "solution.json", "not an esail solution")
    assert (tmp_path / "solution.json").read_bytes() == content
    from esail.solution import check_out_dir

    with pytest.raises(InputError, match="not an esail solution"):
        check_out_dir(tmp_path)


def test_png_is_rendered_before_any_file_appears(tmp_path):
    """A kill during the slow render must not leave a 0-byte hidden temporary PNG behind."""
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    from esail.plots.figures import save_png

    seen = []

    class Watched(Figure):
        def savefig(self, *args, **kwargs):
            seen.append(sorted(p.name for p in tmp_path.iterdir()))
            return super().savefig(*args, **kwargs)

    fig = Watched()
    fig.add_subplot().plot([0, 1], [1, 0])
    path = save_png(fig, tmp_path / "line.png", dpi=30)
    assert seen == [[]]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["line.png"]
    assert (tmp_path / "line.png").read_bytes().startswith(b"\x89PNG") and path == str(tmp_path / "line.png")
