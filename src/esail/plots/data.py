"""A Solution as dense arrays in user units: what both the PNG figures and the HTML report draw.

Everything comes from the :class:`~esail.solution.Solution` alone (so any saved solution.json
can be re-plotted): the nodes are coarse (tens of segments over a year or more), so each
segment is re-integrated from the solution's own node state with its own piecewise-constant
controls (:func:`esail.verify.propagate_segments`, DOP853) and sampled ``per_segment`` times.
The departure and target orbits come from the problem's ephemeris (a point-to-point problem's
states are propagated as Kepler orbits with the sail off).

Units of every array (the names say so too): time in days from departure, positions in AU,
velocities in km/s, accelerations in mm/s^2, angles in degrees. Frame: heliocentric ECLIPJ2000;
accelerations in the RTN frame of the local state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..epochs import et_to_iso
from ..units import ACC_MM_S2, TU_DAYS, TU_S, VU_KM_S

ORBIT_SAMPLES = 361
MAX_ORBIT_PERIOD_TU = 1000.0  # ~160 years: longer (or unbound) orbits are drawn over the flight only
VINF_DRAWN_MIN_KM_S = 1e-3
"""Excess speeds below 1 m/s are drawn as none: a rendezvous ends with ~1e-9 km/s (the solver's
residual) and the verification's velocity tolerance is 1 mm/s; no arrow could show either."""
LIMIT_VIEW = 1.25
"""A distance limit is drawn when it lies within this factor of what is plotted otherwise (the
view grows that much at most); one farther out (or in) is named in the legend only."""
ARROW_FRACTION = 0.2
"""The longer excess arrow is this fraction of the view's span (the other to the same scale):
on Earth -> Mars (3.3 AU wide) a fifth reads at a glance without hiding the orbits; the legend
gives the speed, so the arrows need no absolute scale."""


