"""The mission figures and report (esail.plots.mission), drawn from one real mission solved once.

Earth -> Mars (rendezvous, stay 30 to 60 days) -> Earth (flyby), ESail 1 mm/s^2, departing
2029-02-01, the legs chained (``joint=False``): 1384.05 days, verified; the solve took
3.3-7.6 s on the shared 2-core machine (the fastest of the three quick cases tried: with a
rendezvous at the end it took 7.6 s, with a Mars flyby 72 s).
"""

import math
import os
import shutil
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")
pytest.importorskip("plotly")

import esail  # noqa: E402
from esail.epochs import et_to_iso  # noqa: E402
from esail.units import AU_KM, DAY_S  # noqa: E402

DRAWN_KM = 1000.0
"""How close a drawn point must be to where it belongs: the drawn path ends at the solver's last
node, which meets the body to the NLP's tolerance (the re-integrated miss is 11 km on leg 1)."""


@pytest.fixture(scope="module")
def sol():
    from esail.mission import Mission, Stop, solve_mission

    mission = Mission(stops=[Stop("mars", stay_min_days=30, stay_max_days=60), Stop("earth", event="flyby")],
                      depart="2029-02-01", sail=esail.ESail(ac_mm_s2=1.0))
    solved = solve_mission(mission, joint=False)
    assert solved.verified and solved.complete, solved.verdict()
    return solved


@pytest.fixture(scope="module")
def data(sol):
    from esail.plots import mission

    return mission.mission_data(sol)


@pytest.fixture(scope="module")
def figs(data):
    from esail.plots import mission

    return mission.mission_figures(data)


def _gid(ax, gid):
    return [a for a in ax.get_children() if getattr(a, "get_gid", lambda: None)() == gid]


def _body_au(sol, i, et):
    return np.asarray(sol.mission.bodies[i].state(et)[0], dtype=float)


def _km(a, b):
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b))) * AU_KM


def _day(sol, et):
    return (et - sol.departure_et) / DAY_S


# ---------------------------------------------------------------------- the path
def test_the_path_draws_each_leg_from_body_to_body_in_its_own_colour(sol, figs):
    ax = figs["mission_path"].axes[0]
    lines = [_gid(ax, f"leg-{k + 1}") for k in range(len(sol.legs))]
    assert [len(found) for found in lines] == [1, 1] and not _gid(ax, "leg-3")
    colours = {line[0].get_color() for line in lines}
    assert len(colours) == 2
    for k, (line,) in enumerate(lines):
        x, y = line.get_xdata(), line.get_ydata()
        start = _body_au(sol, k, sol.legs[k].departure_et)
        end = _body_au(sol, k + 1, sol.legs[k].arrival_et)
        assert _km([x[0], y[0]], start[:2]) < DRAWN_KM, f"leg {k + 1} does not start at its body"
        assert _km([x[-1], y[-1]], end[:2]) < DRAWN_KM, f"leg {k + 1} does not end at its body"


def test_every_encounter_is_marked_where_the_body_is_and_labelled_with_its_epoch(sol, figs):
    ax = figs["mission_path"].axes[0]
    expected = [("Earth", "departure", sol.legs[0].departure_et, 0),
                ("Mars", "rendezvous", sol.legs[0].arrival_et, 1),
                ("Earth", "flyby arrival", sol.legs[1].arrival_et, 2)]
    assert et_to_iso(sol.legs[0].arrival_et, seconds=False) == sol.events[0]["arrival_tdb"][:10] == "2030-06-19"
    for j, (body, what, et, i) in enumerate(expected):
        (marker,) = _gid(ax, f"encounter-{j}")
        assert _km([marker.get_xdata()[0], marker.get_ydata()[0]], _body_au(sol, i, et)[:2]) < 1.0
        (label,) = _gid(ax, f"encounter-label-{j}")
        text = label.get_text()
        assert body in text and what in text and et_to_iso(et, seconds=False) in text, text
    assert not _gid(ax, "encounter-3")
    assert "stay 30.0 d" in _gid(ax, "encounter-label-1")[0].get_text()


def test_the_labels_lie_inside_the_view_and_apart(data):
    from esail.plots import mission

    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = mission.mission_path(data)
    renderer = FigureCanvasAgg(fig).get_renderer()
    fig.draw_without_rendering()
    ax = fig.axes[0]
    frame = ax.get_window_extent(renderer)
    boxes = [_gid(ax, f"encounter-label-{j}")[0].get_bbox_patch().get_window_extent(renderer) for j in range(3)]
    for j, box in enumerate(boxes):
        assert frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and box.y1 <= frame.y1, j
        for other in boxes[:j]:
            assert not box.overlaps(other), j


