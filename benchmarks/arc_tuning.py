"""How ARC's chosen defaults were picked: adaptation time, robust fraction, layer rate.

Run from a checkout (the project installed)::

    python benchmarks/arc_tuning.py [--draws 400]

For each point of a grid of ``adaptation_time``, ``robust_fraction`` and ``layer_rate``:

* the estimator study's realistic loop (sampled every 1 ms, 5 um encoder, 1 kPa pressure
  noise, Levant's differentiator) on the paper's bench and sine over 10 s, with the model
  off by mass +20 %, friction x1.5 and valve rating -10 %, and without: the RMS and max
  position error after the first period;
* the first ``--draws`` draws of the controllers' Monte Carlo comparison
  (:mod:`pneumatic_ctrl.studies.controller_robustness`: mass x0.7-1.3, friction x0.5-2,
  valve x0.8-1.2), in the same loop: how many runs fail.

``ARCSpec``'s defaults are, among the points with the fewest failed draws, the one whose
worse RMS of the two (with and without the mismatch) is least; the script says which point
that is today. Not a test:
the figures are for reading, and a default is not re-tuned silently.
"""

from __future__ import annotations

import argparse
import itertools
import math
import warnings

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.control.controllers.arc import ARCSpec
from pneumatic_ctrl.core.errors import SimulationError
from pneumatic_ctrl.engines.simulate import simulate
from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.studies.controller_robustness import (ComparisonSettings, draw_factors,
                                                          mismatch_of)
from pneumatic_ctrl.studies.estimator_study import STUDY_DEFAULTS, with_sensors

TIMES = (1.0, 3.0, 10.0)
FRACTIONS = (0.3, 0.6, 0.9)
LAYER_RATES = (50.0, 60.0, 75.0)


def _metrics(bench, spec, mismatch, **decimate):
    sc = Scenario("arc", estimator="levant", sample_time=STUDY_DEFAULTS.sample_time,
                  t_final=STUDY_DEFAULTS.t_final, mismatch=mismatch, spec=spec)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            return simulate(bench, sc, **decimate).metrics()
        except SimulationError:      # a loop that diverges is a figure too
            return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=400)
    args = parser.parse_args()
    bench = with_sensors(paper_bench(), STUDY_DEFAULTS)
    draws = [mismatch_of(f) for f in draw_factors(ComparisonSettings(runs=args.draws))]
    worst = {}
    for tau, kappa, rate in itertools.product(TIMES, FRACTIONS, LAYER_RATES):
        spec = ARCSpec(adaptation_time=tau, robust_fraction=kappa, layer_rate=rate)
        figures = [_metrics(bench, spec, mm) for mm in (STUDY_DEFAULTS.mismatch, None)]
        failed = sum(_metrics(bench, spec, mm, decimate=10) is None for mm in draws)
        text = "  ".join(
            f"{what} RMS {m['rms_error_mm']:6.3f} max {m['max_error_mm']:6.3f} mm"
            if m else f"{what} diverged" for what, m in zip(("mismatch", "none"), figures))
        print(f"adaptation_time {tau:4.1f} s  robust_fraction {kappa:3.1f}  layer_rate "
              f"{rate:4.0f} 1/s:  {text};  failed draws {failed}/{len(draws)}", flush=True)
        if all(figures):
            worst[tau, kappa, rate] = (failed, max(m["rms_error_mm"] for m in figures))
    d = ARCSpec()
    default = (d.adaptation_time, d.robust_fraction, d.layer_rate)
    if not worst:
        print("no grid point with both runs finished")
        return
    best = min(worst, key=worst.get)
    print(f"fewest failed draws, then least worse-of-two RMS: adaptation_time {best[0]:g} s, "
          f"robust_fraction {best[1]:g}, layer_rate {best[2]:g} 1/s ({worst[best][0]} failed, "
          f"{worst[best][1]:.3f} mm); ARCSpec's defaults {default[0]:g} s, {default[1]:g}, "
          f"{default[2]:g} 1/s" + (f" ({worst[default][0]} failed, {worst[default][1]:.3f} mm)"
                                   if default in worst else " (not a grid point)"))


if __name__ == "__main__":
    main()
