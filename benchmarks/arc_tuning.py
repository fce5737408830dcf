"""How ARC's two chosen defaults were picked: adaptation time and robust fraction.

Run from a checkout (the project installed)::

    python benchmarks/arc_tuning.py

The estimator study's realistic loop (sampled every 1 ms, 5 um encoder, 1 kPa pressure
noise, Levant's differentiator), the paper's bench and sine over 10 s, with the model off
by mass +20 %, friction x1.5 and valve rating -10 %, and without. Printed for each
``adaptation_time`` and ``robust_fraction`` of a grid: the RMS and max position error after
the first period. ``ARCSpec``'s defaults are the grid point whose worse RMS of the two
(with and without the mismatch) is least; the script says which point that is today.
Not a test: the figures are for reading, and a default is not re-tuned silently.
"""

from __future__ import annotations

import itertools
import math
import warnings

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.control.controllers.arc import ARCSpec
from pneumatic_ctrl.core.errors import SimulationError
from pneumatic_ctrl.engines.simulate import simulate
from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.studies.estimator_study import STUDY_DEFAULTS, _with_sensors

TIMES = (1.0, 3.0, 10.0)
FRACTIONS = (0.0, 0.1, 0.3, 0.6)


def main() -> None:
    bench = _with_sensors(paper_bench(), STUDY_DEFAULTS)
    worst = {}
    for tau, kappa in itertools.product(TIMES, FRACTIONS):
        spec = ARCSpec(adaptation_time=tau, robust_fraction=kappa)
        figures = []
        for mismatch in (STUDY_DEFAULTS.mismatch, None):
            sc = Scenario("arc", estimator="levant", sample_time=STUDY_DEFAULTS.sample_time,
                          t_final=STUDY_DEFAULTS.t_final, mismatch=mismatch, spec=spec)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                try:
                    m = simulate(bench, sc).metrics()
                except SimulationError as exc:      # a loop that diverges is a figure too
                    print(f"adaptation_time {tau:5.1f} s  robust_fraction {kappa:4.2f}: "
                          f"mismatch {mismatch or 'none'}: {exc}")
                    m = {"rms_error_mm": math.inf, "max_error_mm": math.inf}
            figures.append((m["rms_error_mm"], m["max_error_mm"]))
        worst[tau, kappa] = max(f[0] for f in figures)
        print(f"adaptation_time {tau:5.1f} s  robust_fraction {kappa:4.2f}:  mismatch RMS "
              f"{figures[0][0]:6.3f} max {figures[0][1]:6.3f} mm;  none RMS {figures[1][0]:6.3f}"
              f" max {figures[1][1]:6.3f} mm")
    best = min(worst, key=worst.get)
    default = (ARCSpec().adaptation_time, ARCSpec().robust_fraction)
    print(f"least worse-of-two RMS: adaptation_time {best[0]:g} s, robust_fraction {best[1]:g} "
          f"({worst[best]:.3f} mm); ARCSpec's defaults {default[0]:g} s, {default[1]:g} "
          f"({worst[default]:.3f} mm)")


if __name__ == "__main__":
    main()
