"""DE421 planets through jplephem, checked against the same kernel read by SPICE itself."""

from __future__ import annotations

import numpy as np
import pytest
import spiceypy

from esail.ephemeris import ECLIPJ2000_TO_ICRF, ICRF_TO_ECLIPJ2000, get_body
from esail.ephemeris.de421 import kernel_path, planets
from esail.epochs import parse_epoch
from esail.errors import EphemerisRangeError, InputError
from esail.units import AU_KM, VU_KM_S

ONE_METER_AU = 1e-3 / AU_KM
ONE_MM_S_VU = 1e-6 / VU_KM_S

EPOCHS = [parse_epoch(d) for d in ("1900-01-01", "1969-07-20T20:17", "2000-01-01T12:00",
                                   "2029-04-13", "2037-11-30T06:00", "2053-10-01")]  # fmt: skip


@pytest.fixture(scope="module")
def spice_de421():
    """DE421 furnished in SPICE for this module only (unload removes just this instance)."""
    spiceypy.furnsh(str(kernel_path()))
    yield
    spiceypy.unload(str(kernel_path()))


@pytest.mark.parametrize("naif_id", [199, 299, 399, 301, 499, 5, 6, 7, 8, 9])
def test_de421_matches_spice(spice_de421, naif_id):
    body = next(p for p in planets() if p.naif_id == naif_id)
    r, v = body.state(np.array(EPOCHS))
    for k, et in enumerate(EPOCHS):
        state, _ = spiceypy.spkgeo(naif_id, et, "ECLIPJ2000", 10)
        assert np.max(np.abs(r[k] - state[:3] / AU_KM)) < ONE_METER_AU
        assert np.max(np.abs(v[k] - state[3:] / VU_KM_S)) < 1e-3 * ONE_MM_S_VU  # 1 um/s


def test_rotation_matches_spice():
    rot = np.array(spiceypy.pxform("J2000", "ECLIPJ2000", 0.0))
    assert np.max(np.abs(rot - ICRF_TO_ECLIPJ2000)) < 1e-15
    assert np.allclose(ECLIPJ2000_TO_ICRF @ ICRF_TO_ECLIPJ2000, np.eye(3), atol=1e-16)


def test_earth_is_the_planet_not_the_barycentre():
    # Earth's offset from the Earth-Moon barycentre is ~4671 km (Moon distance / 82.3)
    earth, moon = get_body("Earth"), get_body("Moon")
    et = parse_epoch("2030-01-01")
    r_e, _ = earth.state(et)
    r_m, _ = moon.state(et)
    distance_km = np.linalg.norm(r_m - r_e) * AU_KM
    assert 356_000 < distance_km < 407_000


def test_heliocentric_not_barycentric():
    # Earth's heliocentric distance stays within perihelion/aphelion; the SSB-relative one
    # would stray by up to ~0.01 AU (the Sun's wobble)
    year = np.linspace(parse_epoch("2030-01-01"), parse_epoch("2031-01-01"), 200)
    r, _ = get_body("Earth").state(year)
    d = np.linalg.norm(r, axis=1)
    assert 0.9832 < d.min() < 0.9834 and 1.0166 < d.max() < 1.0168


def test_sources_and_span():
    assert get_body("Mars").source == "JPL DE421"
    assert "barycentre" in get_body("Jupiter").source
    start, end = get_body("Mars").span
    assert start == parse_epoch("1899-07-29") and end == parse_epoch("2053-10-09")


def test_state_shapes():
    body = get_body("Venus")
    r, v = body.state(0.0)
    assert r.shape == v.shape == (3,)
    r, v = body.state(np.array([0.0, 1e8]))
    assert r.shape == v.shape == (2, 3)
    r_list, _ = body.state([0.0, 1e8])
    assert np.array_equal(r_list, r)


def test_epoch_outside_span_names_the_span():
    with pytest.raises(EphemerisRangeError) as info:
        get_body("Mars").state(parse_epoch("2060-01-01"))
    message = str(info.value)
    assert "1899-07-29" in message and "2053-10-09" in message and "Mars" in message
    assert info.value.start == get_body("Mars").span[0]
    with pytest.raises(EphemerisRangeError, match="1899-07-29"):
        get_body("Earth").state(np.array([0.0, parse_epoch("1850-01-01")]))


def test_bad_epoch_input():
    with pytest.raises(InputError, match="not an epoch"):
        get_body("Mars").state("2030-01-01")
    with pytest.raises(InputError, match="non-finite"):
        get_body("Mars").state(np.nan)
