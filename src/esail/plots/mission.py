"""Figures and the HTML report of a multi-leg mission (:class:`esail.mission.MissionSolution`).

* ``mission_path``: the top view (ecliptic x-y) of the whole path, each leg its own colour,
  the Sun, the bodies' orbits (thin, one period each), every encounter marked and labelled
  with the body, what happened there and its epoch (TDB date), the departure and the final
  arrival marked, each stay drawn along the body's path;
* ``mission_3d``: the same in 3-D (markers named in the legend, not labelled on the plot);
* ``mission_histories``: distance from the Sun, throttle, pitch and clock against mission
  elapsed days, the legs coloured as in the path, a labelled vertical line at each event
  (the stays shaded) and at the final arrival;
* :func:`write_mission_report`: one self-contained, offline HTML page (plotly.js embedded):
  the path, the 3-D view and the histories interactive, and tables of the legs and the events,
  the total, the chained comparison and the verdict.

Every leg is drawn from its own :class:`~esail.solution.Solution` through
:func:`esail.plots.data.from_solution` (each segment re-integrated from the solver's node,
DOP853), as the single-leg figures are. This module reads a MissionSolution by its attributes
and does not import :mod:`esail.mission` (which imports it to draw itself).

Units: days, AU, degrees; epochs TDB; frame heliocentric ECLIPJ2000, controls in the local
RTN frame.
"""

from __future__ import annotations

import html
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..epochs import et_to_iso
from ..errors import InputError
from ..units import DAY_S
from .data import from_solution

MISSION_FIGURES = ("mission_path", "mission_3d", "mission_histories")
LEG_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf",
               "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22")
"""One per leg, cycled (a mission has at most 12 legs): matplotlib's tab10, with its orange
moved back so that the first legs never sit next to the Sun's yellow."""
ORBIT_COLOUR = "#a0a0a0"
SUN = "#f2b705"
MARKERS = {"departure": "o", "rendezvous": "s", "flyby": "^", "gravity-assist": "*", "arrival": "D"}
"""Matplotlib marker by what happens at an encounter (the arrival: the last stop)."""
SYMBOLS = {"o": "circle", "s": "square", "^": "triangle-up", "*": "diamond-wide", "D": "diamond"}
"""The same markers in plotly (2-D; a 3-D scatter knows fewer and draws the rest as circles)."""
SYMBOLS_3D = {"o": "circle", "s": "square", "^": "diamond", "*": "cross", "D": "diamond-open"}
STAY_SAMPLES = 60
HISTORY_LABEL_ROOM = (0.27, 0.12)
"""The history labels by how far apart the events are (the smallest gap, as a fraction of the
mission): at least the first, the full label on three lines (its widest line, "rendezvous
arrival 2037-03-07" at 7 pt, is about a quarter of the 6.6 in wide axes; on a three-asteroid
tour, labels 20 % apart touched); at least the second, the body and the date (a tenth);
closer, the body and the date on one line, turned upright."""
LABEL_OFFSET_PT = 30.0
"""How far an encounter's label sits from its marker (points), joined to it by a thin line:
far enough to clear the marker and the 2.2 pt path lines through it."""
LABEL_DIRECTIONS = 12


@dataclass
class Encounter:
    """A body met on the way: ``role`` "departure", "event" (an intermediate stop) or
    "arrival" (the last stop, or the end of the last leg flown); ``kind``: the event's kind, or the arrival boundary's;
    ``et`` the epoch there (the arrival at an event), ``leave_et`` the next leg's departure (a
    stay ends then); ``day`` and ``leave_day``: mission elapsed days; ``position_au`` (3,):
    the body then. ``details``: what the event came to, for the label (e.g. "stay 30.0 d")."""

    body: str
    role: str
    kind: str
    et: float
    leave_et: float
    day: float
    leave_day: float
    position_au: np.ndarray
    details: str = ""

    @property
    def date(self) -> str:
        return et_to_iso(self.et, seconds=False)

    @property
    def what(self) -> str:
        """"departure", the event's kind, or "<kind> arrival"."""
        if self.role == "departure":
            return "departure"
        return f"{self.kind} arrival" if self.role == "arrival" else self.kind

    @property
    def marker(self) -> str:
        return MARKERS["departure" if self.role == "departure" else
                       "arrival" if self.role == "arrival" else self.kind]

    @property
    def label(self) -> str:
        """One line: "Mars rendezvous 2030-06-19 (stay 30.0 d)"."""
        return f"{self.body} {self.what} {self.date}" + (f" ({self.details})" if self.details else "")

    @property
    def text(self) -> str:
        """The figure's label, on two or three lines."""
        return "\n".join([self.body, f"{self.what} {self.date}", *([self.details] if self.details else [])])


