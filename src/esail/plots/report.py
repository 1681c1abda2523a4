"""One self-contained HTML report of a solution: works offline, plotly.js embedded (no CDN).

Contents: a summary table (problem, flight time, dates, method, solve time, verification misses
and verdict), an interactive 3-D trajectory, the top view, and the control, state and thrust
histories and the force bubble. Units: days, AU, km/s, mm/s^2, degrees; frame heliocentric
ECLIPJ2000, thrust in the local RTN frame.
"""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np

from .data import PlotData, bubble_outline, circle_au, from_solution, used_accelerations

THROTTLE_SCALE = [[0.0, "#b8b8b8"], [0.5, "#f4a261"], [1.0, "#c1121f"]]
CONFIG = {"displaylogo": False, "responsive": True}
VINF = {"departure": "#2ca02c", "arrival": "#8e44ad"}
LIMITS = {"r_min": ("#008b8b", "dash"), "r_max": ("#34495e", "dot")}
ARRIVAL_SYMBOLS = {"target": "diamond", "reached": "square"}
CONE_FRACTION = 0.3  # the 3-D arrowheads' length, of their arrow's

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 1.5rem auto;
       max-width: 1100px; color: #222; padding: 0 1rem; }
h1 { font-size: 1.4rem; margin-bottom: 0.2rem; }
p.sub { color: #555; margin-top: 0; }
table.summary { border-collapse: collapse; margin: 1rem 0; }
table.summary th { text-align: left; padding: 0.25rem 1rem 0.25rem 0; color: #444; font-weight: 600; }
table.summary td { padding: 0.25rem 0; font-variant-numeric: tabular-nums; }
.ok { color: #1b7f3b; font-weight: 600; } .bad { color: #b00020; font-weight: 600; }
.plot { margin: 1.2rem 0; border-top: 1px solid #ddd; padding-top: 0.6rem; }
footer { color: #777; font-size: 0.85rem; margin-top: 2rem; }
"""


def _go():
    import plotly.graph_objects as go

    return go


def heliocentric_scene(fig, points) -> None:
    """The 3-D axes of a path figure: AU, z stretched so that an ecliptic path stays readable
    (its range from the points ``points`` (n, 3), at least a twentieth of the x-y extent)."""
    half = 0.55 * float(np.max(np.ptp(points[:, :2], axis=0)))
    zr = max(float(np.max(np.abs(points[:, 2]))) * 1.2, 0.05 * half)
    fig.update_layout(scene={
        "xaxis": {"title": {"text": "x [AU]"}}, "yaxis": {"title": {"text": "y [AU]"}},
        "zaxis": {"title": {"text": "z [AU]"}, "range": [-zr, zr]},
        "aspectmode": "manual", "aspectratio": {"x": 1, "y": 1, "z": 0.4},
        "camera": {"eye": {"x": 0.95, "y": -1.15, "z": 0.75}}})


def _layout(fig, title: str, height: int):
    fig.update_layout(title={"text": title, "x": 0.01}, height=height, template="plotly_white",
                      margin={"l": 60, "r": 20, "t": 60, "b": 50},
                      legend={"orientation": "h", "y": -0.12})
    return fig


def _circles(d: PlotData, points):
    """(label, (samples, 3) circle or None when beyond the view, colour, dash) per distance
    limit (:meth:`PlotData.limit_marks`); ``points``: what the view shows otherwise (AU)."""
    reach = float(np.max(np.linalg.norm(np.asarray(points)[:, :2], axis=1)))
    return [(m["label"], circle_au(m["radius_au"]) if m["shown"] else None, *LIMITS[m["name"]])
            for m in d.limit_marks(0.0, reach)]


def _marks(d: PlotData):
    """The departure and arrival markers: (position, name, colour, symbol)."""
    return [(d.departure_body_au, f"{d.departure_name} at departure", "#1f77b4", "circle"),
            *((pos, label, "#c0392b", ARRIVAL_SYMBOLS[kind]) for pos, label, kind in d.arrival_marks())]


def _hover_vinf(a) -> str:
    x, y, z = a["vinf_km_s"]
    return (f"{a['label']}<br>({x:.3f}, {y:.3f}, {z:.3f}) km/s ECLIPJ2000<extra></extra>")


def trajectory_figure(d: PlotData):
    """Interactive 3-D transfer: Sun, orbits, bodies, transfer coloured by throttle (AU)."""
    go = _go()
    fig = go.Figure()
    for orbit, name, color in ((d.departure_orbit_au, d.departure_name, "#1f77b4"),
                               (d.target_orbit_au, d.target_name, "#c0392b")):
        fig.add_trace(go.Scatter3d(x=orbit[:, 0], y=orbit[:, 1], z=orbit[:, 2], mode="lines",
                                   line={"color": color, "width": 2}, name=f"{name} orbit",
                                   hoverinfo="skip"))
    fig.add_trace(go.Scatter3d(
        x=d.r_au[:, 0], y=d.r_au[:, 1], z=d.r_au[:, 2], mode="lines", name="transfer",
        # plotly.js cannot draw a legend swatch for a per-vertex coloured 3-D line (it logs
        # "Invalid color specifier"): the colour bar names this trace instead.
        showlegend=False,
        line={"color": d.kappa, "colorscale": THROTTLE_SCALE, "cmin": 0, "cmax": 1, "width": 6,
              "colorbar": {"title": {"text": "kappa"}, "len": 0.6}},
        customdata=np.column_stack([d.t_days, d.kappa, d.dist_au]),
        hovertemplate="t = %{customdata[0]:.1f} d<br>kappa = %{customdata[1]:.2f}"
                      "<br>r = %{customdata[2]:.3f} AU<extra></extra>"))
    fig.add_trace(go.Scatter3d(x=[0], y=[0], z=[0], mode="markers", name="Sun",
                               marker={"size": 8, "color": "#f2b705"}))
    for pos, name, color, symbol in _marks(d):
        fig.add_trace(go.Scatter3d(x=[pos[0]], y=[pos[1]], z=[pos[2]], mode="markers", name=name,
                                   marker={"size": 5, "color": color, "symbol": symbol}))
    allp = np.vstack([d.r_au, d.departure_orbit_au, d.target_orbit_au])
    for name, circle, color, dash in _circles(d, allp):
        if circle is None:
            continue
        fig.add_trace(go.Scatter3d(x=circle[:, 0], y=circle[:, 1], z=circle[:, 2], mode="lines", name=name,
                                   line={"color": color, "width": 3, "dash": dash}, hoverinfo="name"))
        allp = np.vstack([allp, circle])
    for a in d.vinf_arrows(float(np.max(np.ptp(allp[:, :2], axis=0)))):
        start, vec, color = a["origin_au"], a["vector_au"], VINF[a["end"]]
        tip = start + vec
        base = tip - CONE_FRACTION * vec
        # The shaft as a line (it carries the legend entry), the head as a cone on its end.
        fig.add_trace(go.Scatter3d(x=[start[0], base[0]], y=[start[1], base[1]], z=[start[2], base[2]],
                                   mode="lines", name=a["label"], line={"color": color, "width": 6},
                                   hovertemplate=_hover_vinf(a)))
        unit = vec / float(np.linalg.norm(vec))
        fig.add_trace(go.Cone(x=[base[0]], y=[base[1]], z=[base[2]], u=[unit[0]], v=[unit[1]], w=[unit[2]],
                              anchor="tail", sizemode="absolute", sizeref=CONE_FRACTION * float(np.linalg.norm(vec)),
                              colorscale=[[0, color], [1, color]], showscale=False, name=a["label"],
                              showlegend=False, hovertemplate=_hover_vinf(a)))
        allp = np.vstack([allp, tip])
    heliocentric_scene(fig, allp)
    return _layout(fig, "Transfer (heliocentric ECLIPJ2000), coloured by throttle" + _kind_note(d), 620)


def _kind_note(d: PlotData) -> str:
    return {"flyby": ", flyby arrival", "orbit": ", arrival on the target's orbit"}.get(d.arrival_kind, "")


def top_view_figure(d: PlotData):
    """Ecliptic-plane view with both orbits and the initial guess, when kept (AU)."""
    go = _go()
    fig = go.Figure()
    for orbit, name, color in ((d.departure_orbit_au, d.departure_name, "#1f77b4"),
                               (d.target_orbit_au, d.target_name, "#c0392b")):
        fig.add_trace(go.Scatter(x=orbit[:, 0], y=orbit[:, 1], mode="lines", name=f"{name} orbit",
                                 line={"color": color, "width": 1}, hoverinfo="skip"))
    if d.guess_r_au is not None:
        fig.add_trace(go.Scatter(x=d.guess_r_au[:, 0], y=d.guess_r_au[:, 1], mode="lines+markers",
                                 name="initial guess", line={"color": "#7f7f7f", "dash": "dash"},
                                 marker={"size": 3}))
    fig.add_trace(go.Scatter(
        x=d.r_au[:, 0], y=d.r_au[:, 1], mode="markers", name="transfer",
        marker={"color": d.kappa, "colorscale": THROTTLE_SCALE, "cmin": 0, "cmax": 1, "size": 4,
                "colorbar": {"title": {"text": "kappa"}, "len": 0.6}},
        customdata=np.column_stack([d.t_days, d.kappa]),
        hovertemplate="t = %{customdata[0]:.1f} d<br>kappa = %{customdata[1]:.2f}<extra></extra>"))
    fig.add_trace(go.Scatter(x=[0], y=[0], mode="markers", name="Sun",
                             marker={"size": 14, "color": "#f2b705"}))
    for pos, name, color, symbol in _marks(d):
        fig.add_trace(go.Scatter(x=[pos[0]], y=[pos[1]], mode="markers", name=name,
                                 marker={"size": 9, "color": color, "symbol": symbol}))
    shown = np.vstack([d.r_au, d.departure_orbit_au, d.target_orbit_au, np.zeros((1, 3))])
    for name, circle, color, dash in _circles(d, shown):
        fig.add_trace(go.Scatter(x=circle[:, 0] if circle is not None else [None],
                                 y=circle[:, 1] if circle is not None else [None], mode="lines", name=name,
                                 line={"color": color, "dash": dash, "width": 1.5}, hoverinfo="name"))
    for a in d.vinf_arrows(float(np.max(np.ptp(shown[:, :2], axis=0)))):
        start, color = a["origin_au"], VINF[a["end"]]
        tip = start + a["vector_au"]
        fig.add_trace(go.Scatter(x=[start[0], tip[0]], y=[start[1], tip[1]], mode="lines",
                                 name=a["label"], line={"color": color, "width": 2.5},
                                 hovertemplate=_hover_vinf(a)))
        fig.add_annotation(x=tip[0], y=tip[1], ax=start[0], ay=start[1], xref="x", yref="y",
                           axref="x", ayref="y", text="", showarrow=True, arrowhead=2,
                           arrowsize=1.4, arrowwidth=2.5, arrowcolor=color)
    fig.update_xaxes(title_text="x [AU]")
    fig.update_yaxes(title_text="y [AU]", scaleanchor="x", scaleratio=1)
    return _layout(fig, "Top view (ecliptic plane)" + _kind_note(d), 620)


def _history(rows, title: str, d: PlotData, height: int):
    """Stacked time histories: rows = [(y label, [(name, values, color), ...]), ...]."""
    from plotly.subplots import make_subplots

    go = _go()
    fig = make_subplots(rows=len(rows), cols=1, shared_xaxes=True, vertical_spacing=0.05)
    for i, (label, series) in enumerate(rows, start=1):
        for name, values, color, dash in series:
            fig.add_trace(go.Scatter(x=d.t_days, y=values, mode="lines", name=name,
                                     line={"color": color, "dash": dash}), row=i, col=1)
        fig.update_yaxes(title_text=label, row=i, col=1)
    fig.update_xaxes(title_text="time from departure [days]", row=len(rows), col=1)
    return _layout(fig, title, height)


def controls_figure(d: PlotData):
    return _history([
        ("kappa [-]", [("throttle kappa", d.kappa, "#c1121f", "solid")]),
        ("pitch [deg]", [("pitch", d.pitch_deg, "#2a9d8f", "solid")]),
        ("clock [deg]", [("clock", d.clock_deg, "#264653", "solid")]),
    ], "Controls (RTN, piecewise constant per segment)", d, 620)


def states_figure(d: PlotData):
    r_rows = [("spacecraft", d.dist_au, "#222222", "solid")]
    if d.departure_r_au is not None:
        r_rows += [(d.departure_name, d.departure_r_au, "#1f77b4", "dash"),
                   (d.target_name, d.target_r_au, "#c0392b", "dash")]
    plotted = np.concatenate([row[1] for row in r_rows])
    r_rows += [(m["label"], np.full_like(d.t_days, m["radius_au"] if m["shown"] else np.nan), *LIMITS[m["name"]])
               for m in d.limit_marks(float(plotted.min()), float(plotted.max()))]
    return _history([
        ("r [AU]", r_rows),
        ("ecl. latitude [deg]", [("latitude", d.latitude_deg, "#6a4c93", "solid")]),
        ("speed [km/s]", [("|v|", d.speed_km_s, "#222222", "solid"),
                          ("transverse", d.transverse_speed_km_s, "#2a9d8f", "solid"),
                          ("radial", d.radial_speed_km_s, "#e76f51", "solid")]),
    ], "States (heliocentric ECLIPJ2000)", d, 620)


def thrust_figure(d: PlotData):
    a = d.a_rtn_mm_s2
    return _history([
        ("|a| [mm/s^2]", [(f"available {d.scale_text}", d.scale_mm_s2, "#222222", "dash"),
                          ("|a| used", d.accel_mm_s2, "#c1121f", "solid")]),
        ("RTN [mm/s^2]", [("radial", a[:, 0], "#e76f51", "solid"),
                          ("transverse", a[:, 1], "#2a9d8f", "solid"),
                          ("normal", a[:, 2], "#6a4c93", "solid")]),
    ], "Thrust (mm/s^2, RTN)", d, 520)


def bubble_figure(d: PlotData):
    """Attainable set in the (transverse, radial) plane at unit scale, with the used points."""
    go = _go()
    b = bubble_outline(d.sail)
    fig = go.Figure()
    px = np.concatenate([b["perp"], -b["perp"][::-1]])
    py = np.concatenate([b["radial"], b["radial"][::-1]])
    fig.add_trace(go.Scatter(x=px, y=py, mode="lines", name="attainable S",
                             fill="toself" if d.sail.throttle == "free" else None,
                             line={"color": "#1d3557"}, fillcolor="rgba(168,218,220,0.5)"))
    cone = np.radians(b["cone_deg"])
    fig.add_trace(go.Scatter(x=[1.05 * np.sin(cone), 0, -1.05 * np.sin(cone)],
                             y=[1.05 * np.cos(cone), 0, 1.05 * np.cos(cone)], mode="lines",
                             name=f"cone {b['cone_deg']:.2f} deg"
                             + (" (pitch cap)" if b["capped"] and d.sail.throttle == "free" else ""),
                             line={"color": "#e63946", "dash": "dash", "width": 1}))
    x, y = used_accelerations(d)
    fig.add_trace(go.Scatter(x=x, y=y, mode="markers", name="used by the solution",
                             marker={"color": d.t_days, "colorscale": "Viridis", "size": 5,
                                     "colorbar": {"title": {"text": "days"}, "len": 0.6}},
                             customdata=d.t_days,
                             hovertemplate="t = %{customdata:.1f} d<extra></extra>"))
    fig.update_xaxes(title_text=f"transverse / ({d.scale_text}) [-]", range=[-0.5, 0.5])
    fig.update_yaxes(title_text=f"radial / ({d.scale_text}) [-]", range=[-0.05, 1.08],
                     scaleanchor="x", scaleratio=1)
    return _layout(fig, "Force bubble (normalised by the local scale)", 620)


FIGURES = (trajectory_figure, top_view_figure, controls_figure, states_figure, thrust_figure,
           bubble_figure)


def report_html(source, *, per_segment: int = 24) -> str:
    """The report as one HTML string (a Solution or its PlotData)."""
    d = source if isinstance(source, PlotData) else from_solution(source, per_segment=per_segment)
    verified = bool(d.verification and d.verification.get("passed"))
    rows = []
    for key, value in d.summary.items():
        cls = ' class="ok"' if key == "verdict" and verified else ' class="bad"' if key == "verdict" else ""
        rows.append(f"<tr><th>{html.escape(key)}</th><td{cls}>{html.escape(str(value))}</td></tr>")
    plots = [plot_div(make(d), f"plot-{make.__name__.removesuffix('_figure')}") for make in FIGURES]
    return page(d.title, f'<p class="sub">{html.escape(d.sail_text)}; states heliocentric ECLIPJ2000, '
                "epochs TDB; curves re-integrated from the solution's own nodes and controls (DOP853).</p>",
                ['<table class="summary">', *rows, "</table>", *plots])


def plot_div(fig, div_id: str) -> str:
    """One plotly figure as a report section (plotly.js is embedded once, by :func:`page`)."""
    return '<div class="plot">' + fig.to_html(full_html=False, include_plotlyjs=False, include_mathjax=False,
                                              div_id=div_id, config=CONFIG) + "</div>"


def page(heading: str, sub: str, body: list, css: str = "") -> str:
    """A self-contained report page: ``heading`` (text), ``sub`` and ``body`` (HTML), plotly.js
    embedded, ``css`` added to the report's style sheet."""
    import plotly
    from plotly.offline import get_plotlyjs

    from .._version import __version__

    return "\n".join([
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{html.escape(f'esail: {heading}')}</title>",
        f"<style>{_CSS}{css}</style>",
        f'<script type="text/javascript">{get_plotlyjs()}</script>',
        "</head><body>",
        f"<h1>{html.escape(heading)}</h1>",
        sub,
        *body,
        f"<footer>esail {html.escape(__version__)}, plotly {html.escape(plotly.__version__)} "
        "(embedded: this file works offline).</footer>",
        "</body></html>",
    ])


def write_report(source, path, *, per_segment: int = 24) -> str:
    """Write the report to ``path`` atomically; returns the path."""
    from ..solution import atomic_write

    path = Path(path)
    atomic_write(path, report_html(source, per_segment=per_segment))
    return str(path)
