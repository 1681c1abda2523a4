"""Exceptions. Each carries the data needed to act on it, not just a message."""

from __future__ import annotations

from .tdb_dates import et_to_iso_ms


class EsailError(Exception):
    """Base class of every error esail raises on purpose."""


class InputError(EsailError, ValueError):
    """A user input is invalid. The message names the parameter, the value and the fix."""


class UnknownBodyError(InputError, KeyError):
    """A body name that no ephemeris source knows.

    Attributes: ``name`` (what was asked), ``suggestions`` (the nearest known names).
    """

    def __init__(self, name: str, suggestions: list[str]):
        self.name = name
        self.suggestions = list(suggestions)
        hint = f" Did you mean: {', '.join(self.suggestions)}?" if self.suggestions else ""
        super().__init__(f"unknown body {name!r}.{hint} Run 'esail bodies' for the list.")

    def __str__(self) -> str:  # KeyError would otherwise quote the message
        return self.args[0]


class EphemerisRangeError(InputError):
    """An epoch outside the span an ephemeris covers.

    Attributes: ``body``, ``epoch`` (TDB s past J2000), ``start`` and ``end`` of the span.
    """

    def __init__(self, body: str, epoch: float, start: float, end: float, source: str = ""):
        self.body, self.epoch, self.start, self.end, self.source = body, epoch, start, end, source
        where = f" ({source})" if source else ""
        # Milliseconds and the distance outside: an epoch a second past the end must not
        # print the same as the end itself.
        side = f"{epoch - end:.3f} s after its end" if epoch > end else f"{start - epoch:.3f} s before its start"
        super().__init__(
            f"epoch {et_to_iso_ms(epoch)} TDB is outside the ephemeris of {body}{where}, which "
            f"covers {et_to_iso_ms(start)} to {et_to_iso_ms(end)} TDB ({side}); choose an epoch "
            "inside that span" + (" or --ephemeris de440 (1550-2650)." if "DE421" in source else ".")
        )


class UnreachableError(InputError):
    """No trajectory can reach the target within the flight-time bound: the sail's largest
    torque cannot change the orbit's angular momentum enough in time, or its thrust cone lets
    gravity absorb the outward thrust too slowly at any strength
    (:func:`esail.problem.check_reachable`).

    Attributes: ``min_days`` (no flight is shorter), ``max_days`` (the bound), ``ac_mm_s2_needed``
    (no weaker sail reaches the target within ``max_days``; ``inf`` where no sail of the kind does).
    """

    def __init__(self, message: str, min_days: float, max_days: float, ac_mm_s2_needed: float):
        self.min_days, self.max_days, self.ac_mm_s2_needed = min_days, max_days, ac_mm_s2_needed
        super().__init__(message)


class ElementsEpochWarning(UserWarning):
    """Orbital elements used far from their epoch (:func:`esail.ephemeris.drift.epoch_warning`):
    the answer holds for the propagated orbit, which may be far from the real body."""


class ConvergenceError(EsailError):
    """An optimiser did not converge. Keeps the solver status and the last iterate.

    Attributes: ``status`` (solver's return status text), ``solution`` (the last iterate as a
    ``Solution``, or None).
    """

    def __init__(self, message: str, status: str = "", solution=None):
        self.status = status
        self.solution = solution
        super().__init__(message)
