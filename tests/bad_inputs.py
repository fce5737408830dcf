"""The catalogue of bad inputs: each is tested (tests/test_bad_inputs.py) and listed,
with the message it actually gets, in the docs (docs/hardening.rst, built from here)."""

import dataclasses
import math
from pathlib import Path

import numpy as np


def _controllers():
    from pneumatic_ctrl.control.controllers import CONTROLLERS
    return tuple(CONTROLLERS)


def _bench():
    from pneumatic_ctrl import paper_bench
    return paper_bench()


def _replace(section, **change):
    def run():
        b = _bench()
        dataclasses.replace(getattr(b, section), **change)
    return run


def _iso(**change):
    def run():
        from pneumatic_ctrl.plant.valve_laws.iso6358 import ISO6358Valve
        ISO6358Valve(**{"u_max": 10.0, "C": 2.75e-8, "b": 0.3, **change})
    return run


def _with_load(**load):
    def run():
        from pneumatic_ctrl.plant.params import Load
        b = _bench()
        b.replace(load=Load(**load))
    return run


def _simulate(engine="fast", **kwargs):
    def run():
        from pneumatic_ctrl.loop.scenario import Scenario
        from pneumatic_ctrl.engines.simulate import simulate
        scenario = kwargs.pop("scenario", Scenario(controller="pva", t_final=1.0))
        simulate(_bench(), scenario, engine=engine, **kwargs)
    return run


def _scenario(**kwargs):
    def run():
        from pneumatic_ctrl.loop.scenario import Scenario
        Scenario(**kwargs)
    return run


def _with_reference(make):
    def run():
        from pneumatic_ctrl.loop.scenario import Scenario
        from pneumatic_ctrl.engines.simulate import simulate
        simulate(_bench(), Scenario(controller="fl-df", t_final=1.0, reference=make()))
    return run


def _sampled(t, y):
    def run():
        from pneumatic_ctrl.loop.references import SampledReference
        SampledReference(t, y)
    return run


def _toml(edit):
    def run():
        from pneumatic_ctrl.plant.bench_io import bench_from_toml, bench_to_toml
        bench_from_toml(edit(bench_to_toml(_bench())), source="bench.toml")
    return run


def _bench_with(section, **change):
    """The paper's bench with fields of one section changed: a Bench checks plausibility."""
    def run():
        b = _bench()
        b.replace(**{section: dataclasses.replace(getattr(b, section), **change)})
    return run


def _iso_bench(**change):
    def run():
        from pneumatic_ctrl.plant.valve_laws.iso6358 import ISO6358Valve
        _bench().replace(valve=ISO6358Valve(**{"u_max": 10.0, "C": 2.75e-8, "b": 0.3, **change}))
    return run


def _scurve(*limits):
    def run():
        from pneumatic_ctrl.loop.references import SCurveReference
        SCurveReference.from_limits(*limits)
    return run


def _call(fn):
    return fn


def _fl(**kw):
    def run():
        from pneumatic_ctrl.control.design import fl_gains
        fl_gains(**kw)
    return run


def _op(y):
    def run():
        from pneumatic_ctrl.control.design import operating_point
        operating_point(_bench(), y)
    return run


def _gamma():
    from pneumatic_ctrl.control.design import fl_gains, lyapunov_bound
    lyapunov_bound(fl_gains()).bound(-1.0)


def _fit_missing():
    from pneumatic_ctrl.plant.valve_fit import fit_valve_polynomials, iso6358_curves
    pc, oc = iso6358_curves(ps=7e5, patm=1e5, u_max=10, b=0.3)
    del oc["fill2"]
    fit_valve_polynomials(pc, oc, ps=7e5, patm=1e5, u_max=10)


def _controller_gains():
    from pneumatic_ctrl.control.controllers.block import controller_block
    controller_block("pva", _bench(), [1.0, 2.0])


def _valve_opening(cubic):
    def run():
        from pneumatic_ctrl.control.design import linear_model
        b = _bench()
        opening = {name: tuple(cubic) for name in ("fu_fill1", "fu_exh1", "fu_fill2", "fu_exh2")}
        linear_model(b.replace(valve=dataclasses.replace(b.valve, **opening)))
    return run


def _oscillating_spline():
    from pneumatic_ctrl.loop.references import SampledReference
    SampledReference([0.475, 4.146, 6.44, 6.666, 6.829, 9.031, 9.46],
                     [0.653, 0.731, 0.874, 0.518, 0.89, 0.682, 0.84]).check_stroke(1.0, 10.0)


#: A reference file written with ';' between the columns.
SEMICOLON_CSV = str(Path(__file__).resolve().parent / "data" / "semicolon.csv")
THREE_COLUMN_CSV = str(Path(__file__).resolve().parent / "data" / "three_columns.csv")
EXAMPLE_BENCH = Path(__file__).resolve().parent.parent / "docs" / "examples" / "vertical_axis.toml"


def _sine(**kw):
    def make():
        from pneumatic_ctrl.loop.references import SineReference
        return SineReference(**kw)
    return make


def _leaky_overload():
    from pneumatic_ctrl.plant.bench_io import load_bench
    from pneumatic_ctrl.plant.equilibrium import operating_point
    b = load_bench(EXAMPLE_BENCH)
    heavy = b.replace(cylinder=dataclasses.replace(b.cylinder, M=45.0),
                      valve=dataclasses.replace(b.valve, C_leak=1e-8))
    operating_point(heavy)


def _repeated_load():
    from pneumatic_ctrl.plant.loads import LoadProfile
    LoadProfile([0.0, 1.0, 1.0, 2.0, 3.0], [0.0] * 5)


def _leaking_with_p0():
    from pneumatic_ctrl.plant.valve_laws.iso6358 import ISO6358Valve
    b = _bench()
    b.replace(valve=ISO6358Valve(u_max=10.0, C=2.75e-8, b=0.3, C_leak=1e-10))