@dataclass
class MissionData:
    """A mission's legs as dense :class:`PlotData` and what joins them, user units."""

    title: str
    sail_text: str
    total_days: float
    verdict: str
    verified: bool
    legs: list                     # esail.plots.data.PlotData per leg
    offsets_days: list             # each leg's departure, mission elapsed days
    encounters: list               # Encounter: the departure, one per event, the final arrival
    orbits: list                   # (body name, (K, 3) AU): one period of each body
    stays: list = field(default_factory=list)   # (leg index arriving, (M, 3) AU): the body during a stay

    def colour(self, k: int) -> str:
        return LEG_COLOURS[k % len(LEG_COLOURS)]

    def leg_label(self, k: int) -> str:
        d = self.legs[k]
        return f"leg {k + 1}: {d.departure_name} -> {d.target_name}, {d.tf_days:.1f} d"

    def elapsed_days(self, k: int) -> np.ndarray:
        """Leg ``k``'s samples in mission elapsed days."""
        return self.legs[k].t_days + self.offsets_days[k]

    @property
    def events(self) -> list:
        return [e for e in self.encounters if e.role == "event"]


def _details(record: dict | None) -> str:
    """What an event came to, for its label: the stay, the flyby's excess, the turn."""
    if not record:
        return ""
    if record.get("stay_days") is not None:
        return f"stay {record['stay_days']:.1f} d"
    if record.get("turn_deg") is not None:
        return (f"v-inf {record['vinf_in_km_s']:.2f} km/s, turn {record['turn_deg']:.1f} deg "
                f"(limit {record['turn_max_deg']:.1f})")
    if record.get("vinf_km_s") is not None:
        return f"v-inf {record['vinf_km_s']:.2f} km/s"
    return ""


def mission_data(sol, per_segment: int = 24) -> MissionData:
    """The dense drawing data of a MissionSolution (see the module docstring)."""
    if not sol.legs:
        raise InputError(f"{sol.mission.label()}: the solution has no legs to draw ({sol.solver_status}).")
    legs = [from_solution(leg, per_segment=per_segment) for leg in sol.legs]
    t0 = sol.departure_et
    offsets = [(leg.departure_et - t0) / DAY_S for leg in sol.legs]
    first = sol.legs[0]
    encounters = [Encounter(legs[0].departure_name, "departure", "departure", first.departure_et,
                            first.departure_et, 0.0, 0.0, np.asarray(legs[0].departure_body_au))]
    events = {e.get("stop"): e for e in sol.events}
    stays = []
    for k in range(len(sol.legs) - 1):
        a, b = sol.legs[k], sol.legs[k + 1]
        kind = getattr(sol.mission.events[k], "kind", events.get(k + 1, {}).get("kind", "?"))
        encounters.append(Encounter(legs[k].target_name, "event", kind, a.arrival_et, b.departure_et,
                                    (a.arrival_et - t0) / DAY_S, (b.departure_et - t0) / DAY_S,
                                    np.asarray(legs[k].target_body_au), _details(events.get(k + 1))))
        if b.departure_et - a.arrival_et > 1e-3 * DAY_S:
            ets = np.linspace(a.arrival_et, b.departure_et, STAY_SAMPLES)
            stays.append((k, np.asarray(a.problem.tgt_body.state(ets)[0])))
    last = sol.legs[-1]  # (of a mission stopped part-way: the end of what was flown)
    encounters.append(Encounter(legs[-1].target_name, "arrival", legs[-1].arrival_kind, last.arrival_et,
                                last.arrival_et, (last.arrival_et - t0) / DAY_S,
                                (last.arrival_et - t0) / DAY_S, np.asarray(legs[-1].target_body_au)))
    orbits, seen = [], set()
    for d in legs:
        for name, orbit in ((d.departure_name, d.departure_orbit_au), (d.target_name, d.target_orbit_au)):
            if name not in seen:
                seen.add(name)
                orbits.append((name, np.asarray(orbit)))
    return MissionData(title=sol.mission.label(), sail_text=sol.mission.sail.describe(),
                       total_days=sol.total_days, verdict=sol.verdict(), verified=sol.verified,
                       legs=legs, offsets_days=offsets, encounters=encounters, orbits=orbits, stays=stays)


