"""Fixed and scheduled PVA in a realistic loop: the figures quoted for issue 22, item 5.

Run from a checkout (the project installed)::

    python benchmarks/pva_scheduled_realistic.py

The paper's sine on the paper bench, the controller sampled every 1 ms reading a 5 um
encoder and pressures with 1 kPa noise, with and without a controller model that is off
(mass +20 %, friction x1.5, valve rating -10 %). Printed: the RMS position error after
the sine's first period for PVA and PVA-scheduled, each with the differences and the
Levant estimators. Not a test: each run takes seconds, and the figures are for reading.
"""

from __future__ import annotations

import dataclasses
import warnings

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.engines.simulate import simulate
from pneumatic_ctrl.loop.scenario import Scenario

MISMATCH = "mass=+0.2,friction=x1.5,valve=-0.1"


def main() -> None:
    bench = paper_bench()
    bench = bench.replace(sensors=dataclasses.replace(
        bench.sensors, quantization=5e-6, noise_p1=1e3, noise_p2=1e3))
    for mismatch in (MISMATCH, None):
        for controller in ("pva", "pva-scheduled"):
            for estimator in ("differences", "levant"):
                sc = Scenario(controller=controller, sample_time=1e-3, estimator=estimator,
                              mismatch=mismatch)
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always", RuntimeWarning)
                    run = simulate(bench, sc)
                print(f"{controller:14} {estimator:12} mismatch {mismatch or 'none':36} "
                      f"{run.metrics()['rms_error_mm']:8.2f} mm RMS after the first period"
                      f" ({len(caught)} warnings)")


if __name__ == "__main__":
    main()
