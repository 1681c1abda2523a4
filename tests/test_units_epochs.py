"""Units and epochs: canonical constants, round trips, time scales."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from esail import units
from esail.epochs import (et_to_iso, et_to_jd, et_to_utc_datetime, jd_to_et, parse_epoch,
                          tai_minus_utc)
from esail.errors import InputError

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)


def test_canonical_units_match_model_md():
    # MODEL.md section 1: 1 TU = 5 022 642.9 s = 58.13244 d, 1 VU = 29.78469 km/s,
    # 1 acceleration unit = 5.930084 mm/s^2, a_c = 1 mm/s^2 is 0.168632 canonical.
    assert units.TU_S == pytest.approx(5_022_642.9, abs=0.1)
    assert units.TU_DAYS == pytest.approx(58.13244, abs=1e-5)
    assert units.VU_KM_S == pytest.approx(29.78469, abs=1e-5)
    assert units.ACC_MM_S2 == pytest.approx(5.930084, abs=1e-6)
    assert units.mm_s2_to_acc(1.0) == pytest.approx(0.168632, abs=1e-6)


@given(finite)
def test_unit_round_trips(x):
    assert units.tu_to_days(units.days_to_tu(x)) == pytest.approx(x, rel=1e-14, abs=1e-12)
    assert units.au_to_km(units.km_to_au(x)) == pytest.approx(x, rel=1e-14, abs=1e-12)
    assert units.vu_to_km_s(units.km_s_to_vu(x)) == pytest.approx(x, rel=1e-14, abs=1e-12)
    assert units.acc_to_mm_s2(units.mm_s2_to_acc(x)) == pytest.approx(x, rel=1e-14, abs=1e-12)


def test_j2000_and_julian_dates():
    assert parse_epoch("2000-01-01T12:00:00") == 0.0
    assert parse_epoch("JD2451545.0") == 0.0
    assert parse_epoch("JD 2461802.5") == jd_to_et(2461802.5)
    et = parse_epoch("2029-02-01")
    assert et_to_iso(et) == "2029-02-01T00:00:00"
    assert et_to_jd(et) == pytest.approx(2462168.5, abs=1e-9)


def test_utc_uses_the_leap_second_table():
    # IERS Bulletin C: TAI - UTC = 37 s since 2017-01-01; TT = TAI + 32.184 s; |TDB - TT| < 2 ms.
    import datetime as dt

    assert tai_minus_utc(dt.datetime(2016, 12, 31, 23, 59)) == 36
    assert tai_minus_utc(dt.datetime(2017, 1, 1)) == 37
    tdb = parse_epoch("2029-02-01")
    utc = parse_epoch("2029-02-01 UTC")
    assert tdb - utc == pytest.approx(-69.184, abs=0.002)
    assert parse_epoch("2029-02-01T00:00:00Z") == utc
    back = et_to_utc_datetime(utc)
    assert abs((back - dt.datetime(2029, 2, 1)).total_seconds()) < 1e-3


@pytest.mark.parametrize("bad", ["2029-13-01", "tomorrow", "", "2029-02-01T25:00", "JDx"])
def test_malformed_dates_name_the_parameter(bad):
    with pytest.raises(InputError, match="depart"):
        parse_epoch(bad, name="depart")


def test_utc_before_1972_is_refused():
    with pytest.raises(InputError, match="1972"):
        parse_epoch("1960-01-01 UTC")


def test_bare_numbers_are_refused():
    with pytest.raises(InputError, match="Julian date"):
        parse_epoch(2461802.5)
