"""The numbers of deploy.rst: the sampling rule on the paper's design, the C against Python."""

from _ext.common import sci, substitute

#: Random inputs the build compares the generated C on (the tests use 10^4 to 10^5).
INPUTS = 10_000


def _sampling_rule():
    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.control.controllers import get_controller
    from pneumatic_ctrl.control.design import MAX_POLE_TS

    bench = paper_bench()
    ctrl = get_controller("fl-df")
    spec = ctrl.spec_type()
    gains = ctrl.design_gains(bench, spec, "rule", None)
    fastest = max(abs(p) for p in ctrl.linear_poles(bench, spec, gains))
    substitute("max_pole_ts", f"{MAX_POLE_TS:g}")
    substitute("max_pole_samples", f"{2 * 3.141592653589793 / MAX_POLE_TS:.2g}")
    substitute("fl_fastest_pole", f"{fastest:.2g} rad/s")
    substitute("fl_max_sample_time", f"{1e3 * MAX_POLE_TS / fastest:.2g} ms")


def _c_against_python():
    """FL-DF with ``differences``, exported, compiled, and compared on random inputs."""
    import dataclasses
    import platform
    import subprocess
    import tempfile
    from pathlib import Path

    import numpy as np

    from pneumatic_ctrl import paper_bench
    from pneumatic_ctrl.export.check import (CController, PythonController, compare_controllers,
                                             random_inputs)
    from pneumatic_ctrl.export.controller import export_controller
    from pneumatic_ctrl.export.files import C_FLAGS, CompilerMissing, compile_shared, find_compiler
    from pneumatic_ctrl.plant.equilibrium import operating_point

    try:
        cc = find_compiler()
    except CompilerMissing:
        substitute("export_measured", "not measured: the machine that built these pages has no "
                   "C compiler")
        return
    version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout
    b = paper_bench()
    # the tests' bench: a 5 um encoder and 1 kPa pressure sensors
    bench = b.replace(sensors=dataclasses.replace(b.sensors, quantization=5e-6, noise_p1=1e3,
                                                  noise_p2=1e3))
    ex = export_controller(bench, "fl-df", "differences", 1e-3)
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        ex.write(folder, force=True)
        lib = compile_shared([folder / f"{ex.name}.c"], folder / f"{ex.name}.so")
        design = ex.design["bench"]
        inputs = random_inputs(design, INPUTS, 1e-3, operating_point(design, ex.design["y0"]))
        u_c, u_py = compare_controllers(CController(lib, ex), PythonController(ex), inputs)
    if not np.all(np.isfinite(u_py)):
        raise RuntimeError("deploy.rst: the Python controller gave non-finite voltages")
    gap = float(np.max(np.abs(u_c - u_py))) / bench.valve.u_max
    same = int(np.count_nonzero(u_c == u_py))
    result = ("the C and the Python voltages are identical to the bit" if same == u_c.size
              else f"{same} of the voltages are identical to the bit, and the largest "
                   f"difference is {sci(gap)} u_max")
    substitute("export_measured",
               f"FL-DF with ``differences`` at 1 ms, on {sci(INPUTS, 1)} random inputs from "
               f"the tests' generator: {result} (``{version.splitlines()[0]}``, "
               f"{platform.machine()}, ``{' '.join(C_FLAGS)}``)")


def deploy_numbers():
    """Register the substitutions of deploy.rst."""
    _sampling_rule()
    _c_against_python()
