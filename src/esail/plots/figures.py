"""Publication figures (matplotlib, Agg, no pyplot state): one function per figure.

Every solution figure takes a :class:`~esail.solution.Solution` or the :class:`PlotData` made
from it (:func:`esail.plots.data.from_solution`; pass that when drawing several figures, the
re-integration is then done once) and returns a ``matplotlib.figure.Figure``.
:func:`save_figures` writes them all as PNG. The study figures (window scans, a_c and Bezier
degree sweeps) take plain arrays or rows of dicts.

Units on the axes: days, AU, km/s, mm/s^2, degrees; frame heliocentric ECLIPJ2000, thrust in
the local RTN frame.
"""

from __future__ import annotations

import datetime as _dt
import functools
from pathlib import Path

import numpy as np

from .data import PlotData, bubble_outline, circle_au, from_solution, used_accelerations

FIGSIZE = (7.0, 5.0)
SUN = "#f2b705"
DEPARTURE = "#1f77b4"
TARGET = "#c0392b"
GUESS = "#7f7f7f"
VINF = {"departure": "#2ca02c", "arrival": "#8e44ad"}
LIMITS = {"r_min": ("#008b8b", (0, (6, 3))), "r_max": ("#34495e", (0, (2, 2)))}
ARRIVAL_MARKERS = {"target": "D", "reached": "s"}
SOLUTION_FIGURES = ("trajectory_3d", "top_view", "controls", "states", "thrust", "force_bubble")


def _figure(figsize=FIGSIZE, **kw):
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout="constrained", **kw)


def _throttle_cmap():
    """Grey for coasting (kappa = 0) through orange to red at full thrust."""
    from matplotlib.colors import LinearSegmentedColormap

    return LinearSegmentedColormap.from_list("throttle", ["#b8b8b8", "#f4a261", "#c1121f"])


def _data(source) -> PlotData:
    return source if isinstance(source, PlotData) else from_solution(source)


def _segments(points):
    """Consecutive point pairs, for a line coloured sample by sample."""
    p = np.asarray(points)
    return np.stack([p[:-1], p[1:]], axis=1)


def _mid(values):
    v = np.asarray(values)
    return 0.5 * (v[:-1] + v[1:])


def _shade_coasts(ax, d: PlotData, threshold: float = 0.01):
    """Grey bands over the coast arcs (kappa below ``threshold``)."""
    coast = d.kappa < threshold
    if not np.any(coast):
        return
    edges = np.flatnonzero(np.diff(np.concatenate([[0], coast.astype(int), [0]])))
    for k, (a, b) in enumerate(zip(edges[::2], edges[1::2])):
        ax.axvspan(d.t_days[a], d.t_days[b - 1], color="#999999", alpha=0.15, lw=0,
                   label="coast" if k == 0 else None)


def _finish_time_panels(fig, axs, d: PlotData, what: str):
    """The shared finish of the stacked time-history figures: grid, coast shading, titles."""
    for ax in axs:
        ax.grid(alpha=0.3)
        _shade_coasts(ax, d)
    fig.align_ylabels(axs)
    _title(fig, d, what)
    return fig


def _title(fig, d: PlotData, what: str):
    fig.suptitle(f"{what}: {d.title}\n{d.sail_text}; flight {d.tf_days:.1f} days",
                 fontsize=10)


# ------------------------------------------------------------------ trajectory
def _limit_circles(ax, d: PlotData, points, three_d: bool) -> np.ndarray:
    """Dashed circles for the distance limits (a legend entry alone for one beyond the view);
    ``points``: what the view shows otherwise, (n, 3) AU. Returns the circles' points."""
    drawn = [np.zeros((0, 3))]
    for m in d.limit_marks(0.0, float(np.max(np.linalg.norm(np.asarray(points)[:, :2], axis=1)))):
        color, dash = LIMITS[m["name"]]
        circle = circle_au(m["radius_au"]) if m["shown"] else np.zeros((0, 3))
        ax.plot(*(circle.T if three_d else circle[:, :2].T), color=color, ls=dash, lw=1.1, label=m["label"])
        drawn.append(circle)
    return np.vstack(drawn)


