"""Epochs from Python objects keep their time scale (issue 12, item 5).

A UTC instant read as TDB lands 69 s off (TDB - UTC in 2029); a naive datetime names no scale
and is refused. astropy is optional: a real one is tested when installed, and a duck-typed
stand-in (what parse_epoch relies on: the module name, ``.tdb.jd1``/``.jd2``) always.
"""

import datetime as dt

import pytest

from esail.epochs import J2000_JD, DAY_S, et_to_iso, parse_epoch, utc_datetime_to_et
from esail.errors import InputError
from esail.problem import Rendezvous

ONE_MS = 1e-3
UTC_2029 = dt.datetime(2029, 2, 1, 6, 30, 0)
ET_2029_UTC = utc_datetime_to_et(UTC_2029)


def test_an_aware_datetime_is_its_utc_instant():
    assert parse_epoch(UTC_2029.replace(tzinfo=dt.timezone.utc)) == pytest.approx(ET_2029_UTC, abs=ONE_MS)
    plus2 = dt.datetime(2029, 2, 1, 8, 30, 0, tzinfo=dt.timezone(dt.timedelta(hours=2)))
    assert parse_epoch(plus2) == pytest.approx(ET_2029_UTC, abs=ONE_MS)


def test_a_naive_datetime_is_refused_with_the_fix():
    with pytest.raises(InputError, match=r"depart=.*naive datetime.*tzinfo.*' UTC'"):
        parse_epoch(UTC_2029, name="depart")


def test_a_date_object_is_refused_not_stringified():
    with pytest.raises(InputError, match="date"):
        parse_epoch(dt.date(2029, 2, 1))


class _JD:
    def __init__(self, jd1, jd2):
        self.jd1, self.jd2 = jd1, jd2


class FakeUtcTime:
    """Duck-typed astropy Time on the UTC scale: str() looks like a plain (TDB!) date string."""

    isscalar = True

    def __init__(self, moment):
        self.moment = moment

    def __str__(self):
        return self.moment.isoformat()

    @property
    def tdb(self):
        et = utc_datetime_to_et(self.moment)
        return _JD(J2000_JD, et / DAY_S)


FakeUtcTime.__module__ = "astropy.time.core"


def test_a_time_like_object_is_converted_on_its_scale_not_stringified():
    et = parse_epoch(FakeUtcTime(UTC_2029))
    assert et == pytest.approx(ET_2029_UTC, abs=ONE_MS)
    assert abs(et - parse_epoch(str(FakeUtcTime(UTC_2029)))) > 60.0  # what str() would give


def test_rendezvous_takes_a_time_like_departure():
    problem = Rendezvous("mars", FakeUtcTime(dt.datetime(2029, 2, 1)))
    assert problem.et0 == pytest.approx(utc_datetime_to_et(dt.datetime(2029, 2, 1)), abs=ONE_MS)
    between = Rendezvous("mars", "2029-02-01", depart_between=(
        dt.datetime(2029, 1, 1, tzinfo=dt.timezone.utc), FakeUtcTime(dt.datetime(2029, 3, 1))))
    assert between.window_et[1] == pytest.approx(utc_datetime_to_et(dt.datetime(2029, 3, 1)), abs=ONE_MS)


def test_a_non_finite_float_departure_is_an_input_error():
    with pytest.raises(InputError, match="depart"):
        Rendezvous("mars", float("nan"))


def test_real_astropy_time_uses_its_own_scale():
    time = pytest.importorskip("astropy.time")
    utc = time.Time("2029-02-01T06:30:00", scale="utc")
    # astropy's TDB - TT is a fuller series than esail's two terms: agreement to 0.1 ms.
    assert parse_epoch(utc) == pytest.approx(ET_2029_UTC, abs=1e-4)
    tdb = time.Time("2029-02-01T06:30:00", scale="tdb")
    assert et_to_iso(parse_epoch(tdb)) == "2029-02-01T06:30:00"
    with pytest.raises(InputError, match="scalar"):
        parse_epoch(time.Time(["2029-02-01", "2029-03-01"], scale="utc"))
