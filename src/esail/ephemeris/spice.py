"""User-supplied SPICE SPK kernels (e.g. from JPL Horizons), read through spiceypy.

States come from ``spkgeo(target, et, "ECLIPJ2000", 10)``: geometric, heliocentric (relative to
the Sun body, NAIF 10), ECLIPJ2000, km and km/s, converted here to AU and AU/TU. spiceypy needs
no leapseconds kernel because esail hands it ET (TDB s past J2000) directly.

SPICE keeps loaded kernels in one process-wide pool, so this module keeps a registry: each file
is furnished once, the bundled DE421 is furnished *before* the first user kernel (lowest
priority: it only fills gaps such as the Sun's position when a kernel gives its body relative
to the solar-system barycentre, and never overrides a user's newer planetary kernel), and
``unload_kernels`` removes exactly what this module loaded and nothing the caller loaded.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..errors import EphemerisRangeError, InputError, UnknownBodyError
from ..units import AU_KM, DAY_S, VU_KM_S
from .base import as_epochs, check_in_span, shape_state
from .fit import TOL_KM, TOL_M_S, EphemerisFit, fit_state, spacing_days

SUN = 10
FRAME = "ECLIPJ2000"
_FALLBACK_SPACING_DAYS = 1.0  # for states that are not heliocentric ellipses (spacecraft, ...)


@dataclass(frozen=True)
class KernelInfo:
    """A loaded SPK: ``path``, its ``objects`` (NAIF ids) and, per object, its ``coverage``
    as a tuple of ``(start, end)`` windows in TDB s past J2000."""

    path: Path
    objects: tuple[int, ...]
    coverage: dict[int, tuple[tuple[float, float], ...]]


_REGISTRY: dict[Path, KernelInfo] = {}
_BASE: list[str] = []  # the DE421 path, once furnished by this module


def _spice():
    import spiceypy

    return spiceypy


def _ensure_base() -> None:
    if not _BASE:
        from .de421 import kernel_path

        _spice().furnsh(str(kernel_path()))
        _BASE.append(str(kernel_path()))


def load_kernel(path: str | Path) -> KernelInfo:
    """Furnish the SPK at ``path`` (once) and return what it holds."""
    spice = _spice()
    from spiceypy.utils.exceptions import SpiceyError

    resolved = Path(path).expanduser().resolve()
    if resolved in _REGISTRY:
        return _REGISTRY[resolved]
    if not resolved.is_file():
        raise InputError(
            f"kernel={str(path)!r} does not exist; give the path of an SPK (.bsp) file."
        )
    try:
        objects = tuple(int(i) for i in spice.spkobj(str(resolved)))
        coverage = {}
        for obj in objects:
            window = spice.spkcov(str(resolved), obj)
            coverage[obj] = tuple(spice.wnfetd(window, k) for k in range(spice.wncard(window)))
    except SpiceyError as exc:
        raise InputError(
            f"kernel={str(path)!r} is not a readable SPK (binary .bsp) file: "
            f"{_short(exc)}. Ephemeris kernels from JPL Horizons are SPK files."
        ) from None
    if not objects:
        raise InputError(f"kernel={str(path)!r} holds no ephemeris objects.")
    _ensure_base()
    spice.furnsh(str(resolved))
    info = KernelInfo(resolved, objects, coverage)
    _REGISTRY[resolved] = info
    return info


def loaded_kernels() -> list[KernelInfo]:
    """Kernels loaded through this module, in load order (later ones take precedence)."""
    return list(_REGISTRY.values())


def unload_kernels() -> None:
    """Unload every kernel this module furnished (each exactly once) and forget the fits."""
    spice = _spice()
    for path in list(_REGISTRY):
        spice.unload(str(path))
    for path in _BASE:
        spice.unload(path)
    _REGISTRY.clear()
    _BASE.clear()
    _fit.cache_clear()


def _short(exc: Exception) -> str:
    text = " ".join(str(exc).split())
    marker = text.find("SPICE(")
    return text[marker:marker + 300] if marker >= 0 else text[:300]


def body_name(naif_id: int) -> str:
    """SPICE's name for ``naif_id``, title-cased, or ``"NAIF <id>"`` if SPICE has none."""
    from spiceypy.utils.exceptions import SpiceyError

    try:
        return _spice().bodc2n(int(naif_id)).title()
    except SpiceyError:
        return f"NAIF {naif_id}"


