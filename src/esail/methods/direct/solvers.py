"""The direct method's IPOPT instances, kept and reused: :func:`_solver` builds one per NLP
(:func:`_nlp_key`: the ephemeris fits, sail, mesh, controls' form and boundaries' structure),
IPOPT options and thread, and keeps the last ``SOLVER_CACHE_SIZE`` in ``_SOLVERS``.
"""

from __future__ import annotations

import threading
from collections import OrderedDict

from ... import budget
from .. import ipopt
from .transcription import _bounds, _symbolic, uses_lifted_controls


def _sail_key(sail) -> tuple:
    return (type(sail).__name__, *sorted(sail.to_dict().items()))


SOLVER_CACHE_SIZE = 6
"""IPOPT instances kept per thread (see :func:`_solver`)."""
_SOLVERS: "OrderedDict[tuple, object]" = OrderedDict()
_SOLVERS_LOCK = threading.Lock()


def _solver(problem, n_seg: int, degree: int, opts: dict, lifted: bool = True, graph: str = "sx"):
    """An IPOPT instance (``casadi.nlpsol``) for the NLP of ``problem``, its iteration
    monitor (:func:`esail.budget.iteration_monitor`) and its bounds.

    Building one (CasADi derives the exact Hessian's expressions) costs about as much as
    solving Earth -> Mars, so instances are kept, least recently used first out, and reused
    by every later problem with the same NLP (the same ephemeris fits, sail, mesh and IPOPT
    options): the candidates of one solve, the dates of a launch window, a survey's cases.
    """
    import casadi as ca

    fit_key, *ephemerides = problem.epoch_functions()
    # An instance is not re-entrant: each thread gets its own.
    key = (_nlp_key(problem, fit_key, n_seg, degree, lifted, graph), tuple(sorted((k, repr(v)) for k, v in opts.items())),
           threading.get_ident())
    with _SOLVERS_LOCK:
        entry = _SOLVERS.pop(key, None)
    if entry is None:
        symbolic = _symbolic(problem, n_seg, degree, ephemerides, lifted, graph)
        nlp = symbolic["nlp"]
        derivatives = symbolic["derivatives"]() if "derivatives" in symbolic else {}
        monitor = budget.iteration_monitor(nlp["x"].numel(), nlp["g"].numel(), nlp["p"].numel())
        sized = ipopt.size_options(nlp["x"].numel(), opts)
        entry = (ca.nlpsol("direct", "ipopt", nlp, {**sized, **derivatives, "iteration_callback": monitor}), monitor)
    with _SOLVERS_LOCK:
        while len(_SOLVERS) >= SOLVER_CACHE_SIZE:
            _SOLVERS.popitem(last=False)
        _SOLVERS[key] = entry
    return (*entry, _bounds(problem, n_seg, degree, lifted))


def _nlp_key(problem, fit_key, n_seg: int, degree: int, lifted: bool, graph: str) -> tuple:
    """Everything :func:`_symbolic`'s expressions depend on."""
    free_departure = problem.depart_offset_bounds is not None
    return (fit_key, _sail_key(problem.sail), n_seg, degree, free_departure, problem.tf_fixed is None,
            uses_lifted_controls(problem, lifted), graph, problem.boundary_structure(),
            problem.departure_fixed_by_bounds)
