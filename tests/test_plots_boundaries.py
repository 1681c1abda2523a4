"""The figures and the report show the boundaries: the departure and arrival v-infinity
vectors, the distance limits (r_min / r_max circles) and the arrival kind.

Most solutions here are the stored Earth -> Mars rendezvous (tests/data/README.md) with another
problem and boundary record put in its JSON: drawing reads only the problem and
``info["boundaries"]``, so nothing needs solving for them. One real flyby is solved (about 5 s)
to hold the drawn arrow to what the solver and the ephemeris say.
"""

import copy
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")
pytest.importorskip("plotly")

import esail  # noqa: E402
from esail.plots import data as plotdata  # noqa: E402
from esail.plots import figures, report  # noqa: E402
from esail.units import TU_S, VU_KM_S  # noqa: E402

FIXTURE = Path(__file__).parent / "data" / "earth_mars_2029.json"
# The solved excess vectors of Earth -> Mars 2029-02-01, 1 mm/s^2 (ECLIPJ2000, km/s): the flyby
# arrives 8.14 km/s relative to Mars; a departure bounded at 3 km/s uses all of it.
FLYBY_VINF = [-8.13335107, -0.19416571, 0.10098241]
DEPART_VINF = [-0.67011189, -2.81645434, 0.78647000]
ZERO = {"vinf_au_tu": [0.0, 0.0, 0.0], "vinf_km_s": [0.0, 0.0, 0.0], "vinf_speed_km_s": 0.0, "c3_km2_s2": 0.0}
M_S = 1e-3  # km/s


def _stored(problem: dict, boundaries: dict | None):
    """The stored solution with ``problem`` keys changed and ``info["boundaries"]`` set."""
    doc = json.loads(FIXTURE.read_text())
    doc = copy.deepcopy(doc)
    doc["problem"].update(problem)
    if boundaries is not None:
        doc["info"]["boundaries"] = boundaries
    return esail.Solution.from_dict(doc)


def _speed_record(vec):
    return {"vinf_km_s": list(vec), "vinf_speed_km_s": float(np.linalg.norm(vec))}


@pytest.fixture(scope="module")
def flyby():
    sol = _stored({"arrive": "flyby", "r_min_au": 0.95},
                  {"departure": ZERO, "arrival": _speed_record(FLYBY_VINF)})
    return plotdata.from_solution(sol, per_segment=6)


@pytest.fixture(scope="module")
def launched():
    """A 3 km/s departure, both distance limits, the rendezvous' residual excess at arrival."""
    sol = _stored({"vinf_depart_km_s": 3.0, "r_min_au": 0.95, "r_max_au": 1.7},
                  {"departure": {**_speed_record(DEPART_VINF), "c3_km2_s2": 9.0},
                   "arrival": _speed_record([1.6e-9, -7.6e-12, -3.9e-11])})
    return plotdata.from_solution(sol, per_segment=6)


@pytest.fixture(scope="module")
def old():
    """Written before boundaries existed: no "boundaries" in info, no boundary keys."""
    return plotdata.from_solution(esail.Solution.from_json(FIXTURE), per_segment=6)


def _legend(fig) -> list[str]:
    return [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]


def _png(fig, path):
    from matplotlib.image import imread

    figures.save_png(fig, path, dpi=80)
    return imread(path)[..., :3]


def _count(img, hex_colour, tol=0.06):
    target = np.array([int(hex_colour[i:i + 2], 16) / 255 for i in (1, 3, 5)])
    return int(np.sum(np.all(np.abs(img - target) < tol, axis=-1)))


