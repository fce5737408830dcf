"""Robustness at scale: Monte Carlo and parameter sweeps of the closed loop, serial or on Dask.

* :mod:`~pneumatic_ctrl.studies.montecarlo.spec`: the spec (a scenario, distributions over bench
  fields) read from TOML, and the grid of a sweep;
* :mod:`~pneumatic_ctrl.studies.montecarlo.runs`: one run and a batch of them, what a worker does;
* :mod:`~pneumatic_ctrl.studies.montecarlo.executors`: where batches run (here, or on Dask);
* :mod:`~pneumatic_ctrl.studies.montecarlo.study`: a study from spec to runs.csv, summary.json and
  figures;
* :mod:`~pneumatic_ctrl.studies.montecarlo.survival`: runs.csv durable batch by batch, the
  signals that stop a study (:class:`StudyInterrupted`), resuming it.
"""

from pneumatic_ctrl.studies.montecarlo.spec import MonteCarloSpec, SpecError, load_spec, parse_grid, spec_from_dict
from pneumatic_ctrl.studies.montecarlo.study import run_montecarlo, run_sweep
from pneumatic_ctrl.studies.montecarlo.survival import ResumeMismatch, StudyInterrupted

__all__ = ["MonteCarloSpec", "SpecError", "load_spec", "parse_grid", "spec_from_dict",
           "run_montecarlo", "run_sweep", "ResumeMismatch", "StudyInterrupted"]
