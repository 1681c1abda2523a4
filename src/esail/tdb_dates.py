"""TDB seconds past J2000 written as calendar dates (TDB): the conversions that cannot fail.

They live in a module with no dependencies so that :mod:`esail.errors` can format the epochs
of its messages without importing :mod:`esail.epochs`, which raises those errors. Use them
through :mod:`esail.epochs`, which re-exports them.
"""

from __future__ import annotations

import datetime as _dt
import math

J2000_DATETIME = _dt.datetime(2000, 1, 1, 12, 0, 0)
"""J2000 (2000-01-01 12:00:00 TDB) as a naive datetime: ET 0."""


def et_to_datetime(et: float) -> _dt.datetime:
    """TDB seconds past J2000 -> naive datetime on the TDB scale."""
    return J2000_DATETIME + _dt.timedelta(seconds=float(et))


def et_to_iso(et: float, *, seconds: bool = True) -> str:
    """TDB seconds past J2000 -> ``YYYY-MM-DDTHH:MM:SS`` (TDB), rounded to the second."""
    moment = et_to_datetime(round(float(et)))
    return moment.strftime("%Y-%m-%dT%H:%M:%S" if seconds else "%Y-%m-%d")


def et_to_iso_ms(et: float) -> str:
    """TDB seconds past J2000 -> ``YYYY-MM-DDTHH:MM:SS.sss`` (TDB), rounded to the millisecond.

    For messages that compare epochs near a boundary, where whole seconds would print two
    different epochs the same.
    """
    if not math.isfinite(float(et)):
        return repr(float(et))
    moment = J2000_DATETIME + _dt.timedelta(milliseconds=round(float(et) * 1000.0))
    return moment.isoformat(timespec="milliseconds")