def test_the_stay_is_drawn_along_the_body_from_arrival_to_departure(sol, figs):
    (stay,) = _gid(figs["mission_path"].axes[0], "stay-1")
    x, y = stay.get_xdata(), stay.get_ydata()
    assert _km([x[0], y[0]], _body_au(sol, 1, sol.legs[0].arrival_et)[:2]) < 1.0
    assert _km([x[-1], y[-1]], _body_au(sol, 1, sol.legs[1].departure_et)[:2]) < 1.0
    # Mars moves about 0.46 deg a day: 30 days is ~1.7e7 km of its orbit, not a point.
    assert _km([x[0], y[0]], [x[-1], y[-1]]) > 1e7


def test_the_3d_view_draws_the_legs_and_names_every_encounter(sol, figs):
    ax = figs["mission_3d"].axes[0]
    assert len(_gid(ax, "leg-1")) == len(_gid(ax, "leg-2")) == 1
    labels = ax.get_legend_handles_labels()[1]
    for e, body in zip(sol.events, ["Mars"]):
        assert any(body in lab and e["arrival_tdb"][:10] in lab for lab in labels), labels
    assert any(lab.startswith("Earth departure 2029-02-01") for lab in labels)


# ---------------------------------------------------------------------- the histories
def test_the_histories_run_on_mission_days_with_a_line_at_each_event(sol, figs):
    axs = [ax for ax in figs["mission_histories"].axes if ax.get_ylabel()]
    assert [ax.get_ylabel() for ax in axs] == ["r [AU]", "kappa [-]", "pitch [deg]", "clock [deg]"]
    arrive, leave = _day(sol, sol.legs[0].arrival_et), _day(sol, sol.legs[1].departure_et)
    assert leave - arrive == pytest.approx(30.0, abs=1e-3)
    for ax in axs:
        (one,), (two,) = _gid(ax, "leg-1"), _gid(ax, "leg-2")
        assert one.get_xdata()[0] == pytest.approx(0.0, abs=1e-9)
        assert np.nanmax(one.get_xdata()) == pytest.approx(arrive, abs=1e-6)
        assert np.nanmin(two.get_xdata()) == pytest.approx(leave, abs=1e-6)
        assert np.nanmax(two.get_xdata()) == pytest.approx(sol.total_days, abs=1e-6)
        (event,) = _gid(ax, "event-1")
        assert event.get_xdata()[0] == pytest.approx(arrive, abs=1e-6)
        (end,) = _gid(ax, "arrival")
        assert end.get_xdata()[0] == pytest.approx(sol.total_days, abs=1e-6)
    # The distance panel is the spacecraft's: 1 AU at Earth, Mars's distance at the rendezvous.
    r = _gid(axs[0], "leg-1")[0].get_ydata()
    assert r[-1] * AU_KM == pytest.approx(np.linalg.norm(_body_au(sol, 1, sol.legs[0].arrival_et)) * AU_KM,
                                          abs=DRAWN_KM)
    texts = [t.get_text() for t in figs["mission_histories"].findobj(lambda a: hasattr(a, "get_text"))]
    assert any("Mars" in t and "rendezvous 2030-06-19" in t for t in texts), texts
    assert any("Earth" in t and f"flyby arrival {et_to_iso(sol.arrival_et, seconds=False)}" in t for t in texts)


@pytest.mark.parametrize("stretch", [1.0, 2.2, 4.5])
def test_the_event_labels_of_the_histories_never_overprint(data, stretch):
    # The same events on a longer time axis crowd together: 504 and 880 days apart are 36 %
    # of the mission, 17 % at 2.2 times as long, 8 % at 4.5 times.
    import dataclasses

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.text import Text

    from esail.plots import mission

    fig = mission.mission_histories(dataclasses.replace(data, total_days=data.total_days * stretch))
    renderer = FigureCanvasAgg(fig).get_renderer()
    fig.draw_without_rendering()
    labels = [t for t in fig.findobj(Text) if t.get_visible() and ("2030-06-19" in t.get_text()
                                                                    or "2032-11-16" in t.get_text())]
    boxes = [t.get_window_extent(renderer) for t in labels]
    assert len(boxes) == 2
    assert not boxes[0].overlaps(boxes[1]), [t.get_text() for t in labels]
    assert all(b.y1 <= fig.bbox.y1 for b in boxes)


def test_the_figures_save_as_pngs(sol, data, tmp_path):
    from matplotlib.image import imread

    from esail.plots import mission

    paths = mission.save_mission_figures(data, tmp_path, dpi=50)
    assert sorted(paths) == sorted(mission.MISSION_FIGURES)
    for path in paths.values():
        img = imread(path)[..., :3]
        ink = np.any(np.abs(img - 1.0) > 0.1, axis=-1).mean()
        assert Path(path).read_bytes()[:4] == b"\x89PNG" and ink > 0.02, path


