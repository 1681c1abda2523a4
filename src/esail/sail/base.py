"""The sail-model interface shared by the E-sail and the photon sail.

A sail model maps controls to a propulsive acceleration. Two control forms exist:

* the **reported** form, (kappa, pitch, clock): throttle in [0, 1], pitch angle of the
  sail's normal from r_hat in [0, 90] deg, clock angle around r_hat measured from t_hat
  towards h_hat (RTN frame, :func:`esail.dynamics.rtn_basis`);
* the **solver** form, (kappa, d): d is a 3-vector in RTN whose direction encodes pitch and
  clock without trigonometry or singularities (MODEL.md section 3); each model defines it.

All accelerations here are canonical (AU/TU^2) and the distance r is in AU (r_E = 1 AU).
"""

from __future__ import annotations

import math
import numbers
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from .. import _math as m
from ..errors import InputError
from ..units import mm_s2_to_acc, plain_numbers

THROTTLE_MODES = ("free", "on")


def is_real(value) -> bool:
    """A finite real number, and not a bool (``True`` is an int to Python, not a parameter)."""
    return (isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))
            and math.isfinite(value))


@dataclass(frozen=True)
class SailModel(ABC):
    """A sail of characteristic acceleration ``ac_mm_s2`` (mm/s^2 at 1 AU; or an astropy
    Quantity of acceleration, converted).

    ``throttle``: "free" (kappa in [0, 1], coasting allowed) or "on" (kappa = 1, steering
    only). ``alpha_max_deg``: cap on the pitch angle, in (0, 90] degrees.
    """

    ac_mm_s2: float = 1.0
    throttle: str = "free"
    alpha_max_deg: float = 90.0

    kind = "abstract"

    def __post_init__(self):
        # An astropy Quantity (500 * u.um / u.s**2, 1 * u.rad) becomes its number in the unit
        # the field's name states, so the frozen fields only ever hold plain numbers.
        plain_numbers(self, {"ac_mm_s2": "--ac", "alpha_max_deg": "--alpha-max"})
        ac = self.ac_mm_s2
        if not is_real(ac) or ac <= 0:
            raise InputError(
                f"ac_mm_s2 (--ac) = {ac!r}: the characteristic acceleration must be a positive number "
                "of mm/s^2 (E-sail designs are typically 0.1 to 2)."
            )
        if not isinstance(self.throttle, str) or self.throttle not in THROTTLE_MODES:
            raise InputError(
                f"throttle (--throttle) = {self.throttle!r}: choose 'free' (kappa in [0, 1]) or 'on' (kappa = 1)."
            )
        cap = self.alpha_max_deg
        if not is_real(cap) or not (0.0 < cap <= 90.0):
            raise InputError(
                f"alpha_max_deg (--alpha-max) = {cap!r}: the pitch cap must be a number in (0, 90] degrees."
            )

    def _check_r(self, r) -> float:
        """``r`` (AU) as a float, refused unless a finite positive number."""
        if not is_real(r) or r <= 0:
            raise InputError(
                f"r={r!r}: the distance from the Sun must be a finite positive number of AU."
            )
        return float(r)

    # ----------------------------------------------------------------------- basics
    @property
    def ac(self) -> float:
        """Characteristic acceleration at 1 AU, canonical units (AU/TU^2)."""
        return mm_s2_to_acc(self.ac_mm_s2)

    @property
    def alpha_max(self) -> float:
        """Pitch cap in radians."""
        return math.radians(self.alpha_max_deg)

    @property
    def kappa_bounds(self) -> tuple[float, float]:
        return (0.0, 1.0) if self.throttle == "free" else (1.0, 1.0)

    def cone_tangent(self) -> float | None:
        """tan of the half-angle of the cone about r_hat (the Sun-to-sail direction) that holds
        every attainable acceleration, or None where the cone is a half-space (90 deg): then
        |a_perp| <= cone_tangent * a_r whatever the control, the bound behind
        :func:`esail.problem.gravity_bound_tu`."""
        return None

    def max_torque(self) -> float | None:
        """The largest |r x a| (canonical, AU^2/TU^2) any attainable acceleration gives at any
        distance from the Sun, or None where that is unbounded. The angular momentum h then
        changes by at most this much per TU whatever the trajectory (gravity exerts no torque),
        a rigorous lower bound on any flight time (:func:`esail.problem.check_reachable`)."""
        return None

    @abstractmethod
    def scale(self, r):
        """Acceleration scale at distance r (AU): a_c r_E / r for the E-sail, a_c (r_E/r)^2 photon."""

    @abstractmethod
    def accel_rtn(self, kappa, d, r):
        """Solver form: RTN acceleration (canonical) for throttle kappa, direction vector d, |r| = r AU.

        Works on NumPy values and CasADi symbols alike.
        """

    @abstractmethod
    def d_from_angles(self, pitch, clock):
        """The unit direction vector d (RTN) of a pitch and clock angle (radians)."""

    @abstractmethod
    def nlp_constraints(self, kappa, d) -> list[tuple[object, float, float]]:
        """Constraints (expression, lower, upper) that keep (kappa, d) in the attainable set."""

    def accel_constraints(self, a_rtn, r):
        """Constraints (expression, lower, upper) that keep an RTN acceleration itself in the set.

        For methods that prescribe the acceleration (shape-based methods) rather than the
        control. None when the model has no smooth witness-free description; such methods then
        pair the acceleration with a control (kappa, d) under :meth:`nlp_constraints`.
        """
        return None

    # ------------------------------------------------- lifted solver form (optional)
    @property
    def lifted(self) -> bool:
        """Whether NLPs may use the lifted controls (kappa, w = kappa d): the acceleration is
        then linear in the controls and the attainable set a convex cone, which IPOPT needs
        far fewer Hessian regularisations for (see :meth:`ESail.nlp_constraints_lifted`)."""
        return False

    def accel_rtn_lifted(self, kappa, w, r):
        """Lifted form: RTN acceleration for throttle kappa and w = kappa d (NumPy or CasADi)."""
        raise NotImplementedError(f"{type(self).__name__} has no lifted control form.")

    def nlp_constraints_lifted(self, kappa, w) -> list[tuple[object, float, float]]:
        """Lifted form: constraints (expression, lower, upper) keeping (kappa, w) in the set."""
        raise NotImplementedError(f"{type(self).__name__} has no lifted control form.")

    @abstractmethod
    def d_lower_bound_radial(self) -> float:
        """Simple lower bound on d_R implied by the pitch cap (-1 when it does not bind)."""

    @abstractmethod
    def guess_d(self) -> np.ndarray:
        """A neutral first guess for d: the direction of the largest transverse thrust."""

    @abstractmethod
    def controls_from_accel(self, a_rtn, r) -> tuple[float, float, float]:
        """Reported controls (kappa, pitch rad, clock rad) producing RTN acceleration a_rtn at r.

        a_rtn is first projected onto the attainable set, so the result is always valid.
        """

    @abstractmethod
    def _project_unit(self, x: float, y: float) -> tuple[float, float]:
        """Projection onto the attainable set in the (radial, transverse>=0) half-plane, scale 1."""

    @abstractmethod
    def _contains_unit(self, x: float, y: float, tol: float) -> bool:
        """Membership in the attainable set in the (radial, transverse>=0) half-plane, scale 1."""

    @abstractmethod
    def bubble(self, r: float) -> dict:
        """The force bubble's key numbers at distance r (AU), canonical accelerations."""

    # ------------------------------------------------------------ derived (NumPy)
    def accel_from_angles(self, kappa, pitch, clock, r):
        """RTN acceleration (canonical) from reported controls at distance r (AU)."""
        return self.accel_rtn(kappa, self.d_from_angles(pitch, clock), r)

    def acceleration(self, kappa, pitch, clock, r_vec, v_vec):
        """Inertial acceleration (canonical, ECLIPJ2000) from reported controls at state (r, v)."""
        from ..dynamics import rtn_to_inertial

        r = m.norm(r_vec)
        return rtn_to_inertial(self.accel_from_angles(kappa, pitch, clock, r), r_vec, v_vec)

    def _split(self, a_rtn, r):
        a = np.asarray(a_rtn, dtype=float)
        s = float(self.scale(r))
        x = a[0] / s
        perp = a[1:] / s
        y = float(np.hypot(perp[0], perp[1]))
        return s, x, y, perp

    def _attainable_direction(self, a_rtn, r):
        """Project a_rtn onto the set; return (size, unit direction) at scale 1, or None for ~0."""
        a = self.project(a_rtn, r) / self.scale(r)
        size = float(np.linalg.norm(a))
        if size < 1e-14:
            return None
        return size, a / size

    def contains(self, a_rtn, r, tol: float = 1e-9) -> bool:
        """Is the RTN acceleration a_rtn attainable at distance r (AU)? tol is relative to the scale."""
        _, x, y, _ = self._split(a_rtn, r)
        return self._contains_unit(x, y, tol)

    def project(self, a_rtn, r) -> np.ndarray:
        """The nearest attainable RTN acceleration to a_rtn at distance r (AU)."""
        s, x, y, perp = self._split(a_rtn, r)
        if self._contains_unit(x, y, 1e-12):
            return np.asarray(a_rtn, dtype=float).copy()
        px, py = self._project_unit(x, y)
        direction = perp / y if y > 0 else np.array([1.0, 0.0])
        return s * np.array([px, py * direction[0], py * direction[1]])

    def distance(self, a_rtn, r) -> float:
        """Distance from a_rtn to the attainable set, as a fraction of the local scale."""
        s, x, y, _ = self._split(a_rtn, r)
        if self._contains_unit(x, y, 1e-12):
            return 0.0
        px, py = self._project_unit(x, y)
        return float(math.hypot(x - px, y - py))

    def describe(self) -> str:
        cap = "" if self.alpha_max_deg >= 90 else f", pitch <= {self.alpha_max_deg:g} deg"
        return f"{self.kind} a_c = {self.ac_mm_s2:g} mm/s^2, throttle {self.throttle}{cap}"

    def to_dict(self) -> dict:
        return {
            "sail": self.kind,
            "ac_mm_s2": self.ac_mm_s2,
            "throttle": self.throttle,
            "alpha_max_deg": self.alpha_max_deg,
        }
