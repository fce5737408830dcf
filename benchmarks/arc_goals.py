"""ARC against FL-DF in the realistic loop: the figures of issue 22's goals.

Run from a checkout (the project installed)::

    python benchmarks/arc_goals.py [--estimators levant,differences,kalman]

The loop is the estimator study's (``pneumatic_ctrl.studies.estimator_study``): sampled
every 1 ms, a 5 um encoder, 1 kPa pressure noise, the controller's model off by mass
+20 %, friction x1.5 and valve rating -10 %. Printed, for ARC and FL-DF with each
estimator: the RMS and max position error after the first period (or after the move),
with and without the mismatch, on

* the paper's bench and its 450 mm / 2 rad/s sine (10 s);
* the vertical single-rod axis of ``docs/examples/vertical_axis.toml`` and the study's
  default sine scaled to its stroke;
* a 300 mm stroke (the paper's bench, L = 0.3 m) and a 0.2 m rest-to-rest move in 1 s;

and ARC's mass and valve estimates at the end of the paper's run against the plant's.
Not a test: the runs take seconds each, and the figures are for reading.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
import warnings
from pathlib import Path

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.engines.simulate import simulate
from pneumatic_ctrl.loop.references import MoveReference
from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.plant.bench_io import bench_from_toml
from pneumatic_ctrl.plant.mismatch import apply_mismatch
from pneumatic_ctrl.studies.estimator_study import (STUDY_DEFAULTS, with_sensors,
                                                   default_reference)

HERE = Path(__file__).resolve().parent


def benches():
    """``(name, bench, reference, t_final)`` of the three cases."""
    paper = paper_bench()
    path = HERE.parent / "docs" / "examples" / "vertical_axis.toml"
    vertical = bench_from_toml(path.read_text(), source=str(path))
    short = paper.replace(cylinder=dataclasses.replace(paper.cylinder, L=0.3))
    return [("paper sine", paper, default_reference(paper.cylinder.L)[0], 10.0),
            ("vertical axis sine", vertical, default_reference(vertical.cylinder.L)[0], 10.0),
            ("300 mm move", short, MoveReference(y0=0.05, y1=0.25, t0=0.3, T=1.0), 3.0)]


def run(bench, controller, estimator, reference, t_final, mismatch):
    sc = Scenario(controller, estimator=estimator, sample_time=STUDY_DEFAULTS.sample_time,
                  t_final=t_final, reference=reference, mismatch=mismatch,
                  y0=reference.y0 if isinstance(reference, MoveReference) else None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return simulate(with_sensors(bench, STUDY_DEFAULTS), sc)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--estimators", default="levant,differences,kalman")
    args = parser.parse_args()
    mismatch = STUDY_DEFAULTS.mismatch
    for case, bench, ref, t_final in benches():
        for estimator in args.estimators.split(","):
            line = {}
            for controller in ("fl-df", "arc"):
                for mm in (mismatch, None):
                    t0 = time.perf_counter()
                    try:
                        r = run(bench, controller, estimator, ref, t_final, mm)
                    except Exception as exc:     # a failed run is a figure too
                        print(f"{case:20} {estimator:12} {controller:6} {mm or 'none':36} "
                              f"failed: {exc}")
                        continue
                    m = r.metrics()
                    line[controller, mm] = m["rms_error_mm"]
                    print(f"{case:20} {estimator:12} {controller:6} {mm or 'none':36} "
                          f"RMS after {m['rms_error_mm']:7.3f} mm, max after "
                          f"{m['max_error_mm']:7.3f} mm ({time.perf_counter() - t0:.1f} s)")
                    if controller == "arc" and mm:
                        plant = apply_mismatch(bench, mm)
                        M = plant.cylinder.M
                        print(f"{'':20} final M_hat {r.signals['M_hat'][-1]:.4g} kg (plant "
                              f"{M:.4g}, {100 * (r.signals['M_hat'][-1] / M - 1):+.1f} %), "
                              f"q_hat {r.signals['q_hat'][-1]:.4g} (plant 0.9, "
                              f"{100 * (r.signals['q_hat'][-1] / 0.9 - 1):+.1f} %)")
            if ("arc", mismatch) in line and ("fl-df", mismatch) in line:
                print(f"{'':20} FL-DF / ARC with the mismatch: "
                      f"{line['fl-df', mismatch] / line['arc', mismatch]:.2f}x; ARC / FL-DF "
                      f"without: {line['arc', None] / line['fl-df', None]:.2f}x")


if __name__ == "__main__":
    main()
