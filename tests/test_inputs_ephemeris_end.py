"""Flight-time bounds near the end of an ephemeris (issue 12, item 7).

``transfer earth mars --depart 2053-01-01``: the flight-time bound was clipped exactly to
DE421's end (2053-10-09), so an optimum on that bound (IPOPT relaxes bounds by about 1e-8)
had an arrival epoch the verification could not look up, and the result was lost.
"""

from pathlib import Path

import numpy as np
import pytest

from esail.epochs import DAY_S, parse_epoch
from esail.errors import EphemerisRangeError, InputError
from esail.problem import Rendezvous
from esail.solution import Solution
from esail.units import TU_S
from esail.verify import verify

IPOPT_BOUND_RELAX = 1e-8


def test_the_latest_arrival_stays_inside_the_ephemeris():
    problem = Rendezvous("mars", "2052-09-01")  # the default bound clipped to DE421's end
    assert problem.max_days_used < 450
    tf_hi = problem.tf_bounds[1] * (1.0 + IPOPT_BOUND_RELAX)
    r, v = problem.arrival_state(tf_hi)  # raised EphemerisRangeError at the old exact clip
    assert np.all(np.isfinite(r)) and np.all(np.isfinite(v))
    span_end = min(problem.dep_body.span[1], problem.tgt_body.span[1])
    assert span_end - (problem.et0 + tf_hi * TU_S) > 0.5 * DAY_S


def test_a_departure_with_no_room_for_a_transfer_is_refused_up_front():
    end = Rendezvous("mars", "2029-02-01").tgt_body.span[1]
    with pytest.raises(InputError, match="leaves no room for a transfer.*earlier departure"):
        Rendezvous("mars", end - 1.5 * DAY_S)


def test_range_error_message_separates_an_epoch_a_fraction_of_a_second_outside():
    end = parse_epoch("2053-10-09")
    message = str(EphemerisRangeError("Mars", end + 0.4, end - 1e9, end, "JPL DE421"))
    outside, inside = message.split(" is outside ")[0].split()[1], message.split(" to ")[1].split()[0]
    assert outside != inside, message
    assert "0.400 s after its end" in message


class _ShortKernel:
    """A target whose ephemeris ends before the reference arrival."""

    name, source, span = "Mars", "short kernel", (0.0, 1.9e9)

    def state(self, et):
        raise EphemerisRangeError("Mars", 2.0e9, 0.0, 1.9e9, "short kernel")


def _ArrivalPastTheEphemeris(problem):  # noqa: N802
    """The reference problem, but its target's ephemeris ends before the arrival."""
    from esail.boundaries import Arrival

    return problem.with_arrival(Arrival(_ShortKernel()))


def test_verification_reports_an_unreachable_arrival_instead_of_raising():
    sol = Solution.from_json(Path(__file__).parent / "data" / "earth_mars_2029.json")
    v = verify(sol, _ArrivalPastTheEphemeris(sol.problem))
    assert v["passed"] is False and "short kernel" in v["error"]
    assert v["max_segment_defect_km"] < 100.0  # the rest of the verification still ran