def trajectory_3d(source, *, figsize=FIGSIZE):
    """3-D transfer with the Sun, both orbits (one period each), the bodies at departure and
    arrival, and the transfer coloured by throttle (grey = coasting). Axes in AU."""
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    d = _data(source)
    fig = _figure(figsize)
    ax = fig.add_subplot(projection="3d")
    ax.plot(*d.departure_orbit_au.T, color=DEPARTURE, lw=0.9, alpha=0.7,
            label=f"{d.departure_name} orbit")
    ax.plot(*d.target_orbit_au.T, color=TARGET, lw=0.9, alpha=0.7, label=f"{d.target_name} orbit")
    lc = Line3DCollection(_segments(d.r_au), cmap=_throttle_cmap(), linewidths=2.2)
    lc.set_array(_mid(d.kappa))
    lc.set_clim(0.0, 1.0)
    ax.add_collection(lc)
    ax.scatter([0], [0], [0], s=120, color=SUN, edgecolor="#b07d00", label="Sun", depthshade=False)
    ax.scatter(*d.departure_body_au, s=40, color=DEPARTURE, label=f"{d.departure_name} at departure",
               depthshade=False)
    for pos, label, kind in d.arrival_marks():
        ax.scatter(*pos, s=40, color=TARGET, marker=ARRIVAL_MARKERS[kind], label=label, depthshade=False)
    allp = np.vstack([d.r_au, d.departure_orbit_au, d.target_orbit_au, np.zeros((1, 3))])
    allp = np.vstack([allp, _limit_circles(ax, d, allp, three_d=True)])
    arrows = d.vinf_arrows(float(np.max(np.ptp(allp[:, :2], axis=0))))
    for a in arrows:
        allp = np.vstack([allp, a["origin_au"] + a["vector_au"]])
    half = 0.55 * np.max(np.ptp(allp[:, :2], axis=0))
    cx, cy = 0.5 * (allp[:, 0].max() + allp[:, 0].min()), 0.5 * (allp[:, 1].max() + allp[:, 1].min())
    ax.set_xlim(cx - half, cx + half)
    ax.set_ylim(cy - half, cy + half)
    zr = max(np.max(np.abs(allp[:, 2])) * 1.2, 0.05 * half)
    ax.set_zlim(-zr, zr)
    stretch = half / zr
    ax.set_box_aspect((1.0, 1.0, 0.4))
    for a in arrows:
        _arrow_3d(ax, a["origin_au"], a["vector_au"], np.array([0.5 / half, 0.5 / half, 0.2 / zr]),
                  VINF[a["end"]], a["label"])
    ax.set_xlabel("x [AU]")
    ax.set_ylabel("y [AU]")
    ax.set_zlabel("z [AU]" + (f" (x{0.4 * stretch:.0f} stretched)" if 0.4 * stretch > 1.5 else ""))
    ax.tick_params(labelsize=8)
    cb = fig.colorbar(lc, ax=ax, shrink=0.6, pad=0.08)
    cb.set_label("throttle kappa")
    ax.legend(loc="upper left", fontsize=7, framealpha=0.8)
    _title(fig, d, "Transfer, ecliptic J2000")
    return fig


