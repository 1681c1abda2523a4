"""How well the tour search's leg estimate (esail.tour.estimate.leg_days) ranks the true
single-leg optima: 24 legs (10 Earth -> asteroid departures in 2029, 14 asteroid -> asteroid
in 2030-2032, drawn with a fixed seed), each solved with the default method (hybrid), a_c =
1 mm/s^2; prints each leg and the Spearman rank correlation of the estimate (and of the study's
eq. 4.51 alone) with the verified optima.

    PYTHONPATH=src .venv/bin/python bench/tour_estimate.py [--save sample.json | --load sample.json]
"""

from __future__ import annotations

import argparse
import json
import random
import time

NEAR = ["didymos", "apophis", "bennu", "phaethon", "ryugu", "itokawa", "eros", "psyche",
        "kamo'oalewa", "nereus", "apollo", "icarus"]


def sample_legs():
    rng = random.Random(14)
    legs = [("earth", n, rng.choice(["2029-01-01", "2029-04-01", "2029-07-01", "2029-10-01"]))
            for n in ["didymos", "bennu", "ryugu", "eros", "apophis", "nereus", "itokawa", "icarus",
                      "kamo'oalewa", "apollo"]]
    for _ in range(14):
        a, b = rng.sample(NEAR, 2)
        legs.append((a, b, rng.choice(["2030-06-01", "2031-01-01", "2031-06-01", "2032-01-01"])))
    return legs


def solve_sample():
    import esail
    from esail import Rendezvous
    from esail.sail import ESail

    out = []
    for a, b, d in sample_legs():
        t = time.perf_counter()
        sol = esail.solve(Rendezvous(target=b, departure=a, depart=d, sail=ESail(ac_mm_s2=1.0)), max_time_s=90)
        out.append({"dep": a, "tgt": b, "date": d, "tf_days": sol.tf_days, "verified": bool(sol.verified),
                    "wall": time.perf_counter() - t})
        print(f"  solved {a} -> {b} {d}: {sol.tf_days:.1f} d, verified {sol.verified}", flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--save")
    ap.add_argument("--load")
    args = ap.parse_args()
    rows = json.load(open(args.load)) if args.load else solve_sample()
    if args.save:
        json.dump(rows, open(args.save, "w"), indent=1)

    import numpy as np
    from scipy.stats import spearmanr

    from esail.ephemeris import get_body
    from esail.epochs import parse_epoch
    from esail.methods.guess import flight_time_estimate
    from esail.sail import ESail
    from esail.tour.estimate import leg_days
    from esail.units import TU_DAYS

    sail = ESail(ac_mm_s2=1.0)
    rows = [r for r in rows if r.get("verified")]
    true, est, eq451 = [], [], []
    print(f"{'from':>12} {'to':>12} {'depart':<10} {'optimum d':>9} {'estimate':>8} {'eq. 4.51':>8} ratio")
    for r in rows:
        a, b, et = get_body(r["dep"]), get_body(r["tgt"]), parse_epoch(r["date"])
        r0, v0 = a.state(et)
        rf, vf = b.state(et)
        e, h = leg_days(a, b, et, sail), flight_time_estimate(r0, v0, rf, vf, sail.ac) * TU_DAYS
        true.append(r["tf_days"]); est.append(e); eq451.append(h)
        print(f"{r['dep']:>12} {r['tgt']:>12} {r['date']:<10} {r['tf_days']:9.1f} {e:8.1f} {h:8.1f} {e / r['tf_days']:.2f}")
    ratio = np.array(est) / np.array(true)
    print(f"\n{len(rows)} verified legs: Spearman(estimate, optimum) = {spearmanr(est, true).correlation:.2f}, "
          f"eq. 4.51 alone {spearmanr(eq451, true).correlation:.2f}; estimate/optimum median {np.median(ratio):.2f}, "
          f"range {ratio.min():.2f}..{ratio.max():.2f}, median |log ratio| {np.median(np.abs(np.log(ratio))):.2f}")


if __name__ == "__main__":
    main()
