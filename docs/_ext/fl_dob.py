"""The numbers of fl_dob.rst: FL-DOB against FL-DF in the realistic loop, and its filter's grid.

Every run is the estimator study's realistic loop (its sampling, encoder and pressure
noise, its mismatch or none), on the paper's bench and sine, 10 s; the figure is the RMS
position error after the first period (:meth:`~pneumatic_ctrl.loop.result.SimulationResult.metrics`).
"""

import warnings

from _ext.common import list_table, sci, substitute

#: The loops compared, (controller, estimator): FL-DOB with each estimator of the force,
#: FL-DF with the same two and with Levant's differentiator (the study's best for it).
PAIRS = (("fl-dob", "kalman"), ("fl-dob", "high-gain"), ("fl-df", "kalman"),
         ("fl-df", "high-gain"), ("fl-df", "levant"))

#: The filter bandwidths [rad/s] of the grid the default was chosen from.
BANDWIDTHS = (30.0, 100.0, 300.0)


def run_loop(controller, estimator, mismatch, spec=None):
    """One 10 s run of the realistic loop."""
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.engines.simulate import simulate
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.studies.estimator_study import STUDY_DEFAULTS, with_sensors

    sc = Scenario(controller, estimator=estimator, sample_time=STUDY_DEFAULTS.sample_time,
                  t_final=10.0, mismatch=mismatch, spec=spec)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return simulate(with_sensors(paper_bench(), STUDY_DEFAULTS), sc)


def run_metric(controller, estimator, mismatch, spec=None):
    """RMS after the first period [mm] of one 10 s run of the realistic loop."""
    return run_loop(controller, estimator, mismatch, spec).metrics()["rms_error_mm"]


def fl_dob_numbers():
    """The comparison table and the grid's (the text of ``generated/fl_dob_numbers.rst``)."""
    from pneumatic_ctrl.control.controllers import get_controller
    from pneumatic_ctrl.control.controllers.fl_dob import FLDOBSpec
    from pneumatic_ctrl.studies.estimator_study import STUDY_DEFAULTS

    mismatch = STUDY_DEFAULTS.mismatch
    rms = {(c, e, mm): run_metric(c, e, mm) for c, e in PAIRS for mm in (mismatch, None)}
    rows = [[get_controller(c).label, e, f"{rms[c, e, mismatch]:.2f}",
             f"{rms[c, e, None]:.2f}"] for c, e in PAIRS]
    text = list_table(
        f"RMS position error after the first period [mm] in the realistic loop, with the "
        f"model off by ``{mismatch}`` and without", ["Controller", "Estimator", "Mismatch",
                                                      "No mismatch"], rows)
    dob, df = rms["fl-dob", "kalman", mismatch], rms["fl-df", "kalman", mismatch]
    substitute("fl_dob_kalman", f"{dob:.2f} mm")
    substitute("fl_dob_fl_df_kalman", f"{df:.2f} mm")
    substitute("fl_dob_gain", f"{100 * (1 - dob / df):.0f} %")
    substitute("fl_dob_plain", f"{rms['fl-dob', 'kalman', None]:.2f} mm")
    substitute("fl_dob_fl_df_plain", f"{rms['fl-df', 'kalman', None]:.2f} mm")
    grid = [[f"{w:g}", *(f"{run_metric('fl-dob', 'kalman', mm, FLDOBSpec(rate_bandwidth=w)):.2f}"
                         for mm in (mismatch, None))] for w in BANDWIDTHS]
    text += "\n" + list_table(
        "FL-DOB with the Kalman filter: RMS after the first period [mm] against the "
        "bandwidth of the rate's filter", ["w_f [rad/s]", "Mismatch", "No mismatch"], grid)
    # the raw rate's noise against the plant's friction rate, without the mismatch
    import numpy as np
    run = run_loop("fl-dob", "kalman", None)
    after = run.t >= np.pi
    substitute("fl_dob_raw_rate", f"{sci(np.std(run.signals['F_est_rate'][after]))} N/s")
    friction_rate = np.gradient(run.signals["F"], run.t)[after]
    substitute("fl_dob_friction_rate", f"{sci(np.max(np.abs(friction_rate)))} N/s")
    # the mismatch without the valve's part: what of the error the valve leaves
    no_valve = ",".join(p for p in mismatch.split(",") if not p.startswith("valve"))
    substitute("fl_dob_no_valve", f"{run_metric('fl-dob', 'kalman', no_valve):.2f} mm")
    substitute("fl_dob_no_valve_mismatch", f"``{no_valve}``")
    substitute("fl_dob_bandwidth", f"{FLDOBSpec().rate_bandwidth:g} rad/s")
    return text
