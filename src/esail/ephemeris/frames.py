"""Reference frames: the one rotation esail needs, ICRF/J2000 equator -> ECLIPJ2000.

ECLIPJ2000 is SPICE's ecliptic frame: the J2000 (ICRF-aligned) equatorial frame rotated about
its x axis (the equinox) by the IAU 1976 obliquity of the ecliptic, 84381.448 arcsec. JPL's
small-body elements refer to this frame, so every esail state does too. The DE kernels' frame
is ICRF, which SPICE treats as identical to J2000; the 20 mas frame bias is not applied here,
matching SPICE's own ``ECLIPJ2000``.
"""

from __future__ import annotations

import math

import numpy as np

OBLIQUITY_J2000_ARCSEC = 84381.448
"""IAU 1976 mean obliquity of the ecliptic at J2000, in arcseconds."""

OBLIQUITY_J2000_RAD = math.radians(OBLIQUITY_J2000_ARCSEC / 3600.0)

_C, _S = math.cos(OBLIQUITY_J2000_RAD), math.sin(OBLIQUITY_J2000_RAD)

ICRF_TO_ECLIPJ2000 = np.array(
    [
        [1.0, 0.0, 0.0],
        [0.0, _C, _S],
        [0.0, -_S, _C],
    ]
)
"""3x3 rotation taking ICRF/J2000 equatorial vectors to ECLIPJ2000: ``x_ecl = R @ x_icrf``."""
ICRF_TO_ECLIPJ2000.setflags(write=False)

ECLIPJ2000_TO_ICRF = ICRF_TO_ECLIPJ2000.T
"""The inverse (transpose) rotation, ECLIPJ2000 -> ICRF/J2000."""