class SpiceEphemeris:
    """A body from a user SPK kernel: heliocentric ECLIPJ2000 state in AU and AU/TU.

    Attributes: ``name``, ``naif_id``, ``kernel`` (path), ``source`` (``"SPICE: <file>"``),
    ``span`` (TDB s past J2000: first to last covered epoch) and ``windows`` (the covered
    intervals; an epoch in a gap also raises ``EphemerisRangeError``).
    """

    def __init__(self, info: KernelInfo, naif_id: int, name: str | None = None):
        self._info = info
        self.naif_id = int(naif_id)
        self.kernel = info.path
        self.name = name or body_name(naif_id)
        self.source = f"SPICE: {info.path.name}"
        self.windows = info.coverage[self.naif_id]
        self.span = (self.windows[0][0], self.windows[-1][1])

    def __repr__(self) -> str:
        return f"SpiceEphemeris({self.name!r}, naif_id={self.naif_id}, kernel={str(self.kernel)!r})"

    def state(self, et) -> tuple[np.ndarray, np.ndarray]:
        """Heliocentric ECLIPJ2000 (r AU, v AU/TU) at ``et`` (TDB s past J2000; float or 1-D)."""
        from spiceypy.utils.exceptions import SpiceyError

        ets, scalar = as_epochs(et)
        check_in_span(ets, self.span, self.name, self.source)
        if len(self.windows) > 1:
            inside = np.zeros(ets.shape, dtype=bool)
            for start, end in self.windows:
                inside |= (ets >= start) & (ets <= end)
            if not inside.all():
                bad = float(ets[~inside][0])
                start, end = max((w for w in self.windows if w[0] <= bad), key=lambda w: w[0])
                raise EphemerisRangeError(self.name, bad, start, end, self.source + ", in a gap")
        load_kernel(self.kernel)  # reloads transparently after unload_kernels()
        spkgeo = _spice().spkgeo
        try:
            states = np.array([spkgeo(self.naif_id, t, FRAME, SUN)[0] for t in ets.tolist()])
        except SpiceyError as exc:
            raise InputError(
                f"SPICE cannot give {self.name} (NAIF {self.naif_id}) relative to the Sun from "
                f"{self.kernel.name}: {_short(exc)}. Load a kernel that links its centre to the "
                "Sun (a planetary ephemeris such as de440.bsp)."
            ) from None
        r = states[:, :3] / AU_KM
        v = states[:, 3:] / VU_KM_S
        return shape_state(r, v, scalar)

    def fit_spacing_days(self, et: float) -> float:
        """Initial fit knot spacing (days): from the osculating orbit at ``et``, or DE421's
        table when the body is one of its planets."""
        from . import de421
        from .kepler import state_to_elements

        if self.naif_id in {p.naif_id for p in de421.planets()}:
            return de421.planet(self.naif_id).fit_spacing_days
        r, v = self.state(et)
        try:
            elements = state_to_elements(r, v)
        except InputError:
            return _FALLBACK_SPACING_DAYS
        terms = [(elements.period_days, elements.a_au * AU_KM, min(elements.e, 0.99))]
        return min(spacing_days(terms), 0.1 * elements.period_days)

    def fit(
        self, et_start: float, et_end: float, *, tol_km: float = TOL_KM, tol_m_s: float = TOL_M_S
    ) -> EphemerisFit:
        """Cached quintic-spline fit on ``[et_start, et_end]`` (see :mod:`esail.ephemeris.fit`)."""
        return _fit(self, float(et_start), float(et_end), float(tol_km), float(tol_m_s))

    def casadi_state(self, et_start: float, et_end: float):
        """``casadi.Function`` ``et -> [r (AU); v (AU/TU)]`` fitted to the kernel on the window;
        carries ``max_error_km``, ``max_error_m_s`` and ``fit``."""
        return self.fit(et_start, et_end).function

    def __hash__(self) -> int:
        return hash((self.kernel, self.naif_id))

    def __eq__(self, other) -> bool:
        return (
            isinstance(other, SpiceEphemeris)
            and (self.kernel, self.naif_id) == (other.kernel, other.naif_id)
        )


@lru_cache(maxsize=64)
def _fit(
    body: SpiceEphemeris, et_start: float, et_end: float, tol_km: float, tol_m_s: float
) -> EphemerisFit:
    from .base import check_window

    check_window(et_start, et_end, body.span, body.name, body.source)
    return fit_state(
        body.name,
        body.source,
        body.state,
        body.span,
        et_start,
        et_end,
        body.fit_spacing_days(et_start),
        tol_km=tol_km,
        tol_m_s=tol_m_s,
    )


def _candidate_ids(name: str, numbers: tuple[int, ...]) -> list[int]:
    """NAIF ids ``name`` may mean: itself if numeric, SPICE's name table, and the small-body
    conventions 2000000 + n and 20000000 + n for asteroid numbers n."""
    from spiceypy.utils.exceptions import SpiceyError

    ids: list[int] = []
    text = name.strip()
    if text.lstrip("-").isdigit():
        ids.append(int(text))
        numbers = numbers + ((int(text),) if 0 < int(text) < 2_000_000 else ())
    else:
        try:
            ids.append(int(_spice().bodn2c(text)))
        except SpiceyError:
            pass
    for n in numbers:
        ids += [2_000_000 + n, 20_000_000 + n]
    return ids


def body_from_kernel(
    path: str | Path,
    name: str | int | None = None,
    *,
    numbers: tuple[int, ...] = (),
    display_name: str | None = None,
) -> SpiceEphemeris:
    """The body ``name`` (NAIF id or name) in the SPK at ``path``.

    With no ``name``, a kernel holding exactly one object yields that object. ``numbers`` are
    asteroid numbers the name is known to mean (from the catalogue), tried as NAIF ids
    2000000 + n and 20000000 + n. A name SPICE cannot resolve at all, given for a one-object
    kernel, labels that object. Raises ``UnknownBodyError`` listing the kernel's objects.
    """
    info = load_kernel(path)
    names = [f"{body_name(i)} ({i})" for i in info.objects]
    text = "" if name is None else str(name).strip()
    if not text:
        if len(info.objects) == 1:
            return SpiceEphemeris(info, info.objects[0], display_name)
        raise InputError(
            f"kernel {info.path.name} holds {len(info.objects)} objects ({', '.join(names)}); "
            "name one of them or give its NAIF id."
        )
    candidates = _candidate_ids(text, tuple(numbers))
    for naif_id in candidates:
        if naif_id in info.objects:
            return SpiceEphemeris(info, naif_id, display_name)
    if not candidates and len(info.objects) == 1:
        return SpiceEphemeris(info, info.objects[0], display_name or text)
    raise UnknownBodyError(text, names)
