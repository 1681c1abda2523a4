"""The three contracts that hold esail together: what a boundary gives the NLP, what a problem
gives a method, and what a method gives everything else (the CLI, sweeps, studies).

They are ``typing.Protocol`` classes: nothing inherits from them; they name the members the
rest of the code may use, and ``tests/test_protocols.py`` checks that every boundary, problem
and method provides them. docs/problems.md ("Adding a boundary kind", "What a method may use
on a problem") says what each member means; units are canonical (AU, TU, AU/TU, ECLIPJ2000;
epochs TDB).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable


@runtime_checkable
class Boundary(Protocol):
    """One end of a leg (:mod:`esail.boundaries`): its part of the NLP and its check."""

    source: object
    side: str

    @property
    def kind(self) -> str: ...

    @property
    def variables(self) -> int: ...

    def variable_bounds(self): ...

    def variable_guess(self, values=None): ...

    def constraints(self, x, epoch, state, z) -> list: ...

    def constraint_bounds(self): ...

    def structure(self) -> tuple: ...

    def values(self, z, *args): ...

    def to_dict(self) -> dict: ...


@runtime_checkable
class Problem(Protocol):
    """A leg between two boundaries (:mod:`esail.problem`): the members a method may read."""

    sail: object
    et0: float
    departure_boundary: Boundary
    arrival_boundary: Boundary
    path_limits: object

    @property
    def tf_bounds(self) -> tuple: ...

    @property
    def departure_fixed_by_bounds(self) -> bool: ...

    def departure_state(self): ...

    def arrival_state(self, t_tu): ...

    def arrival_function(self): ...

    def epoch_functions(self): ...

    def departure_span(self): ...

    def boundary_structure(self) -> tuple: ...

    def with_arrival(self, arrival, stage=None): ...

    def tightened(self): ...

    def label(self) -> str: ...

    def to_dict(self) -> dict: ...


@runtime_checkable
class Method(Protocol):
    """A solution method (:mod:`esail.methods`): ``solve`` returns a verified-or-not
    :class:`esail.solution.Solution` and does not raise on a hard problem (it reports in the
    solution's status; an input it cannot pose is an ``InputError``); ``to_dict`` records the
    settings in ``solution.json``."""

    name: str

    def solve(self, problem): ...

    def to_dict(self) -> dict: ...


@runtime_checkable
class WarmStartable(Method, Protocol):
    """A method that continues from a neighbour's solution (launch windows and surveys chain
    their dates through it): the direct method and the hybrid."""

    max_iter: int

    def solve_from_solution(self, problem, previous, max_iter=None, stall_iter=None): ...


__all__ = ["Boundary", "Problem", "Method", "WarmStartable"]
