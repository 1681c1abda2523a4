"""Asteroids propagated with the planets' perturbations: an N-body ephemeris from elements.

Physics. Heliocentric equations of motion in ECLIPJ2000, canonical units (AU, TU, GM_sun = 1):

    r'' = -r / |r|^3 + sum_i mu_i [ (r_i - r) / |r_i - r|^3 - r_i / |r_i|^3 ]
          + [ (4 / |r| - |v|^2) r + 4 (r . v) v ] / (c^2 |r|^3)

with r_i the heliocentric positions of the nine planetary system barycentres of a JPL DE kernel
(NAIF 1..9: Mercury, Venus, the Earth-Moon barycentre, Mars, Jupiter ... Pluto) and mu_i their
GM over the Sun's. The second term in the bracket is the indirect term: the planets accelerate
the Sun, the origin of the frame. The last line is the Sun's relativistic (Schwarzschild,
PPN beta = gamma = 1) correction, IERS Conventions 2010 eq. 10.12 with the Sun as the central
body, the term JPL's small-body integrations carry too: it moves an NEA by ~10-100 km over a
few years, about ten times the error left without it (``bench/perturbed.py``; ``relativity``
switches it off). Point masses only: no asteroid perturbers, no non-gravitational (Yarkovsky)
force, no Earth-Moon split (a body passing within ~0.01 AU of Earth is poorly served; use a
JPL SPK then). The body's own mass is neglected.

The initial state is the two-body state of the osculating elements at their epoch (heliocentric
osculating elements with GM_sun, the convention of JPL's SBDB and Horizons), so the perturbed
orbit and the Kepler orbit coincide at the epoch and part as the planets act.

Numerics. SciPy's DOP853 (8th-order Dormand-Prince, dense output) at rtol 1e-12. The planets'
positions come from the DE kernel through jplephem, sampled once per integrated stretch on a
uniform grid of ``GRID_DAYS`` (one vectorised jplephem call per body, positions *and*
velocities) and interpolated inside the right-hand side by a cubic Hermite spline
(``scipy.interpolate.CubicHermiteSpline``'s coefficients, one interval evaluated by Horner's
rule): calling jplephem per right-hand-side evaluation would cost ~10x more. The right-hand
side itself is written on Python floats (``_right_hand_side``), about 4x faster than the same
sums on NumPy arrays of 3 and 9. The interpolation error is measured by ``interpolation_error`` and in
``bench/perturbed.py``: it is negligible against the perturbation (docs/ephemerides.md).

Why not REBOUND: it is not a dependency (nor to become one for this), and it would either
integrate the planets itself (their orbits then drift from the DE kernel the rest of esail
uses) or need a Python callback per step for the kernel's planets, losing its speed.

Laziness. Nothing is integrated at construction. A request for epochs integrates from the
elements' epoch outwards, forwards and backwards separately, only as far as the latest (or
earliest) epoch asked for, in whole chunks of ``CHUNK_DAYS`` from the epoch; later requests
add chunks from where the last one ends. The chunks' ends are fixed, so a state does not depend
on the order the epochs were asked for (a survey's Dask worker and this process agree to the
last bit). A 2029 solve from 2026 elements integrates four years, not the kernel's century and
a half.

Disk cache. Each chunk, once integrated, is stored in esail's disk cache (:mod:`esail.cache`,
``~/.cache/esail/nbody`` unless ``ESAIL_CACHE_DIR`` says otherwise) under a hash of everything it
depends on: the sources it reads (this module, ``frames``, ``units``, ``kepler``) and
jplephem's version, the elements and their epoch, the GMs, the relativity switch,
the planet grid, the tolerances, the kernel file (path, size, modification time), the chunk's
ends and starting state, SciPy's and NumPy's versions. A later process reads it back instead of
integrating: the same bits (``tests/test_cache.py``), in milliseconds (Earth -> Didymos
2031-01-01: building the problem 2.7 s -> 1.3 s, most of what is left importing
``scipy.integrate``, which the verification needs anyway).

The span is the kernel's, less ``SPAN_MARGIN_DAYS`` at each end (the planet grid reaches past
the integrated stretch); epochs outside it raise ``EphemerisRangeError``.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..epochs import et_to_iso
from ..errors import ConvergenceError, InputError
from ..units import AU_KM, DAY_S, GM_SUN_M3_S2, TU_S, VU_KM_S
from . import de421
from .base import as_epochs, check_in_span, shape_state
from .fit import TOL_KM, TOL_M_S, EphemerisFit, fit_state, spacing_days
from .frames import ICRF_TO_ECLIPJ2000
from .kepler import ElementsBody, KeplerEphemeris, OrbitalElements, elements_to_state

GM_KM3_S2 = {
    1: 2.2031780000000021e04,  # Mercury barycentre
    2: 3.2485859200000006e05,  # Venus barycentre
    3: 4.0350323550225981e05,  # Earth-Moon barycentre
    4: 4.2828375214000022e04,  # Mars barycentre
    5: 1.2671276480000021e08,  # Jupiter barycentre
    6: 3.7940585200000003e07,  # Saturn barycentre
    7: 5.7945486000000080e06,  # Uranus barycentre
    8: 6.8365271005800236e06,  # Neptune barycentre
    9: 9.7700000000000068e02,  # Pluto barycentre
}
"""GM of the planetary system barycentres, km^3/s^2: NAIF generic kernel ``gm_de431.tpc``
(BODY1_GM ... BODY9_GM). They serve whichever DE kernel gives the positions: DE440's own
values differ in the last digits, and whole propagations with DE421 and with DE440 positions
agree to within 2 km over 6-20 years (``bench/perturbed.py --kernel de440``)."""

BARYCENTRES = tuple(GM_KM3_S2)
SUN = 10
J2000_JD = 2451545.0

GRID_DAYS = 1.0
"""Spacing of the planet-position samples (days). Cubic Hermite error ~ h^4/384 |r''''|: for
Mercury at perihelion (the fastest) ~20 km at 1 day. Measured in ``bench/perturbed.py``: the
perturbing acceleration errs by 1e-8 to 1e-7 of itself, and a 4x finer grid moves a 10-year
position by 6-70 m."""

RTOL = 1e-12
ATOL = 1e-13
"""DOP853 tolerances: relative, and absolute in AU and AU/TU (1e-13 AU = 1.5 cm)."""

CHUNK_DAYS = 365.25
"""The integration runs in chunks of this many days from the elements' epoch, forwards and
backwards: a solver asking for epochs a little later each time does not restart the
integrator at every call, and every chunk starts and ends at the same epochs whatever was
asked first (before 2026-12-22 a segment ended 180 days past the request: the same tour then
differed in the 11th digit between a Dask worker and this process)."""

SPAN_MARGIN_DAYS = 5.0
"""The span is the kernel's less this at each end: room for the planet grid's outer samples."""

CACHE_KIND = "nbody"
"""The disk cache's folder for integrated chunks (:mod:`esail.cache`): a chunk integrated once
on a machine loads in milliseconds in every later process (Earth -> Icarus 2033-01-01: 29
chunks, 2.5 s of integration on the 2-core machine of 2026-12-25)."""

SOURCE_PREFIX = "N-body"
KEPLER_PREFIX = "Kepler: "


def _kernel_span(kernel) -> tuple[float, float]:
    segments = [kernel[0, i] for i in BARYCENTRES + (SUN,)]
    margin = SPAN_MARGIN_DAYS * DAY_S
    start = max(s.start_second for s in segments) + margin
    end = min(s.end_second for s in segments) - margin
    return start, end


def planet_states(kernel, et: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Heliocentric ECLIPJ2000 positions (AU) and velocities (AU/TU) of barycentres 1..9.

    ``et``: 1-D TDB s past J2000. Returns two arrays shaped (n, 9, 3). One vectorised jplephem
    call per barycentre and the Sun.
    """
    days = np.asarray(et, dtype=float) / DAY_S

    def segment(target):
        r, v = kernel[0, target].compute_and_differentiate(J2000_JD, days)
        return np.reshape(r, (3, -1)), np.reshape(v, (3, -1))

    r_sun, v_sun = segment(SUN)
    r = np.empty((len(days), len(BARYCENTRES), 3))
    v = np.empty_like(r)
    for k, naif in enumerate(BARYCENTRES):
        r_i, v_i = segment(naif)
        r[:, k] = (ICRF_TO_ECLIPJ2000 @ (r_i - r_sun)).T / AU_KM
        v[:, k] = (ICRF_TO_ECLIPJ2000 @ (v_i - v_sun)).T / (DAY_S * VU_KM_S)
    return r, v


C_VU = 299_792.458 / VU_KM_S
"""The speed of light in canonical units (AU/TU)."""


def relativistic_acceleration(r: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The Sun's Schwarzschild (1PN, PPN beta = gamma = 1) acceleration, AU/TU^2.

    ``r``, ``v``: heliocentric position (AU) and velocity (AU/TU), shape (3,). IERS
    Conventions 2010 eq. 10.12 with GM = 1, c = ``C_VU``: ~1e-8 of the Sun's pull at 1 AU.
    """
    rr = float(r @ r)
    rn = math.sqrt(rr)
    return ((4.0 / rn - float(v @ v)) * r + 4.0 * float(r @ v) * v) / (C_VU**2 * rr * rn)


def perturbing_acceleration(r: np.ndarray, planets: np.ndarray, mu: np.ndarray) -> np.ndarray:
    """Planetary acceleration (AU/TU^2) of a body at heliocentric ``r`` (AU, shape (3,)).

    ``planets``: heliocentric positions (9, 3) in AU; ``mu``: their GM over the Sun's (9,).
    Direct pull minus the Sun's acceleration by the same planets (the indirect term).
    """
    d = planets - r
    d2 = (d * d).sum(axis=1)
    p2 = (planets * planets).sum(axis=1)
    # (Sums and square roots, not einsum and ** 1.5: a quarter of the integration's time.)
    return mu @ (d / (d2 * np.sqrt(d2))[:, None] - planets / (p2 * np.sqrt(p2))[:, None])


class _PlanetTrack:
    """Heliocentric barycentre positions on ``[et_lo, et_hi]``, a function of t (TU from the
    body's epoch): a cubic Hermite spline through kernel samples every ``grid_days``, kept as
    its per-interval cubic coefficients (SciPy's ``CubicHermiteSpline`` builds them) so that
    the right-hand side evaluates one interval by Horner's rule instead of a ``PPoly`` call."""

    def __init__(self, kernel, epoch_et: float, et_lo: float, et_hi: float, span, grid_days):
        from scipy.interpolate import CubicHermiteSpline

        h = grid_days * DAY_S
        lo = max(et_lo - 2.0 * h, span[0] - SPAN_MARGIN_DAYS * DAY_S)
        hi = min(et_hi + 2.0 * h, span[1] + SPAN_MARGIN_DAYS * DAY_S)
        n = max(int(math.ceil((hi - lo) / h)), 3)
        et = np.linspace(lo, hi, n + 1)
        r, v = planet_states(kernel, et)
        t = (et - epoch_et) / TU_S
        spline = CubicHermiteSpline(t, r.reshape(len(t), -1), v.reshape(len(t), -1))
        self.knots = spline.x
        self.step = (self.knots[-1] - self.knots[0]) / (len(self.knots) - 1)
        # c[k][i]: the coefficient of (t - knots[i])**(3 - k) on interval i, shape (n, 27)
        self.c3, self.c2, self.c1, self.c0 = (np.ascontiguousarray(spline.c[k]) for k in range(4))

    def flat(self, t: float) -> list[float]:
        """The 27 coordinates (x, y, z of barycentres 1..9, AU) at ``t`` as floats."""
        knots = self.knots
        last = len(knots) - 2
        i = min(max(int((t - knots[0]) / self.step), 0), last)
        if t < knots[i] and i > 0:  # (the uniform grid's index, corrected for rounding)
            i -= 1
        elif t >= knots[i + 1] and i < last:
            i += 1
        s = t - knots[i]
        return (((self.c3[i] * s + self.c2[i]) * s + self.c1[i]) * s + self.c0[i]).tolist()

    def __call__(self, t: float) -> np.ndarray:
        return np.array(self.flat(t)).reshape(len(BARYCENTRES), 3)


def _right_hand_side(track: _PlanetTrack, mu: np.ndarray, relativity: bool):
    """``f(t, y)`` of the equations of motion (module docstring): the same sums as
    ``perturbing_acceleration`` and ``relativistic_acceleration``, written on Python floats. On
    arrays of 3 and 9 NumPy's per-call overhead dominates: this evaluates in ~50 us against
    ~190 us, and the right-hand side was half of an integration's time (Earth -> Didymos 2032,
    photon sail: 15 000 evaluations, 4.5 s of a 17 s solve)."""
    mus = [float(m) for m in mu]
    gr = 1.0 / C_VU**2 if relativity else 0.0
    sqrt, flat, count = math.sqrt, track.flat, range(len(mus))

    def rhs(t, y):
        x, y_, z, vx, vy, vz = y.tolist()
        p = flat(t)
        rr = x * x + y_ * y_ + z * z
        rn = sqrt(rr)
        k = -1.0 / (rr * rn)
        ax, ay, az = k * x, k * y_, k * z
        for j in count:
            px, py, pz = p[3 * j], p[3 * j + 1], p[3 * j + 2]
            dx, dy, dz = px - x, py - y_, pz - z
            d2 = dx * dx + dy * dy + dz * dz
            p2 = px * px + py * py + pz * pz
            direct, indirect = mus[j] / (d2 * sqrt(d2)), mus[j] / (p2 * sqrt(p2))
            ax += direct * dx - indirect * px
            ay += direct * dy - indirect * py
            az += direct * dz - indirect * pz
        if gr:
            g = gr / (rr * rn)
            f = 4.0 / rn - (vx * vx + vy * vy + vz * vz)
            rv4 = 4.0 * (x * vx + y_ * vy + z * vz)
            ax += g * (f * x + rv4 * vx)
            ay += g * (f * y_ + rv4 * vy)
            az += g * (f * z + rv4 * vz)
        return np.array((vx, vy, vz, ax, ay, az))

    return rhs


@dataclass(frozen=True, eq=False)
class _Segment:
    """One integrated stretch: dense output on [t_min, t_max] (TU from the epoch)."""

    t_min: float
    t_max: float
    solution: object  # scipy OdeSolution
    t_end: float  # where it was integrated to (t_max forwards, t_min backwards)
    y_end: np.ndarray
    seconds: float  # wall time of the integration
    n_rhs: int
    cached: bool = False  # loaded from the disk cache (esail.cache), not integrated here


class PerturbedEphemeris(ElementsBody):
    """A small body propagated from osculating elements under the Sun and the planets.

    Same attributes as ``KeplerEphemeris`` (``name``, ``elements``, ``epoch_et``, ``source``,
    ``number``, ``designation``, ``source_url``, ``solution``, ``provenance``, ``epoch_iso``,
    ``period_days``) and the Ephemeris protocol: ``state(et)`` heliocentric ECLIPJ2000 r (AU), v
    (AU/TU); ``casadi_state(et_start, et_end)`` a quintic-spline fit of it (``fit``). ``span`` is
    the DE kernel's, less ``SPAN_MARGIN_DAYS``. See the module docstring for the model.

    ``kernel``: a ``jplephem.spk.SPK`` with segments SSB -> 1..10 (default DE421); ``kernel_label``
    names it in ``source``. ``gm_km3_s2``: the barycentres' GMs keyed by NAIF id (default
    ``GM_KM3_S2``; zeros and ``relativity=False`` recover the two-body orbit). ``relativity``:
    include the Sun's relativistic term (default True). ``grid_days``: spacing of the planet
    samples (default ``GRID_DAYS``).

    Pickles (for worker processes) by the kernel's file path, reopened on arrival; the
    integrated segments travel along.
    """

    def __init__(
        self,
        name: str,
        elements: OrbitalElements,
        epoch_et: float,
        source: str,
        number: int | None = None,
        designation: str | None = None,
        *,
        source_url: str = "",
        solution: str = "",
        provenance: Mapping[str, str] | None = None,
        kernel=None,
        kernel_label: str | None = None,
        gm_km3_s2: Mapping[int, float] | None = None,
        relativity: bool = True,
        grid_days: float = GRID_DAYS,
    ):
        self.two_body = KeplerEphemeris(
            name, elements, epoch_et, source, number, designation,
            source_url=source_url, solution=solution, provenance=provenance,
        )  # fmt: skip
        """The Kepler orbit of the same elements (validated there), for comparison."""
        self.name = self.two_body.name
        self.elements = elements
        self.epoch_et = self.two_body.epoch_et
        self.number = number
        self.designation = designation
        self.source_url = source_url
        self.solution = solution
        self.provenance = dict(provenance or {})
        self.kernel = de421.kernel() if kernel is None else kernel
        self.kernel_label = (
            (de421.SOURCE if kernel is None else "SPK kernel") if kernel_label is None
            else str(kernel_label)
        )  # fmt: skip
        self.source = f"{SOURCE_PREFIX} (Sun + planets, {self.kernel_label}): {source}"
        self.mean_motion = self.two_body.mean_motion
        self.span = _kernel_span(self.kernel)
        self.mu = _mu(gm_km3_s2)
        if not (isinstance(grid_days, (int, float)) and 0.0 < grid_days <= 10.0):
            raise InputError(f"grid_days={grid_days!r} must be a number of days in (0, 10].")
        self.grid_days = float(grid_days)
        self.relativity = bool(relativity)
        check_in_span(np.array([self.epoch_et]), self.span, self.name, self.source)
        r0, v0 = elements_to_state(elements)
        self._y0 = np.concatenate([r0, v0])
        self._forward: list[_Segment] = []
        self._backward: list[_Segment] = []
        self._fits: dict[tuple[float, float, float, float], EphemerisFit] = {}

    @property
    def integrated(self) -> tuple[float, float]:
        """``(et_min, et_max)`` integrated so far (TDB s past J2000); the epoch twice if none."""
        lo = self._backward[-1].t_min if self._backward else 0.0
        hi = self._forward[-1].t_max if self._forward else 0.0
        return self.epoch_et + lo * TU_S, self.epoch_et + hi * TU_S

    @property
    def segments(self) -> list[_Segment]:
        """The integrated segments, backward ones first (earliest first), then forward ones."""
        return self._backward[::-1] + self._forward

    # ----------------------------------------------------------------------------------------
    # Integration

    def _integrate(self, t0: float, y0: np.ndarray, t1: float) -> _Segment:
        """The chunk from ``t0`` (state ``y0``) to ``t1``: from the disk cache
        (:mod:`esail.cache`) when an earlier process integrated the same one, else integrated
        and stored there."""
        from .. import cache

        name = self._cache_name(t0, y0, t1)
        if name is not None:
            started = time.perf_counter()
            hit = cache.load(CACHE_KIND, name, lambda e: isinstance(e, _Segment) and e.t_end == t1)
            if hit is not None:
                return dataclasses.replace(hit, seconds=time.perf_counter() - started, cached=True)
        segment = self._integrated(t0, y0, t1)
        if name is not None:
            cache.store(CACHE_KIND, name, segment)
        return segment

    def _cache_name(self, t0: float, y0: np.ndarray, t1: float) -> str | None:
        """The chunk's cache entry: a hash of everything its integration depends on (None
        when the kernel is not a file, whose contents the key could not name)."""
        from .. import cache

        try:
            path = self.kernel.daf.file.name
            info = os.stat(path)
        except (AttributeError, OSError, TypeError):
            return None
        import scipy

        return cache.key("nbody", _model_hash(), repr(self.elements), float(self.epoch_et), tuple(self.mu.tolist()),
                         self.relativity, self.grid_days, RTOL, ATOL, SPAN_MARGIN_DAYS,
                         os.path.abspath(path), info.st_size, info.st_mtime_ns, float(t0), float(t1),
                         np.asarray(y0, dtype=float).tobytes().hex(), scipy.__version__, np.__version__)

    def _integrated(self, t0: float, y0: np.ndarray, t1: float) -> _Segment:
        from scipy.integrate import solve_ivp

        started = time.perf_counter()
        et0, et1 = self.epoch_et + t0 * TU_S, self.epoch_et + t1 * TU_S
        track = _PlanetTrack(
            self.kernel, self.epoch_et, min(et0, et1), max(et0, et1), self.span, self.grid_days
        )
        rhs = _right_hand_side(track, self.mu, self.relativity)
        result = solve_ivp(
            rhs, (t0, t1), y0, method="DOP853", rtol=RTOL, atol=ATOL, dense_output=True
        )
        if not result.success:
            raise ConvergenceError(
                f"the N-body propagation of {self.name} ({self.source}) stopped before "
                f"{et_to_iso(et1)} TDB: {result.message}; use a JPL SPK (--kernel) instead.",
                status=str(result.message),
            )
        return _Segment(
            t_min=min(t0, t1),
            t_max=max(t0, t1),
            solution=result.sol,
            t_end=t1,
            y_end=result.y[:, -1].copy(),
            seconds=time.perf_counter() - started,
            n_rhs=int(result.nfev),
        )

    def _extend(self, segments: list[_Segment], target: float, sign: float) -> None:
        """Integrate further in direction ``sign`` until ``target`` (TU from the epoch)."""
        t0, y0 = (segments[-1].t_end, segments[-1].y_end) if segments else (0.0, self._y0)
        if sign * (target - t0) <= 0.0:
            return
        limit = ((self.span[1] if sign > 0 else self.span[0]) - self.epoch_et) / TU_S
        chunk = CHUNK_DAYS * DAY_S / TU_S
        while sign * (target - t0) > 0.0:
            t1 = t0 + sign * chunk
            t1 = min(t1, limit) if sign > 0 else max(t1, limit)
            segments.append(self._integrate(t0, y0, t1))
            t0, y0 = segments[-1].t_end, segments[-1].y_end

    def _covered(self, t: np.ndarray) -> None:
        self._extend(self._forward, float(np.max(t, initial=0.0)), +1.0)
        self._extend(self._backward, float(np.min(t, initial=0.0)), -1.0)

    # ----------------------------------------------------------------------------------------
    # The Ephemeris protocol

    def state(self, et) -> tuple[np.ndarray, np.ndarray]:
        """Heliocentric ECLIPJ2000 (r AU, v AU/TU) at ``et`` (TDB s past J2000; float or 1-D).

        Integrates (once, then cached) out to the requested epochs. Raises
        ``EphemerisRangeError`` outside ``span``.
        """
        ets, scalar = as_epochs(et)
        check_in_span(ets, self.span, self.name, self.source)
        t = (ets - self.epoch_et) / TU_S
        self._covered(t)
        y = np.empty((len(t), 6))
        y[t == 0.0] = self._y0
        # the segments tile (t_min, t_max] forwards and [t_min, t_max) backwards without gaps
        for segment in self._forward:
            inside = (t > segment.t_min) & (t <= segment.t_max)
            if np.any(inside):
                y[inside] = segment.solution(t[inside]).T
        for segment in self._backward:
            inside = (t >= segment.t_min) & (t < segment.t_max)
            if np.any(inside):
                y[inside] = segment.solution(t[inside]).T
        return shape_state(y[:, :3], y[:, 3:], scalar)

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["kernel"] = self.kernel.daf.file.name
        return state

    def __setstate__(self, state: dict) -> None:
        state["kernel"] = _open_kernel(state["kernel"])
        self.__dict__.update(state)

    @property
    def fit_spacing_days(self) -> float:
        """Initial knot spacing of the CasADi fit (days), from the osculating orbit."""
        el = self.elements
        return spacing_days(((el.period_days, el.a_au * AU_KM, el.e),))

    def fit(
        self, et_start: float, et_end: float, *, tol_km: float = TOL_KM, tol_m_s: float = TOL_M_S
    ) -> EphemerisFit:
        """Cached quintic-spline fit on ``[et_start, et_end]`` (TDB s past J2000).

        Its errors against ``state``, measured between the nodes, are at most ``tol_km`` and
        ``tol_m_s`` (see :mod:`esail.ephemeris.fit`).
        """
        key = (float(et_start), float(et_end), float(tol_km), float(tol_m_s))
        if key not in self._fits:
            self._fits[key] = fit_state(
                self.name, self.source, self.state, self.span, key[0], key[1],
                self.fit_spacing_days, tol_km=key[2], tol_m_s=key[3],
            )  # fmt: skip
        return self._fits[key]

    def casadi_state(self, et_start: float, et_end: float):
        """``casadi.Function`` ``et -> [r (AU); v (AU/TU)]`` fitted to ``state`` on the window.

        Carries ``max_error_km``, ``max_error_m_s`` and ``fit``. Raises ``EphemerisRangeError``
        if the window leaves ``span``.
        """
        return self.fit(et_start, et_end).function

    def interpolation_error(self, et: np.ndarray) -> tuple[float, float]:
        """Largest error of the interpolated perturbing acceleration at epochs ``et``.

        Returns ``(max |a_interp - a_kernel|, max |a_kernel|)`` in AU/TU^2, with the body on its
        two-body orbit and the planets from the spline vs. straight from the kernel.
        """
        ets, _ = as_epochs(et)
        check_in_span(ets, self.span, self.name, self.source)
        track = _PlanetTrack(
            self.kernel, self.epoch_et, ets.min(), ets.max(), self.span, self.grid_days
        )
        exact, _ = planet_states(self.kernel, ets)
        r, _ = self.two_body.state(ets)
        t = (ets - self.epoch_et) / TU_S
        errors, sizes = [], []
        for k in range(len(ets)):
            a_exact = perturbing_acceleration(r[k], exact[k], self.mu)
            a_interp = perturbing_acceleration(r[k], track(t[k]), self.mu)
            errors.append(np.linalg.norm(a_interp - a_exact))
            sizes.append(np.linalg.norm(a_exact))
        return float(max(errors)), float(max(sizes))


@lru_cache(maxsize=1)
def _model_hash() -> str:
    """A hash of the sources an integration reads (this module, the frame rotation, the units,
    the elements' conversion) and of jplephem's version: a chunk cached by other code (another
    right-hand side, other tolerances or constants) is another entry, with no version number
    to remember to bump."""
    import hashlib

    import jplephem

    from .. import units
    from . import frames, kepler

    digest = hashlib.sha256(str(getattr(jplephem, "__version__", "")).encode())
    for module in (__file__, frames.__file__, units.__file__, kepler.__file__):
        with open(module, "rb") as fh:
            digest.update(fh.read())
    return digest.hexdigest()[:16]


@lru_cache(maxsize=8)
def _open_kernel(path: str):
    """A kernel by path, opened once per process (DE421's own cached handle for its file)."""
    if path == str(de421.kernel_path()):
        return de421.kernel()
    from jplephem.spk import SPK

    return SPK.open(path)


def _mu(gm_km3_s2: Mapping[int, float] | None) -> np.ndarray:
    gm = GM_KM3_S2 if gm_km3_s2 is None else dict(gm_km3_s2)
    unknown = set(gm) - set(BARYCENTRES)
    if unknown:
        raise InputError(
            f"gm_km3_s2 has keys {sorted(unknown)}; give GMs (km^3/s^2) for the barycentres "
            f"{list(BARYCENTRES)} (NAIF ids); missing ones take the gm_de431.tpc value."
        )
    values = [float(gm.get(i, GM_KM3_S2[i])) for i in BARYCENTRES]
    if not all(math.isfinite(x) and x >= 0.0 for x in values):
        raise InputError(f"gm_km3_s2={gm!r}: every GM must be finite and >= 0 (km^3/s^2).")
    return np.array(values) / (GM_SUN_M3_S2 * 1e-9)


def _plain_source(source: str) -> str:
    return source[len(KEPLER_PREFIX):] if source.startswith(KEPLER_PREFIX) else source


def perturbed(
    body: KeplerEphemeris, kernel=None, label: str | None = None, **options
) -> PerturbedEphemeris:
    """The N-body twin of a two-body ``body`` (catalogue or elements file): same elements.

    ``kernel``: a ``jplephem.spk.SPK`` (default DE421, ``esail.ephemeris.de421.kernel()``);
    ``label``: its name in ``source`` (default ``"JPL DE421"``). ``options`` go to
    ``PerturbedEphemeris`` (``gm_km3_s2``, ``relativity``, ``grid_days``). Raises ``EphemerisRangeError`` if
    the elements' epoch lies outside the kernel.
    """
    if not isinstance(body, KeplerEphemeris):
        raise InputError(
            f"perturbed() takes a KeplerEphemeris (a catalogue body or an elements file), "
            f"not {type(body).__name__}; planets and SPK bodies are already exact."
        )
    return PerturbedEphemeris(
        body.name, body.elements, body.epoch_et, _plain_source(body.source), body.number,
        body.designation, source_url=body.source_url, solution=body.solution,
        provenance=body.provenance, kernel=kernel,
        kernel_label=(de421.SOURCE if kernel is None else None) if label is None else label,
        **options,
    )  # fmt: skip