@dataclass
class PlotData:
    """Dense samples of one solution, user units (see the module docstring)."""

    title: str
    sail: object                 # the SailModel (for the force bubble)
    sail_text: str
    method_text: str
    departure_name: str
    target_name: str
    departure_tdb: str
    arrival_tdb: str
    tf_days: float
    t_days: np.ndarray           # (M,)  samples; segment ends repeat, so controls draw as steps
    r_au: np.ndarray             # (M, 3)
    v_km_s: np.ndarray           # (M, 3)
    kappa: np.ndarray            # (M,)
    pitch_deg: np.ndarray        # (M,)
    clock_deg: np.ndarray        # (M,)
    a_rtn_mm_s2: np.ndarray      # (M, 3) radial, transverse, normal
    scale_mm_s2: np.ndarray      # (M,)  a_c r_E / r (E-sail) or a_c (r_E / r)^2 (photon)
    t_nodes_days: np.ndarray     # (N+1,)
    r_nodes_au: np.ndarray       # (N+1, 3)
    departure_orbit_au: np.ndarray   # (K, 3)
    target_orbit_au: np.ndarray      # (K, 3)
    departure_body_au: np.ndarray    # (3,) departure body at departure
    target_body_au: np.ndarray       # (3,) target at arrival
    departure_r_au: np.ndarray | None    # (M,) departure body's distance at the sample epochs
    target_r_au: np.ndarray | None       # (M,) target's distance at the sample epochs
    guess_t_days: np.ndarray | None      # initial guess of the solve, when the method kept it
    guess_r_au: np.ndarray | None
    verification: dict | None
    summary: dict
    # The boundaries (absent from solutions written before they existed: the defaults then).
    arrival_kind: str = "rendezvous"     # "rendezvous", "flyby" or "orbit"
    departure_vinf_km_s: np.ndarray | None = None   # (3,) ECLIPJ2000; None: zero excess
    arrival_vinf_km_s: np.ndarray | None = None     # (3,) relative to the target; None: matched
    arrival_shift_days: float | None = None  # orbit: the target reaches the arrival point this much later
    r_min_au: float | None = None        # the path limits (None: not set)
    r_max_au: float | None = None

    # ------------------------------------------------------------- derived columns
    @property
    def scale_text(self) -> str:
        """The name of the local acceleration scale, for axis labels."""
        return "a_c (r_E/r)^2" if self.sail.kind == "photon" else "a_c r_E/r"

    @property
    def dist_au(self) -> np.ndarray:
        return np.linalg.norm(self.r_au, axis=1)

    @property
    def latitude_deg(self) -> np.ndarray:
        """Ecliptic latitude of the spacecraft (deg)."""
        return np.degrees(np.arcsin(np.clip(self.r_au[:, 2] / self.dist_au, -1.0, 1.0)))

    @property
    def speed_km_s(self) -> np.ndarray:
        return np.linalg.norm(self.v_km_s, axis=1)

    @property
    def radial_speed_km_s(self) -> np.ndarray:
        return np.einsum("ij,ij->i", self.r_au, self.v_km_s) / self.dist_au

    @property
    def transverse_speed_km_s(self) -> np.ndarray:
        """In-orbit-plane speed perpendicular to r: |r x v| / r (km/s)."""
        return np.linalg.norm(np.cross(self.r_au, self.v_km_s), axis=1) / self.dist_au

    @property
    def accel_mm_s2(self) -> np.ndarray:
        return np.linalg.norm(self.a_rtn_mm_s2, axis=1)

    @property
    def arrival_text(self) -> str:
        """What the arrival marker is called: the target at arrival, at the flyby, or the point
        of its orbit reached (with how far the target is from it)."""
        name = self.target_name
        if self.arrival_kind == "flyby":
            return f"{name} at the flyby"
        if self.arrival_kind == "orbit":
            shift = self.arrival_shift_days
            if shift is None or abs(shift) < 0.05:
                return f"{name}'s orbit reached"
            return f"{name}'s orbit reached ({name} {abs(shift):.1f} d {'behind' if shift > 0 else 'ahead'})"
        return f"{name} at arrival"

    def vinf_arrows(self, span_au: float = 1.0) -> list[dict]:
        """The excess velocities to draw, each a dict: ``end`` ("departure"/"arrival"),
        ``origin_au`` (3,) (the spacecraft's first or last sample), ``vinf_km_s`` (3,),
        ``speed_km_s``, ``label`` (with the speed) and ``vector_au`` (3,): the arrow, the
        longer one ``ARROW_FRACTION`` of ``span_au`` long."""
        out = []
        for end, vec, origin in (("departure", self.departure_vinf_km_s, self.r_au[0]),
                                 ("arrival", self.arrival_vinf_km_s, self.r_au[-1])):
            if vec is None:
                continue
            speed = float(np.linalg.norm(vec))
            what = "flyby" if end == "arrival" and self.arrival_kind == "flyby" else end
            out.append({"end": end, "origin_au": np.asarray(origin, dtype=float),
                        "vinf_km_s": np.asarray(vec, dtype=float), "speed_km_s": speed,
                        "label": f"{what} v-infinity {speed:.2f} km/s"})
        if out:
            scale = ARROW_FRACTION * span_au / max(a["speed_km_s"] for a in out)  # AU per km/s
            for a in out:
                a["vector_au"] = a["vinf_km_s"] * scale
        return out

    def limits(self) -> list[tuple[str, float]]:
        """The distance limits set, as (name, AU): ("r_min", ...), ("r_max", ...)."""
        return [(name, value) for name, value in (("r_min", self.r_min_au), ("r_max", self.r_max_au))
                if value is not None]

    def limit_marks(self, lo_au: float, hi_au: float) -> list[dict]:
        """The distance limits to draw over a view of distances ``lo_au`` .. ``hi_au``: each a
        dict of ``name``, ``radius_au``, ``shown`` (within ``LIMIT_VIEW`` of that range) and
        ``label`` (saying "beyond the view" when not shown)."""
        out = []
        for name, radius in self.limits():
            shown = lo_au / LIMIT_VIEW <= radius <= hi_au * LIMIT_VIEW
            out.append({"name": name, "radius_au": radius, "shown": shown,
                        "label": f"{name} = {radius:g} AU" + ("" if shown else " (beyond the view)")})
        return out

    def arrival_marks(self) -> list[tuple[np.ndarray, str, str]]:
        """(position AU, label, "target" or "reached") of the arrival markers: the target at
        arrival (at the flyby), and for an orbit arrival also the point of its orbit reached."""
        if self.arrival_kind == "orbit":
            return [(self.target_body_au, f"{self.target_name} at arrival", "target"),
                    (self.r_au[-1], self.arrival_text, "reached")]
        return [(self.target_body_au, self.arrival_text, "target")]


