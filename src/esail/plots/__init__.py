"""Figures and the interactive report of a solution (the ``plots`` extra: matplotlib, plotly).

* :mod:`esail.plots.data`: a Solution as dense arrays in user units (shared by both);
* :mod:`esail.plots.figures`: matplotlib PNG figures (Agg, no pyplot state);
* :mod:`esail.plots.report`: one self-contained, offline HTML report (plotly.js embedded).

Nothing heavy is imported until a figure or report is asked for. This package is the
plotting layer that :class:`~esail.solution.Solution` draws itself with
(:class:`esail.plotting.Plotter`: ``from_solution``, ``solution_figures``, ``save_figures``,
``write_report``); the package root installs it there.
"""

from __future__ import annotations

_FIGURES = frozenset({
    "trajectory_3d", "top_view", "controls", "states", "thrust", "force_bubble",
    "departure_scan", "ac_sweep", "degree_study", "save_figures", "solution_figures",
})


def __getattr__(name):
    if name in _FIGURES:
        from . import figures

        return getattr(figures, name)
    if name in ("write_report", "report_html"):
        from . import report

        return getattr(report, name)
    if name in ("from_solution", "PlotData"):
        from . import data

        return getattr(data, name)
    raise AttributeError(f"module 'esail.plots' has no attribute {name!r}")
