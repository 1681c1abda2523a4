"""IPOPT's settings shared by every esail NLP (one place: the direct and Bezier methods)."""

from __future__ import annotations

LARGE_NLP_VARIABLES = 4000
"""An NLP with at least this many variables gets ``LARGE_NLP_HESSIAN_PERTURBATION``
(:func:`size_options`)."""

LARGE_NLP_HESSIAN_PERTURBATION = 1e10
"""IPOPT's ``max_hessian_perturbation`` (its default 1e20) for a large NLP: past it IPOPT stops
correcting the inertia of that iteration's matrix and switches to its restoration phase. A
direct stage that cannot reduce its infeasibility (steps of 1e-3, the multipliers and the dual
infeasibility growing without bound) raises the Hessian's perturbation by about 0.43 decades an
iteration; from 10^13 each of MUMPS's factorisations of a 9952-variable KKT matrix fills and
reallocates, and one iteration takes 12, 48, then over 110 s that no time budget can interrupt
(point to point 1 -> 0.5 AU, E-sail 0.5 mm/s^2 always on: the command gave up after 195 s
against its 110 s budget; with this cap, after 111 s). Small NLPs keep IPOPT's default: their
factorisations stay cheap, and stages of a few hundred variables converge after perturbations
of 10^13 to 10^16.5 (the Bezier guesses, Earth -> Bennu's 968-variable direct guesses)."""


def options(*, max_iter: int, tol: float, constr_tol: float, verbose: bool = False,
            barrier: dict | None = None, extra: dict | None = None) -> dict:
    """``casadi.nlpsol`` options for IPOPT: silent unless ``verbose``, no banner, the iteration
    cap, the optimality and constraint tolerances (canonical units), no "acceptable" early
    exit (a point is converged to ``tol`` or not at all), then ``barrier`` (the barrier
    update, e.g. ``{"mu_strategy": "adaptive"}``) and ``extra`` (plain IPOPT option names,
    last: a user's ``ipopt_options`` win)."""
    opts = {
        "ipopt.print_level": 5 if verbose else 0,
        "print_time": False,
        "ipopt.sb": "yes",
        "ipopt.max_iter": max_iter,
        "ipopt.tol": tol,
        "ipopt.constr_viol_tol": constr_tol,
        "ipopt.acceptable_iter": 0,
    }
    opts.update({f"ipopt.{k}": v for k, v in {**(barrier or {}), **(extra or {})}.items()})
    return opts


def size_options(n_variables: int, opts: dict) -> dict:
    """``opts`` (as :func:`options` gives them) with the settings that depend on the NLP's size:
    ``LARGE_NLP_HESSIAN_PERTURBATION`` from ``LARGE_NLP_VARIABLES`` variables on, unless
    ``opts`` set it (a user's ``ipopt_options``)."""
    if n_variables < LARGE_NLP_VARIABLES:
        return opts
    return {"ipopt.max_hessian_perturbation": LARGE_NLP_HESSIAN_PERTURBATION, **opts}
