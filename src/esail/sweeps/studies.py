"""Parameter studies: flight time against one parameter, by continuation.

:func:`ac_study`: one departure date, several characteristic accelerations. The a_c values
form one chain in *decreasing* order (from the shortest, easiest transfer towards the slow
ones, where cold guesses fail most); each is warm-started from the previous one's solution
*and* solved from the method's own guesses, and the better verified solution is kept
(policy "both"): lowering a_c can add a revolution, which continuation alone cannot find.
"""

from __future__ import annotations

from .cases import Case
from .runner import Chain, run_chains


def ac_study(template: Case, acs: list[float], store, executor, *, policy: str = "both",
             retry_failed: bool = False, on_event=None) -> list[dict]:
    """Solve ``template`` for each a_c (mm/s^2); rows in increasing a_c, each with
    ``delta_tf_days`` (change from the previous a_c) and ``delta_tf_per_0p1_days``."""
    acs = sorted(float(a) for a in acs)
    cases = [template.replace(kind="study", ac_mm_s2=a) for a in acs]
    run_chains([Chain(cases[::-1])], store, executor, policy=policy, retry_failed=retry_failed,
               on_event=on_event)
    rows = [store.row(c.key()) for c in cases]
    prev = None
    for r in rows:
        r["delta_tf_days"] = r["delta_tf_per_0p1_days"] = None
        if r["status"] == "verified":
            if prev is not None:
                d = r["tf_days"] - prev["tf_days"]
                r["delta_tf_days"] = d
                r["delta_tf_per_0p1_days"] = d / ((r["ac_mm_s2"] - prev["ac_mm_s2"]) / 0.1)
            prev = r
    return rows
