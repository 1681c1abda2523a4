"""Figures, the report and their data, drawn from a stored solution (tests/data/README.md).

Nothing here solves an NLP except the one CLI transfer test.
"""

import json
import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")
pytest.importorskip("plotly")

import esail  # noqa: E402
from esail.plots import data as plotdata  # noqa: E402
from esail.plots import figures  # noqa: E402
from esail.units import AU_KM  # noqa: E402

DATA = Path(__file__).parent / "data"
FIXTURE = DATA / "earth_mars_2029.json"


@pytest.fixture(scope="module")
def solution():
    return esail.Solution.from_json(FIXTURE)


@pytest.fixture(scope="module")
def dense(solution):
    return plotdata.from_solution(solution)


def png_pixels(path):
    from matplotlib.image import imread

    raw = Path(path).read_bytes()
    assert raw[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return imread(path)[..., :3]


def assert_not_blank(img, min_ink=0.02):
    """At least ``min_ink`` of the pixels differ from the (white) background, in many colours."""
    background = np.median(img.reshape(-1, 3), axis=0)
    ink = np.any(np.abs(img - background) > 0.1, axis=-1).mean()
    colours = len(np.unique((img * 255).astype(np.uint8).reshape(-1, 3), axis=0))
    assert ink > min_ink, f"only {ink:.1%} of the pixels are drawn"
    assert colours > 50, f"only {colours} distinct colours"


def count_near(img, hex_colour, tol=0.06):
    target = np.array([int(hex_colour[i:i + 2], 16) / 255 for i in (1, 3, 5)])
    return int(np.sum(np.all(np.abs(img - target) < tol, axis=-1)))


# ---------------------------------------------------------------------- the data
def test_dense_path_passes_through_the_solution_nodes(solution, dense):
    # Each segment restarts at its node: the dense path meets the next node to within the
    # solution's own segment defect (0.23 km for this fixture).
    ends = np.flatnonzero(np.diff(dense.t_days) == 0)  # segment k ends where k+1 starts
    assert len(ends) == len(solution.kappa) - 1
    gap_km = np.linalg.norm(dense.r_au[ends] - dense.r_nodes_au[1:-1], axis=1) * AU_KM
    assert gap_km.max() < 1.0
    assert np.linalg.norm(dense.r_au[-1] - dense.target_body_au) * AU_KM < 100.0
    assert dense.t_days[-1] == pytest.approx(solution.tf_days, abs=1e-9)


def test_dense_controls_and_thrust_are_the_solutions(solution, dense):
    assert set(np.round(dense.kappa, 12)) == set(np.round(solution.kappa, 12))
    # Thrust never exceeds what the sail has at that distance, and every used acceleration
    # lies in the attainable set (up to the solver's 1e-11 control violation).
    assert np.all(dense.accel_mm_s2 <= dense.scale_mm_s2 * (1 + 1e-9))
    sail = solution.problem.sail
    from esail.units import ACC_MM_S2

    a_canon = dense.a_rtn_mm_s2 / ACC_MM_S2
    assert all(sail.contains(a, r, tol=1e-8) for a, r in zip(a_canon, dense.dist_au))
    # Earth -> Mars: starts at 1 AU, ends at Mars' distance.
    assert dense.dist_au[0] == pytest.approx(np.linalg.norm(dense.departure_body_au), abs=1e-9)
    assert 1.3 < dense.dist_au[-1] < 1.7


def test_body_orbits_are_one_closed_period(dense):
    for orbit in (dense.departure_orbit_au, dense.target_orbit_au):
        closure_km = np.linalg.norm(orbit[0] - orbit[-1]) * AU_KM
        # DE421 is not a Kepler orbit: one osculating period closes to ~1e5 km, not 0.
        assert closure_km < 3e6
        assert np.ptp(orbit[:, 0]) > 1.5  # a full lap, not an arc


def test_bubble_outline_is_the_esail_set():
    b = plotdata.bubble_outline(esail.ESail(1.0))
    # A/4 at pitch 45 deg, to the resolution of 181 sampled directions
    assert max(b["perp"]) == pytest.approx(0.25, abs=5e-5)
    assert max(b["radial"]) == pytest.approx(1.0, abs=1e-9)
    assert b["cone_deg"] == pytest.approx(math.degrees(math.asin(1 / 3)), abs=1e-9)
    assert not b["capped"]
    capped = plotdata.bubble_outline(esail.ESail(1.0, alpha_max_deg=30.0))
    a = math.radians(30.0)
    assert capped["capped"]
    assert capped["cone_deg"] == pytest.approx(math.degrees(math.atan(math.sin(a) * math.cos(a) / (1 + math.cos(a) ** 2))), abs=1e-9)
    on = plotdata.bubble_outline(esail.ESail(1.0, throttle="on", alpha_max_deg=60.0))
    assert np.allclose((on["radial"] - 0.75) ** 2 + on["perp"] ** 2, 1 / 16, atol=1e-12)
    assert on["capped"]


# ---------------------------------------------------------------------- figures
@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("name", figures.SOLUTION_FIGURES)
def test_each_solution_figure_is_a_drawn_png(dense, name, tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = getattr(figures, name)(dense)
        path = figures.save_png(fig, tmp_path / f"{name}.png", dpi=80)
    assert Path(path).stat().st_size > 10_000
    img = png_pixels(path)
    assert_not_blank(img)


def _log_drawing_pids(monkeypatch, tmp_path):
    """Make every PNG written append its process id to a file (returned); set before the
    helpers fork, so that they inherit it."""
    import os

    drawn_by = tmp_path / "pids"
    own_save = figures.save_png

    def save_png(fig, path, dpi=150):
        with open(drawn_by, "a") as fh:
            fh.write(f"{os.getpid()}\n")
        return own_save(fig, path, dpi=dpi)

    monkeypatch.setattr(figures, "save_png", save_png)
    return drawn_by


def test_forked_renderers_write_the_serial_figures_byte_for_byte(dense, tmp_path, monkeypatch):
    # esail.plots.render: the command forks the renderers before its solve; the PNGs they
    # write must be the serial ones, and drawn in the workers, not here.
    import os

    from esail.plots import render

    serial = figures.save_figures(dense, tmp_path / "serial", dpi=40)
    drawn_by = _log_drawing_pids(monkeypatch, tmp_path)
    if not render.start(force=True):
        pytest.skip("no fork or a single CPU: figures render serially")
    try:
        forked = figures.save_figures(dense, tmp_path / "forked", dpi=40)
    finally:
        render.stop()
    assert render.executor() is None
    assert list(forked) == list(figures.SOLUTION_FIGURES)
    for name in figures.SOLUTION_FIGURES:
        assert Path(forked[name]).read_bytes() == Path(serial[name]).read_bytes(), name
    pids = drawn_by.read_text().split()
    assert len(pids) == len(figures.SOLUTION_FIGURES) and str(os.getpid()) not in pids
    assert len(set(pids)) == render.RENDER_WORKERS  # the renderer and its forked copy


def test_the_renderer_is_the_verification_helper_when_one_runs(dense, tmp_path, monkeypatch):
    # esail transfer forks the verification's helper first; the renderer is then that helper
    # (one process importing beside the solve, not two) and draws with a forked copy of itself.
    import os

    from esail import verify
    from esail.plots import render

    drawn_by = _log_drawing_pids(monkeypatch, tmp_path)
    if not verify.start_worker(force=True):
        pytest.skip("no fork or a single CPU: figures render serially")
    try:
        assert render.start(force=True) and render.executor() is verify._WORKER["executor"]
        forked = figures.save_figures(dense, tmp_path / "forked", dpi=40)
        assert sorted(Path(p).name for p in forked.values()) == sorted(f"{n}.png" for n in figures.SOLUTION_FIGURES)
    finally:
        render.stop()
    assert render.executor() is None and verify._WORKER["executor"] is None
    pids = drawn_by.read_text().split()
    assert len(pids) == len(figures.SOLUTION_FIGURES) and str(os.getpid()) not in pids
    assert len(set(pids)) == render.RENDER_WORKERS


def _square_or_fail(x):
    if x == 3:
        raise ValueError("item 3 refused")
    return x * x


def test_the_renderers_return_results_in_order_and_raise_a_copy_s_error():
    from esail.plots import render

    if not render.start(force=True):
        pytest.skip("no fork or a single CPU: figures render serially")
    try:
        assert render.run(_square_or_fail, [0, 1, 2, 4, 5]) == [0, 1, 4, 16, 25]
        # item 3 is the copy's (odd places go to the copy): its error is raised here
        with pytest.raises(ValueError, match="item 3 refused"):
            render.run(_square_or_fail, [0, 3, 1])
        assert render.run(_square_or_fail, [7]) == [49]  # the renderer still serves
    finally:
        render.stop()


def _note_pid_and_sleep(path):
    import os
    import time

    with open(path, "a") as fh:
        fh.write(f"{os.getpid()}\n")
    time.sleep(60)


def _fail_once_the_copy_runs_or_sleep(item):
    import os
    import time

    kind, path = item
    if kind == "sleep":
        _note_pid_and_sleep(path)
    deadline = time.monotonic() + 20
    while not os.path.exists(path) and time.monotonic() < deadline:
        time.sleep(0.02)
    raise ValueError("the renderer's own figure failed")


def test_a_failing_figure_in_the_renderer_ends_its_copy(tmp_path):
    # The renderer's own figure raises while its copy still draws: the copy's work is moot
    # and it must not outlive the call (it would write into a staging directory being removed).
    import time

    from esail.plots import render

    if not render.start(force=True):
        pytest.skip("no fork or a single CPU: figures render serially")
    note = tmp_path / "pids"
    try:
        with pytest.raises(ValueError, match="own figure failed"):
            render.run(_fail_once_the_copy_runs_or_sleep, [("fail", str(note)), ("sleep", str(note))])
        pid = int(note.read_text().split()[0])
        deadline = time.monotonic() + 5
        while _alive(pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(pid)
        assert render.run(_square_or_fail, [2]) == [4]  # the renderer still serves
    finally:
        render.stop()


def _alive(pid):
    import os

    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:
        with open(f"/proc/{pid}/stat") as fh:  # a zombie (exited, not yet reaped) is gone too
            return fh.read().split(") ")[-1][0] != "Z"
    except FileNotFoundError:
        return False


def test_killing_the_renderer_ends_its_copies_too(tmp_path):
    # Ctrl-C in `esail transfer` ends the helpers with stop(kill=True): no forked copy may
    # go on drawing (or hold the terminal) after the command has exited.
    import time

    from esail.plots import render

    if not render.start(force=True):
        pytest.skip("no fork or a single CPU: figures render serially")
    note = tmp_path / "pids"
    try:
        render.executor().submit(render._split, _note_pid_and_sleep, [str(note)] * 2, 2)
        deadline = time.monotonic() + 20
        while (not note.exists() or len(note.read_text().split()) < 2) and time.monotonic() < deadline:
            time.sleep(0.05)
        pids = [int(p) for p in note.read_text().split()]
        assert len(set(pids)) == 2
    finally:
        render.stop(kill=True)

    deadline = time.monotonic() + 5
    while any(_alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_alive(p) for p in pids)


def test_transfer_is_coloured_by_throttle_and_shows_the_guess(dense, tmp_path):
    img = png_pixels(figures.save_png(figures.top_view(dense), tmp_path / "top.png", dpi=100))
    assert count_near(img, "#b8b8b8") > 50   # coast arcs (kappa = 0) in grey
    assert count_near(img, "#c1121f") > 50   # full thrust in red
    assert dense.guess_r_au is not None and len(dense.guess_r_au) == len(dense.r_nodes_au)
    assert count_near(img, figures.GUESS) > 50


@pytest.mark.filterwarnings("error")
def test_point_to_point_solutions_plot_with_kepler_orbits(solution, tmp_path):
    x = solution.x_nodes
    p2p = esail.PointToPoint(r0=x[0, :3], v0=x[0, 3:6], rf=x[-1, :3], vf=x[-1, 3:6],
                             sail=solution.problem.sail, name="states")
    sol = esail.Solution(problem=p2p, method=solution.method, converged=True,
                         solver_status="test", iterations=0, t_nodes=solution.t_nodes,
                         x_nodes=solution.x_nodes, kappa=solution.kappa,
                         pitch=solution.pitch, clock=solution.clock)
    d = plotdata.from_solution(sol, per_segment=6)
    assert d.departure_r_au is None and d.guess_r_au is None
    # A Kepler orbit closes on itself after one period (to the integrator's tolerance).
    assert np.linalg.norm(d.departure_orbit_au[0] - d.departure_orbit_au[-1]) * AU_KM < 1.0
    img = png_pixels(figures.save_png(figures.trajectory_3d(d), tmp_path / "p2p.png", dpi=60))
    assert_not_blank(img)


@pytest.mark.filterwarnings("error")
def test_study_figures_from_arrays_and_rows(tmp_path):
    dates = ["2029-01-01", "2029-02-01", "2029-03-01", "2029-04-01"]
    tf = [520.0, 503.9, 490.0, 530.0]
    fig = figures.departure_scan(dates, tf, verified=[True, True, False, True])
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    # The unverified 490 days is not the best: the best verified departure is.
    assert "best: 2029-02-01, 503.9 days" in labels
    rows = [{"depart_tdb": d, "tf_days": t} for d, t in zip(dates, tf)]
    fig2 = figures.departure_scan(rows)
    assert "best: 2029-03-01, 490.0 days" in [t.get_text() for t in fig2.axes[0].get_legend().get_texts()]
    fig3 = figures.ac_sweep({"ac_mm_s2": [1.0, 0.5, 0.6, 1.1], "tf_days": [504, 1400, 1000, 491]})
    x, y = fig3.axes[0].lines[0].get_data()
    assert list(x) == [0.5, 0.6, 1.0, 1.1] and list(y) == [1400, 1000, 504, 491]
    fig4 = figures.degree_study([10, 20, 40], [1300, 1200, 1080], [10, 30, 90])
    assert fig4.axes[1].get_ylabel() == "solve time [s]"
    for i, f in enumerate((fig, fig2, fig3, fig4)):
        assert_not_blank(png_pixels(figures.save_png(f, tmp_path / f"study{i}.png", dpi=60)), 0.01)


# ---------------------------------------------------------------------- writing
def test_write_with_plots_and_report(solution, tmp_path):
    paths = solution.write(tmp_path, plots=True, report=True, dpi=50)
    for name in figures.SOLUTION_FIGURES:
        assert Path(paths[name]).stat().st_size > 5_000
    html = Path(paths["report"]).read_text()
    assert html.count("Plotly.newPlot") == 6 and "VERIFIED" in html
    # A later failed solve must not overwrite the converged solution's figures.
    failed = esail.Solution.from_json(FIXTURE)
    failed.converged = False
    before = Path(paths["controls"]).stat().st_mtime_ns
    more = failed.write(tmp_path, plots=True, report=True)
    assert set(more) == {"solution"} and more["solution"].endswith("solution.failed.json")
    assert Path(paths["controls"]).stat().st_mtime_ns == before


def test_report_html_is_self_contained(solution, dense):
    from esail.plots.report import report_html

    html = report_html(dense)
    assert "<script src=" not in html and "cdn.plot.ly/plotly" not in html
    assert html.count('class="plot"') == 6
    assert "503.91 days" in html and "10.998 km" in html


def test_cli_report_writes_html_and_pngs(tmp_path):
    from typer.testing import CliRunner

    from esail.cli.app import app

    res = CliRunner().invoke(app, ["report", str(FIXTURE), "-o", str(tmp_path / "r.html"),
                                   "--png", str(tmp_path / "png"), "--dpi", "40", "--json"])
    assert res.exit_code == 0, res.output
    paths = json.loads(res.stdout)
    assert Path(paths["report"]).stat().st_size > 1_000_000  # plotly.js is inside
    assert len(list((tmp_path / "png").glob("*.png"))) == len(figures.SOLUTION_FIGURES)
    bad = CliRunner().invoke(app, ["report", str(tmp_path / "nope.json")])
    assert bad.exit_code == 2 and "no such file" in bad.output
    (tmp_path / "junk.json").write_text("{not json")
    bad = CliRunner().invoke(app, ["report", str(tmp_path / "junk.json")])
    assert bad.exit_code == 2 and "not valid JSON" in bad.output


def test_cli_transfer_writes_figures_and_report(tmp_path):
    from typer.testing import CliRunner

    from esail.cli.app import app
    from esail.cli.report import plot_options

    out = tmp_path / "em"
    res = CliRunner().invoke(app, ["transfer", "earth", "mars", "--depart", "2029-02-01",
                                   "--out", str(out), "--report", "--json"])
    assert res.exit_code == 0, res.output
    files = json.loads(res.stdout)["files"]
    assert set(files) == {"solution", "trajectory", "report", *figures.SOLUTION_FIGURES}
    assert len(list(out.glob("*.png"))) == len(figures.SOLUTION_FIGURES)
    assert "VERIFIED" in (out / "report.html").read_text()
    # --no-plots (and no --out) turn the PNGs off; --report alone does not need matplotlib.
    assert plot_options(str(out), report=False, no_plots=True) is False
    assert plot_options(None, report=True, no_plots=False) is False
    assert plot_options(str(out), report=False, no_plots=False) is True


def test_importing_esail_and_help_do_not_import_plotting():
    code = ("import sys, esail, esail.cli.app\n"
            "try:\n    esail.cli.app.app(['--help'])\nexcept SystemExit:\n    pass\n"
            "sol = esail.Solution\n"
            "bad = [m for m in ('matplotlib', 'plotly', 'esail.plots.figures') if m in sys.modules]\n"
            "assert not bad, bad\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