def from_solution(solution, per_segment: int = 24) -> PlotData:
    """Dense plotting arrays of ``solution`` (see the module docstring).

    ``per_segment``: samples per control segment, both ends included (at least 2).
    """
    from ..verify import propagate_segments

    per_segment = max(int(per_segment), 2)
    problem = solution.problem
    sail = problem.sail
    t = np.asarray(solution.t_nodes, dtype=float)
    nodes = np.asarray(solution.x_nodes, dtype=float)
    kappa = np.asarray(solution.kappa, dtype=float)
    pitch = np.asarray(solution.pitch, dtype=float)
    clock = np.asarray(solution.clock, dtype=float)
    # Restarting each segment at the solver's node draws the solution itself (through every
    # node, up to the tiny segment defects), not its drift when integrated from departure.
    _, samples = propagate_segments(sail, nodes[0, :6], t, kappa, pitch, clock,
                                    restart=nodes[:, :6], dense=per_segment)
    tt = np.concatenate([s[0] for s in samples])
    xx = np.concatenate([s[1] for s in samples])
    seg = np.repeat(np.arange(len(kappa)), [len(s[0]) for s in samples])
    r = xx[:, :3]
    rn = np.linalg.norm(r, axis=1)
    a_rtn = np.array([sail.accel_from_angles(kappa[k], pitch[k], clock[k], rk)
                      for k, rk in zip(seg, rn)]) * ACC_MM_S2
    scale = np.asarray(sail.scale(rn), dtype=float) * ACC_MM_S2

    et0 = solution.departure_et
    et_f = solution.arrival_et
    dep_orbit, tgt_orbit, dep_pos, tgt_pos, dep_r, tgt_r, dep_name, tgt_name = _bodies(
        problem, solution, tt)

    guess_t = guess_r = None
    g = (solution.info or {}).get("initial_guess")
    if g and g.get("r_au"):
        guess_r = np.asarray(g["r_au"], dtype=float)
        guess_t = np.asarray(g.get("t_tu", []), dtype=float) * TU_DAYS

    method = dict(solution.method or {})
    info = solution.info or {}
    method_text = str(method.get("name", "?"))
    if info.get("segments") is not None:
        method_text += f", {info['segments']} segments"
    if info.get("revs") is not None:
        method_text += f", {info['revs']} revs"
    ends = _ends(solution)
    summary = _summary(solution, method_text, ends)
    return PlotData(
        title=problem.label(),
        sail=sail,
        sail_text=sail.describe(),
        method_text=method_text,
        departure_name=dep_name,
        target_name=tgt_name,
        departure_tdb=et_to_iso(et0, seconds=False),
        arrival_tdb=et_to_iso(et_f, seconds=False),
        tf_days=solution.tf_days,
        t_days=tt * TU_DAYS,
        r_au=r,
        v_km_s=xx[:, 3:6] * VU_KM_S,
        kappa=kappa[seg],
        pitch_deg=np.degrees(pitch[seg]),
        clock_deg=np.degrees(clock[seg]),
        a_rtn_mm_s2=a_rtn,
        scale_mm_s2=scale,
        t_nodes_days=t * TU_DAYS,
        r_nodes_au=nodes[:, :3],
        departure_orbit_au=dep_orbit,
        target_orbit_au=tgt_orbit,
        departure_body_au=dep_pos,
        target_body_au=tgt_pos,
        departure_r_au=dep_r,
        target_r_au=tgt_r,
        guess_t_days=guess_t,
        guess_r_au=guess_r,
        verification=solution.verification,
        summary=summary,
        **ends,
    )


