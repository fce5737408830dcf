"""Studies built on the engines: the paper's reproduction, the estimator study, benchmarks, simulated experiments, Monte Carlo, plots."""