def top_view(source, *, figsize=(6.4, 6.6)):
    """The ecliptic-plane (x, y) projection with both orbits and, when the solution kept it,
    the initial guess the solver started from. Axes in AU."""
    from matplotlib.collections import LineCollection

    d = _data(source)
    fig = _figure(figsize)
    ax = fig.add_subplot()
    ax.plot(*d.departure_orbit_au[:, :2].T, color=DEPARTURE, lw=0.9, alpha=0.7,
            label=f"{d.departure_name} orbit")
    ax.plot(*d.target_orbit_au[:, :2].T, color=TARGET, lw=0.9, alpha=0.7, label=f"{d.target_name} orbit")
    if d.guess_r_au is not None:
        ax.plot(*d.guess_r_au[:, :2].T, color=GUESS, lw=1.2, ls="--", marker=".", ms=3,
                label="initial guess")
    lc = LineCollection(_segments(d.r_au[:, :2]), cmap=_throttle_cmap(), linewidths=2.2)
    lc.set_array(_mid(d.kappa))
    lc.set_clim(0.0, 1.0)
    ax.add_collection(lc)
    ax.plot(*d.r_nodes_au[:, :2].T, ls="none", marker="o", ms=2.2, color="k", label="nodes")
    ax.plot(0, 0, marker="o", ms=11, color=SUN, mec="#b07d00", ls="none", label="Sun")
    ax.plot(*d.departure_body_au[:2], marker="o", ms=6, color=DEPARTURE, ls="none",
            label=f"{d.departure_name} at departure")
    for pos, label, kind in d.arrival_marks():
        ax.plot(*pos[:2], marker=ARRIVAL_MARKERS[kind], ms=6, color=TARGET, ls="none", label=label)
    shown = np.vstack([d.r_au, d.departure_orbit_au, d.target_orbit_au, np.zeros((1, 3))])
    _limit_circles(ax, d, shown, three_d=False)
    _arrows_2d(ax, d, float(np.max(np.ptp(shown[:, :2], axis=0))))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [AU]")
    ax.set_ylabel("y [AU]")
    ax.grid(alpha=0.3)
    cb = fig.colorbar(lc, ax=ax, shrink=0.7)
    cb.set_label("throttle kappa")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=3, fontsize=7, frameon=False)
    _title(fig, d, "Top view (ecliptic plane)")
    return fig