def _data(source) -> MissionData:
    return source if isinstance(source, MissionData) else mission_data(source)


def _suptitle(fig, m: MissionData, what: str):
    fig.suptitle(f"{what}: {m.title}\n{m.sail_text}; {m.total_days:.1f} days, {len(m.legs)} legs",
                 fontsize=10)


def _everything(m: MissionData) -> np.ndarray:
    """Every point a path view shows (AU), the Sun included."""
    return np.vstack([*(d.r_au for d in m.legs), *(o for _, o in m.orbits), np.zeros((1, 3))])


def _place_labels(fig, ax, m: MissionData, points: np.ndarray) -> None:
    """Label every encounter in the top view. Of ``LABEL_DIRECTIONS`` offsets, each label takes
    the one whose box (measured by the renderer, after the layout) stays inside the axes, off
    the other markers and the labels already placed, and covers the fewest drawn points
    (``points``, AU: the paths and orbits); outward from the view's centre on a tie."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.text import Text

    renderer = FigureCanvasAgg(fig).get_renderer()
    fig.draw_without_rendering()  # the layout and the equal aspect: the data-to-pixel scale
    to_px = ax.transData.transform
    frame = ax.get_window_extent(renderer)
    drawn = to_px(points[:: max(1, len(points) // 4000), :2])
    markers = to_px(np.array([e.position_au[:2] for e in m.encounters] + [[0.0, 0.0]]))
    centre = to_px(0.5 * (points[:, :2].min(axis=0) + points[:, :2].max(axis=0)))
    pad = LABEL_OFFSET_PT / 3.0 * fig.dpi / 72.0  # (markers are about 7 pt across)
    box_pad = 3.0 * fig.dpi / 72.0  # the box round the text: pad 0.2 of the 7 pt font, and its edge
    placed = []
    for j, e in enumerate(m.encounters):
        colour = m.colour(max(j - 1, 0))  # the leg that arrives there (the first leg at the departure)
        label = ax.annotate(e.text, e.position_au[:2], xytext=(0, 0), textcoords="offset points", fontsize=7,
                            gid=f"encounter-label-{j}", zorder=5,
                            bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": colour, "lw": 0.6,
                                  "alpha": 0.85},
                            arrowprops={"arrowstyle": "-", "color": colour, "lw": 0.6})
        outward = markers[j] - centre
        outward = outward / max(float(np.linalg.norm(outward)), 1e-9)
        others = np.delete(markers, j, axis=0)
        best = None
        for angle in np.radians(np.arange(0.0, 360.0, 360.0 / LABEL_DIRECTIONS)):
            u = np.array([math.cos(angle), math.sin(angle)])
            _aim(label, u)
            label.update_positions(renderer)
            box = Text.get_window_extent(label, renderer)  # the text alone, not the line to the marker
            lo, hi = np.array([box.x0, box.y0]) - box_pad, np.array([box.x1, box.y1]) + box_pad
            outside = float(np.sum(np.maximum(frame.p0 - lo, 0) + np.maximum(hi - frame.p1, 0)))
            overlap = sum(_overlap(lo, hi, b) for b in placed) / max(box.width * box.height, 1.0)
            cost = (10.0 * outside + 100.0 * _inside(others, lo - pad, hi + pad) + 100.0 * overlap
                    + _inside(drawn, lo, hi) - 5.0 * float(u @ outward))
            if best is None or cost < best[0]:
                best = (cost, u, (lo, hi))
        _aim(label, best[1])
        placed.append(best[2])


def _aim(label, u: np.ndarray) -> None:
    """Put ``label`` ``LABEL_OFFSET_PT`` from its point along the unit vector ``u``, its box
    growing away from the point."""
    label.xyann = tuple(u * LABEL_OFFSET_PT)
    label.set_horizontalalignment("left" if u[0] >= -1e-9 else "right")
    label.set_verticalalignment("bottom" if u[1] >= -1e-9 else "top")


def _inside(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> int:
    """How many of ``points`` (n, 2) lie in the box from ``lo`` to ``hi``."""
    return int(np.sum(np.all((points >= lo) & (points <= hi), axis=1)))


def _overlap(lo: np.ndarray, hi: np.ndarray, other: tuple) -> float:
    """The area the box ``lo``..``hi`` shares with ``other`` (lo, hi)."""
    w = np.minimum(hi, other[1]) - np.maximum(lo, other[0])
    return float(np.prod(np.maximum(w, 0.0)))


# ------------------------------------------------------------------ matplotlib
def mission_path(source, *, figsize=(7.2, 7.4)):
    """Top view (ecliptic x-y, AU) of the whole mission (see the module docstring). The legs'
    lines carry ``gid`` "leg-<k>", the encounters' markers "encounter-<j>" and their labels
    "encounter-label-<j>" (j = 0 the departure), for anyone reading the figure back."""
    from .figures import _figure

    m = _data(source)
    fig = _figure(figsize)
    ax = fig.add_subplot()
    for name, orbit in m.orbits:
        ax.plot(*orbit[:, :2].T, color=ORBIT_COLOUR, lw=0.7, alpha=0.8, zorder=1)
        i = int(np.argmax(orbit[:, 1]))  # named at its top (the legend would hold one grey line per body)
        ax.annotate(f"{name} orbit", orbit[i, :2], xytext=(0, 3), textcoords="offset points",
                    ha="center", va="bottom", fontsize=7, color="#707070")
    ax.plot(0, 0, marker="o", ms=11, color=SUN, mec="#b07d00", ls="none", label="Sun", zorder=3)
    for k, d in enumerate(m.legs):
        ax.plot(*d.r_au[:, :2].T, color=m.colour(k), lw=2.2, label=m.leg_label(k), gid=f"leg-{k + 1}", zorder=2)
    for k, path in m.stays:
        e = m.events[k]
        ax.plot(*path[:, :2].T, color=m.colour(k), lw=6, alpha=0.35, solid_capstyle="round",
                label=f"at {e.body}: {e.details}", gid=f"stay-{k + 1}", zorder=2)
    for j, e in enumerate(m.encounters):
        ax.plot(*e.position_au[:2], marker=e.marker, ms=9 if e.marker == "*" else 7, color=m.colour(max(j - 1, 0)),
                mec="k", mew=0.7, ls="none", gid=f"encounter-{j}", zorder=4)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [AU]")
    ax.set_ylabel("y [AU]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=2, fontsize=7, frameon=False)
    _suptitle(fig, m, "Mission path, top view (ecliptic J2000)")
    _place_labels(fig, ax, m, _everything(m))
    return fig


def mission_3d(source, *, figsize=(7.2, 6.0)):
    """The mission in 3-D (AU): orbits, legs, the Sun and the encounters (named in the
    legend). The z axis is stretched as in :func:`esail.plots.figures.trajectory_3d`."""
    from .figures import _figure

    m = _data(source)
    fig = _figure(figsize)
    ax = fig.add_subplot(projection="3d")
    for name, orbit in m.orbits:
        ax.plot(*orbit.T, color=ORBIT_COLOUR, lw=0.7, alpha=0.8)
    for k, d in enumerate(m.legs):
        ax.plot(*d.r_au.T, color=m.colour(k), lw=2.0, label=m.leg_label(k), gid=f"leg-{k + 1}")
    for k, path in m.stays:
        ax.plot(*path.T, color=m.colour(k), lw=5, alpha=0.35, label=f"at {m.events[k].body}: {m.events[k].details}")
    ax.scatter([0], [0], [0], s=100, color=SUN, edgecolor="#b07d00", label="Sun", depthshade=False)
    for j, e in enumerate(m.encounters):
        colour = m.colour(max(j - 1, 0))
        ax.scatter(*e.position_au, s=40, color=colour, marker=e.marker, edgecolor="k", linewidths=0.5,
                   label=e.label, depthshade=False)
    allp = _everything(m)
    half = 0.55 * float(np.max(np.ptp(allp[:, :2], axis=0)))
    cx, cy = (0.5 * (allp[:, i].max() + allp[:, i].min()) for i in (0, 1))
    ax.set_xlim(cx - half, cx + half)
    ax.set_ylim(cy - half, cy + half)
    zr = max(float(np.max(np.abs(allp[:, 2]))) * 1.2, 0.05 * half)
    ax.set_zlim(-zr, zr)
    ax.set_box_aspect((1.0, 1.0, 0.4))
    stretch = 0.4 * half / zr
    ax.set_xlabel("x [AU]")
    ax.set_ylabel("y [AU]")
    ax.set_zlabel("z [AU]" + (f" (x{stretch:.0f} stretched)" if stretch > 1.5 else ""))
    ax.tick_params(labelsize=8)
    ax.legend(loc="upper left", fontsize=6, framealpha=0.8)
    _suptitle(fig, m, "Mission path, ecliptic J2000")
    return fig


def _history_rows(m: MissionData, k: int):
    """Leg ``k``'s panels: (y label, t, values) for r, kappa, pitch and clock (clock broken
    where it wraps)."""
    from .figures import break_wraps

    d = m.legs[k]
    t = m.elapsed_days(k)
    return [("r [AU]", t, d.dist_au), ("kappa [-]", t, d.kappa), ("pitch [deg]", t, d.pitch_deg),
            ("clock [deg]", *break_wraps(t, d.clock_deg))]


def _history_labels(m: MissionData, marks: list) -> tuple[list, bool]:
    """The labels of the history figures' event lines (lines split by "\\n") and whether they
    stand upright, by how crowded the events are (``HISTORY_LABEL_ROOM``)."""
    gaps = np.diff([e.day for e in marks]) / max(m.total_days, 1e-6)
    room = float(gaps.min()) if gaps.size else 1.0
    if room >= HISTORY_LABEL_ROOM[0]:
        return [e.text for e in marks], False
    if room >= HISTORY_LABEL_ROOM[1]:
        return [f"{e.body}\n{e.date}" for e in marks], False
    return [f"{e.body} {e.date}" for e in marks], True


def mission_histories(source, *, figsize=(7.6, 7.4)):
    """Distance from the Sun (AU), throttle kappa, pitch and clock (deg, RTN) against mission
    elapsed days, one colour per leg; a dashed line at each event (``gid`` "event-<stop>") and
    a dotted one at the final arrival ("arrival"), labelled with the body, the kind and the
    date, the stays shaded."""
    from .figures import _figure

    m = _data(source)
    fig = _figure(figsize)
    axs = fig.subplots(4, 1, sharex=True)
    for k in range(len(m.legs)):
        for i, (ylabel, t, values) in enumerate(_history_rows(m, k)):
            axs[i].plot(t, values, color=m.colour(k), lw=1.3, label=m.leg_label(k) if i == 0 else None,
                        gid=f"leg-{k + 1}")
            axs[i].set_ylabel(ylabel)
    axs[1].set_ylim(-0.05, 1.05)
    axs[2].set_ylim(-3, 93)
    axs[2].set_yticks([0, 30, 60, 90])
    axs[3].set_ylim(-190, 190)
    axs[3].set_yticks([-180, -90, 0, 90, 180])
    marks = [(e, f"event-{n + 1}", "--") for n, e in enumerate(m.events)]
    marks += [(e, "arrival", ":") for e in m.encounters if e.role == "arrival"]
    for e, gid, dash in marks:
        for ax in axs:
            ax.axvline(e.day, color="#333333", ls=dash, lw=0.9, gid=gid)
            if e.leave_day > e.day:
                ax.axvspan(e.day, e.leave_day, color="#999999", alpha=0.2, lw=0)
    # The labels as the ticks of a top axis: the layout makes room for them, and they never
    # sit on a curve.
    top = axs[0].secondary_xaxis("top")
    labels, upright = _history_labels(m, [e for e, _, _ in marks])
    top.set_xticks([e.day for e, _, _ in marks], labels=labels, fontsize=7, rotation=90 if upright else 0)
    top.tick_params(length=0)
    for ax in axs:
        ax.grid(alpha=0.3)
    axs[0].legend(fontsize=7, loc="best")
    axs[-1].set_xlabel(f"time from the mission's departure ({m.encounters[0].date}) [days]")
    axs[-1].set_xlim(0.0, max(m.total_days, 1e-6))
    fig.align_ylabels(axs)
    _suptitle(fig, m, "Time histories (controls in RTN)")
    return fig


def mission_figures(sol) -> dict:
    """Every mission figure by name (``MISSION_FIGURES``), from one re-integration."""
    m = _data(sol)
    return {name: globals()[name](m) for name in MISSION_FIGURES}


def save_mission_figures(sol, out_dir, dpi: int = 150) -> dict:
    """Write every mission figure as ``out_dir/<name>.png``; returns {name: path}."""
    from .figures import save_png

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return {name: save_png(fig, out / f"{name}.png", dpi=dpi) for name, fig in mission_figures(sol).items()}


# ------------------------------------------------------------------ plotly
def path_figure(m: MissionData):
    """Interactive top view: as :func:`mission_path`, the labels on the plot and the full
    record on hover."""
    from .report import _go, _layout

    go = _go()
    fig = go.Figure()
    for name, orbit in m.orbits:
        fig.add_trace(go.Scatter(x=orbit[:, 0], y=orbit[:, 1], mode="lines", name=f"{name} orbit",
                                 line={"color": ORBIT_COLOUR, "width": 1}, hoverinfo="name"))
    fig.add_trace(go.Scatter(x=[0], y=[0], mode="markers", name="Sun", marker={"size": 14, "color": SUN}))
    for k, d in enumerate(m.legs):
        fig.add_trace(go.Scatter(
            x=d.r_au[:, 0], y=d.r_au[:, 1], mode="lines", name=m.leg_label(k), legendgroup=f"leg-{k + 1}",
            line={"color": m.colour(k), "width": 3}, customdata=np.column_stack([m.elapsed_days(k), d.kappa]),
            hovertemplate=f"leg {k + 1}<br>day %{{customdata[0]:.1f}}<br>kappa %{{customdata[1]:.2f}}<extra></extra>"))
    for k, path in m.stays:
        e = m.events[k]
        fig.add_trace(go.Scatter(x=path[:, 0], y=path[:, 1], mode="lines", name=f"at {e.body}: {e.details}",
                                 line={"color": m.colour(k), "width": 9}, opacity=0.35, hoverinfo="name"))
    for j, e in enumerate(m.encounters):
        p = e.position_au
        fig.add_trace(go.Scatter(
            x=[p[0]], y=[p[1]], mode="markers+text", name=e.label, text=[f"{e.body} {e.what}<br>{e.date}"],
            textposition="top center" if p[1] >= 0 else "bottom center", textfont={"size": 11},
            marker={"size": 12, "color": m.colour(max(j - 1, 0)), "symbol": SYMBOLS[e.marker],
                    "line": {"color": "#000", "width": 1}},
            hovertemplate=html.escape(e.label) + "<extra></extra>"))
    fig.update_xaxes(title_text="x [AU]")
    fig.update_yaxes(title_text="y [AU]", scaleanchor="x", scaleratio=1)
    return _layout(fig, "Mission path, top view (ecliptic plane)", 720)


def path_3d_figure(m: MissionData):
    """Interactive 3-D view of the mission (AU)."""
    from .report import _go, _layout, heliocentric_scene

    go = _go()
    fig = go.Figure()
    for name, orbit in m.orbits:
        fig.add_trace(go.Scatter3d(x=orbit[:, 0], y=orbit[:, 1], z=orbit[:, 2], mode="lines",
                                   name=f"{name} orbit", line={"color": ORBIT_COLOUR, "width": 2},
                                   hoverinfo="name"))
    for k, d in enumerate(m.legs):
        fig.add_trace(go.Scatter3d(x=d.r_au[:, 0], y=d.r_au[:, 1], z=d.r_au[:, 2], mode="lines",
                                   name=m.leg_label(k), line={"color": m.colour(k), "width": 6},
                                   customdata=m.elapsed_days(k),
                                   hovertemplate=f"leg {k + 1}<br>day %{{customdata:.1f}}<extra></extra>"))
    fig.add_trace(go.Scatter3d(x=[0], y=[0], z=[0], mode="markers", name="Sun",
                               marker={"size": 8, "color": SUN}))
    for j, e in enumerate(m.encounters):
        p = e.position_au
        fig.add_trace(go.Scatter3d(x=[p[0]], y=[p[1]], z=[p[2]], mode="markers", name=e.label,
                                   marker={"size": 5, "color": m.colour(max(j - 1, 0)),
                                           "symbol": SYMBOLS_3D[e.marker]},
                                   hovertemplate=html.escape(e.label) + "<extra></extra>"))
    heliocentric_scene(fig, _everything(m))
    return _layout(fig, "Mission path (heliocentric ECLIPJ2000)", 640)


def histories_figure(m: MissionData):
    """Interactive time histories: as :func:`mission_histories`."""
    from plotly.subplots import make_subplots

    from .report import _go, _layout

    go = _go()
    fig = make_subplots(rows=4, cols=1, shared_xaxes=True, vertical_spacing=0.04)
    for k in range(len(m.legs)):
        for i, (ylabel, t, values) in enumerate(_history_rows(m, k), start=1):
            fig.add_trace(go.Scatter(x=t, y=values, mode="lines", name=m.leg_label(k), legendgroup=f"leg-{k + 1}",
                                     showlegend=i == 1, line={"color": m.colour(k)}), row=i, col=1)
            fig.update_yaxes(title_text=ylabel, row=i, col=1)
    for i, span in ((2, [-0.05, 1.05]), (3, [-3, 93]), (4, [-190, 190])):
        fig.update_yaxes(range=span, row=i, col=1)
    marks = [(e, "dash") for e in m.events] + [(e, "dot") for e in m.encounters if e.role == "arrival"]
    labels, upright = _history_labels(m, [e for e, _ in marks])
    for (e, dash), label in zip(marks, labels):
        fig.add_vline(x=e.day, line={"color": "#333", "dash": dash, "width": 1}, row="all", col=1)
        if e.leave_day > e.day:
            fig.add_vrect(x0=e.day, x1=e.leave_day, fillcolor="#999", opacity=0.2, line_width=0, row="all", col=1)
        # Above the top panel (as the matplotlib figure's top axis); upright, inside it, when
        # the events crowd; the full label on hover.
        fig.add_annotation(x=e.day, y=1.0, xref="x", yref="paper", showarrow=False,
                           text="<br>".join(html.escape(t) for t in label.split("\n")), hovertext=html.escape(e.label),
                           textangle=-90 if upright else 0, yanchor="top" if upright else "bottom",
                           xanchor=("right" if e.role == "arrival" else "left") if upright else "center",
                           font={"size": 10}, bgcolor="rgba(255,255,255,0.75)")
    fig.update_xaxes(title_text=f"time from the mission's departure ({m.encounters[0].date}) [days]", row=4, col=1)
    _layout(fig, "Time histories: r, throttle, pitch and clock (RTN)", 860)
    lines = max((t.count("\n") + 1 for t in labels), default=0)
    return fig.update_layout(margin={"t": 60 if upright else 60 + 20 * lines})


MISSION_PLOTS = {"path": path_figure, "path_3d": path_3d_figure, "histories": histories_figure}
"""The report's interactive figures, by the id of their div (``plot-<key>``)."""

