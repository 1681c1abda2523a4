"""Solution methods. Each is a small value passed to :func:`esail.solve`:

* :class:`~esail.methods.direct.Direct`: multiple shooting with RK4 substeps on a
  Sundman-regularised mesh, CasADi + IPOPT with exact derivatives.
"""

from __future__ import annotations

from .direct import Direct

__all__ = ["Direct"]
