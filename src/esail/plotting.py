"""The plotting layer as :class:`~esail.solution.Solution` sees it: one slot, filled at start-up.

:mod:`esail.plots` draws solutions, so it depends on :mod:`esail.solution`; the core must not
depend back on it (nor, through it, on matplotlib and plotly). ``Solution.plot``,
``Solution.report`` and ``Solution.write(plots=..., report=...)`` reach it through this slot
instead. The package root (``esail/__init__.py``) fills the slot with a loader of
:mod:`esail.plots`, because it is the one module sure to have run before any Solution exists;
nothing is imported until a Solution draws. :func:`install` another loader to draw elsewhere.
"""

from __future__ import annotations

from typing import Callable, Protocol


class Plotter(Protocol):
    """What a Solution asks of the plotting layer; :mod:`esail.plots` provides it. ``source``
    is a Solution or the :func:`from_solution` of one (one re-integration for many drawings)."""

    def from_solution(self, solution): ...

    def solution_figures(self, source) -> dict:
        """{name: figure}."""

    def save_figures(self, source, out_dir, dpi: int = 150) -> dict:
        """Write ``<name>.png`` into ``out_dir``; {name: path}."""

    def write_report(self, source, path) -> str:
        """Write the HTML report at ``path``; its path."""


_LOADER: list[Callable[[], Plotter]] = []


def install(loader: Callable[[], Plotter]) -> None:
    """Make ``loader()`` the plotting layer of every Solution (called when one draws)."""
    _LOADER[:] = [loader]


def plotter() -> Plotter:
    """The installed plotting layer."""
    if not _LOADER:
        raise RuntimeError("no plotting layer installed (esail/__init__.py installs esail.plots); "
                           "call esail.plotting.install(loader) first.")
    return _LOADER[0]()