_TABLE_CSS = """
table.grid { border-collapse: collapse; margin: 0.6rem 0 1.2rem; font-size: 0.92rem; }
table.grid th, table.grid td { border-bottom: 1px solid #ddd; padding: 0.25rem 0.6rem; text-align: left;
                               font-variant-numeric: tabular-nums; }
table.grid th { color: #444; background: #f6f6f6; }
h2 { font-size: 1.1rem; margin: 1.4rem 0 0.2rem; }
"""


def _num(value, fmt: str) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return format(value, fmt)


def _yes_no(value) -> str:
    return "-" if value is None else ("yes" if value else "NO")


def _table(cls: str, head: list, rows: list) -> list:
    """An HTML table (cells escaped)."""
    out = [f'<table class="{cls}">', "<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>"]
    for row in rows:
        out.append("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>")
    return out + ["</table>"]


LEG_HEAD = ["leg", "from", "to", "arrival kind", "departure (TDB)", "arrival (TDB)", "flight [days]",
            "segments", "verified", "position miss [km]", "velocity miss [m/s]"]
EVENT_HEAD = ["stop", "body", "kind", "arrival (TDB)", "departure (TDB)", "stay [days] (bounds)",
              "v-infinity [km/s]", "turn [deg] (limit)", "periapsis [km] (minimum)", "checks"]


