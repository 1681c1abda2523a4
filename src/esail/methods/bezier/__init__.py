"""The Bezier shape-based method (the study's chapter 4, MODEL.md section 6), checked honestly.

Each cylindrical coordinate q in {rho (AU), theta (rad, unwrapped), z (AU)} is a Bezier curve
of degree n in tau = t / tf in [0, 1]. The boundary states fix four control points per
coordinate; the free ones, P_2 .. P_{n-2}, and tf are the decision variables. The sail's
required acceleration follows from the equations of motion (:mod:`esail.dynamics`), and the
shape is feasible where it lies in the attainable set S.

What this implementation does that the study did not:

* **True rendezvous.** The target's state (and its unwrapped azimuth) is a CasADi function of
  tf inside the NLP, as in the direct method, so P_{n-1}, P_n move with the arrival epoch.
* **The boundaries read, not the problem's class** (:func:`_layout`): a departure excess
  frees P_1 (or shifts it), a flyby frees P_{n-1}, an orbit arrival adds its phase; each adds
  variables and rows only when its boundary needs them (docs/bezier.md, "Boundary kinds").
* **Exact membership in S at the check points.** Each check point carries a witness control
  (kappa, d) in the sail's own singularity-free form, with the sail's own NLP constraints
  (:meth:`esail.sail.SailModel.nlp_constraints`), and the required acceleration must *equal*
  the sail's acceleration for that control: no penalty, no relaxed tolerance.
* **Feasibility measured, not assumed**, between check points on a grid ten times denser
  (:meth:`esail.sail.SailModel.distance`, as a fraction of the local a_c r_E / r), and the
  shape's projected controls re-integrated like every other solution (:mod:`esail.verify`).
  A shape that leaves S by more than ``feasibility_tol`` is reported as infeasible.
* IPOPT with CasADi's exact first and second derivatives.

Units: canonical (AU, TU, mu = 1) throughout; states ECLIPJ2000.

The modules, each importing only those before it:

* :mod:`~esail.methods.bezier.basis`: the Bernstein basis, the boundary control points,
  :class:`BezierShape`, :func:`fit_control_points`;
* :mod:`~esail.methods.bezier.nlp`: the required acceleration, the per-point constraints,
  the boundaries' layout and rows, the NLP and its structured derivatives (:func:`_build`);
* :mod:`~esail.methods.bezier.feasibility`: distances outside S and over the distance
  limits, the feasibility record, the points the refinement adds, :func:`shape_solution`;
* :mod:`~esail.methods.bezier.method`: the constants, :func:`unsupported`,
  :class:`ShapeResult` and :class:`Bezier`.

This package re-exports their names, the private ones other modules and the tests use
included. A constant is read where it is defined: patch it in its module
(``esail.methods.bezier.method.OUTRUN_MARGIN``), not here.
"""

from .basis import (BezierShape, _cubic_points, bernstein, bernstein_derivative,  # noqa: F401
                    boundary_points, fit_control_points)
from .feasibility import (_excess_function, _required_on, _worst_points, distances,  # noqa: F401
                          feasibility_summary, path_excess, shape_boundaries, shape_solution)
from .method import (BARRIER, DEFAULT_CHECK_POINTS, DEFAULT_DEGREE, DENSE_FACTOR,  # noqa: F401
                     FEASIBILITY_TOLERANCE, INITIAL_POINTS, OUTRUN_MARGIN, PATH_REFINE_KM,
                     PHASE_EDGE, REFINE_IPOPT, REFINE_TOLERANCE, SCAN_ABOVE, SCAN_FACTORS, Bezier,
                     ShapeResult, UnsupportedProblem, _forced, _path, _summary, _wrapped_phase,
                     unsupported)
from .nlp import (_arrival_cylindrical, _boundary_rows, _build, _initial_point,  # noqa: F401
                  _layout, _local, _mean_motion, _required_function, _start_state)

__all__ = ["Bezier", "BezierShape", "bernstein", "bernstein_derivative", "boundary_points",
           "fit_control_points", "shape_boundaries", "shape_solution", "unsupported"]
