"""A mission's verification: every leg re-integrated alone (DOP853, :mod:`esail.verify`, from
its departure boundary's state), then every event checked between the re-integrated end of
one leg and the start of the next (a stay within its bounds; a flyby's velocity continuous; a
gravity assist's excess equal in and out and its turn within the planet's limit), and the
mission's duration within ``max_days``."""

from __future__ import annotations

import numpy as np

from ..units import DAY_S, TU_S

DURATION_TOLERANCE_DAYS = 1e-3
"""Slack of a verified mission-duration bound (days)."""


def verify_mission(sol) -> dict:
    from ..verify import IntegrationStalled, propagate_segments

    legs, ends, starts = [], [], []
    for leg in sol.legs:
        legs.append(leg.verify())
        prob = leg.problem
        values = leg.info.get("boundaries") or {}
        r0, v0 = prob.departure_boundary.start_state(prob.et0, values.get("departure"))
        x0 = np.concatenate([r0, v0])
        starts.append(x0)
        try:
            path = propagate_segments(prob.sail, x0, np.asarray(leg.t_nodes), leg.kappa, leg.pitch, leg.clock)
            ends.append(path[-1])
        except IntegrationStalled:
            ends.append(np.full(6, np.nan))
    events = []
    for k, event in enumerate(sol.mission.events[: max(len(sol.legs) - 1, 0)]):
        a, b = sol.legs[k], sol.legs[k + 1]
        _, v_body = sol.mission.bodies[k + 1].state(a.arrival_et)
        gap = (b.departure_et - a.arrival_et) / TU_S
        check = event.check(gap, ends[k][3:6], starts[k + 1][3:6], np.asarray(v_body))
        events.append({"stop": k + 1, "body": sol.mission.bodies[k + 1].name, "kind": event.kind, **check})
    duration = sol.total_days if sol.legs else float("nan")
    duration_ok = bool(duration <= sol.mission.max_days_used + DURATION_TOLERANCE_DAYS)
    ok = (sol.complete and all(v.get("passed") for v in legs) and duration_ok
          and all(ok for e in events for key, ok in e.items() if key.endswith("_ok")))
    return {"legs": legs, "events": events, "duration_days": duration, "duration_ok": duration_ok,
            "max_days": sol.mission.max_days_used, "passed": bool(ok),
            "first_departure_et": sol.legs[0].departure_et if sol.legs else None,
            "last_arrival_et": sol.legs[-1].arrival_et if sol.legs else None,
            "span_days": (sol.legs[-1].arrival_et - sol.legs[0].departure_et) / DAY_S if sol.legs else None}