#: (what is wrong, Python call or CLI argv, expected exception or exit status, fragment)

def _sampled_run(bench_change=None, **scenario):
    """A sampled FL-DF run (0.01 s) with the given scenario fields and sensors."""
    def run():
        from pneumatic_ctrl.loop.scenario import Scenario
        from pneumatic_ctrl.plant.params import Sensors
        from pneumatic_ctrl.engines.simulate import simulate
        b = _bench()
        if bench_change:
            b = b.replace(sensors=Sensors(**bench_change))
        simulate(b, Scenario(controller="fl-df", t_final=0.01, **scenario))
    return run


def _mismatch(text):
    def run():
        from pneumatic_ctrl.plant.mismatch import apply_mismatch
        apply_mismatch(_bench(), text)
    return run



def _identify_files():
    """Small bad data files for identify, written once under tests/data/identify/."""
    folder = Path(__file__).parent / "data" / "identify"
    texts = {
        "no_F": "v,G\n0.1,2\n",
        "nan": "v,F\n0.1,20\n0.2,nan\n",
        "mm_per_s": "v,F\n" + "".join(f"{v},{20 + v / 100}\n" for v in (10, 200, 300, 400, 500)),
        "few": "v,F\n0.1,20\n0.2,30\n-0.3,-31\n",
        "one_way": "v,F\n" + "".join(f"{v},{20 + 40 * v}\n" for v in (0.01, 0.1, 0.2, 0.3, 0.5)),
        "pressures": "v,p1,p2\n0.1,3e5,2e5\n",
        "flat": "v,F\n" + "".join(f"{v},{20 * (1 - 0.5 * 2.718 ** -(v / 0.01) ** 2) + 40 * v}\n"
                                   for v in (0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.3))
        + "".join(f"{-v},{-20 * (1 - 0.5 * 2.718 ** -(v / 0.01) ** 2) - 40 * v}\n"
                  for v in (0.002, 0.01, 0.1)),
        "rest": "v,F\n0.1,25\n0.0,0\n0.2,30\n0.3,33\n0.4,36\n0.5,40\n",
        "process": "process,u,p,q\nfill3,10,2e5,0.01\n",
        "mm_unit": "v [mm/s],F [N]\n1,20\n2,21\n",
        "opposite": "v,F\n" + "".join(f"{v},{-20 - 40 * v}\n" for v in (0.01, 0.1, 0.2, 0.3, 0.5)),
        "bar": "v,p1,p2\n" + "".join(f"{v},3.5,3.0\n" for v in (0.01, 0.1, 0.2, 0.3, 0.5)),
        "twice": "v,F,v\n0.1,20,0.1\n",
        "gauge": "process,u,p,q\n" + "".join(f"fill1,10,{p},0.01\n" for p in (-5e4, 1e5, 2e5, 3e5)),
        "grams": "process,u,p,q\n" + "".join(f"fill1,10,{p},60\n" for p in (2e5, 3e5, 4e5, 5e5)),
        "run_back": "t,u,y,p1,p2\n" + "".join(f"{t},0,0.5,5e5,5e5\n" for t in (0, 0.001, 0.002,
                                                                              0.002, 0.003)),
        "run_mm": "t,u,y,p1,p2\n" + "".join(f"{i / 1000},0,500,5e5,5e5\n" for i in range(25)),
        "run_bar": "t,u,y,p1,p2\n" + "".join(f"{i / 1000},0,0.5,5.1,5.1\n" for i in range(25)),
        "voltage_late": "t,u\n0.5,0\n1.0,1\n",
        "run_ms": "t,u,y,p1,p2\n" + "".join(f"{i},0,0.5,5e5,5e5\n" for i in range(25)),
        "run_gauge": "t,u,y,p1,p2\n" + "".join(f"{i / 1000},0,0.5,{4e5 - 1.5e4 * i},4e5\n"
                                               for i in range(25)),
        "voltage_mv": "t,u\n0,0\n0.001,5000\n0.002,0\n",
    }
    return _written(folder, texts, ".csv")


def _written(folder, texts, suffix):
    """Each text as ``folder/NAME+suffix`` (rewritten only when it changed): name -> path."""
    paths = {}
    for name, text in texts.items():
        path = folder / f"{name}{suffix}"
        if not path.exists() or path.read_text() != text:
            folder.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
        paths[name] = str(path)
    return paths


BAD_DATA = _identify_files()


def _spec_files():
    """Small Monte Carlo specs, good and bad, written once under tests/data/montecarlo/."""
    folder = Path(__file__).parent / "data" / "montecarlo"
    head = '[scenario]\ncontroller = "fl-df"\nt_final = 0.2\n'
    texts = {
        "good": head + '[plant.M]\ndistribution = "normal"\nmean = 3.66\nstd = 0.3\n',
        "unknown": head + '[plant.weight]\ndistribution = "normal"\nmean = 3.66\nstd = 0.3\n',
        "negative": head + '[plant.M]\ndistribution = "normal"\nmean = 3.66\nstd = 2.0\n',
        "no_controller": '[scenario]\nt_final = 1.0\n',
    }
    return _written(folder, texts, ".toml")


SPECS = _spec_files()

