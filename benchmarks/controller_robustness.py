"""FL-DF, SMC, FL-DOB and ARC under the same Monte Carlo draws: the figures of issue 22, item 6.

Run from a checkout (the project installed)::

    python benchmarks/controller_robustness.py            # 1000 draws
    python benchmarks/controller_robustness.py 300 --seed 1

Each draw scales the paper bench's moving mass, LuGre friction forces and valve flow
rating (the factors and their distributions:
``pneumatic_ctrl.studies.controller_robustness.ComparisonSettings``); each controller,
designed on the nominal bench, runs on every draw in the estimator study's realistic loop
(1 ms sampling, 5 um encoder, 1 kPa pressure noise, 10 s of the paper's sine) with
Levant's differentiator (FL-DOB with the Kalman filter, whose force estimate it
uses). Printed: the median, 95th percentile and worst of the RMS and
of the largest error after the sine's first period, each controller's p95 / median ratio
against the goal of at most 2 (issue 22), the failed runs, each simulated again at half
the step (is the failure the loop's or the fixed-step RK4's?), and the wall time. The docs'
robustness page runs the same comparison at the default n (200) when it is built. Not a
test: the figures are for reading.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace

from pneumatic_ctrl.studies.controller_robustness import (COMPARISON_DEFAULTS,
                                                         compare_controllers, format_table,
                                                         run_draw)

#: The issue's goal: the 95th percentile of the RMS error after the first period at most
#: this many times its median.
GOAL_RATIO = 2.0


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="?", type=int, default=1000, help="draws (default 1000)")
    parser.add_argument("--seed", type=int, default=COMPARISON_DEFAULTS.seed)
    parser.add_argument("--no-recheck", action="store_true",
                        help="do not simulate the failed runs again at half the step")
    args = parser.parse_args(argv)
    settings = replace(COMPARISON_DEFAULTS, runs=args.runs, seed=args.seed)
    start = time.perf_counter()
    out = compare_controllers(settings, log=print)
    print()
    print(f"{args.runs} draws, seed {args.seed}; reference: {out['reference']}")
    print(format_table(out))
    print()
    for name, s in out["summary"].items():
        ratio, with_failed = (s["rms_after_p95_over_p50"],
                              s["rms_after_with_failed_p95_over_p50"])
        verdict = "met" if ratio <= GOAL_RATIO else "not met"
        line = (f"{s['label']}: RMS p95 / median = {ratio:.2f} over the {s['finished']} "
                f"finished runs (goal <= {GOAL_RATIO:g}: {verdict})")
        if s["failed"]:
            line += (f"; counting the {s['failed']} failed runs as worse than any, "
                     f"{with_failed:.2f}" if math.isfinite(with_failed) else
                     f"; counting the {s['failed']} failed runs as worse than any, the p95 "
                     "is a failed run (not met)")
        print(line)
        for w in s["warnings"]:
            print(f"  warning: {w}")
    for name, s in out["summary"].items():
        failed = [r for r in out["rows"] if r["controller"] == name and r["outcome"] != "ok"]
        if not failed:
            continue
        print(f"\n{s['label']}: {len(failed)} failed runs")
        for r in failed:
            factors = (r["mass_factor"], r["friction_factor"], r["valve_factor"])
            text = (f"  draw {r['draw']:4d}: mass x{factors[0]:.3f}, friction "
                    f"x{factors[1]:.3f}, valve x{factors[2]:.3f}: {r['outcome']}")
            if not args.no_recheck:
                again = run_draw(settings, name, s["estimator"], factors, dt=5e-5,
                                 decimate=20)
                text += ("; at dt = 5e-5 s: " + (f"finishes, RMS after {again['rms_after_mm']:.1f}"
                                                 f" mm" if again["outcome"] == "ok"
                                                 else again["outcome"]))
            print(text)
    print(f"\nwall time {time.perf_counter() - start:.1f} s (the comparison "
          f"{out['wall_s']:.1f} s: " + ", ".join(f"{s['label']} {s['wall_s']:.1f} s"
                                                  for s in out["summary"].values()) + ")")


if __name__ == "__main__":
    main()
