import pytest

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.packed import pack


@pytest.fixture(scope="session")
def bench():
    return paper_bench()


@pytest.fixture(scope="session")
def const(bench):
    return pack(bench)
