"""Figures of windows and studies (PNG, the ``plots`` extra).

The figures of :mod:`esail.plots.figures` (``departure_scan``, ``ac_sweep``) are used when
this esail has them; otherwise the minimal matplotlib figures here.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path


def _mpl():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        from ..errors import InputError

        raise InputError("figures need matplotlib: install the 'plots' extra (pip install 'esail[plots]').") from None
    return plt


def _save(fig, path, plt, dpi: int = 120) -> None:
    """Render in memory, then write atomically (a kill or a full disk never leaves half a
    PNG in place of the last good one)."""
    import io

    from ..solution import atomic_write_bytes

    buf = io.BytesIO()
    try:
        fig.savefig(buf, dpi=dpi, format="png")
    finally:
        plt.close(fig)
    atomic_write_bytes(Path(path), buf.getvalue())


def _date(iso: str) -> _dt.datetime:
    return _dt.datetime.fromisoformat(iso)


def _shared():
    try:
        from ..plots import figures
    except ImportError:
        return None
    return figures


def window_figure(result: dict, path: str | Path, title: str = "") -> str:
    """Flight time (days) against departure date (TDB): grid points, failed dates, refined
    optima and the best one. An empty window (every date left to another run on the store) is
    an InputError: the caller notes it instead of writing an empty figure."""
    if not result["grid"] and not any(result.get("refined", [])):
        from ..errors import InputError

        raise InputError("no window.png: no date has a result in the store yet")
    figures = _shared()
    if figures is not None:
        rows = list(result["grid"]) + [
            {**r, "depart_tdb": r["departure_tdb"]} for r in result.get("refined", []) if r]
        rows = sorted(rows, key=lambda r: r["depart_tdb"])
        return figures.save_png(figures.departure_scan(rows, title=title or "Launch window"), path)
    plt = _mpl()
    fig, ax = plt.subplots(figsize=(9, 4.5), constrained_layout=True)
    ok = [r for r in result["grid"] if r["status"] == "verified"]
    bad = [r for r in result["grid"] if r["status"] != "verified"]
    if ok:
        ax.plot([_date(r["depart_tdb"]) for r in ok], [r["tf_days"] for r in ok], "o-", ms=3,
                lw=1, color="tab:blue", label="grid (verified)")
    if bad:
        y = [r["tf_days"] for r in bad if r["tf_days"] is not None]
        lo = min([r["tf_days"] for r in ok] or y or [0])
        ax.plot([_date(r["depart_tdb"]) for r in bad], [lo] * len(bad), "x", color="tab:red",
                label="not verified")
    ref = [r for r in result.get("refined", []) if r and r["status"] == "verified"]
    if ref:
        ax.plot([_date(r["departure_tdb"]) for r in ref], [r["tf_days"] for r in ref], "D",
                color="tab:orange", label="free-departure optimum")
    best = result.get("best")
    if best:
        ax.plot([_date(best["departure_tdb"])], [best["tf_days"]], "*", ms=14, color="gold",
                mec="k", label=f"best: {best['departure_tdb'][:10]}, {best['tf_days']:.1f} d")
    ax.set_xlabel("departure date (TDB)")
    ax.set_ylabel("flight time (days)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.autofmt_xdate()
    _save(fig, path, plt)
    return str(path)


def study_figure(rows: list[dict], path: str | Path, *, x: str = "ac_mm_s2",
                 xlabel: str = "characteristic acceleration a_c (mm/s^2)", title: str = "") -> str:
    """Flight time (days) against a study parameter."""
    figures = _shared()
    if figures is not None and x == "ac_mm_s2":
        return figures.save_png(figures.ac_sweep(rows, title=title or "Flight time against a_c"), path)
    plt = _mpl()
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    ok = [r for r in rows if r["status"] == "verified"]
    ax.plot([r[x] for r in ok], [r["tf_days"] for r in ok], "o-", color="tab:blue")
    for r in ok:
        ax.annotate(f"{r['tf_days']:.0f} d", (r[x], r["tf_days"]), textcoords="offset points",
                    xytext=(4, 4), fontsize=8)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("flight time (days)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    _save(fig, path, plt)
    return str(path)
