import os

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