def _arrow_3d(ax, start, vec, box, color, label):
    """An arrow from ``start`` along ``vec`` (AU) with a filled head shaped in the axes' box
    (``box``: box units per AU on each axis), not in data units: the z axis is stretched, and
    matplotlib's 3-D quiver, which shapes its head in data units, draws it as a tall V."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    tip = start + vec
    v = vec * box
    length = float(np.linalg.norm(v))
    u = v / length
    elev, azim = np.radians(ax.elev), np.radians(ax.azim)
    camera = np.array([np.cos(elev) * np.cos(azim), np.cos(elev) * np.sin(azim), np.sin(elev)])
    side = np.cross(u, camera)  # the head faces the camera (a head in another plane can be edge-on)
    side = side / np.linalg.norm(side) if np.linalg.norm(side) > 1e-6 else np.array([1.0, 0.0, 0.0])
    head = 0.22 * length
    wings = [tip - head * (u * np.cos(0.4) + sign * side * np.sin(0.4)) / box for sign in (1.0, -1.0)]
    base = tip - 0.8 * head * u / box
    ax.plot(*np.array([start, base]).T, color=color, lw=1.8, label=label)
    ax.add_collection3d(Poly3DCollection([np.array([tip, wings[0], base, wings[1]])], facecolor=color,
                                         edgecolor=color, lw=0.8))


def _arrows_2d(ax, d: PlotData, span_au: float):
    """The excess velocities as arrows in the (x, y) plane, each with a legend entry."""
    for a in d.vinf_arrows(span_au):
        start = a["origin_au"][:2]
        tip = start + a["vector_au"][:2]
        color = VINF[a["end"]]
        ax.annotate("", xy=tip, xytext=start, zorder=4,
                    arrowprops={"arrowstyle": "-|>", "color": color, "lw": 1.8, "mutation_scale": 14,
                                "shrinkA": 0, "shrinkB": 0})
        ax.plot([], [], color=color, lw=1.8, label=a["label"])  # (an annotation has no legend entry)
        ax.update_datalim([start, tip])  # (nor does it autoscale)


# ------------------------------------------------------------------ histories
def break_wraps(t, angle_deg, jump_deg: float = 180.0):
    """(t, angle) with NaN inserted where the angle jumps by more than ``jump_deg``: clock
    angles near +-180 deg wrap, and a line broken there reads better than a vertical jump."""
    t = np.asarray(t, dtype=float)
    angle = np.asarray(angle_deg, dtype=float)
    idx = np.flatnonzero(np.abs(np.diff(angle)) > jump_deg) + 1
    if idx.size == 0:
        return t, angle
    return np.insert(t, idx, np.nan), np.insert(angle, idx, np.nan)


def controls(source, *, figsize=FIGSIZE):
    """Throttle kappa, pitch and clock angles (deg) against days from departure (piecewise
    constant per segment, RTN frame)."""
    d = _data(source)
    fig = _figure(figsize)
    axs = fig.subplots(3, 1, sharex=True)
    axs[0].plot(d.t_days, d.kappa, color="#c1121f")
    axs[0].set_ylabel("kappa [-]")
    axs[0].set_ylim(-0.05, 1.05)
    axs[1].plot(d.t_days, d.pitch_deg, color="#2a9d8f")
    axs[1].set_ylabel("pitch [deg]")
    cap = d.sail.alpha_max_deg
    if cap < 90.0:
        axs[1].axhline(cap, color="k", ls=":", lw=0.9, label=f"pitch cap {cap:g} deg")
        axs[1].legend(fontsize=7, loc="best")
    axs[1].set_ylim(-3, 93)
    axs[1].set_yticks([0, 30, 60, 90])
    axs[2].plot(*break_wraps(d.t_days, d.clock_deg), color="#264653")
    axs[2].set_ylabel("clock [deg]")
    axs[2].set_ylim(-190, 190)
    axs[2].set_yticks([-180, -90, 0, 90, 180])
    axs[2].set_xlabel("time from departure [days]")
    return _finish_time_panels(fig, axs, d, "Controls (RTN)")


def states(source, *, figsize=FIGSIZE):
    """Distance from the Sun (AU), ecliptic latitude (deg) and speeds (km/s) against days."""
    d = _data(source)
    fig = _figure(figsize)
    axs = fig.subplots(3, 1, sharex=True)
    axs[0].plot(d.t_days, d.dist_au, color="k", label="spacecraft")
    if d.departure_r_au is not None:
        axs[0].plot(d.t_days, d.departure_r_au, color=DEPARTURE, ls="--", lw=0.9, label=d.departure_name)
        axs[0].plot(d.t_days, d.target_r_au, color=TARGET, ls="--", lw=0.9, label=d.target_name)
    plotted = np.concatenate([d.dist_au, *(r for r in (d.departure_r_au, d.target_r_au) if r is not None)])
    for m in d.limit_marks(float(plotted.min()), float(plotted.max())):
        color, dash = LIMITS[m["name"]]
        # A line over the flight rather than axhline, so that the view includes it.
        axs[0].plot(d.t_days[[0, -1]] if m["shown"] else [], [m["radius_au"]] * 2 if m["shown"] else [],
                    color=color, ls=dash, lw=1.1, label=m["label"])
    axs[0].set_ylabel("r [AU]")
    axs[0].legend(fontsize=7, loc="best")
    axs[1].plot(d.t_days, d.latitude_deg, color="#6a4c93")
    axs[1].set_ylabel("ecl. latitude [deg]")
    axs[2].plot(d.t_days, d.speed_km_s, color="k", label="|v|")
    axs[2].plot(d.t_days, d.transverse_speed_km_s, color="#2a9d8f", label="transverse")
    axs[2].plot(d.t_days, d.radial_speed_km_s, color="#e76f51", label="radial")
    axs[2].set_ylabel("speed [km/s]")
    axs[2].legend(fontsize=7, loc="best", ncol=3)
    axs[2].set_xlabel("time from departure [days]")
    return _finish_time_panels(fig, axs, d, "States (heliocentric ECLIPJ2000)")


def thrust(source, *, figsize=FIGSIZE):
    """Propulsive acceleration (mm/s^2): magnitude with the available a_c r_E / r, and its
    radial, transverse and normal (RTN) parts, against days."""
    d = _data(source)
    fig = _figure(figsize)
    axs = fig.subplots(2, 1, sharex=True)
    axs[0].plot(d.t_days, d.scale_mm_s2, color="k", ls="--", lw=0.9,
                label=f"available {d.scale_text}")
    axs[0].plot(d.t_days, d.accel_mm_s2, color="#c1121f", label="|a| used")
    axs[0].set_ylabel("|a| [mm/s^2]")
    axs[0].set_ylim(bottom=0.0)
    axs[0].legend(fontsize=7, loc="best")
    for k, (name, color) in enumerate((("radial", "#e76f51"), ("transverse", "#2a9d8f"),
                                       ("normal", "#6a4c93"))):
        axs[1].plot(d.t_days, d.a_rtn_mm_s2[:, k], color=color, label=name)
    axs[1].axhline(0.0, color="k", lw=0.5)
    axs[1].set_ylabel("a_R, a_T, a_N [mm/s^2]")
    axs[1].set_xlabel("time from departure [days]")
    axs[1].legend(fontsize=7, loc="best", ncol=3)
    return _finish_time_panels(fig, axs, d, "Thrust")


def force_bubble(source, *, figsize=(6.0, 6.0)):
    """The attainable set S in the (transverse, radial) plane normalised by the local scale
    (a_c r_E / r; a_c (r_E / r)^2 for a photon sail), with the cone of attainable directions (narrowed by a pitch cap, if any), and
    every acceleration the solution used, coloured by time."""
    d = _data(source)
    b = bubble_outline(d.sail)
    fig = _figure(figsize)
    ax = fig.add_subplot()
    ax.plot(b["full_perp"], b["full_radial"], color="#bbbbbb", lw=0.8, ls=":")
    ax.plot(-b["full_perp"], b["full_radial"], color="#bbbbbb", lw=0.8, ls=":",
            label="kappa = 1, pitch 0..90 deg")
    if d.sail.throttle == "on":
        ax.plot(b["perp"], b["radial"], color="#1d3557", lw=2.0)
        cap = f", pitch <= {d.sail.alpha_max_deg:g} deg" if b["capped"] else ""
        ax.plot(-b["perp"], b["radial"], color="#1d3557", lw=2.0, label=f"attainable S (throttle on{cap})")
    else:
        px = np.concatenate([b["perp"], -b["perp"][::-1]])
        py = np.concatenate([b["radial"], b["radial"][::-1]])
        ax.fill(px, py, color="#a8dadc", alpha=0.6, lw=0)
        ax.plot(px, py, color="#1d3557", lw=1.5, label="attainable S")
    cone = np.radians(b["cone_deg"])
    ray = 1.05
    for sign in (1.0, -1.0):
        ax.plot([0, sign * ray * np.sin(cone)], [0, ray * np.cos(cone)], color="#e63946",
                ls="--", lw=1.0, label=(f"pitch-cap cone {b['cone_deg']:.2f} deg "
                                        f"(pitch <= {d.sail.alpha_max_deg:g} deg)"
                                        if b["capped"] and d.sail.throttle == "free"
                                        else f"cone {b['cone_deg']:.2f} deg") if sign > 0 else None)
    x, y = used_accelerations(d)
    sc = ax.scatter(x, y, c=d.t_days, s=9, cmap="viridis", zorder=3, label="used by the solution")
    cb = fig.colorbar(sc, ax=ax, shrink=0.7)
    cb.set_label("time from departure [days]")
    ax.set_aspect("equal")
    ax.set_xlim(-0.5, 0.5)
    ax.set_ylim(-0.05, 1.08)
    ax.set_xlabel(f"transverse a_T / ({d.scale_text})  [-]  (with normal: sign(a_T) |a_perp|)")
    ax.set_ylabel(f"radial a_R / ({d.scale_text})  [-]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right", framealpha=0.85)
    _title(fig, d, "Force bubble")
    return fig


# ------------------------------------------------------------------ studies
def _columns(rows, keys):
    """Arrays for ``keys`` from a dict of columns or a list of row dicts (missing -> None)."""
    if isinstance(rows, dict):
        return [None if rows.get(k) is None else list(rows[k]) for k in keys]
    rows = list(rows)
    return [[r.get(k) for r in rows] if any(k in r for r in rows) else None for k in keys]


def _as_dates(values):
    """Departure epochs (ISO TDB strings, datetimes/dates, or TDB s past J2000) as datetimes."""
    from ..epochs import et_to_datetime, parse_epoch

    out = []
    for v in values:
        if isinstance(v, _dt.datetime):
            out.append(v)
        elif isinstance(v, _dt.date):
            out.append(_dt.datetime(v.year, v.month, v.day))
        elif isinstance(v, str):
            out.append(et_to_datetime(parse_epoch(v, name="departure")))
        else:
            out.append(et_to_datetime(float(v)))
    return out


def _ok_mask(n, verified):
    return np.ones(n, bool) if verified is None else np.array([bool(v) for v in verified])


def _mark_best(ax, x, y, ok, fmt):
    y = np.asarray(y, float)
    finite = ok & np.isfinite(y)
    if not np.any(finite):
        return
    k = int(np.flatnonzero(finite)[np.argmin(y[finite])])
    ax.plot([x[k]], [y[k]], marker="*", ms=15, color="#f2b705", mec="k", ls="none",
            zorder=4, label=f"best: {fmt(x[k])}, {y[k]:.1f} days")


def _study_points(ax, x, y, ok, color):
    y = np.asarray(y, float)
    xs = np.asarray(x, dtype=object)
    ax.plot(list(xs[ok]), y[ok], marker="o", ms=4, color=color, lw=1.2, label="verified" if not ok.all() else None)
    if not ok.all():
        ax.plot(list(xs[~ok]), y[~ok], marker="x", ms=6, color="#888888", ls="none", label="not verified")


def departure_scan(depart, tf_days=None, *, verified=None, title="Launch window", figsize=FIGSIZE):
    """Flight time (days) against departure date, the best verified one marked.

    ``depart``: ISO dates (TDB), datetimes or TDB s past J2000; or rows (a dict of columns or a
    list of dicts) with keys ``depart`` (or ``depart_tdb``), ``tf_days`` and optionally
    ``verified``.
    """
    if tf_days is None:
        d1, d2, tf_days, ver = _columns(depart, ("depart", "depart_tdb", "tf_days", "verified"))
        depart, verified = (d1 if d1 is not None else d2), (verified if verified is not None else ver)
    dates = _as_dates(depart)
    ok = _ok_mask(len(dates), verified)
    fig = _figure(figsize)
    ax = fig.add_subplot()
    _study_points(ax, dates, tf_days, ok, "#1d3557")
    _mark_best(ax, dates, tf_days, ok, lambda x: x.strftime("%Y-%m-%d"))
    ax.set_xlabel("departure date (TDB)")
    ax.set_ylabel("flight time [days]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.autofmt_xdate()
    fig.suptitle(title, fontsize=10)
    return fig


def ac_sweep(ac_mm_s2, tf_days=None, *, verified=None, title="Flight time against characteristic acceleration",
             figsize=FIGSIZE):
    """Flight time (days) against a_c (mm/s^2). Rows form: keys ``ac_mm_s2``, ``tf_days``,
    ``verified``."""
    if tf_days is None:
        ac_mm_s2, tf_days, ver = _columns(ac_mm_s2, ("ac_mm_s2", "tf_days", "verified"))
        verified = verified if verified is not None else ver
    x = np.asarray(ac_mm_s2, float)
    order = np.argsort(x)
    x = x[order]
    y = np.asarray(tf_days, float)[order]
    ok = _ok_mask(len(x), verified)[order]
    fig = _figure(figsize)
    ax = fig.add_subplot()
    _study_points(ax, x, y, ok, "#c1121f")
    ax.set_xlabel("characteristic acceleration a_c [mm/s^2]")
    ax.set_ylabel("flight time [days]")
    ax.grid(alpha=0.3)
    if not ok.all():
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    return fig


def degree_study(degree, tf_days=None, solve_time_s=None, *, verified=None,
                 title="Bezier degree: flight time and solve time", figsize=FIGSIZE):
    """Flight time (days, left axis) and solve time (s, right axis) against the Bezier degree.
    Rows form: keys ``degree``, ``tf_days``, ``solve_time_s``, ``verified``."""
    if tf_days is None:
        degree, tf_days, solve_time_s, ver = _columns(degree, ("degree", "tf_days", "solve_time_s", "verified"))
        verified = verified if verified is not None else ver
    x = np.asarray(degree, float)
    order = np.argsort(x)
    x = x[order]
    y = np.asarray(tf_days, float)[order]
    ok = _ok_mask(len(x), verified)[order]
    fig = _figure(figsize)
    ax = fig.add_subplot()
    _study_points(ax, x, y, ok, "#1d3557")
    ax.set_xlabel("Bezier degree n")
    ax.set_ylabel("flight time [days]", color="#1d3557")
    ax.grid(alpha=0.3)
    if solve_time_s is not None:
        ax2 = ax.twinx()
        ax2.plot(x, np.asarray(solve_time_s, float)[order], color="#e76f51", marker="s", ms=4,
                 ls="--", lw=1.0)
        ax2.set_ylabel("solve time [s]", color="#e76f51")
        ax2.set_ylim(bottom=0.0)
        from matplotlib.lines import Line2D

        handles, labels = ax.get_legend_handles_labels()
        handles = [Line2D([], [], color="#1d3557", marker="o", ms=4), *handles,
                   Line2D([], [], color="#e76f51", marker="s", ms=4, ls="--")]
        labels = ["flight time", *labels, "solve time"]
        ax.legend(handles, labels, fontsize=8, loc="upper center")
    elif not ok.all():
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    return fig


# ------------------------------------------------------------------ writing
def save_png(fig, path, dpi: int = 150) -> str:
    """Write ``fig`` as PNG at ``path`` atomically: rendered in memory first (the slow part),
    then a temporary file and a rename."""
    import io

    from ..solution import atomic_write_bytes

    buf = io.BytesIO()
    fig.savefig(buf, dpi=dpi, format="png")
    atomic_write_bytes(Path(path), buf.getvalue())
    return str(path)


def solution_figures(source) -> dict:
    """Every solution figure, by name (see ``SOLUTION_FIGURES``)."""
    d = _data(source)
    return {name: globals()[name](d) for name in SOLUTION_FIGURES}


def _render_one(data, name: str, out_dir: str, dpi: int) -> str:
    """In a renderer of :mod:`esail.plots.render`: draw solution figure ``name`` from ``data``
    (PlotData) into ``out_dir/<name>.png``."""
    return save_png(globals()[name](data), Path(out_dir) / f"{name}.png", dpi=dpi)


def save_figures(source, out_dir, dpi: int = 150) -> dict:
    """Write every solution figure as ``out_dir/<name>.png``; returns {name: path}."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    d = _data(source)
    from . import render

    # Drawn by the renderers forked before the solve (esail.plots.render.start), if any.
    drawn = render.run(functools.partial(_render_one, d, out_dir=str(out), dpi=dpi), list(SOLUTION_FIGURES))
    if drawn is not None:
        return dict(zip(SOLUTION_FIGURES, drawn))
    paths = {}
    for name in SOLUTION_FIGURES:
        fig = globals()[name](d)
        paths[name] = save_png(fig, out / f"{name}.png", dpi=dpi)
    return paths