# ---------------------------------------------------------------------- the data
def test_flyby_data_carries_the_arrival_vector_and_the_limit(flyby):
    assert flyby.arrival_kind == "flyby" and flyby.arrival_text == "Mars at the flyby"
    np.testing.assert_allclose(flyby.arrival_vinf_km_s, FLYBY_VINF, atol=M_S)
    assert flyby.departure_vinf_km_s is None  # a zero-excess departure: nothing to draw
    assert (flyby.r_min_au, flyby.r_max_au) == (0.95, None)
    (arrow,) = flyby.vinf_arrows(span_au=3.0)
    assert arrow["end"] == "arrival" and arrow["label"] == "flyby v-infinity 8.14 km/s"
    np.testing.assert_array_equal(arrow["origin_au"], flyby.r_au[-1])
    assert np.linalg.norm(arrow["vector_au"]) == pytest.approx(plotdata.ARROW_FRACTION * 3.0)
    assert flyby.summary["arrival v-infinity"].startswith("8.136 km/s, (-8.133, -0.194, 0.101) km/s")
    assert flyby.summary["distance limits"] == "r >= 0.95 AU"
    assert "flyby" in flyby.summary["arrival"]


def test_departure_excess_and_both_limits(launched):
    np.testing.assert_allclose(launched.departure_vinf_km_s, DEPART_VINF, atol=M_S)
    assert launched.arrival_vinf_km_s is None  # a rendezvous' 1e-9 km/s residual is no vector
    assert launched.limits() == [("r_min", 0.95), ("r_max", 1.7)]
    (arrow,) = launched.vinf_arrows(span_au=3.0)
    np.testing.assert_array_equal(arrow["origin_au"], launched.r_au[0])
    # The arrow points along the excess.
    cos = np.dot(arrow["vector_au"], DEPART_VINF) / np.linalg.norm(arrow["vector_au"]) / 3.0
    assert cos == pytest.approx(1.0, abs=1e-6)
    assert launched.summary["departure v-infinity"].startswith("3.000 km/s (C3 9.000 km^2/s^2), at most 3 km/s")
    assert launched.summary["distance limits"] == "r >= 0.95 AU, r <= 1.7 AU"


def test_old_solution_files_draw_no_boundaries(old):
    assert old.arrival_kind == "rendezvous"
    assert old.departure_vinf_km_s is None and old.arrival_vinf_km_s is None
    assert old.vinf_arrows() == [] and old.limits() == []
    assert not any("v-infinity" in k or k in ("arrival", "distance limits") for k in old.summary)


def test_orbit_arrival_marks_the_point_reached():
    sol = _stored({"arrive": "orbit"}, {"departure": ZERO,
                                        "arrival": {"shift_tu": -0.3597, "shift_days": -20.91,
                                                    **_speed_record([-3e-9, 1e-9, 1e-10])}})
    d = plotdata.from_solution(sol, per_segment=4)
    assert d.arrival_kind == "orbit" and d.arrival_vinf_km_s is None
    assert d.arrival_text == "Mars's orbit reached (Mars 20.9 d ahead)"
    assert d.summary["arrival"].endswith("the target passed the arrival point 20.91 days earlier (ahead)")
    labels = _legend(figures.top_view(d))
    assert "Mars at arrival" in labels and d.arrival_text in labels
    assert "Top view (ecliptic plane): Earth -> Mars (orbit)" in figures.top_view(d)._suptitle.get_text()


def test_point_to_point_carries_its_limits():
    s = esail.Solution.from_json(FIXTURE)
    x = s.x_nodes
    p2p = esail.PointToPoint(r0=x[0, :3], v0=x[0, 3:6], rf=x[-1, :3], vf=x[-1, 3:6],
                             sail=s.problem.sail, name="states", r_min_au=0.9)
    sol = esail.Solution(problem=p2p, method=s.method, converged=True, solver_status="test",
                         iterations=0, t_nodes=s.t_nodes, x_nodes=x, kappa=s.kappa, pitch=s.pitch,
                         clock=s.clock)
    d = plotdata.from_solution(sol, per_segment=4)
    assert d.limits() == [("r_min", 0.9)] and d.vinf_arrows() == []
    assert "r_min = 0.9 AU" in _legend(figures.top_view(d))


# ---------------------------------------------------------------------- the figures
def test_top_view_draws_the_arrow_and_the_circle(flyby, old, tmp_path):
    fig = figures.top_view(flyby)
    assert {"flyby v-infinity 8.14 km/s", "r_min = 0.95 AU", "Mars at the flyby"} <= set(_legend(fig))
    img = _png(fig, tmp_path / "flyby.png")
    assert _count(img, figures.VINF["arrival"]) > 40
    assert _count(img, figures.LIMITS["r_min"][0]) > 40
    plain = _png(figures.top_view(old), tmp_path / "old.png")
    assert _count(plain, figures.VINF["arrival"]) == 0 and _count(plain, figures.LIMITS["r_min"][0]) == 0