def leg_rows(sol) -> list:
    """The legs table's rows (``LEG_HEAD``), from :meth:`MissionSolution.table`."""
    return [[r["leg"], r["from"], r["to"], r["arrive"], r["departure_tdb"], r["arrival_tdb"],
             _num(r["tf_days"], ".2f"), r["segments"], _yes_no(r["verified"]),
             _num(r["position_miss_km"], ".3f"), _num(r["velocity_miss_m_s"], ".4f")] for r in sol.table()]


def _stay_bounds(event) -> str:
    lo, hi = getattr(event, "min_days", None), getattr(event, "max_days", None)
    if lo is None:
        return ""
    return f" ({lo:g} to {'the mission bound' if hi is None else format(hi, 'g')})"


def _checks(check: dict | None) -> str:
    if not check:
        return "not verified"
    failed = [k[:-3].replace("_", " ") for k, ok in check.items() if k.endswith("_ok") and not ok]
    return "FAILED: " + ", ".join(failed) if failed else "ok"


def event_rows(sol) -> list:
    """The events table's rows (``EVENT_HEAD``): what each event came to (the solver's
    record), with its bounds and its verification checks."""
    checks = {c.get("stop"): c for c in (sol.verification or {}).get("events", [])}
    rows = []
    for e in sol.events:
        stop = e.get("stop")
        event = sol.mission.events[stop - 1] if stop and stop <= len(sol.mission.events) else None
        stay = f"{e['stay_days']:.2f}{_stay_bounds(event)}" if e.get("stay_days") is not None else "-"
        if e.get("vinf_in_km_s") is not None:
            vinf = f"{e['vinf_in_km_s']:.3f} in / {e['vinf_out_km_s']:.3f} out"
        else:
            vinf = _num(e.get("vinf_km_s"), ".3f")
        turn = (f"{e['turn_deg']:.2f} ({e['turn_max_deg']:.2f})" if e.get("turn_deg") is not None else "-")
        rp = (f"{_num(e['periapsis_km'], '.0f')} ({e['rp_min_km']:.0f})" if e.get("periapsis_km") is not None else "-")
        rows.append([stop, e.get("body"), e.get("kind"), e.get("arrival_tdb"), e.get("departure_tdb"), stay, vinf,
                     turn, rp, _checks(checks.get(stop))])
    return rows