def _vector(values: dict, key: str) -> np.ndarray | None:
    """``values[key]`` as a (3,) array, None when absent, malformed or below
    ``VINF_DRAWN_MIN_KM_S``."""
    vec = values.get(key)
    try:
        vec = np.asarray(vec, dtype=float).reshape(3)
    except (TypeError, ValueError):
        return None
    if not np.all(np.isfinite(vec)) or float(np.linalg.norm(vec)) < VINF_DRAWN_MIN_KM_S:
        return None
    return vec


def _ends(solution) -> dict:
    """The boundary fields of PlotData: the arrival kind, the solved excess vectors
    (``info["boundaries"]``), the orbit arrival's phase and the path limits. A solution saved
    before boundaries existed, or a problem without them, gets the defaults (a zero-excess
    rendezvous, no limits)."""
    problem = solution.problem
    arrival = getattr(problem, "arrival_boundary", None)
    kind = getattr(arrival, "kind", "rendezvous")
    values = (solution.info or {}).get("boundaries") or {}
    dep = values.get("departure") or {}
    arr = values.get("arrival") or {}
    shift = arr.get("shift_days")
    limits = getattr(problem, "path_limits", None)
    return {
        "arrival_kind": kind,
        "departure_vinf_km_s": _vector(dep, "vinf_km_s"),
        # A rendezvous or an orbit arrival matches the target's velocity: its "excess" is the
        # solver's residual, never a vector to draw.
        "arrival_vinf_km_s": _vector(arr, "vinf_km_s") if kind == "flyby" else None,
        "arrival_shift_days": float(shift) if shift is not None else None,
        "r_min_au": getattr(limits, "r_min_au", None),
        "r_max_au": getattr(limits, "r_max_au", None),
    }


def circle_au(radius: float, samples: int = 361) -> np.ndarray:
    """A circle of ``radius`` AU about the Sun in the ecliptic plane, (samples, 3)."""
    phi = np.linspace(0.0, 2.0 * math.pi, samples)
    return np.column_stack([radius * np.cos(phi), radius * np.sin(phi), np.zeros(samples)])


def _period_tu(r, v) -> float | None:
    """Osculating Kepler period (TU) of a canonical state, None when unbound or very long."""
    inv_a = 2.0 / float(np.linalg.norm(r)) - float(np.dot(v, v))
    if inv_a <= 0:
        return None
    period = 2.0 * math.pi * inv_a ** -1.5
    return period if period <= MAX_ORBIT_PERIOD_TU else None


def _ephemeris_orbit(body, et0: float, tf_tu: float) -> np.ndarray:
    """One period of ``body``'s ephemeris path from et0, slid back to fit the ephemeris span."""
    r, v = body.state(et0)
    period = _period_tu(r, v) or max(tf_tu, 1e-3)
    length = period * TU_S
    start, end = body.span
    a = et0
    b = et0 + length
    if b > end:  # slide the window back so it stays inside the ephemeris
        a, b = max(start, end - length), end
    ets = np.linspace(a, b, ORBIT_SAMPLES)
    rr, _ = body.state(ets)
    return np.asarray(rr)


def _kepler_orbit(r, v) -> np.ndarray:
    """One period of the sail-off (Kepler) orbit through the canonical state (r, v)."""
    from ..sail import ESail
    from ..verify import propagate_segments

    period = _period_tu(r, v) or 2.0 * math.pi
    x0 = np.concatenate([np.asarray(r, float), np.asarray(v, float)])
    zeros = np.zeros(1)
    _, samples = propagate_segments(ESail(), x0, np.array([0.0, period]), zeros, zeros, zeros,
                                    dense=ORBIT_SAMPLES, rtol=1e-10, atol=1e-12)
    return samples[0][1][:, :3]


