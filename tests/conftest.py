"""Shared physical tolerances (skyfield's habit: tolerances in physical units, not bare 1e-6)."""

from esail.units import AU_KM, VU_KM_S

ONE_METER_AU = 1e-3 / AU_KM
ONE_KM_AU = 1.0 / AU_KM
ONE_MM_S_VU = 1e-6 / VU_KM_S
ONE_M_S_VU = 1e-3 / VU_KM_S

from hypothesis import settings

# Timings on a loaded 2-core CI machine are not what these properties test.
settings.register_profile("esail", deadline=None, max_examples=100)
settings.load_profile("esail")
