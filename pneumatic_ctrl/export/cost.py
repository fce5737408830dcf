"""What one step of an exported controller costs: time, operations, code size, M4F instructions.

:func:`step_cost` measures an export four ways, each repeatable on the same
inputs (a run of :func:`~pneumatic_ctrl.export.check.random_inputs`, seed 0):

* the time of a step on this machine: the export compiled with the system's
  compiler (:data:`~pneumatic_ctrl.export.toolchain.FP_FLAGS`) into a small
  timing program that runs the inputs through ``step`` several times and
  prints the nanoseconds per step of each pass (the median is kept);
* the operations the generated equations write (``+ - * /`` and the
  ``<math.h>`` calls), counted in the C: what the code contains, not how
  often a loop runs it;
* the size of the step's object for a Cortex-M4F (zig's clang), its code and
  its constants;
* where ``unicorn`` is installed, the instructions a Cortex-M4F executes for
  each step: the export linked for the M4F with zig's musl libm, loaded into
  unicorn's ARM emulator in Thumb mode with the FPU on, ``init`` and then
  ``step`` called on each input row with the hard-float ABI, every instruction
  counted by a code hook.
"""

from __future__ import annotations

import re
import struct
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from pneumatic_ctrl.export.files import find_compiler
from pneumatic_ctrl.export.precision import get_precision
from pneumatic_ctrl.export.toolchain import (FP_FLAGS, INSTALL, M4_TARGET, ToolMissing,
                                             cross_compile_m4, elf_sizes, zig_cc)

__all__ = ["step_cost", "count_operations", "time_steps", "emulated_instructions",
           "cost_inputs", "MATH_CALLS"]

#: The <math.h> functions counted as calls (double and float names).
MATH_CALLS = ("atan2", "atan", "exp", "sqrt", "log", "sin", "cos", "tanh", "tan", "floor",
              "ceil", "copysign", "fabs", "pow", "hypot")
_CALL = re.compile(r"\b(%s)f?\(" % "|".join(MATH_CALLS))
_BINARY = re.compile(r"(?<=[\w)\]]) ([-+*/]) (?=[\w(])")
_COMMENT = re.compile(r"/\*.*?\*/", re.S)


def count_operations(source: str) -> dict:
    """``{"+": n, "-": n, "*": n, "/": n, "calls": {name: n}, "total": n}`` in the
    equations of a generated controller (the part between its equations' banner and its
    calling convention), comments removed; unary minus counted as ``-``."""
    start = source.find("/* ---- the equations ---- */")
    end = source.find("/* ---- the calling convention")
    code = _COMMENT.sub("", source[start:end])
    ops = {op: 0 for op in "+-*/"}
    for m in _BINARY.finditer(code):
        ops[m.group(1)] += 1
    ops["-"] += len(re.findall(r"\(-(?=[\w(])", code))
    calls = {}
    for m in _CALL.finditer(code):
        calls[m.group(1)] = calls.get(m.group(1), 0) + 1
    return dict(ops, calls=calls, total=sum(ops.values()) + sum(calls.values()))


def cost_inputs(export, n: int = 1000):
    """``n`` rows ``(y, p1, p2, yd, vd, ad, jd)``: one continuous random run from the
    export's rest state (:func:`~pneumatic_ctrl.export.check.random_inputs`, seed 0)."""
    from pneumatic_ctrl.export.check import random_inputs
    from pneumatic_ctrl.plant.equilibrium import operating_point
    bench = export.design["bench"]
    return random_inputs(bench, n, export.sample_time,
                         operating_point(bench, export.design["y0"]), seed=0, run=n)


def _timing_main(export, inputs, passes: int) -> str:
    prec = get_precision(export.precision)
    real, name = prec.ctype, export.name
    rows = ",\n".join("    {" + ", ".join(prec.literal(float(v)) for v in row) + "}"
                      for row in inputs)
    return f"""/* times {name}_step: {passes} passes over {len(inputs)} input rows */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "{name}.h"

static const {real} ROWS[{len(inputs)}][7] = {{
{rows}
}};

int main(void) {{
    {name}_state s;
    volatile {real} sink = 0;
    int pass, k;
    for (pass = 0; pass < {passes}; pass++) {{
        struct timespec t0, t1;
        {name}_init(&s);
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (k = 0; k < {len(inputs)}; k++) {{
            const {real} *r = ROWS[k];
            sink = {name}_step(&s, r[0], r[1], r[2], r[3], r[4], r[5], r[6]);
        }}
        clock_gettime(CLOCK_MONOTONIC, &t1);
        printf("%.3f\\n", ((double)(t1.tv_sec - t0.tv_sec) * 1e9
                          + (double)(t1.tv_nsec - t0.tv_nsec)) / {len(inputs)}.0);
    }}
    (void)sink;
    return 0;
}}
"""