# ---------------------------------------------------------------------- the report
class _Tables(HTMLParser):
    """Every table of a page as lists of cell texts, by class; and the ids of the divs."""

    def __init__(self):
        super().__init__()
        self.tables, self.ids, self._cls, self._cell = {}, [], None, None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "table":
            self._cls = attrs.get("class", "")
            self.tables[self._cls] = []
        elif tag == "tr" and self._cls is not None:
            self.tables[self._cls].append([])
        elif tag in ("td", "th") and self._cls is not None:
            self._cell = []
        elif tag == "div" and attrs.get("id"):
            self.ids.append(attrs["id"])

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self.tables[self._cls][-1].append("".join(self._cell).strip())
            self._cell = None
        elif tag == "table":
            self._cls = None

    def handle_data(self, text):
        if self._cell is not None:
            self._cell.append(text)


@pytest.fixture(scope="module")
def report(sol, tmp_path_factory):
    path = tmp_path_factory.mktemp("mission") / "report.html"
    assert sol.report(path) == str(path)
    text = path.read_text()
    parsed = _Tables()
    parsed.feed(text)
    return {"path": path, "text": text, "tables": parsed.tables, "ids": parsed.ids}


def test_the_report_tables_the_legs(sol, report):
    head, *rows = report["tables"]["grid legs"]
    assert head[:7] == ["leg", "from", "to", "arrival kind", "departure (TDB)", "arrival (TDB)", "flight [days]"]
    assert [r[:4] for r in rows] == [["1", "Earth", "Mars", "rendezvous"], ["2", "Mars", "Earth", "flyby"]]
    for row, leg in zip(rows, sol.legs):
        assert row[4] == et_to_iso(leg.departure_et, seconds=False) and row[5] == et_to_iso(leg.arrival_et, seconds=False)
        assert float(row[6]) == pytest.approx(leg.tf_days, abs=0.005)
        assert int(row[7]) == len(leg.kappa) and row[8] == "yes"
        assert float(row[9]) == pytest.approx(leg.verification["position_miss_km"], abs=5e-4)
    assert rows[1][10] == "-"  # a flyby's arrival velocity is free: no velocity miss


def test_the_report_tables_the_events_and_states_the_total(sol, report):
    head, *rows = report["tables"]["grid events"]
    assert head[:3] == ["stop", "body", "kind"] and head[5] == "stay [days] (bounds)"
    (row,) = rows
    assert row[:3] == ["1", "Mars", "rendezvous"]
    assert row[3] == sol.events[0]["arrival_tdb"] and row[4] == sol.events[0]["departure_tdb"]
    assert row[5] == "30.00 (30 to 60)" and row[-1] == "ok"
    summary = dict(r for r in report["tables"]["summary"])
    assert summary["total"].startswith(f"{sol.total_days:.2f} days") and summary["total"].startswith("1384.")
    assert summary["verdict"].startswith("VERIFIED")
    assert summary["chained legs"].startswith(f"{sol.info['chained']['total_days']:.2f} days")
    assert summary["final arrival"].startswith("flyby at Earth, v-infinity ")
    assert '<td class="ok">VERIFIED' in report["text"]


def test_the_report_holds_the_interactive_figures(sol, data, report):
    from esail.plots import mission

    assert {"plot-path", "plot-path_3d", "plot-histories"} <= set(report["ids"])
    path = mission.path_figure(data)
    legs = [t for t in path.data if t.name.startswith("leg ")]
    assert [t.name.split(":")[0] for t in legs] == ["leg 1", "leg 2"]
    assert len({t.line.color for t in legs}) == 2
    marks = [t for t in path.data if t.mode == "markers+text"]
    assert [t.text[0] for t in marks] == ["Earth departure<br>2029-02-01", "Mars rendezvous<br>2030-06-19",
                                          f"Earth flyby arrival<br>{et_to_iso(sol.arrival_et, seconds=False)}"]
    hist = mission.histories_figure(data)
    lines = [s for s in hist.layout.shapes if s.type == "line"]
    assert sorted(round(s.x0, 3) for s in lines) == sorted([round(_day(sol, sol.legs[0].arrival_et), 3)] * 4
                                                           + [round(sol.total_days, 3)] * 4)
    assert any("2030-06-19" in a.text and "Mars" in a.text for a in hist.layout.annotations)


