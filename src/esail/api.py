"""The curated Python API (what notebooks import).

    import esail
    problem = esail.Rendezvous("mars", depart="2029-02-01", sail=esail.ESail(ac_mm_s2=1.0))
    sol = esail.solve(problem)                   # method=esail.Direct() by default
    sol.tf_days, sol.verification["position_miss_km"]
    sol.write("results/earth-mars")              # solution.json + trajectory.csv

Units: arguments named ``*_days``, ``*_mm_s2``, ``*_deg`` are in those units; everything else
is canonical (AU, TU, mu_sun = 1). States are heliocentric ECLIPJ2000, epochs TDB.
"""

from __future__ import annotations

from .ephemeris import get_body, list_bodies
from .epochs import et_to_iso, parse_epoch
from .errors import ConvergenceError, EphemerisRangeError, EsailError, InputError, UnknownBodyError
from .methods import Direct
from .problem import PointToPoint, Rendezvous, problem_from_dict
from .sail import ESail, PhotonSail, make_sail
from .solution import Solution


def solve(problem, method=None) -> Solution:
    """Solve ``problem`` with ``method`` (default :class:`Direct`); the result is verified."""
    method = method if method is not None else Direct()
    return method.solve(problem)


__all__ = [
    "ConvergenceError", "Direct", "ESail", "EphemerisRangeError", "EsailError", "InputError",
    "PhotonSail", "PointToPoint", "Rendezvous", "Solution", "UnknownBodyError", "et_to_iso",
    "get_body", "list_bodies", "make_sail", "parse_epoch", "problem_from_dict", "solve",
]