def test_trajectory_3d_and_states_show_the_marks(launched, tmp_path):
    fig = figures.trajectory_3d(launched)
    labels = set(_legend(fig))
    assert {"departure v-infinity 3.00 km/s", "r_min = 0.95 AU", "r_max = 1.7 AU"} <= labels
    assert _count(_png(fig, tmp_path / "3d.png"), figures.VINF["departure"]) > 20
    assert {"r_min = 0.95 AU", "r_max = 1.7 AU"} <= set(_legend(figures.states(launched)))


def test_a_limit_beyond_the_view_is_named_not_drawn(tmp_path):
    sol = _stored({"r_max_au": 8.0}, None)
    d = plotdata.from_solution(sol, per_segment=4)
    fig = figures.top_view(d)
    assert "r_max = 8 AU (beyond the view)" in _legend(fig)
    ax = fig.axes[0]
    fig.canvas.draw()
    assert ax.get_xlim()[1] < 3.0  # the view stays on the transfer


def test_every_figure_draws_old_and_new_solutions(flyby, launched, old):
    for d, arrows in ((flyby, 1), (launched, 1), (old, 0)):
        drawn = figures.solution_figures(d)
        assert set(drawn) == set(figures.SOLUTION_FIGURES)
        assert len(drawn["top_view"].axes[0].texts) == arrows  # one annotation arrow per excess


# ---------------------------------------------------------------------- the report
def _traces(fig) -> dict:
    return {(t.type, t.name) for t in fig.data}


def test_report_has_the_vectors_limits_and_rows(flyby, launched, old):
    arrow = "flyby v-infinity 8.14 km/s"
    scene = _traces(report.trajectory_figure(flyby))
    assert {("scatter3d", arrow), ("cone", arrow), ("scatter3d", "r_min = 0.95 AU")} <= scene
    top = report.top_view_figure(flyby)
    assert {("scatter", arrow), ("scatter", "r_min = 0.95 AU"), ("scatter", "Mars at the flyby")} <= _traces(top)
    assert len(top.layout.annotations) == 1  # the arrowhead
    assert "flyby arrival" in top.layout.title.text
    assert ("scatter", "r_max = 1.7 AU") in _traces(report.states_figure(launched))
    page = report.report_html(flyby)
    assert "<th>arrival v-infinity</th><td>8.136 km/s" in page
    assert '"type":"cone"' in page and 'flyby v-infinity 8.14 km\\u002fs' in page
    page = report.report_html(launched)
    assert "departure v-infinity 3.00 km" in page and "r_max = 1.7 AU" in page
    assert "<th>distance limits</th><td>r &gt;= 0.95 AU, r &lt;= 1.7 AU</td>" in page
    page = report.report_html(old)
    assert "v-infinity" not in page and '"type":"cone"' not in page


# ---------------------------------------------------------------------- a real flyby
def test_solved_flyby_arrow_is_the_velocity_relative_to_mars():
    # Earth -> Mars 2029-02-01 flyby: 280.51 days, 8.14 km/s at Mars (measured, ~5 s).
    sol = esail.solve(esail.problem.Rendezvous("mars", "2029-02-01", arrive="flyby"))
    d = plotdata.from_solution(sol, per_segment=4)
    _, v_mars = sol.problem.tgt_body.state(sol.departure_et + sol.tf * TU_S)
    relative = d.v_km_s[-1] - np.asarray(v_mars) * VU_KM_S
    np.testing.assert_allclose(d.arrival_vinf_km_s, relative, atol=10 * M_S)
    assert np.linalg.norm(relative) == pytest.approx(8.14, abs=0.01)
    assert d.departure_vinf_km_s is None
    assert any(a["end"] == "arrival" for a in d.vinf_arrows())
