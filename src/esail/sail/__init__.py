"""Sail models: the E-sail (default) and the ideal photon sail, behind one interface.

``make_sail("esail", ac_mm_s2=1.0, throttle="free", alpha_max_deg=90)`` builds one from user
units; see :class:`esail.sail.base.SailModel` for the control conventions.
"""

from __future__ import annotations

from collections.abc import Mapping

from ..errors import InputError
from .base import THROTTLE_MODES, SailModel
from .electric import CONE_HALF_ANGLE, PITCH_AT_CONE_EDGE, ESail
from .photon import PhotonSail

SAIL_KINDS = {"esail": ESail, "photon": PhotonSail}
SAIL_PARAMETERS = ("ac_mm_s2", "throttle", "alpha_max_deg")


def make_sail(kind: str = "esail", **kwargs) -> SailModel:
    """Build a sail model by name ("esail" or "photon") with ac_mm_s2, throttle, alpha_max_deg."""
    cls = SAIL_KINDS.get(kind.lower()) if isinstance(kind, str) else None
    if cls is None:
        raise InputError(
            f"sail={kind!r}: unknown sail model; choose one of {', '.join(SAIL_KINDS)}."
        )
    unknown = sorted(set(kwargs) - set(SAIL_PARAMETERS))
    if unknown:
        raise InputError(
            f"sail parameters {unknown}: unknown; the parameters are {', '.join(SAIL_PARAMETERS)}."
        )
    return cls(**kwargs)


def sail_from_dict(data: dict) -> SailModel:
    """Inverse of :meth:`SailModel.to_dict`."""
    if not isinstance(data, Mapping):
        raise InputError(
            f"sail description {data!r}: give a table of keys sail, {', '.join(SAIL_PARAMETERS)}."
        )
    data = dict(data)
    return make_sail(data.pop("sail", "esail"), **data)


__all__ = [
    "CONE_HALF_ANGLE",
    "PITCH_AT_CONE_EDGE",
    "SAIL_KINDS",
    "THROTTLE_MODES",
    "ESail",
    "PhotonSail",
    "SailModel",
    "make_sail",
    "sail_from_dict",
]
