"""Regenerate docs/figures/*.png: the figures of the Earth -> Mars reference transfer and of
a sample-return mission.

    make figures        # or: python docs/make_figures.py [OUT_DIR]

Solves the same problem as ``esail transfer earth mars --depart 2029-02-01 --ac 1`` (direct
method, default settings), prints what it got, and writes every solution figure at 100 dpi,
quantised to a 256-colour palette so the committed PNGs stay small. Then solves the mission
Earth -> Didymos (stay 30 to 200 days) -> Earth (flyby), departing 2029-01-01 (``MISSION``),
and writes its top view and time histories (``MISSION_FIGURES``) the same way.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import esail
from esail.plots import data, figures

OUT = Path(__file__).parent / "figures"
DPI = 100


def main(out: Path = OUT) -> None:
    from PIL import Image

    out.mkdir(parents=True, exist_ok=True)
    t = time.perf_counter()
    problem = esail.Rendezvous("mars", depart="2029-02-01", sail=esail.ESail(ac_mm_s2=1.0))
    sol = esail.solve(problem)
    v = sol.verification
    print(f"{problem.label()}: {sol.tf_days:.2f} days, solve {sol.solve_time_s:.2f} s "
          f"(wall {time.perf_counter() - t:.1f} s), miss {v['position_miss_km']:.1f} km / "
          f"{v['velocity_miss_m_s']:.4f} m/s; {sol.verdict()}")
    d = data.from_solution(sol)
    for name, path in figures.save_figures(d, out, dpi=DPI).items():
        _shrink(Image, path)
    mission_figures(out)


MISSION_FIGURES = ("mission_path", "mission_histories")


def mission_figures(out: Path) -> None:
    """The sample return's figures (the 3-D view is left to the report)."""
    from PIL import Image

    from esail.mission import Mission, Stop, solve_mission
    from esail.plots import mission as drawing

    t = time.perf_counter()
    mission = Mission(stops=[Stop("didymos", stay_min_days=30, stay_max_days=200), Stop("earth", event="flyby")],
                      depart="2029-01-01", sail=esail.ESail(ac_mm_s2=1.0))
    sol = solve_mission(mission)
    print(f"{sol.summary()}\n  solve {sol.solve_time_s:.1f} s (wall {time.perf_counter() - t:.1f} s); "
          f"chained {sol.info['chained']['total_days']:.2f} d")
    m = drawing.mission_data(sol)
    for name in MISSION_FIGURES:
        _shrink(Image, figures.save_png(getattr(drawing, name)(m), out / f"{name}.png", dpi=DPI))


def _shrink(Image, path) -> None:
    Image.open(path).convert("RGB").quantize(256).save(path, optimize=True)
    print(f"  {path}  {Path(path).stat().st_size / 1024:.0f} KiB")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else OUT)
