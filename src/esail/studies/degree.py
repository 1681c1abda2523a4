"""The Bezier degree sweep (the study: on Dionysus, n = 10 -> 40 cut tf by 17 % at nine times
the runtime). Here every degree's shape is held to the same standard: the required thrust
inside the attainable set at the check points, its worst excursion between them measured on a
dense grid, and the shape's projected controls re-integrated (misses in km and m/s).
"""

from __future__ import annotations

import time

from ..errors import InputError

COLUMNS = ["degree", "tf_days", "revs", "feasible", "max_violation", "iterations",
           "solve_time_s", "wall_time_s", "position_miss_km", "velocity_miss_m_s"]


def parse_degrees(text: str) -> list[int]:
    """'6:40' or '6:40:2' (inclusive) or '8,12,16' -> a list of degrees."""
    try:
        if ":" in text:
            parts = [int(p) for p in text.split(":")]
            if len(parts) not in (2, 3):
                raise ValueError
            lo, hi = parts[0], parts[1]
            step = parts[2] if len(parts) == 3 else 1
            if step <= 0 or hi < lo:
                raise ValueError
            out = list(range(lo, hi + 1, step))
        else:
            out = [int(p) for p in text.split(",") if p.strip()]
    except ValueError:
        raise InputError(
            f"--degrees {text!r}: give FIRST:LAST[:STEP] (inclusive, e.g. 6:40:2) or a comma list (8,12,16)."
        ) from None
    bad = [d for d in out if not 4 <= d <= 60]
    if not out or bad:
        raise InputError(f"--degrees {text!r}: every degree must be a whole number from 4 to 60.")
    return out


def degree_sweep(problem, degrees, *, check_points: int = 150, revs: int | None = None,
                 progress=None) -> list[dict]:
    """Solve ``problem`` with the Bezier method at each degree; one row (dict) per degree.

    ``progress``: optional callable receiving each row as it is done.
    """
    from ..methods.bezier import Bezier

    rows = []
    for n in degrees:
        t0 = time.perf_counter()
        method = Bezier(degree=n, check_points=max(check_points, n), revs=revs)
        sol = method.solve(problem)
        v = sol.verification or {}
        f = sol.info.get("feasibility", {})
        row = {
            "degree": n,
            "tf_days": sol.tf_days,
            "revs": sol.info.get("revs"),
            "feasible": bool(sol.converged),
            "status": sol.solver_status,
            "max_violation": f.get("max_violation"),
            "iterations": sum(c["iterations"] for c in sol.info.get("candidates", [])),
            "solve_time_s": sum(c["solve_time_s"] for c in sol.info.get("candidates", [])),
            "build_time_s": sol.build_time_s,
            "wall_time_s": time.perf_counter() - t0,
            "position_miss_km": v.get("position_miss_km"),
            "velocity_miss_m_s": v.get("velocity_miss_m_s"),
            "segments": sol.info.get("segments"),
        }
        rows.append(row)
        if progress is not None:
            progress(row)
    return rows


__all__ = ["COLUMNS", "degree_sweep", "parse_degrees"]