PYTHON_CASES = [
    ("stroke given in mm", _bench_with("cylinder", L=300.0), ValueError, "cylinder.L = 300 m: outside the plausible 0.005-5 m; did you mean 300 mm (0.3 m)?"),
    ("supply given as gauge", _bench_with("supply", ps=6e5), ValueError, "did you mean 6 bar gauge (701325 Pa)?"),
    ("ISO conductance in l/(s bar)", _iso_bench(C=2.75), ValueError, "did you mean 2.75 l/(s bar)"),
    ("temperature in degrees Celsius", _bench_with("cylinder", T=20.0), ValueError, "did you mean 20 degC (293.15 K)?"),
    ("a unit of the wrong dimension in a bench file", _toml(lambda t: t.replace("L = 1.0", 'L = "3 kg"')), ValueError, "cylinder.L = '3 kg': kg is [mass], expected m ([length])"),
    ("a pressure with a unit but not absolute or gauge", _toml(lambda t: t.replace("ps = 700000.0", 'ps = "7 bar"')), ValueError, "supply.ps = '7 bar': say whether the pressure is absolute or gauge"),
    ("an S-curve without a speed", _scurve(0.3, 0.7, 0.0, 2.0, 20.0), ValueError, "vmax = 0.0: must be positive and finite"),
    ("negative piston area", _replace("cylinder", A1=-4.19e-4), ValueError, "Cylinder.A1 = -0.000419: must be positive"),
    ("zero dead volume V10", _replace("cylinder", V10=0.0), ValueError, "Cylinder.V10 = 0.0: must be positive"),
    ("NaN mass", _replace("cylinder", M=math.nan), ValueError, "Cylinder.M = nan: must be finite"),
    ("infinite stroke", _replace("cylinder", L=math.inf), ValueError, "Cylinder.L = inf: must be finite"),
    ("ratio of specific heats <= 1", _replace("cylinder", r=1.0), ValueError, "Cylinder.r = 1.0: must be greater than 1"),
    ("temperature given as text", _replace("cylinder", T="293"), ValueError, "must be a real number"),
    ("supply not above atmosphere", _replace("supply", ps=1.0e5), ValueError, "Supply.ps = 100000.0: must be greater than patm"),
    ("equilibrium pressure above supply", _replace("supply", p0=8e5), ValueError, "Supply.p0 = 800000.0: must lie in [patm, ps]"),
    ("static friction below Coulomb", _replace("friction", F_S=10.0), ValueError, "Friction.F_S = 10.0: must be >= F_C"),
    ("infinite bristle stiffness", _replace("friction", sigma0=math.inf), ValueError, "Friction.sigma0 = inf: must be finite"),
    ("negative bristle damping", _replace("friction", sigma1=-1.0), ValueError, "Friction.sigma1 = -1.0: must be >= 0"),
    ("zero voltage range", _replace("valve", u_max=0.0), ValueError, "ServoValve.u_max = 0.0: must be positive"),
    ("valve cubic with 2 coefficients", _replace("valve", fp_fill1=(1.0, 2.0)), ValueError, "ServoValve.fp_fill1 = (1.0, 2.0): must be 4 finite coefficients"),
    ("negative filter cut-off", _replace("filters", wc_velocity=-60.0), ValueError, "Filters.wc_velocity = -60.0: must be positive"),
    ("unknown controller", _scenario(controller="lqr"), ValueError, "controller = 'lqr': must be one of " + ", ".join(_controllers())),
    ("zero duration", _scenario(t_final=0.0), ValueError, "t_final = 0.0: must be positive and finite"),
    ("unknown PVA gain set", _scenario(pva_gains="mine"), ValueError, "pva_gains = 'mine': must be one of rule, paper"),
    ("unknown friction model", _scenario(friction="coulomb"), ValueError, "friction = 'coulomb'"),
    ("unknown engine", _simulate(engine="rk45"), ValueError, "engine = 'rk45': must be one of fast, iosys"),
    ("zero step", _simulate(dt=0.0), ValueError, "dt = 0.0: must be positive and finite"),
    ("step longer than the run", _simulate(dt=2.0), ValueError, "dt = 2.0: must not exceed t_final = 1.0"),
    ("decimation of 0", _simulate(decimate=0), ValueError, "decimate = 0: must be an integer >= 1"),
    ("unknown solver", _simulate(engine="iosys", method="Euler"), ValueError, "method = 'Euler': must be one of"),
    ("zero relative tolerance", _simulate(engine="iosys", rtol=0.0), ValueError, "rtol = 0.0: must lie in (0, 1)"),
    ("gains of the wrong length", _simulate(gains=(1.0, 2.0)), ValueError, "pva takes 3 finite numbers (k_pos, k_vel, k_acc)"),
    ("sine leaving the stroke", _with_reference(_sine(centre=0.5, amplitude=0.6, omega=2.0)), ValueError, "leaves the stroke (0, 1) m"),
    ("sine faster than the valve", _with_reference(_sine(centre=0.5, amplitude=0.45, omega=50.0)), ValueError, "peak speed 22.5 m/s exceeds the 17.89 m/s the valve can feed"),
    ("negative sine amplitude", _sine(centre=0.5, amplitude=-0.1, omega=2.0), ValueError, "SineReference.amplitude = -0.1"),
    ("trajectory with repeated time", _sampled([0, 1, 2, 2, 3, 4], [0.5] * 6), ValueError, "t must be strictly increasing: t[2] = 2.0, t[3] = 2.0"),
    ("trajectory with a missing time", _sampled([0, 1, 2, 3, np.nan, 5], [0.5] * 6), ValueError, "t has missing or non-finite samples"),
    ("trajectory with a missing position", _sampled([0, 1, 2, 3, 4, 5], [0.5, 0.5, np.nan, 0.5, 0.5, 0.5]), ValueError, "y has missing or non-finite samples"),
    ("trajectory with 3 samples", _sampled([0, 1, 2], [0.5] * 3), ValueError, "a quintic spline needs at least 6"),
    ("bench file without a key", _toml(lambda t: "\n".join(l for l in t.splitlines() if not l.startswith("kv ="))), ValueError, "bench.toml: missing key friction.kv"),
    ("bench file with an unknown key", _toml(lambda t: t.replace("M = 3.66", "M = 3.66\nmass = 2.0")), ValueError, "unknown key cylinder.mass"),
    ("bench file with text for a number", _toml(lambda t: t.replace("L = 1.0", 'L = "1.0"')), ValueError, "cylinder.L = '1.0': must be a number"),
    ("malformed bench file", _toml(lambda t: t.replace("L = 1.0", "L = [1.0")), ValueError, "bench.toml: malformed TOML"),
    ("bench file without a section", _toml(lambda t: t.split("[filters]")[0]), ValueError, "missing section [filters]"),
    ("overshoot of 150 %", _fl(overshoot=1.5), ValueError, "overshoot = 1.5: must lie in (0, 1)"),
    ("negative settling time", _fl(settling_time=-1.0), ValueError, "settling_time = -1.0: must be positive"),
    ("operating point outside the stroke", _op(1.2), ValueError, "y = 1.2: operating position must lie inside the stroke"),
    ("negative Gamma for Eq. 31", _call(_gamma), ValueError, "gamma = -1.0: must be finite and >= 0"),
    ("valve fit without a curve", _call(_fit_missing), ValueError, "opening_curves: missing ['fill2']"),
    ("controller with 2 gains", _call(_controller_gains), ValueError, "pva takes 3 finite numbers"),
    ("valve with a dead zone", _valve_opening((-0.02, 1.02, 0.0, 0.0)), ValueError, "ServoValve.fu_fill1 = (-0.02, 1.02, 0.0, 0.0): the opening cubic is negative near u = 0 (a dead zone or overlap)"),
    ("valve with no gain at u = 0", _valve_opening((0.0, 0.0, 1.0, 0.0)), ValueError, "the opening cubic is without slope at u = 0 (zero flow gain)"),
    ("sparse samples the spline swings through", _call(_oscillating_spline), ValueError, "but the quintic spline through these 7 samples swings to"),
    ("rod-side area above the cap side's", _replace("cylinder", A2=5e-4), ValueError, "Cylinder.A2 = 0.0005: must not exceed A1 = 0.000419"),
    ("zero rod-side area", _replace("cylinder", A2=0.0), ValueError, "Cylinder.A2 = 0.0: must be positive"),
    ("negative sonic conductance", _iso(C=-1e-8), ValueError, "ISO6358Valve.C = -1e-08: must be positive"),
    ("negative leakage conductance", _iso(C_leak=-1e-10), ValueError, "ISO6358Valve.C_leak = -1e-10: must be >= 0"),
    ("critical ratio of 1", _iso(b=1.0), ValueError, "ISO6358Valve.b = 1.0: must lie in (0, 1)"),
    ("dead zone beyond the voltage range", _iso(u_dead=12.0), ValueError, "ISO6358Valve.u_dead = 12.0: must be below u_max = 10.0"),
    ("spool damping without a bandwidth", _replace("valve", damping=0.7), ValueError, "ServoValve.damping = 0.7: needs bandwidth_hz"),
    ("incline beyond vertical", _with_load(incline_deg=120.0), ValueError, "Load.incline_deg = 120.0: must lie in [-90, 90] degrees"),
    ("load the cylinder cannot push", _with_load(F_ext=-300.0), ValueError, "Load.F_ext = -300.0: the cylinder cannot hold this load: it needs 300 N pushing at rest, and at full supply pressure it pushes at most 250.845 N (A1 (ps - patm))"),
    ("load the cylinder cannot pull", _with_load(F_ext=300.0), ValueError, "it pulls at most 250.845 N (A2 (ps - patm))"),
    ("unknown valve law", _toml(lambda t: t.replace('law = "polynomial"', 'law = "bernoulli"')), ValueError, "bench.toml: valve.law = 'bernoulli': must be one of polynomial, iso6358"),
    ("a key of another valve law", _toml(lambda t: t.replace("u_max = 10.0", "u_max = 10.0\nC = 2.75e-8")), ValueError, "unknown key valve.C for law 'polynomial': it belongs to law 'iso6358' (set valve.law = 'iso6358' to use it)"),
    ("both A and A1 in a bench file", _toml(lambda t: t.replace("A1 = 0.000419", "A = 0.000419\nA1 = 0.000419")), ValueError, "cylinder.A and cylinder.A1 both given"),
    ("valve law given as a list", _toml(lambda t: t.replace('law = "polynomial"', 'law = ["iso6358"]')), ValueError, "bench.toml: valve.law = ['iso6358']: must be one of polynomial, iso6358"),
    ("load a leaking valve cannot hold", _call(_leaky_overload), ValueError, "Load.incline_deg = 90.0: the leaking valve cannot hold this load: it needs A1 p1 - A2 p2 = "),
    ("load profile with repeated time", _call(_repeated_load), ValueError, "t must be strictly increasing: t[1] = 1.0, t[2] = 1.0"),
    ("p0 with a leaking valve", _call(_leaking_with_p0), ValueError, "Supply.p0 = 516090.1614549524: must be left out: the valve leaks"),
    ("sample time not a multiple of dt", _sampled_run(sample_time=2.5e-4), ValueError, "sample_time = 0.00025: must be a multiple of dt = 0.0001 s (nearest: 0.0002 or 0.0003 s)"),
    ("zero sample time", _scenario(sample_time=0.0), ValueError, "sample_time = 0.0: must be positive and finite [s]"),
    ("delay longer than a sample", _scenario(sample_time=1e-3, delay=2e-3), ValueError, "delay = 0.002: must not exceed one sample, sample_time = 0.001 s"),
    ("delay without a sample time", _scenario(delay=1e-3), ValueError, "delay = 0.001: a computation delay needs a sampled controller"),
    ("delay not a multiple of dt", _sampled_run(sample_time=1e-3, delay=1.5e-4), ValueError, "delay = 0.00015: must be a multiple of dt = 0.0001 s"),
    ("negative pressure noise", _replace("sensors", noise_p1=-1.0), ValueError, "Sensors.noise_p1 = -1.0: must be >= 0"),
    ("negative encoder resolution", _replace("sensors", quantization=-1e-6), ValueError, "Sensors.quantization = -1e-06: must be >= 0"),
    ("unknown estimator", _scenario(estimator="luenberger"), ValueError, "estimator = 'luenberger': must be one of ideal, filters, differences, kalman, high-gain, levant"),
    ("sampled estimator without a sample time", _scenario(estimator="kalman"), ValueError, "estimator = 'kalman': it runs at the controller's samples: give a sample time"),
    ("Kalman filter with a noiseless encoder", _sampled_run(sample_time=1e-3, estimator="kalman"), ValueError, "estimator = 'kalman': the position reading has no noise"),
    ("filters and an estimator that disagree", _scenario(filters=True, estimator="kalman", sample_time=1e-3), ValueError, "filters = True and estimator = 'kalman': give one"),
    ("a mismatch the plant cannot have", _mismatch("ps=-0.5"), ValueError, "mismatch ps=-0.5: the plant would have Supply.p0 = 516090.1614549524: must lie in [patm, ps]"),
    ("sample time longer than the run", _sampled_run(sample_time=0.02), ValueError, "sample_time = 0.02: exceeds t_final = 0.01 s"),
    ("negative noise seed", _scenario(noise_seed=-1), ValueError, "noise_seed = -1: must be an integer >= 0"),
    ("mismatch without a sign", _mismatch("mass=0.2"), ValueError, "mismatch item 'mass=0.2': must be NAME=+R, NAME=-R"),
    ("mismatch of an unknown field", _mismatch("weight=+0.2"), ValueError, "mismatch field 'weight': not a numeric field of this bench; use mass, friction, valve or a field name"),
    ("mismatch that makes a field negative", _mismatch("mass=-1.5"), ValueError, "mismatch item 'mass=-1.5': the field would not stay positive"),
    ("mismatch of a field the valve law lacks", _mismatch("C=x2"), ValueError, "mismatch field 'C': not a numeric field of this bench"),
    ("mismatch of one name twice", _mismatch("mass=+0.2,mass=+0.3"), ValueError, "mismatch item 'mass=+0.3': mass is changed twice; give one change per name"),
]

