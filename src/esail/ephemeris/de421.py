"""Planets (and the Moon) from JPL's DE421, the kernel the ``skyfield-data`` package ships.

DE421 (Folkner et al. 2008, IPN Progress Report 42-178) gives Chebyshev positions in km and
km/day, ICRF axes, relative to the solar-system barycentre (SSB), for 1899-07-29 to
2053-10-09 TDB. esail wants heliocentric ECLIPJ2000 in AU and AU/TU, so each state is the chain
SSB -> body minus SSB -> Sun (NAIF 10), rotated by ``ICRF_TO_ECLIPJ2000`` and scaled. The kernel
is read with ``jplephem`` (never a hand-written reader) and opened once per process.

The kernel holds the planets themselves only for Mercury, Venus, Earth and Mars; for Jupiter
through Pluto it holds the system barycentres, and ``source`` says so (Jupiter's barycentre is
within ~1000 km of the planet's centre, negligible for interplanetary design).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

from ..units import AU_KM, DAY_S, VU_KM_S
from .base import as_epochs, check_in_span, shape_state
from .fit import TOL_KM, TOL_M_S, EphemerisFit, fit_state, spacing_days
from .frames import ICRF_TO_ECLIPJ2000

KERNEL_NAME = "de421.bsp"
SOURCE = "JPL DE421"
J2000_JD = 2451545.0
SUN = 10

# Periodic terms (period days, amplitude km, eccentricity) that set the fit's knot spacing.
# The Sun's wobble about the SSB enters every heliocentric planet; its fastest part is the
# reflex to Mercury (Mercury's a over its mass ratio 6.0236e6: 9.6 km, 88 d), which limits the
# smooth outer planets. Earth circles the Earth-Moon barycentre monthly at 4671 km.
_SUN_REFLEX = (87.969, 9.6, 0.2056)
_LUNAR_MONTH = 27.3217


@dataclass(frozen=True)
class _Planet:
    name: str
    naif_id: int
    chain: tuple[tuple[int, int], ...]  # (center, target) segments from the SSB to the body
    kind: str
    note: str
    terms: tuple[tuple[float, float, float], ...]


_PLANETS = (
    _Planet("Mercury", 199, ((0, 1), (1, 199)), "planet", "", ((87.969, 5.791e7, 0.2056),)),
    _Planet(
        "Venus", 299, ((0, 2), (2, 299)), "planet", "", ((224.701, 1.082e8, 0.0068), _SUN_REFLEX)
    ),
    _Planet(
        "Earth",
        399,
        ((0, 3), (3, 399)),
        "planet",
        "",
        ((365.256, 1.496e8, 0.0167), (_LUNAR_MONTH, 4671.0, 0.0549), _SUN_REFLEX),
    ),
    _Planet(
        "Moon",
        301,
        ((0, 3), (3, 301)),
        "moon",
        "",
        ((365.256, 1.496e8, 0.0167), (_LUNAR_MONTH, 3.797e5, 0.0549), _SUN_REFLEX),
    ),
    _Planet(
        "Mars", 499, ((0, 4), (4, 499)), "planet", "", ((686.980, 2.279e8, 0.0934), _SUN_REFLEX)
    ),
    _Planet(
        "Jupiter", 5, ((0, 5),), "planet", "Jupiter system barycentre",
        ((4332.59, 7.785e8, 0.0489), _SUN_REFLEX),
    ),
    _Planet(
        "Saturn", 6, ((0, 6),), "planet", "Saturn system barycentre",
        ((10759.2, 1.434e9, 0.0565), _SUN_REFLEX),
    ),
    _Planet(
        "Uranus", 7, ((0, 7),), "planet", "Uranus system barycentre",
        ((30688.5, 2.871e9, 0.0457), _SUN_REFLEX),
    ),
    _Planet(
        "Neptune", 8, ((0, 8),), "planet", "Neptune system barycentre",
        ((60182.0, 4.495e9, 0.0113), _SUN_REFLEX),
    ),
    _Planet(
        "Pluto", 9, ((0, 9),), "dwarf planet", "Pluto system barycentre",
        ((90560.0, 5.906e9, 0.2488), _SUN_REFLEX),
    ),
)  # fmt: skip

PLANET_NAMES = tuple(p.name for p in _PLANETS)


def kernel_path() -> Path:
    """Path of the ``de421.bsp`` shipped by the ``skyfield-data`` package."""
    return Path(str(resources.files("skyfield_data") / "data" / KERNEL_NAME))


@lru_cache(maxsize=1)
def kernel():
    """The DE421 kernel as a ``jplephem.spk.SPK``, opened (memory-mapped) once per process."""
    from jplephem.spk import SPK

    return SPK.open(str(kernel_path()))


def _segment_km(center: int, target: int, et: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    # jplephem takes a two-part Julian date; splitting off J2000 keeps full precision in et
    position, velocity = kernel()[center, target].compute_and_differentiate(J2000_JD, et / DAY_S)
    return np.reshape(position, (3, -1)), np.reshape(velocity, (3, -1))


class PlanetEphemeris:
    """A DE421 body: heliocentric ECLIPJ2000 state in AU and AU/TU (see the module docstring).

    Attributes: ``name``, ``naif_id``, ``kind`` (``"planet"``, ``"moon"``, ``"dwarf planet"``),
    ``source``, ``span`` (TDB s past J2000, the kernel's coverage).
    """

    def __init__(self, planet: _Planet):
        self._planet = planet
        self.name = planet.name
        self.naif_id = planet.naif_id
        self.kind = planet.kind
        self.source = f"{SOURCE} ({planet.note})" if planet.note else SOURCE
        segments = [kernel()[c, t] for c, t in planet.chain + ((0, SUN),)]
        self.span = (
            max(s.start_second for s in segments),
            min(s.end_second for s in segments),
        )

    def __repr__(self) -> str:
        return f"PlanetEphemeris({self.name!r}, naif_id={self.naif_id}, {self.source!r})"

    def state(self, et) -> tuple[np.ndarray, np.ndarray]:
        """Heliocentric ECLIPJ2000 (r AU, v AU/TU) at ``et`` (TDB s past J2000; float or 1-D).

        Raises ``EphemerisRangeError`` for epochs outside DE421 (1899-07-29 to 2053-10-09).
        """
        ets, scalar = as_epochs(et)
        check_in_span(ets, self.span, self.name, self.source)
        r_km, v_km_day = _segment_km(0, SUN, ets)
        r_km, v_km_day = -r_km, -v_km_day
        for center, target in self._planet.chain:
            r_seg, v_seg = _segment_km(center, target, ets)
            r_km = r_km + r_seg
            v_km_day = v_km_day + v_seg
        r = (ICRF_TO_ECLIPJ2000 @ r_km).T / AU_KM
        v = (ICRF_TO_ECLIPJ2000 @ v_km_day).T / (DAY_S * VU_KM_S)
        return shape_state(r, v, scalar)

    @property
    def fit_spacing_days(self) -> float:
        """Initial knot spacing of the CasADi fit (days), from the body's periodic terms."""
        return spacing_days(self._planet.terms)

    def fit(
        self, et_start: float, et_end: float, *, tol_km: float = TOL_KM, tol_m_s: float = TOL_M_S
    ) -> EphemerisFit:
        """Cached quintic-spline fit of this body on ``[et_start, et_end]`` (TDB s past J2000).

        The fit's errors, measured against DE421 between the nodes, are at most ``tol_km`` in
        position and ``tol_m_s`` in velocity (see :mod:`esail.ephemeris.fit`).
        """
        return _fit(self.naif_id, float(et_start), float(et_end), float(tol_km), float(tol_m_s))

    def casadi_state(self, et_start: float, et_end: float):
        """``casadi.Function`` ``et -> [r (AU); v (AU/TU)]`` fitted to DE421 on the window.

        Carries ``max_error_km``, ``max_error_m_s`` and ``fit`` (the ``EphemerisFit``).
        Raises ``EphemerisRangeError`` if the window leaves DE421's span.
        """
        return self.fit(et_start, et_end).function


@lru_cache(maxsize=None)
def _planets() -> dict[int, PlanetEphemeris]:
    return {p.naif_id: PlanetEphemeris(p) for p in _PLANETS}


def planet(naif_id: int) -> PlanetEphemeris:
    """The DE421 body with NAIF id ``naif_id`` (199, 299, 399, 301, 499, 5, 6, 7, 8 or 9)."""
    return _planets()[naif_id]


def planets() -> list[PlanetEphemeris]:
    """All DE421 bodies esail offers, Sun-outwards (the Moon after Earth)."""
    return list(_planets().values())


@lru_cache(maxsize=64)
def _fit(
    naif_id: int, et_start: float, et_end: float, tol_km: float, tol_m_s: float
) -> EphemerisFit:
    body = planet(naif_id)
    return fit_state(
        body.name,
        body.source,
        body.state,
        body.span,
        et_start,
        et_end,
        body.fit_spacing_days,
        tol_km=tol_km,
        tol_m_s=tol_m_s,
    )

