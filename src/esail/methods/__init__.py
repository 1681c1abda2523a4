"""Solution methods. Each is a small value passed to :func:`esail.solve`:

* :class:`~esail.methods.direct.Direct`: Legendre-Gauss collocation on a Sundman-regularised
  mesh, CasADi + IPOPT with exact derivatives.
* :class:`~esail.methods.bezier.Bezier`: the study's Bezier shape-based method, with the
  target's state a function of tf and the attainable set enforced and measured.
* :class:`~esail.methods.hybrid.Hybrid`: Bezier first, then the direct method from its shape.

``DEFAULT_METHOD`` (kept in :mod:`esail.defaults`, which the CLI imports without NumPy)
decides what ``esail.solve`` and ``esail transfer`` use when no method is named.
"""

from __future__ import annotations

from .bezier import Bezier
from .direct import Direct
from .hybrid import Hybrid

from ..defaults import DEFAULT_METHOD, METHOD_NAMES  # noqa: F401  (dependency-free: the CLI reads them)

METHODS = {"direct": Direct, "bezier": Bezier, "hybrid": Hybrid}


def make_method(name: str | None = None, **settings):
    """A method by name (``DEFAULT_METHOD`` when None) with the settings it accepts.

    Settings a method does not have (e.g. ``degree`` for the direct method) are an error
    only when given (not None).
    """
    import dataclasses

    from ..errors import InputError

    key = DEFAULT_METHOD if name is None else str(name).lower()
    if key not in METHODS:
        raise InputError(f"--method {name!r}: available methods: {', '.join(METHODS)}.")
    cls = METHODS[key]
    known = {f.name for f in dataclasses.fields(cls)}
    extra = sorted(k for k, v in settings.items() if v is not None and k not in known)
    if extra:
        flags = ", ".join("--" + k.replace("_", "-") for k in extra)
        raise InputError(f"{flags}: not a setting of the {key} method; drop it or choose another --method.")
    return cls(**{k: v for k, v in settings.items() if v is not None and k in known})


__all__ = ["Bezier", "DEFAULT_METHOD", "Direct", "Hybrid", "METHODS", "make_method"]
