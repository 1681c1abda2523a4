"""IPOPT's settings shared by every esail NLP (one place: the direct and Bezier methods)."""

from __future__ import annotations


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
