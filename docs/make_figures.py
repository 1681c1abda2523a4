"""Regenerate docs/figures/*.png: the figures of the Earth -> Mars reference transfer.

    make figures        # or: python docs/make_figures.py [OUT_DIR]

Solves the same problem as ``esail transfer earth mars --depart 2029-02-01 --ac 1`` (direct
method, default settings), prints what it got, and writes every solution figure at 100 dpi,
quantised to a 256-colour palette so the committed PNGs stay small.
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
        Image.open(path).convert("RGB").quantize(256).save(path, optimize=True)
        print(f"  {path}  {Path(path).stat().st_size / 1024:.0f} KiB")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else OUT)
