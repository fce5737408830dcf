"""The plant FMU as a host uses it: the instance name is the FMU's own copy, a step that is
not finite or positive is refused without harm, a step that is not a multiple of the RK4
step is honoured (``canHandleVariableCommunicationStepSize``), and every unit declares its
SI base units."""

import os
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

from pneumatic_ctrl import paper_bench

HAS_CC = shutil.which(os.environ.get("CC") or "cc") is not None

pytestmark = [pytest.mark.skipif(not HAS_CC, reason="no C compiler: cc (or $CC) is not on PATH")]


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    pytest.importorskip("fmpy", reason="export plant needs fmpy (the export extra)")
    from pneumatic_ctrl.export.fmu import export_plant
    folder = tmp_path_factory.mktemp("fmu")
    path = export_plant(paper_bench()).build(folder / "plant.fmu")
    unzipped = folder / "unzipped"
    with zipfile.ZipFile(path) as zf:
        zf.extractall(unzipped)
    return path, unzipped


# A host that frees and overwrites the name it passed to fmi2Instantiate, then makes the FMU
# log (a NaN communication step), then steps normally: the logger must see the FMU's copy.
HOST = r"""
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env; (void)category;
    printf("log %d [%s] %s\n", (int)status, name, message);
}

int main(int argc, char **argv) {
    void *lib = dlopen(argv[1], RTLD_NOW);
    fmi2InstantiateTYPE *inst;
    fmi2DoStepTYPE *step;
    fmi2GetRealTYPE *get;
    fmi2FreeInstanceTYPE *freeinst;
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference vr = 1;
    fmi2Real y0, y1, y2;
    char *name = malloc(32);
    fmi2Component c;
    int bad, good;
    if (!lib) { printf("dlopen: %s\n", dlerror()); return 1; }
    inst = (fmi2InstantiateTYPE *)dlsym(lib, "fmi2Instantiate");
    step = (fmi2DoStepTYPE *)dlsym(lib, "fmi2DoStep");
    get = (fmi2GetRealTYPE *)dlsym(lib, "fmi2GetReal");
    freeinst = (fmi2FreeInstanceTYPE *)dlsym(lib, "fmi2FreeInstance");
    strcpy(name, "the-hosts-plant");
    c = inst(name, fmi2CoSimulation, argv[2], "", &cb, fmi2False, fmi2False);
    memset(name, 'X', 31); name[31] = 0; free(name);
    get(c, &vr, 1, &y0);
    bad = step(c, 0.0, strtod("nan", NULL), fmi2True);
    get(c, &vr, 1, &y1);
    bad += step(c, 0.0, -1e-3, fmi2True) + step(c, 0.0, 1e300, fmi2True);
    good = step(c, 0.0, 1e-3, fmi2True);
    get(c, &vr, 1, &y2);
    printf("status %d %d\ny %.17g %.17g %.17g\n", bad, good, y0, y1, y2);
    freeinst(c);
    return 0;
}
"""


def test_the_instance_name_is_copied_and_bad_steps_are_refused_without_harm(plant, tmp_path):
    path, unzipped = plant
    from fmpy import platform, read_model_description
    guid = read_model_description(str(path)).guid
    (tmp_path / "host.c").write_text(HOST)
    cc = os.environ.get("CC") or "cc"
    subprocess.run([cc, "-std=c99", "-D_POSIX_C_SOURCE=200809L", "-Wall", "-Werror", "-g",
                    "-fsanitize=address", f"-I{unzipped / 'sources'}",
                    str(tmp_path / "host.c"), "-o", str(tmp_path / "host"), "-ldl"],
                   check=True)
    binary = next((unzipped / "binaries" / platform).iterdir())
    run = subprocess.run([str(tmp_path / "host"), str(binary), guid], capture_output=True,
                         text=True, env={**os.environ, "ASAN_OPTIONS": "detect_leaks=1"})
    assert run.returncode == 0, run.stderr
    logs = [line for line in run.stdout.splitlines() if line.startswith("log")]
    assert len(logs) == 3                                   # NaN, negative, too long
    assert all("[the-hosts-plant]" in line for line in logs)
    assert "communication step h = nan s" in logs[0]
    lines = dict(line.split(" ", 1) for line in run.stdout.splitlines()
                 if line.startswith(("status", "y ")))
    assert lines["status"].split() == ["9", "0"]           # three fmi2Error (3), then fmi2OK
    y0, y1, y2 = map(float, lines["y"].split())
    assert y1 == y0                                         # the refused step changed nothing
    assert np.isfinite(y2)


def test_a_step_that_is_not_a_multiple_ends_with_one_shorter_rk4_step(plant):
    path, _ = plant
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from pneumatic_ctrl.engines.open_loop import initial_plant_side, plant_step
    from pneumatic_ctrl.engines.plant_side import N_PLANT_SIDE, Y
    from pneumatic_ctrl.plant.cylinder import friction_model_code
    from pneumatic_ctrl.plant.equilibrium import operating_point
    from pneumatic_ctrl.plant.packed import pack
    bench = paper_bench()
    md = read_model_description(str(path))
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="plant")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    steps = [2.5e-4, 1e-3, 3.3e-4, 7e-5]                    # DT = 1e-4
    u = [0.6, -0.4, 0.9, 0.2]
    t, got = 0.0, []
    for h, uk in zip(steps, u):
        fmu.setReal([vr["u"]], [uk])
        fmu.doStep(t, h)
        t += h
        got.append(fmu.getReal([vr["y"]])[0])
    fmu.terminate()
    fmu.freeInstance()

    op = operating_point(bench, bench.cylinder.L / 2)
    x = initial_plant_side(bench, float(op.y), u0=float(op.u))
    c, fm = pack(bench), friction_model_code("continuous")
    scratch = [np.zeros(N_PLANT_SIDE) for _ in range(5)]
    want = []
    for h, uk in zip(steps, u):
        n = int(np.floor(h / 1e-4 + 0.5))
        if abs(n * 1e-4 - h) > 1e-9 * h:
            n = int(np.floor(h / 1e-4))
        for _ in range(n):
            plant_step(x, uk, 1e-4, c, fm, *scratch)
        rest = h - n * 1e-4
        if abs(n * 1e-4 - h) > 1e-9 * h:
            plant_step(x, uk, rest, c, fm, *scratch)
        want.append(x[Y])
    # the C is the Python translated: measured equal to the bit; asserted at the C gap
    assert np.allclose(got, want, rtol=1e-12, atol=0.0)
    assert got[-1] != got[0]


def test_every_unit_declares_its_si_base_units(plant):
    path, _ = plant
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(path)) == []
    with zipfile.ZipFile(path) as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    units = {u.get("name"): u.find("BaseUnit").attrib for u in root.iter("Unit")}
    assert units["Pa"] == {"kg": "1", "m": "-1", "s": "-2"}
    assert units["V"] == {"kg": "1", "m": "2", "s": "-3", "A": "-1"}
    used = {r.get("unit") for r in root.iter("Real")}
    assert used <= set(units)