#: (what is wrong, argv after "pneumatic-ctrl", expected exit status, fragment of stderr)
CLI_CASES = [
    ("an S-curve with no speed", ["simulate", "--controller", "fl-df", "--scurve", "0.3,0.7,0,2,20"], 2, "--scurve 0.3,0.7,0,2,20: SCurveReference.from_limits vmax = 0.0: must be positive and finite"),
    ("an S-curve of four numbers", ["simulate", "--controller", "fl-df", "--scurve", "0.3,0.7,2,20"], 2, "--scurve '0.3,0.7,2,20': must be 5 comma-separated numbers"),
    ("metrics from before the start", ["simulate", "--controller", "pva", "--metrics-from", "-1"], 2, "--metrics-from -1"),
    ("metrics from the run's end", ["simulate", "--controller", "pva", "--metrics-from", "1", "--t-final", "1"], 2, "--metrics-from 1: not before the run's end (--t-final 1)"),
    ("a settling band of zero", ["simulate", "--controller", "pva", "--settle-band", "0"], 2, "--settle-band 0"),
    ("an encoder step in m", ["simulate", "--controller", "fl-df", "--sample-time", "1e-3", "--quantization", "2"], 2, "--quantization 2: sensors.quantization = 2 m: outside the plausible"),
    ("a sample time in s meant as ms", ["simulate", "--controller", "fl-df", "--sample-time", "1"], 2, "did you mean 1 ms (0.001 s)?"),
    ("a duration in ms", ["simulate", "--controller", "pva", "--t-final", "10000"], 2, "did you mean 10000 ms (10 s)?"),
    ("an existing output without --force", ["simulate", "--controller", "pva", "--out", SEMICOLON_CSV], 2, "exists; choose another name or give --force to replace it"),
    ("a sweep over a point the bench refuses", ["sweep", "--spec", SPECS["good"], "--grid", "M=-1:2:3", "--out", "/tmp/pneumatic-ctrl-mc"], 2, "M = -1 is a point the bench refuses (Cylinder.M = -1.0: must be positive)"),
    ("a sweep whose axes meet where the bench refuses", ["sweep", "--spec", SPECS["good"], "--grid", "F_C=20:40:3,F_S=30:80:2", "--out", "/tmp/pneumatic-ctrl-mc"], 2, "F_C = 40, F_S = 30 is a point the bench refuses"),
    ("a steady-velocity test longer than the stroke", ["experiment", "steady-velocity", "--speeds", "1", "--out", "/tmp/pneumatic-ctrl-x.csv"], 2, "1 m/s: its test travels 1.5 m"),
    ("an open-loop run of 30 years", ["experiment", "open-loop", "--duration", "1e9", "--out", "/tmp/pneumatic-ctrl-x.csv"], 2, "--duration 1e+09: 1e+12 logged samples"),
    ("a valve test of a billion points", ["experiment", "valve", "--points", "1000000000", "--out", "/tmp/pneumatic-ctrl-x.csv"], 2, "--points 1000000000: 8 flow tests a point"),
    ("a speed that is not a number", ["experiment", "steady-velocity", "--speeds", "0.1,abc", "--out", "/tmp/pneumatic-ctrl-x.csv"], 2, "--speeds 0.1,abc: 'abc' is not a number"),
    ("a plateau of no length", ["experiment", "steady-velocity", "--plateau", "0", "--out", "/tmp/pneumatic-ctrl-x.csv"], 2, "--plateau 0.0: must be positive and finite"),
    ("a negative voltage delay", ["identify", "model", "--free", "M", "--delay", "-0.001", "--data", BAD_DATA["run_ms"]], 2, "--delay -0.001: must be >= 0 seconds"),
    ("no delays to try", ["identify", "model", "--free", "M", "--estimate-delay", "0", "--data", BAD_DATA["run_ms"]], 2, "--estimate-delay 0: the most samples to try, from 1 to 100"),
    ("a controller for the engine benchmark", ["bench", "--controller", "smc"], 2, "--controller smc: only with --export"),
    ("an unknown estimator for the export benchmark", ["bench", "--export", "--estimator", "nope"], 2, "--estimator nope: not a registered estimator"),
    ("missing bench file", ["design", "--config", "no-such-bench.toml"], 2, "no-such-bench.toml: no such file"),
    ("unknown command", ["simulat"], 2, "invalid choice: 'simulat'"),
    ("unknown controller", ["simulate", "--controller", "pid", "--filters", "on"], 2, "invalid choice: 'pid'"),
    ("zero step", ["simulate", "--controller", "pva", "--filters", "on", "--dt", "0"], 2, "dt = 0.0: must be positive"),
    ("step longer than the run", ["simulate", "--controller", "pva", "--filters", "on", "--t-final", "0.1", "--dt", "0.5"], 2, "must not exceed t_final"),
    ("output of unknown type", ["simulate", "--controller", "pva", "--filters", "on", "--out", "run.txt"], 2, "must end in .csv or .npz"),
    ("missing trajectory file", ["simulate", "--controller", "pva", "--filters", "on", "--reference", "no-such.csv"], 2, "no-such.csv: no such file"),
    ("negative Gamma", ["design", "--gamma", "-1"], 2, "gamma = -1.0: must be finite and >= 0"),
    ("no repetitions", ["bench", "--repeat", "0"], 2, "--repeat 0: must be at least 1"),
    ("unknown solver", ["simulate", "--controller", "pva", "--filters", "on", "--engine", "iosys", "--method", "Euler"], 2, "method = 'Euler'"),
    ("output into a missing folder", ["simulate", "--controller", "pva", "--out", "/nonexistent/dir/run.csv"], 2, "--out '/nonexistent/dir/run.csv': the folder '/nonexistent/dir' does not exist"),
    ("reproduction into a file", ["reproduce", "--out", "/proc/version"], 2, "--out '/proc/version': exists and is not a folder"),
    ("reproduction where no folder can be made", ["reproduce", "--out", "/proc/x"], 2, "--out '/proc/x': cannot create the folder"),
    ("a sine given with 2 numbers", ["simulate", "--controller", "pva", "--sine", "0.5,0.1"], 2, "--sine '0.5,0.1': must be 3 comma-separated numbers"),
    ("a move leaving the stroke", ["simulate", "--controller", "pva", "--move", "0.5,1.2,1"], 2, "MoveReference: the reference spans [0.5, 1.2] m, which leaves the stroke (0, 1) m"),
    ("initial position outside the stroke", ["simulate", "--controller", "pva", "--y0", "1.5"], 2, "--y0 1.5: must lie inside the stroke (0, 1) m"),
    ("plot of unknown type", ["simulate", "--controller", "pva", "--plot", "run.jpg"], 2, "--plot 'run.jpg': must end in .png or .pdf or .svg"),
    ("output into a folder that cannot be written", ["simulate", "--controller", "pva", "--out", "/proc/x.csv"], 2, "--out '/proc/x.csv': cannot write in '/proc'"),
    ("overshoot given in per cent", ["design", "--overshoot", "2"], 2, "Spec.overshoot = 2.0: must lie in (0, 1) (a fraction: 0.02 for 2 %)"),
    ("run too long to record", ["simulate", "--controller", "pva", "--t-final", "1e6"], 2, "GiB, above the 2 GiB a run may take: record every"),
    ("reference file with ';' between columns", ["simulate", "--controller", "pva", "--reference", SEMICOLON_CSV], 2, "rows of two comma-separated numbers t [s], y [m]; the first data line is '0;0.5'"),
    ("overshoot of zero", ["design", "--spec", "overshoot=0"], 2, "Spec.overshoot = 0.0: must lie in (0, 1)"),
    ("linearization outside the stroke", ["design", "--at", "1.5"], 2, "--at 1.5: the position must lie inside the stroke (0, 1) m"),
    ("missing load file", ["simulate", "--controller", "fl-df", "--load", "no-such-load.csv"], 2, "--load no-such-load.csv: no such file or unreadable"),
    ("load file with ';' between columns", ["simulate", "--controller", "fl-df", "--load", SEMICOLON_CSV], 2, "--load " + SEMICOLON_CSV + ": expected a header line, then rows of two comma-separated numbers t [s], F [N]"),
    ("feed-forward without a load", ["simulate", "--controller", "fl-df", "--load-feedforward"], 2, "--load-feedforward: there is no --load profile to tell the controller of"),
    ("printed gains for the scheduled PVA", ["simulate", "--controller", "pva-scheduled", "--pva-gains", "paper"], 2, "--pva-gains paper: the printed gains are for --controller pva"),
    ("load file with three columns", ["simulate", "--controller", "fl-df", "--load", THREE_COLUMN_CSV], 2, "expected a header line, then rows of two comma-separated numbers t [s], F [N]"),
    ("scheduled gains for an FL controller", ["simulate", "--controller", "fl-df", "--pva-gains", "scheduled"], 2, "--pva-gains scheduled: only for --controller pva, not 'fl-df'"),
    ("SMC design field for PVA", ["simulate", "--controller", "pva", "--spec", "mass_uncertainty=0.2"], 2, "design field mass_uncertainty: pva has no such field"),
    ("unknown design field", ["design", "--spec", "foo=1"], 2, "design field foo: no controller has such a field"),
    ("a design field given twice", ["simulate", "--controller", "arc", "--spec", "adaptation_time=1", "--spec", "adaptation_time=5"], 2, "--spec 'adaptation_time=5': adaptation_time is given twice (first 1.0); give each field once"),
    ("sample time not a multiple of dt", ["simulate", "--controller", "fl-df", "--sample-time", "1.5e-4", "--t-final", "0.01"], 2, "--sample-time 0.00015: must be a multiple of dt = 0.0001 s (nearest: 0.0001 or 0.0002 s)"),
    ("negative sample time", ["simulate", "--controller", "fl-df", "--sample-time", "-1"], 2, "--sample-time -1.0: must be positive and finite [s]"),
    ("delay longer than a sample", ["simulate", "--controller", "fl-df", "--sample-time", "1e-3", "--delay", "2e-3"], 2, "--delay 0.002: must not exceed one sample"),
    ("negative pressure noise", ["simulate", "--controller", "fl-df", "--sample-time", "1e-3", "--noise-pressure", "-5"], 2, "--noise-pressure: Sensors.noise_p1 = -5.0: must be >= 0"),
    ("unknown estimator", ["simulate", "--controller", "fl-df", "--estimator", "luenberger"], 2, "invalid choice: 'luenberger'"),
    ("Kalman design without measurement noise", ["simulate", "--controller", "fl-df", "--sample-time", "1e-3", "--estimator", "kalman", "--t-final", "0.01"], 2, "--estimator 'kalman': the position reading has no noise"),
    ("filters and an estimator", ["simulate", "--controller", "fl-df", "--filters", "off", "--estimator", "kalman"], 2, "--filters off and --estimator kalman: give one"),
    ("unknown estimator setting", ["simulate", "--controller", "fl-df", "--sample-time", "1e-3", "--estimator", "levant", "--estimator-setting", "bandwidth=3"], 2, "--estimator-setting bandwidth: estimator 'levant' has the settings lipschitz"),
    ("bad mismatch", ["simulate", "--controller", "fl-df", "--mismatch", "mass"], 2, "--mismatch item 'mass': must be NAME=+R"),
    ("negative delay in exponent form", ["simulate", "--controller", "fl-df", "--sample-time", "1e-3", "--delay", "-1e-4"], 2, "--delay -0.0001: must be >= 0 and finite [s]"),
    ("encoder without a sample time", ["simulate", "--controller", "fl-df", "--quantization", "5e-6"], 2, "sensors.quantization = 5e-06: the sensors are read at the controller's samples"),
    ("study with a sample time not a multiple of dt", ["study", "estimators", "--out", "/tmp/pneumatic-ctrl-study-bad", "--sample-time", "1.05e-3"], 2, "--sample-time 0.00105: must be a multiple of dt = 0.0001 s"),
    ("friction data without an F column", ["identify", "friction", "--data", BAD_DATA["no_F"]], 2, "missing column F (header line 1: 'v,G'); expected v,F (or v,p1,p2[,a]"),
    ("friction data with a NaN row", ["identify", "friction", "--data", BAD_DATA["nan"]], 2, "line 3: F is not a finite number"),
    ("friction data in mm/s", ["identify", "friction", "--data", BAD_DATA["mm_per_s"]], 2, "speeds up to 500 m/s, above 10 m/s: are they in mm/s?"),
    ("fewer tests than parameters", ["identify", "friction", "--data", BAD_DATA["few"]], 2, "3 data points for 4 parameters (F_C, F_S, v_S, sigma2): at least 5 are needed"),
    ("one direction only for an asymmetric fit", ["identify", "friction", "--asymmetric", "--data", BAD_DATA["one_way"]], 2, "data from one direction only (positive speeds): --asymmetric needs tests in both"),
    ("pressure columns without a bench", ["identify", "friction", "--data", BAD_DATA["pressures"]], 2, "columns v,p1,p2 need the bench's areas and mass: give --config"),
    ("friction data with no Stribeck rise", ["identify", "friction", "--data", BAD_DATA["flat"]], 2, "the data show no Stribeck rise"),
    ("a test at rest", ["identify", "friction", "--data", BAD_DATA["rest"]], 2, "data row 2 has v = 0: a constant-velocity test moves"),
    ("an asymmetric fit written as a bench", ["identify", "friction", "--asymmetric", "--data", BAD_DATA["few"], "--out", "/tmp/pneumatic-ctrl-x.toml"], 2, "--out with --asymmetric: the bench's friction is one map"),
    ("flow data of an unknown process", ["identify", "valve", "--data", BAD_DATA["process"]], 2, "unknown process 'fill3'; expected one of fill1, exh1, fill2, exh2"),
    ("flow data without a q column", ["identify", "valve", "--data", BAD_DATA["no_F"]], 2, "missing columns process, u, p, q"),
    ("friction data with a unit not SI", ["identify", "friction", "--data", BAD_DATA["mm_unit"]], 2, "column v is in [mm/s]: give it in m/s"),
    ("friction force of the opposite sign", ["identify", "friction", "--data", BAD_DATA["opposite"]], 2, "in 5 of 5 tests F has the opposite sign of v"),
    ("friction pressures in bar", ["identify", "friction", "--config", "docs/examples/rig_bench.toml", "--data", BAD_DATA["bar"]], 2, "p1 up to 3.5 Pa: are the pressures in bar or kPa?"),
    ("a column named twice", ["identify", "friction", "--data", BAD_DATA["twice"]], 2, "column v appears twice in the header"),
    ("gauge pressures in flow data", ["identify", "valve", "--data", BAD_DATA["gauge"]], 2, "below patm = 101325 Pa: gauge pressures?"),
    ("flows in g/s", ["identify", "valve", "--data", BAD_DATA["grams"]], 2, "flows up to 60 kg/s: are they in g/s or l/min?"),
    ("flow meter error of 100 %", ["experiment", "valve", "--out", "/tmp/pneumatic-ctrl-x.csv", "--noise-flow", "1"], 2, "--noise-flow 1.0: must lie in [0, 1)"),
    ("experiment with negative noise", ["experiment", "steady-velocity", "--out", "/tmp/pneumatic-ctrl-x.csv", "--noise-pressure", "-1"], 2, "--noise-pressure -1.0: must be >= 0 and finite"),
    ("a logged run whose time goes back", ["identify", "model", "--free", "M", "--data", BAD_DATA["run_back"]], 2, "line 5: t = 0.002 does not increase (the row before has 0.002)"),
    ("a logged run in mm", ["identify", "model", "--free", "M", "--data", BAD_DATA["run_mm"]], 2, "y reaches 500: positions in m are expected (mm given?)"),
    ("a logged run in bar", ["identify", "model", "--free", "M", "--data", BAD_DATA["run_bar"]], 2, "p1 falls to 5.1: absolute pressures in Pa are expected"),
    ("a free value that is not the plant's", ["identify", "model", "--free", "wc_position", "--data", BAD_DATA["run_mm"]], 2, "--free 'wc_position': not a numeric field of this bench"),
    ("a logged run with t in ms", ["identify", "model", "--free", "M", "--data", BAD_DATA["run_ms"]], 2, "samples every 1 (the median step of t): seconds are expected"),
    ("a logged run in gauge pressures", ["identify", "model", "--free", "M", "--data", BAD_DATA["run_gauge"]], 2, "p1 falls to 4e+04 Pa, below the atmosphere (101325 Pa): absolute pressures are expected (gauge given?)"),
    ("a field freed twice, by an alias and its name", ["identify", "model", "--free", "mass,M", "--data", BAD_DATA["run_ms"]], 2, "--free: 'M' and 'mass' both set cylinder.M: free each field once"),
    ("a logged voltage in mV", ["simulate", "--voltage", BAD_DATA["voltage_mv"]], 2, "|u| reaches 5000 V, above the bench's u_max = 10 V (mV given?"),
    ("a negative segment", ["identify", "model", "--free", "M", "--segment", "-1", "--data", BAD_DATA["run_mm"]], 2, "--segment -1.0: must be >= 0 seconds"),
    ("a logged voltage that starts late", ["simulate", "--voltage", BAD_DATA["voltage_late"]], 2, "t must start at 0 (got t = 0.5 s first)"),
    ("an open-loop run with a reference", ["simulate", "--voltage", BAD_DATA["voltage_late"], "--move", "0.2,0.4,1"], 2, "--move with --voltage: an open-loop run has no controller"),
    ("simulate with neither a controller nor a voltage", ["simulate"], 2, "--controller is required (or --voltage FILE.csv for an open-loop run)"),
    ("a Monte Carlo of no runs", ["montecarlo", "--spec", SPECS["good"], "--runs", "0", "--out", "/tmp/pneumatic-ctrl-mc"], 2, "--runs 0: at least 1"),
    ("a spec that names no field of the bench", ["montecarlo", "--spec", SPECS["unknown"], "--runs", "2", "--out", "/tmp/pneumatic-ctrl-mc"], 2, "plant.weight: 'weight': not a numeric field of this bench"),
    ("a spec that can draw a negative mass", ["montecarlo", "--spec", SPECS["negative"], "--runs", "2", "--out", "/tmp/pneumatic-ctrl-mc"], 2, "can draw cylinder.M = -8.34 (at its 6-sigma or range end), which the bench refuses"),
    ("a spec without a controller", ["montecarlo", "--spec", SPECS["no_controller"], "--runs", "2", "--out", "/tmp/pneumatic-ctrl-mc"], 2, "[scenario] must name a controller"),
    ("a sweep with three axes", ["sweep", "--spec", SPECS["good"], "--grid", "M=3:4:2,F_C=20:30:2,F_S=40:50:2", "--out", "/tmp/pneumatic-ctrl-mc"], 2, "one or two axes"),
    ("no workers", ["montecarlo", "--spec", SPECS["good"], "--runs", "2", "--workers", "0", "--out", "/tmp/pneumatic-ctrl-mc"], 2, "--workers 0: at least 1"),
    ("a logged run of no length", ["experiment", "open-loop", "--out", "/tmp/pneumatic-ctrl-x.csv", "--duration", "0"], 2, "--duration 0.0: must be positive and finite"),
    ("study of an unknown controller", ["study", "estimators", "--out", "/tmp/pneumatic-ctrl-study-bad", "--controllers", "fl-df,pid"], 2, "--controllers 'pid': must be among"),
    ("exporting an estimator that reads the true signals", ["export", "controller", "--controller", "fl-df", "--estimator", "filters", "--sample-time", "1e-3", "--out", "/tmp/pneumatic-ctrl-export-bad"], 2, "--estimator 'filters': cannot be exported: it reads the true signals through the paper's analogue Butterworth filters"),
    ("exporting at a sample time off the substep", ["export", "controller", "--controller", "fl-df", "--estimator", "levant", "--sample-time", "1.5e-4", "--out", "/tmp/pneumatic-ctrl-export-bad"], 2, "--sample-time 0.00015: must be a multiple of --dt 0.0001 s"),
    ("exporting a Kalman filter the bench gives no noise", ["export", "controller", "--controller", "fl-df", "--estimator", "kalman", "--sample-time", "1e-3", "--out", "/tmp/pneumatic-ctrl-export-bad"], 2, "--estimator 'kalman': the position reading has no noise in the controller's bench"),
    ("exporting a negative sample time", ["export", "controller", "--controller", "pva", "--estimator", "levant", "--sample-time", "-1e-3", "--out", "/tmp/pneumatic-ctrl-export-bad"], 2, "--sample-time -0.001: must be positive and finite"),
    ("exporting into a folder that holds files", ["export", "controller", "--controller", "pva", "--estimator", "levant", "--sample-time", "1e-3", "--out", str(Path(__file__).parent / "data")], 2, "the folder exists and is not empty; choose another or give --force"),
    ("an FMU file name without .fmu", ["export", "plant", "--out", "/tmp/pneumatic-ctrl-plant.zip"], 2, "an FMU's file name ends in .fmu"),
]