def summary_rows(sol) -> dict:
    """The report's summary (label -> text): the total, the dates, how it was solved, the
    chained comparison and the verdict."""
    from ..units import JULIAN_YEAR_DAYS

    info = sol.info or {}
    rows = {
        "mission": sol.mission.label(),
        "sail": sol.mission.sail.describe(),
        "total": f"{sol.total_days:.2f} days ({sol.total_days / JULIAN_YEAR_DAYS:.3f} years), "
                 f"{len(sol.legs)} of {sol.mission.legs} legs",
        "departure (TDB)": et_to_iso(sol.departure_et),
        "arrival (TDB)": et_to_iso(sol.arrival_et),
        "bound": f"at most {sol.mission.max_days_used:.1f} days"
                 + (" (objective: the last arrival)" if sol.mission.objective == "arrival" else ""),
        "solved by": f"{info.get('method', '?')}: {sol.solver_status}, {sol.iterations} iterations, "
                     f"{sol.solve_time_s:.2f} s",
    }
    final = sol.legs[-1]
    kind = final.problem.arrival_boundary.kind
    speed = (((final.info or {}).get("boundaries") or {}).get("arrival") or {}).get("vinf_speed_km_s")
    rows["final arrival"] = f"{kind} at {final.problem.tgt_body.name}" + (
        f", v-infinity {speed:.3f} km/s" if kind == "flyby" and speed is not None else "")
    chained = info.get("chained")
    if chained and chained.get("total_days") is not None:
        text = (f"{chained['total_days']:.2f} days, the legs flown one after another with the shortest stays"
                f" ({'verified' if chained.get('verified') else 'not verified'})")
        if info.get("method") != "chained legs":
            text += f"; this solution {chained['total_days'] - sol.total_days:+.2f} days shorter"
        rows["chained legs"] = text
    joint = info.get("joint")
    if joint:
        rows["joint NLP"] = (f"{joint.get('status')}, {joint.get('iterations')} iterations, "
                             f"{joint.get('variables')} variables, {joint.get('solve_time_s', float('nan')):.2f} s")
        if info.get("method") == "chained legs":
            rows["joint NLP"] += " (not kept: the chained legs are returned)"
    rows["verdict"] = sol.verdict()
    return rows


