"""The joint NLP of a mission: every leg's direct transcription side by side, linked.

Each leg k is the single-leg NLP of :func:`esail.methods.direct.transcription._symbolic` for
its :func:`esail.mission.legs.joint_leg` problem: its own mesh, controls, Sundman constant,
departure shift T0_k (legs after the first: their departure epoch is free) and boundary
variables. Its departure epoch is E_k = p_k + T0_k (p_k the leg's reference epoch, a
parameter), its arrival A_k = E_k + tf_k. The links (dymos' ``link_phases``, rockit's
``subject_to``) are rows the events own (:mod:`esail.mission.events`):

* the gap E_{k+1} - A_k within the event's bounds (a stay; 0 for a flyby or an assist);
* the event's velocity rows (continuity at a flyby; equal excess and a turn within the
  planet's limit at an assist), in leg k's arrival velocity, leg k+1's departure velocity
  and its departure excess variable;
* the mission's duration A_n - E_0 at most ``max_days``, and each arrival inside its
  ephemerides' span.

The objective is the duration (or the last arrival epoch). Units canonical; epochs TU past J2000.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..methods.direct.transcription import NX, _bounds, _ends, _symbolic
from ..units import TU_DAYS, TU_S
from .legs import span_end


@dataclass
class LegLayout:
    """Where leg k's quantities sit in its own variable vector."""

    problem: object
    n_seg: int
    degree: int
    offset: int = 0  # where the leg's block starts in the joint vector
    size: int = 0

    @property
    def n_pts(self) -> int:
        return self.n_seg * (self.degree + 1) + 1

    @property
    def tf(self) -> int:
        return NX * (self.n_pts - 1) + 6

    @property
    def end(self) -> int:
        return NX * (self.n_pts - 1)

    @property
    def own(self) -> int:
        """The transcription's own variables (states, controls, c, T0)."""
        return NX * self.n_pts + 4 * self.n_seg + 1 + self.free

    @property
    def free(self) -> int:
        return int(self.problem.depart_offset_bounds is not None)

    @property
    def t0(self) -> int | None:
        return self.own - 1 if self.free else None

    def boundary_slices(self) -> dict:
        """{side: slice} of the boundaries' variables within the leg's block."""
        out, at = {}, self.own
        for end in _ends(self.problem):
            out[end.side] = slice(at, at + end.variables)
            at += end.variables
        return out


def build(mission, layouts: list[LegLayout], lifted: bool = True) -> dict:
    """The joint NLP ({"x", "p", "f", "g"}) and its bounds for legs laid out as ``layouts``."""
    import casadi as ca

    xs, gs, lbg, ubg, lbx, ubx, ps = [], [], [], [], [], [], []
    epochs = []  # (E_k, A_k, x_k) expressions per leg
    offset = 0
    for k, lay in enumerate(layouts):
        prob = lay.problem
        _, *ephemerides = prob.epoch_functions()
        nlp = _symbolic(prob, lay.n_seg, lay.degree, ephemerides, lifted, "sx")["nlp"]
        b = _bounds(prob, lay.n_seg, lay.degree, lifted)
        x = nlp["x"]
        lay.offset, lay.size = offset, x.numel()
        offset += lay.size
        xs.append(x)
        ps.append(nlp["p"])
        gs.append(nlp["g"])
        lo_x, hi_x = b["lbx"].copy(), b["ubx"].copy()
        # The mission bounds its duration; a leg's own flight time only by it.
        hi_x[lay.tf] = max(hi_x[lay.tf], mission.max_days_used / TU_DAYS)
        for i in range(lay.n_pts):
            hi_x[NX * i + 6] = hi_x[lay.tf]
        lbx.append(lo_x)
        ubx.append(hi_x)
        lbg.append(b["lbg"])
        ubg.append(b["ubg"])
        e = nlp["p"] + (x[lay.t0] if lay.free else 0)
        epochs.append((e, e + x[lay.tf], x))
        # This leg's arrival inside its ephemerides' span.
        gs.append(epochs[-1][1])
        lbg.append(np.array([-np.inf]))
        ubg.append(np.array([span_end(mission, k) / TU_S]))
    for k, event in enumerate(mission.events):
        (_, a_k, x_k), (e_n, _, x_n) = epochs[k], epochs[k + 1]
        lay_k, lay_n = layouts[k], layouts[k + 1]
        gap_lo, gap_hi = event.gap_bounds_tu(mission.max_days_used)
        gs.append(e_n - a_k)
        lbg.append(np.array([gap_lo]))
        ubg.append(np.array([gap_hi]))
        v_in = x_k[lay_k.end + 3: lay_k.end + 6]
        v_out = x_n[3:6]
        dep = lay_n.boundary_slices().get("departure")
        vinf_out = x_n[dep] if dep is not None and dep.stop > dep.start else None
        rows = event.link_rows(v_in, v_out, vinf_out)
        if rows:
            gs.extend(rows)
            lo, hi = event.link_bounds()
            lbg.append(lo)
            ubg.append(hi)
    duration = epochs[-1][1] - epochs[0][0]
    gs.append(duration)
    lbg.append(np.array([0.0]))
    ubg.append(np.array([mission.max_days_used / TU_DAYS]))
    f = duration if mission.objective == "duration" else epochs[-1][1] - ps[0]
    nlp = {"x": ca.vertcat(*xs), "p": ca.vertcat(*ps), "f": f, "g": ca.vertcat(*gs)}
    bounds = {"lbx": np.concatenate(lbx), "ubx": np.concatenate(ubx),
              "lbg": np.concatenate(lbg), "ubg": np.concatenate(ubg),
              "p": np.array([lay.problem.epoch_tu for lay in layouts])}
    return {"nlp": nlp, "bounds": bounds}