def _bodies(problem, solution, t_tu):
    tf = solution.tf
    et0 = solution.departure_et
    r0, v0 = problem.departure_state()
    rf, vf = problem.arrival_state(tf)
    dep_body = getattr(problem, "dep_body", None)
    tgt_body = getattr(problem, "tgt_body", None)
    if dep_body is not None and tgt_body is not None:
        ets = et0 + np.asarray(t_tu) * TU_S
        dep_r = np.linalg.norm(np.asarray(dep_body.state(ets)[0]), axis=1)
        tgt_r = np.linalg.norm(np.asarray(tgt_body.state(ets)[0]), axis=1)
        return (_ephemeris_orbit(dep_body, et0, tf), _ephemeris_orbit(tgt_body, et0 + tf * TU_S, tf),
                np.asarray(r0), np.asarray(rf), dep_r, tgt_r, dep_body.name, tgt_body.name)
    return (_kepler_orbit(r0, v0), _kepler_orbit(rf, vf), np.asarray(r0), np.asarray(rf),
            None, None, "departure state", "arrival state")


def _vec_text(vec) -> str:
    return "(" + ", ".join(f"{c:.3f}" for c in vec) + ") km/s ECLIPJ2000"


def _boundary_rows(solution, ends: dict) -> dict:
    """Summary rows for the boundaries: the departure excess, the arrival kind and excess,
    the distance limits. Nothing for a zero-excess rendezvous without limits (as before)."""
    rows = {}
    boundary = getattr(solution.problem, "departure_boundary", None)
    vec = ends["departure_vinf_km_s"]
    if vec is not None or getattr(boundary, "kind", "zero-excess") != "zero-excess":
        speed = float(np.linalg.norm(vec)) if vec is not None else 0.0
        text = f"{speed:.3f} km/s (C3 {speed ** 2:.3f} km^2/s^2)"
        if getattr(boundary, "kind", None) == "vinf-bounded":
            text += f", at most {boundary.vinf_max_km_s:g} km/s, direction free"
        elif getattr(boundary, "kind", None) == "vinf-vector":
            text += ", given vector"
        if vec is not None:
            text += ", " + _vec_text(vec)
        rows["departure v-infinity"] = text
    kind = ends["arrival_kind"]
    if kind == "flyby":
        arrival = solution.problem.arrival_boundary
        rows["arrival"] = "flyby (position matched, velocity free)" + (
            ", arrival speed maximised" if arrival.objective_kind == "max-vinf" else "")
        vec = ends["arrival_vinf_km_s"]
        if vec is not None:
            rows["arrival v-infinity"] = f"{float(np.linalg.norm(vec)):.3f} km/s, {_vec_text(vec)}"
        bounds = [f"{label} {b:g} km/s" for label, b in (("at least", arrival.vinf_min_km_s),
                                                          ("at most", arrival.vinf_max_km_s)) if b is not None]
        if bounds:
            rows["arrival v-infinity bounds"] = ", ".join(bounds)
    elif kind == "orbit":
        shift = ends["arrival_shift_days"]
        rows["arrival"] = "orbit (the target's osculating orbit, phase free)" + (
            "" if shift is None else f"; the target reaches the arrival point {shift:.2f} days later (behind)"
            if shift >= 0 else f"; the target passed the arrival point {-shift:.2f} days earlier (ahead)")
    limits = [f"{label} {value:g} AU" for label, value in (("r >=", ends["r_min_au"]), ("r <=", ends["r_max_au"]))
              if value is not None]
    if limits:
        rows["distance limits"] = ", ".join(limits)
    return rows


def _summary(solution, method_text: str, ends: dict) -> dict:
    """The rows of the report's summary table (label -> text)."""
    v = solution.verification or {}
    rows = {
        "problem": solution.problem.label(),
        "sail": solution.problem.sail.describe(),
        "flight time": f"{solution.tf_days:.2f} days ({solution.tf_days / 365.25:.3f} years)",
        "departure (TDB)": et_to_iso(solution.departure_et),
        "arrival (TDB)": et_to_iso(solution.arrival_et),
        "method": method_text,
        "solver": f"{solution.solver_status}, {solution.iterations} iterations",
        "solve time": f"{solution.solve_time_s:.2f} s (build {solution.build_time_s:.2f} s)",
        **_boundary_rows(solution, ends),
    }
    if v:
        tol = v.get("tolerances", {})
        rows["position miss"] = f"{v['position_miss_km']:.3f} km (tolerance {tol.get('position_km', float('nan')):g} km)"
        if v.get("velocity_miss_m_s") is not None:  # (a flyby's arrival velocity is free)
            rows["velocity miss"] = f"{v['velocity_miss_m_s']:.5f} m/s (tolerance {tol.get('velocity_m_s', float('nan')):g} m/s)"
        if v.get("arrival_vinf_km_s") is not None and "arrival v-infinity" in rows:
            rows["arrival v-infinity, re-integrated"] = f"{v['arrival_vinf_km_s']:.4f} km/s"
        if v.get("min_r_au") is not None:
            rows["distance from the Sun"] = f"{v['min_r_au']:.4f} to {v['max_r_au']:.4f} AU"
        rows["max segment defect"] = f"{v['max_segment_defect_km']:.3f} km"
        rows["max control violation"] = f"{v['max_control_violation']:.2e} of the local scale"
    rows["verdict"] = solution.verdict()
    return rows


