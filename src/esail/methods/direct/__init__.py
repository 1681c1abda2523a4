"""Direct transcription: Legendre-Gauss collocation on a Sundman-regularised mesh, CasADi + IPOPT.

Why this transcription (see docs/direct.md for the measurements):

* The independent variable is s in [0, 1] with dt/ds = c r^1.5 (c a decision variable), so
  nodes are spread by orbital angle rather than by time: a time-uniform mesh starves the fast
  inner arcs of multi-revolution spirals.
* Each of N segments carries ``degree`` Legendre-Gauss collocation states (order 2 * degree);
  node states [r, v, t] and the collocation defects are NLP constraints.
* Controls are constant per segment in the RTN frame, in the singularity-free form
  a = kappa A (3/4 r_hat + 1/4 d), |d| <= 1 (MODEL.md section 3): no trigonometry, no
  singularity at zero pitch or zero thrust.
* The target's ephemeris is evaluated at the arrival epoch t0 + t(1) inside the NLP: a full
  6-state rendezvous.
* IPOPT gets exact first and second derivatives from CasADi.

The modules, each importing only those before it:

* :mod:`~esail.methods.direct.transcription`: the NLP (:func:`_symbolic`, :func:`_bounds`),
  the collocation points, the boundaries' blocks and layout, the lifted controls;
* :mod:`~esail.methods.direct.warmstart`: guesses from a shape or an earlier solution, and
  the boundary values carried over;
* :mod:`~esail.methods.direct.solvers`: the IPOPT instance cache (:func:`_solver`,
  ``_SOLVERS``);
* :mod:`~esail.methods.direct.method`: the constants and :class:`Direct`.

This package re-exports their names, the private ones other modules and the tests use
included (``_SOLVERS`` is the cache itself: clearing it here clears it). A constant is read
where it is defined: patch it in its module (``esail.methods.direct.method.RETRY_BARRIERS``),
not here.
"""

from .. import guess as guesses  # noqa: F401  (tests patch esail.methods.direct.guesses.candidates)
from .method import (BARRIER, MAX_SEGMENTS, OTHER_GUESSES_SHARE, REFINE_IPOPT,  # noqa: F401
                     REFINE_STALL_ITER, RETRY_BARRIERS, Direct, _best_attempt, _summary,
                     _to_solution)
from .solvers import SOLVER_CACHE_SIZE, _SOLVERS, _SOLVERS_LOCK, _nlp_key, _sail_key, _solver  # noqa: F401
from .transcription import (NX, _bounds, _control_constraints, _ends, _layout,  # noqa: F401
                            _placeholder_controls, _symbolic, boundary_layout, collocation_points,
                            lift, unlift, uses_lifted_controls)
from .warmstart import _carried_values, _guess_from_shape, _guess_from_solution, _s_to_tau  # noqa: F401

__all__ = ["Direct"]
