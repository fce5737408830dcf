import os
import pickle

import pytest
from hypothesis import settings

# CI runs the same examples every time (a failure there can be replayed); local runs
# keep exploring new ones.
settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.plant.packed import pack


@pytest.fixture(scope="session")
def bench():
    return paper_bench()


@pytest.fixture(scope="session")
def const(bench):
    return pack(bench)


_RUNS = {}


def _run_once(bench, scenario, controller_bench=None, **kwargs):
    """``simulate(bench, scenario, controller_bench, **kwargs)``, integrated once a session.

    Several files check the same run (the paper's 10 s cases, a controller's engines
    side by side): the first test to ask integrates it, the others read it. The result
    is shared, so a test must not change it; a test that checks a warning or times a
    run calls ``simulate`` itself.
    """
    from pneumatic_ctrl.engines.simulate import simulate
    key = pickle.dumps((bench, scenario, controller_bench, sorted(kwargs.items())))
    if key not in _RUNS:
        _RUNS[key] = simulate(bench, scenario, controller_bench, **kwargs)
    return _RUNS[key]


@pytest.fixture(scope="session")
def reproduction_runs_shared():
    """The reproduction's simulations through :func:`_run_once` for the rest of the session.

    ``pneumatic-ctrl reproduce`` (tests/test_cli.py) and ``reproduce()``
    (tests/test_readme_figures.py) run the same 24 cases; each is integrated once. The
    reproduction itself (its tables, claims, report, figures and progress) runs in full
    every time.
    """
    import pneumatic_ctrl.studies.reproduce as reproduce
    patch = pytest.MonkeyPatch()
    patch.setattr(reproduce, "simulate", lambda bench, scenario, engine="fast":
                  _run_once(bench, scenario, engine=engine))
    yield
    patch.undo()


@pytest.fixture(scope="session")
def run_once():
    """``run_once(bench, scenario, controller_bench=None, **simulate_kwargs)``: see
    :func:`_run_once`."""
    return _run_once
