import numpy as np
import pytest

from pneumatic_ctrl.plant.filters import butterworth2_block, instrument_filters


@pytest.mark.parametrize("wc", [350.0, 60.0, 40.0])
def test_butterworth_response(wc):
    f = butterworth2_block(wc, "v")
    # measured: each to 2.2e-16
    assert f.dcgain() == pytest.approx(1.0, rel=1e-14)
    h = f(1j * wc)
    assert abs(h) == pytest.approx(1 / np.sqrt(2), rel=1e-12)
    assert np.angle(h) == pytest.approx(-np.pi / 2, rel=1e-12)
    poles = np.sort_complex(f.poles())
    assert np.abs(poles) == pytest.approx([wc, wc], rel=1e-14)
    assert np.angle(poles[1]) == pytest.approx(3 * np.pi / 4, rel=1e-14)


def test_named_signals(bench):
    fy, fv, fa = instrument_filters(bench.filters)
    assert (fy.input_labels, fy.output_labels) == (["y"], ["y_f"])
    assert (fv.input_labels, fv.output_labels) == (["v"], ["v_f"])
    assert (fa.input_labels, fa.output_labels) == (["a"], ["a_f"])
    assert fy.poles() == pytest.approx(butterworth2_block(350.0, "y").poles(), rel=1e-14)


def test_bad_cutoff():
    with pytest.raises(ValueError, match="wc = -1.0"):
        butterworth2_block(-1.0, "y")