def time_steps(export, inputs, passes: int = 7, work=None) -> list:
    """Nanoseconds per step of each of ``passes`` passes over ``inputs`` on this machine
    (the system's compiler, :data:`FP_FLAGS`)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(work or tmp)
        export.write(out, force=True)
        (out / "timing_main.c").write_text(_timing_main(export, inputs, passes))
        exe = out / "timing"
        cmd = [find_compiler(), "-std=c99", *FP_FLAGS, str(out / "timing_main.c"),
               str(out / f"{export.name}.c"), "-o", str(exe), "-lm"]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed:\n{done.stderr}")
        text = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    return [float(x) for x in text.split()]


def _m4_program(export, out: Path) -> Path:
    """The export linked for the M4F (static, musl's libm), entered at its step."""
    export.write(out, force=True)
    elf = out / "m4.elf"
    cmd = [*zig_cc(), *M4_TARGET, "-std=c99", *FP_FLAGS, "-static",
           f"-Wl,-e,{export.name}_step", str(out / f"{export.name}.c"), "-o", str(elf), "-lm"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{done.stderr}")
    return elf


def emulated_instructions(export, inputs, work=None) -> list:
    """Instructions a Cortex-M4F executes for ``step`` on each row of ``inputs``
    (``init`` first); ToolMissing without zig, unicorn or pyelftools.

    Also checks each voltage against ``export``'s C compiled here: RuntimeError if the
    emulated one differs (the emulation would not be running the step).
    """
    try:
        import unicorn
        from unicorn import arm_const as arm
        from elftools.elf.elffile import ELFFile
    except ImportError:
        raise ToolMissing(f"emulating the M4F needs unicorn and pyelftools ({INSTALL})") \
            from None
    single = export.precision == "single"
    with tempfile.TemporaryDirectory() as tmp:
        elf_path = _m4_program(export, Path(work or tmp))
        with open(elf_path, "rb") as f:
            elf = ELFFile(f)
            loads = [(s["p_vaddr"], s.data(), s["p_memsz"]) for s in elf.iter_segments()
                     if s["p_type"] == "PT_LOAD"]
            symtab = elf.get_section_by_name(".symtab")
            entry = {k: symtab.get_symbol_by_name(f"{export.name}_{k}")[0]["st_value"]
                     for k in ("init", "step")}
    # Thumb-2 with VFPv4 on a core unicorn emulates with its coprocessor registers (an
    # A15): the M4F's instructions are a subset, so the count is the M4F's
    uc = unicorn.Uc(unicorn.UC_ARCH_ARM, unicorn.UC_MODE_THUMB)
    uc.ctl_set_cpu_model(arm.UC_CPU_ARM_CORTEX_A15)
    lo = min(a for a, _, _ in loads) & ~0xFFF
    hi = (max(a + m for a, _, m in loads) + 0xFFF) & ~0xFFF
    uc.mem_map(lo, hi - lo)
    for addr, data, _ in loads:
        uc.mem_write(addr, data)
    stack, state, ret = 0x80000000, 0x90000000, 0xA0000000
    uc.mem_map(stack - 0x100000, 0x100000)
    uc.mem_map(state, 0x1000)
    uc.mem_map(ret, 0x1000)
    uc.reg_write(arm.UC_ARM_REG_C1_C0_2, uc.reg_read(arm.UC_ARM_REG_C1_C0_2) | (0xF << 20))
    uc.reg_write(arm.UC_ARM_REG_FPEXC, 0x40000000)        # the FPU enabled
    count = [0]
    sizes = {}

    def block(uc_, address, size, data):
        # a block's instructions from its bytes: a Thumb instruction is 32-bit when its
        # first halfword starts 0b11101, 0b11110 or 0b11111, else 16-bit (counting per
        # block, not per instruction, keeps the hook's cost down)
        n = sizes.get((address, size))
        if n is None:
            code = bytes(uc_.mem_read(address, size))
            n, i = 0, 0
            while i < size:
                half = code[i] | code[i + 1] << 8
                i += 4 if half >> 11 in (0b11101, 0b11110, 0b11111) else 2
                n += 1
            sizes[(address, size)] = n
        count[0] += n
    uc.hook_add(unicorn.UC_HOOK_BLOCK, block)

    def call(fn, args):
        uc.reg_write(arm.UC_ARM_REG_SP, stack - 0x100)
        uc.reg_write(arm.UC_ARM_REG_LR, ret | 1)
        uc.reg_write(arm.UC_ARM_REG_R0, state)
        for i, v in enumerate(args):         # the hard-float ABI: s0.. or d0..
            if single:
                uc.reg_write(arm.UC_ARM_REG_S0 + i, struct.unpack("<I", struct.pack("<f", v))[0])
            else:
                uc.reg_write(arm.UC_ARM_REG_D0 + i, struct.unpack("<Q", struct.pack("<d", v))[0])
        count[0] = 0
        uc.emu_start(entry[fn] | 1, ret, count=50_000_000)
        if single:
            u = struct.unpack("<f", struct.pack("<I", uc.reg_read(arm.UC_ARM_REG_S0)
                                                & 0xFFFFFFFF))[0]
        else:
            u = struct.unpack("<d", struct.pack("<Q", uc.reg_read(arm.UC_ARM_REG_D0)))[0]
        return count[0], u

    call("init", [])
    counts, volts = [], []
    for row in inputs:
        n, u = call("step", [float(v) for v in row])
        counts.append(n)
        volts.append(u)
    _check_voltages(export, inputs, volts)
    return counts


def _check_voltages(export, inputs, volts):
    from pneumatic_ctrl.export.check import CController
    from pneumatic_ctrl.export.files import compile_shared
    with tempfile.TemporaryDirectory() as tmp:
        export.write(tmp, force=True)
        here = CController(compile_shared([Path(tmp) / f"{export.name}.c"],
                                          Path(tmp) / "step.so"), export)
        u_here = np.array([here.step(*row) for row in inputs])
    # the same C, another compiler and libm: the last bits may differ and the estimator
    # carries them on; a step that did not run would be off by volts
    gap = float(np.max(np.abs(np.asarray(volts) - u_here)))
    if not gap <= 1e-2 * float(export.design["bench"].valve.u_max):
        raise RuntimeError(f"the emulated M4F step gives voltages {gap:.3g} V away from the "
                           "same C compiled here: the emulation is not running the step")
    return gap


def step_cost(export, passes: int = 7, rows: int = 1000, emulated_rows: int = 100) -> dict:
    """The cost of one step of ``export`` (JSON-able; see the module's description).

    Parameters
    ----------
    export : ControllerExport
        What :func:`~pneumatic_ctrl.export.controller.export_controller` made.
    passes : int
        Timing passes over the inputs; the median is reported.
    rows : int
        Input rows timed (one continuous random run).
    emulated_rows : int
        The first rows also run on the emulated M4F.
    """
    inputs = cost_inputs(export, rows)
    ns = time_steps(export, inputs, passes)
    report = {"precision": export.precision, "ns_per_step": float(np.median(ns)),
              "ns_per_step_passes": ns, "rows": rows,
              "operations": count_operations(export.files[f"{export.name}.c"])}
    with tempfile.TemporaryDirectory() as tmp:
        try:
            export.write(tmp, force=True)
            obj = cross_compile_m4(Path(tmp) / f"{export.name}.c", Path(tmp) / "m4.o")
            report["m4_size_bytes"] = elf_sizes(obj)
        except ToolMissing as exc:
            report["m4_size_bytes"] = None
            report["m4_size_missing"] = str(exc)
    try:
        counts = emulated_instructions(export, inputs[:emulated_rows])
        report["m4_instructions"] = {"median": float(np.median(counts)), "max": int(max(counts)),
                                     "mean": float(np.mean(counts)), "steps": len(counts)}
    except ToolMissing as exc:
        report["m4_instructions"] = None
        report["m4_instructions_missing"] = str(exc)
    return report
