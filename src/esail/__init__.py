"""esail: minimum-time interplanetary trajectories for Electric Solar Wind Sails.

Units and frames, stated once for the whole package:

* Inside (dynamics, sail models, solvers): canonical heliocentric units, AU, TU and
  mu_sun = 1 (see :mod:`esail.units`). 1 TU = 58.13244 days, 1 AU/TU = 29.78469 km/s,
  1 AU/TU^2 = 5.930084 mm/s^2.
* At the boundary (API arguments named ``*_days``, ``*_km``, ``*_mm_s2``, ``*_deg``; the CLI):
  days, calendar dates, km, km/s, mm/s^2, degrees.
* Epochs: TDB seconds past J2000 inside (SPICE's "ET"); ISO dates at the boundary are TDB
  unless suffixed ``UTC`` (see :mod:`esail.epochs`).
* Frame of every state: heliocentric ecliptic J2000, SPICE's ``ECLIPJ2000`` (the ICRF/J2000
  equator rotated about x by the IAU 1976 obliquity, 84381.448 arcsec), the frame of JPL's
  small-body elements.

The public API lives in :mod:`esail.api` and is re-exported here lazily, so that importing
esail (and ``esail --help``) stays instant.

Threads: importing esail sets ``OPENBLAS_NUM_THREADS=1`` unless it is already set, for the
OpenBLAS inside CasADi's IPOPT (and NumPy's, if NumPy is imported after esail). Our KKT
systems are small: a second BLAS thread doubled the CPU time of IPOPT's solves and bought no
wall time (Earth -> Mars Bezier solve: 0.26 CPU-s / 0.14 s against 0.12 / 0.12). Set the
variable before importing esail to choose otherwise.
"""

from __future__ import annotations

import os

from . import plotting as _plotting
from ._version import __version__  # noqa: F401  (esail.__version__)

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def _plots():
    # The package root wires the plotting layer into Solution (esail.plotting): esail.plots
    # imports esail.solution, so esail.solution cannot import it.
    from . import plots

    return plots


_plotting.install(_plots)


_API = frozenset({
    "Bezier", "ConvergenceError", "Direct", "Hybrid", "ESail", "EphemerisRangeError", "EsailError", "InputError",
    "PhotonSail", "PointToPoint", "Rendezvous", "Solution", "UnknownBodyError", "UnreachableError", "et_to_iso",
    "get_body", "list_bodies", "make_sail", "parse_epoch", "problem_from_dict", "solve",
    "Mission", "MissionSolution", "Stop", "solve_mission",
})


def __getattr__(name):
    # Only the public names are resolved lazily; submodules import normally.
    if name in _API:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'esail' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | _API)