def bubble_outline(sail, samples: int = 181) -> dict:
    """The force bubble at unit scale (accelerations divided by a_c r_E / r), half-plane.

    Returns ``radial`` and ``perp`` (>= 0) arrays tracing the attainable set's boundary from the
    origin out along the cone's edge and round the far side to the radial axis (throttle
    "free"; mirror ``perp`` for the whole set), or the full-throttle curve alone (throttle
    "on", where S is that curve); ``full_radial``/``full_perp``: the kappa = 1 curve over pitch
    0..90 deg; ``cone_deg``: the half-angle of the cone of attainable directions (the pitch cap
    narrows it); ``capped``: whether the pitch cap binds.
    """
    pitch = np.linspace(0.0, math.pi / 2, samples)
    unit = float(sail.scale(1.0))

    def curve(p):
        a = np.array([sail.accel_from_angles(1.0, pk, 0.0, 1.0) for pk in p]) / unit
        return a[:, 0], np.hypot(a[:, 1], a[:, 2])

    full_x, full_y = curve(pitch)
    b = sail.bubble(1.0)
    cone = math.radians(b["cone_half_angle_deg"])
    if sail.throttle == "on":
        x, y = curve(np.linspace(0.0, sail.alpha_max, samples))
        capped = sail.alpha_max_deg < 90.0
    else:
        # From the origin out along the cone's edge, then round the far boundary to r_hat.
        phis = np.linspace(cone, 0.0, samples)
        reach = np.array([_reach(sail, phi) for phi in phis])
        x = np.concatenate([[0.0], reach * np.cos(phis)])
        y = np.concatenate([[0.0], reach * np.sin(phis)])
        uncapped = type(sail)(ac_mm_s2=sail.ac_mm_s2, throttle=sail.throttle, alpha_max_deg=90.0)
        capped = b["cone_half_angle_deg"] < uncapped.bubble(1.0)["cone_half_angle_deg"] - 1e-9
    return {"radial": x, "perp": y, "full_radial": full_x, "full_perp": full_y,
            "cone_deg": b["cone_half_angle_deg"], "capped": bool(capped)}


def _reach(sail, phi: float) -> float:
    """Largest attainable |a| (unit scale) in the direction phi from r_hat, by bisection."""
    c, s = math.cos(phi), math.sin(phi)
    unit = float(sail.scale(1.0))
    lo, hi = 0.0, 1.0 + 1e-9
    if sail.contains(np.array([hi * c, hi * s, 0.0]) * unit, 1.0, tol=1e-12):
        return hi
    for _ in range(48):
        mid = 0.5 * (lo + hi)
        if sail.contains(np.array([mid * c, mid * s, 0.0]) * unit, 1.0, tol=1e-12):
            lo = mid
        else:
            hi = mid
    return lo


def used_accelerations(data: PlotData) -> tuple[np.ndarray, np.ndarray]:
    """The solution's accelerations at unit scale: (perp signed by a_T, radial).

    The attainable set is symmetric about r_hat, so the transverse and normal parts are shown
    together as the perpendicular magnitude, with the sign of the transverse part.
    """
    a = data.a_rtn_mm_s2 / data.scale_mm_s2[:, None]
    sign = np.where(a[:, 1] < 0, -1.0, 1.0)
    return sign * np.hypot(a[:, 1], a[:, 2]), a[:, 0]
