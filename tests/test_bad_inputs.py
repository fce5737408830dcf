import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from bad_inputs import CLI_CASES, PYTHON_CASES  # noqa: E402

from pneumatic_ctrl.cli import main  # noqa: E402


def test_catalogue_is_large_enough():
    assert len(PYTHON_CASES) + len(CLI_CASES) >= 25


@pytest.mark.parametrize("what, call, error, fragment", PYTHON_CASES, ids=[c[0] for c in PYTHON_CASES])
def test_python_bad_input(what, call, error, fragment):
    with pytest.raises(error) as info:
        call()
    assert fragment in str(info.value)


@pytest.mark.parametrize("what, argv, status, fragment", CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_cli_bad_input(capsys, what, argv, status, fragment):
    code = main(argv)
    err = capsys.readouterr().err
    assert code == status
    assert fragment in err
    assert err.count("\n") == 1 and "Traceback" not in err
