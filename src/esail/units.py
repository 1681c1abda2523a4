"""Physical constants and the conversions between canonical and user units.

Inside every solver esail works in canonical heliocentric units:

* length: 1 AU = 149 597 870.7 km (IAU 2012 Resolution B2, exact),
* gravitational parameter of the Sun: mu = 1, i.e. GM_sun = 1.32712440018e20 m^3/s^2
  (the IAU/JPL value used by the study, MODEL.md section 1),
* time: 1 TU = sqrt(AU^3 / GM_sun) = 5 022 642.9 s = 58.13244 days,
* velocity: 1 VU = AU / TU = 29.78469 km/s,
* acceleration: 1 AU/TU^2 = 5.930084 mm/s^2.

Users speak days, km, km/s, mm/s^2 and degrees. Everything that crosses the API or CLI
boundary is converted here and only here, so a unit is never guessed twice.
"""

from __future__ import annotations

import math

import numpy as np

AU_KM = 149_597_870.7
"""Astronomical unit in km (exact by IAU 2012 definition)."""

GM_SUN_M3_S2 = 1.32712440018e20
"""Heliocentric gravitational constant in m^3/s^2."""

AU_M = AU_KM * 1e3
TU_S = math.sqrt(AU_M**3 / GM_SUN_M3_S2)
"""Canonical time unit in seconds."""
DAY_S = 86_400.0
TU_DAYS = TU_S / DAY_S
JULIAN_YEAR_DAYS = 365.25
VU_KM_S = AU_KM / TU_S
"""Canonical velocity unit in km/s."""
ACC_MM_S2 = AU_M / TU_S**2 * 1e3
"""Canonical acceleration unit in mm/s^2."""

MU = 1.0
"""The Sun's gravitational parameter in canonical units."""


def _scaled(value, factor: float):
    """value * factor, keeping Python floats as floats and arrays as float arrays."""
    if np.ndim(value):
        return np.asarray(value, dtype=float) * factor
    return float(value) * factor


def days_to_tu(days):
    """Convert a duration in days to canonical time units."""
    return _scaled(days, 1.0 / TU_DAYS)


def tu_to_days(tu):
    """Convert a duration in canonical time units to days."""
    return _scaled(tu, TU_DAYS)


def km_to_au(km):
    """Convert km to AU."""
    return _scaled(km, 1.0 / AU_KM)


def au_to_km(au):
    """Convert AU to km."""
    return _scaled(au, AU_KM)


def km_s_to_vu(km_s):
    """Convert km/s to canonical velocity units (AU/TU)."""
    return _scaled(km_s, 1.0 / VU_KM_S)


def vu_to_km_s(vu):
    """Convert canonical velocity units (AU/TU) to km/s."""
    return _scaled(vu, VU_KM_S)


def mm_s2_to_acc(mm_s2):
    """Convert an acceleration in mm/s^2 to canonical units (AU/TU^2)."""
    return _scaled(mm_s2, 1.0 / ACC_MM_S2)


def acc_to_mm_s2(acc):
    """Convert a canonical acceleration (AU/TU^2) to mm/s^2."""
    return _scaled(acc, ACC_MM_S2)