def test_a_gravity_assist_row_shows_the_turn_against_its_limit(sol):
    import copy

    from esail.mission.events import PLANETS, GravityAssist
    from esail.plots import mission
    from esail.units import VU_KM_S

    assist = GravityAssist(PLANETS["earth"], 7000.0)
    body_v = np.array([0.0, 1.0, 0.0])
    v_in = body_v + np.array([5.0, 0.0, 0.0]) / VU_KM_S
    turn = math.radians(20.0)
    v_out = body_v + np.array([5.0 * math.cos(turn), 5.0 * math.sin(turn), 0.0]) / VU_KM_S
    record = {"stop": 1, "body": "Earth", "kind": "gravity-assist", "arrival_tdb": "a", "departure_tdb": "b",
              **assist.values(0.0, v_in, v_out, body_v)}
    other = copy.copy(sol)
    other.events = [record]
    other.verification = {**sol.verification, "events": [{"stop": 1, **assist.check(0.0, v_in, v_out, body_v)}]}
    (row,) = mission.event_rows(other)
    assert row[5] == "-" and row[6] == "5.000 in / 5.000 out"
    limit = record["turn_max_deg"]
    assert row[7] == f"20.00 ({limit:.2f})" and limit > 20.0
    assert row[8] == f"{record['periapsis_km']:.0f} (7000)" and record["periapsis_km"] > 7000.0
    assert row[9] == "ok"
    assert mission._details(record) == f"v-inf 5.00 km/s, turn 20.0 deg (limit {limit:.1f})"


# ---------------------------------------------------------------------- in a browser
CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def _require(ok: bool, why: str):
    """As tests/test_report_browser.py: skip, or fail under ESAIL_REQUIRE_BROWSER=1."""
    if ok:
        return
    if os.environ.get("ESAIL_REQUIRE_BROWSER") == "1":
        pytest.fail(f"{why} (ESAIL_REQUIRE_BROWSER=1)")
    pytest.skip(why)


def test_the_report_renders_offline_in_chromium(report):
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        sync_playwright = None
    _require(sync_playwright is not None, "playwright is not installed (pip install -e '.[test]')")
    _require(Path(CHROMIUM).exists() or shutil.which("chromium") is not None,
             "no system chromium (apt-get install -y chromium)")
    exe = CHROMIUM if Path(CHROMIUM).exists() else shutil.which("chromium")
    log = {"blocked": [], "console": [], "errors": []}
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, args=ARGS)
        try:
            context = browser.new_context(viewport={"width": 1200, "height": 900}, service_workers="block")
            page = context.new_page()

            def route(r):
                if r.request.url.startswith("file:"):
                    r.continue_()
                else:
                    log["blocked"].append(r.request.url)
                    r.abort()

            page.route("**/*", route)
            page.on("console", lambda msg: log["console"].append((msg.type, msg.text)))
            page.on("pageerror", lambda exc: log["errors"].append(str(exc)))
            page.goto(report["path"].as_uri(), wait_until="load", timeout=120_000)
            for name in ("path", "path_3d", "histories"):
                page.wait_for_selector(f"#plot-{name} .main-svg", timeout=60_000)
            traces = {name: page.locator(f"#plot-{name} .trace").count() for name in ("path", "histories")}
            texts = page.locator("#plot-path .textpoint").evaluate_all("els => els.map(e => e.textContent)")
            rows = page.locator("table.legs tr").count()
        finally:
            browser.close()
    assert log["blocked"] == []
    assert [t for kind, t in log["console"] if kind == "error"] == [] and log["errors"] == []
    # path: 2 orbits, the Sun, 2 legs, the stay, 3 encounters; histories: 2 legs x 4 panels.
    assert traces["path"] >= 9 and traces["histories"] >= 8, traces
    assert any("2030-06-19" in t for t in texts), texts
    assert rows == 3


def test_a_mission_stopped_part_way_draws_the_legs_it_has(sol, tmp_path):
    # A chain whose second leg failed keeps its first: the figures and the report show it,
    # ending where it got to, and the report says INCOMPLETE.
    import copy

    from esail.plots import mission

    part = copy.copy(sol)
    part.legs, part.events, part.verification = sol.legs[:1], [], None
    part.solver_status = "leg 2 flown alone did not converge (test)"
    figs = mission.mission_figures(part)
    ax = figs["mission_path"].axes[0]
    assert len(_gid(ax, "leg-1")) == 1 and not _gid(ax, "leg-2")
    assert [e.label for e in mission.mission_data(part).encounters] == [
        "Earth departure 2029-02-01", "Mars rendezvous arrival 2030-06-19"]
    hist = [a for a in figs["mission_histories"].axes if a.get_ylabel() == "r [AU]"][0]
    assert _gid(hist, "arrival")[0].get_xdata()[0] == pytest.approx(sol.legs[0].tf_days, abs=1e-6)
    assert not _gid(hist, "event-1")
    text = Path(mission.write_mission_report(part, tmp_path / "part.html")).read_text()
    assert '<td class="bad">INCOMPLETE: 1 of 2 legs solved' in text
