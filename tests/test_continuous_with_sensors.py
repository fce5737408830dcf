"""A bench whose file describes its sensors still runs a continuous simulation: the sensors
are read only at a sampled controller's samples, which the warning says; a sensor option
given explicitly without a sample time is refused, as it would change nothing."""

import warnings

import pytest

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.cli import main
from pneumatic_ctrl.engines.simulate import simulate
from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.plant.bench_io import bench_to_toml
from pneumatic_ctrl.plant.params import Sensors


def _rig():
    return paper_bench().replace(sensors=Sensors(quantization=5e-6, noise_p1=1e3, noise_p2=1e3))


def test_a_continuous_run_on_a_bench_with_sensors_runs_on_the_true_states():
    scenario = Scenario(controller="pva", t_final=0.05)
    with pytest.warns(RuntimeWarning, match=r"sensors.quantization = 5e-06: the sensors are "
                                            r"read at a sampled controller's samples"):
        with_sensors = simulate(_rig(), scenario)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ideal = simulate(paper_bench(), scenario)
    # the sensors play no part in a continuous loop: the same trajectory to the bit
    for name in ("y", "u", "p1", "p2"):
        assert (with_sensors.signals[name] == ideal.signals[name]).all(), name


def test_the_cli_runs_a_bench_file_with_sensors_and_refuses_a_lone_sensor_option(
        tmp_path, capsys):
    path = tmp_path / "rig.toml"
    path.write_text(bench_to_toml(_rig()))
    assert main(["simulate", "--controller", "pva", "--t-final", "0.05", "--config",
                 str(path)]) == 0
    capsys.readouterr()
    assert main(["simulate", "--controller", "pva", "--t-final", "0.05",
                 "--noise-pressure", "500"]) == 2
    err = capsys.readouterr().err
    assert "sensors.noise_p1 = 500.0: the sensors are read at the controller's samples: " \
           "give --sample-time" in err