def mission_report_html(sol, *, per_segment: int = 24) -> str:
    """The mission's report as one HTML string (see the module docstring)."""
    from .report import page, plot_div

    m = mission_data(sol, per_segment=per_segment)
    summary = []
    for key, value in summary_rows(sol).items():
        cls = (' class="ok"' if sol.verified else ' class="bad"') if key == "verdict" else ""
        summary.append(f"<tr><th>{html.escape(key)}</th><td{cls}>{html.escape(str(value))}</td></tr>")
    body = ['<table class="summary">', *summary, "</table>",
            "<h2>Legs</h2>", *_table("grid legs", LEG_HEAD, leg_rows(sol))]
    if sol.events:
        body += ["<h2>Events</h2>", *_table("grid events", EVENT_HEAD, event_rows(sol))]
    body += [plot_div(make(m), f"plot-{key}") for key, make in MISSION_PLOTS.items()]
    sub = (f'<p class="sub">{html.escape(m.sail_text)}; states heliocentric ECLIPJ2000, epochs TDB; each leg '
           "re-integrated from its own nodes and controls (DOP853); days, AU, km, km/s, degrees.</p>")
    return page(m.title, sub, body, css=_TABLE_CSS)


def write_mission_report(sol, path, *, per_segment: int = 24) -> str:
    """Write the mission's report to ``path`` atomically; returns the path."""
    from ..solution import atomic_write

    path = Path(path)
    atomic_write(path, mission_report_html(sol, per_segment=per_segment))
    return str(path)
