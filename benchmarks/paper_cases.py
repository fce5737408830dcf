"""The paper's six cases timed side by side against another revision of this repository.

Run from a checkout (the project installed, e.g. ``pip install -e .``)::

    python benchmarks/paper_cases.py --baseline c260784 --rounds 7
    python benchmarks/paper_cases.py --baseline c260784 --sampled   # the sampled engine

``--sampled`` times the sampled engine instead: the paper's sine on the paper's bench
with the controller sampled every 1 ms, a 5 um encoder and 1 kPa of pressure noise, for
:data:`SAMPLED_CASES` (controller and estimator).

The baseline is checked out into a temporary git worktree. Each round runs, in fresh
processes and alternately (baseline, current, baseline, ...), every case once after a
warm-up run that compiles or loads the compiled engine; the integration time
``sim_wall_s`` of each run is collected. Alternating spreads a burst of load on a shared
machine over both. Printed: the median per case and the ratio current / baseline.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CASES = [(c, f) for c in ("pva", "fl-pd", "fl-df") for f in (True, False)]
#: The sampled engine's cases: (controller, estimator), sampled at 1 ms, without filters.
SAMPLED_CASES = [("fl-df", "differences"), ("fl-df", "kalman"), ("arc", "levant"),
                 ("fl-dob", "kalman")]

_RUN = """
import json, sys
import pneumatic_ctrl
from pneumatic_ctrl import paper_bench
import importlib, pathlib
def _first(names, attr):
    # the module holding attr in this revision's layout (the package was reorganised); a
    # module is looked for in this revision's files only (an editable install of another
    # checkout would otherwise supply the modules this one lacks)
    root = pathlib.Path(pneumatic_ctrl.__file__).parent
    for name in names:
        if (root.joinpath(*name.split(".")[1:]).with_suffix(".py")).exists():
            module = importlib.import_module(name)
            if hasattr(module, attr):
                return getattr(module, attr)
    raise ImportError(f"{attr} in none of {names}")
Scenario = _first(["pneumatic_ctrl.loop.scenario", "pneumatic_ctrl.loop.closed_loop",
                   "pneumatic_ctrl.closed_loop"], "Scenario")
simulate = _first(["pneumatic_ctrl.engines.simulate", "pneumatic_ctrl.simulate"], "simulate")
bench = paper_bench()
import dataclasses
# the sampled cases read a 5 um encoder and pressures with 1 kPa of noise (the Kalman
# filter needs a noisy position to be designed)
sensed = bench.replace(sensors=dataclasses.replace(bench.sensors, quantization=5e-6,
                                                   noise_p1=1e3, noise_p2=1e3))
out = {}
for c, f in %r:
    if isinstance(f, bool):
        label, kw = f"{c},{'on' if f else 'off'}", dict(controller=c, filters=f)
    else:                        # a sampled case: f is the estimator
        label, kw = f"{c}/{f}", dict(controller=c, filters=False, estimator=f,
                                     sample_time=1e-3)
    b = bench if isinstance(f, bool) else sensed
    sc = Scenario(t_final=10.0, **kw)
    simulate(b, Scenario(t_final=0.01, **kw))   # compile or load
    run = simulate(b, sc)
    out[label] = [run.sim_wall_s, run.rms_error_mm()]
print(json.dumps({"package": pneumatic_ctrl.__file__, "cases": out}))
"""


def _run(source: Path, cwd: Path, cases=CASES) -> dict:
    # PYTHONPATH first: the worktree's package shadows the installed one. The process
    # starts in an empty folder: "python -c" puts its working directory first on the path.
    done = subprocess.run([sys.executable, "-c", _RUN % (cases,)], capture_output=True,
                          text=True, check=True, cwd=cwd,
                          env={"PYTHONPATH": str(source), "PATH": "/usr/bin:/bin"})
    report = json.loads(done.stdout)
    if not Path(report["package"]).resolve().is_relative_to(source.resolve()):
        raise RuntimeError(f"imported {report['package']}, not the package in {source}")
    return report["cases"]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", required=True, help="git revision to compare with")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--cases", nargs="+", metavar="CONTROLLER,on|off",
                        help="only these cases (e.g. fl-df,on pva,off, or with --sampled "
                             "fl-df/kalman); default all")
    parser.add_argument("--sampled", action="store_true",
                        help="time the sampled engine's cases (SAMPLED_CASES) instead")
    args = parser.parse_args(argv)
    cases = SAMPLED_CASES if args.sampled else CASES
    if args.cases:
        known = ({f"{c}/{e}": (c, e) for c, e in SAMPLED_CASES} if args.sampled else
                 {f"{c},{'on' if f else 'off'}": (c, f) for c, f in CASES})
        unknown = [c for c in args.cases if c not in known]
        if unknown:
            parser.error(f"unknown cases {unknown}: choose from {sorted(known)}")
        cases = [known[c] for c in args.cases]
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "baseline"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(base),
                        args.baseline], check=True, capture_output=True)
        try:
            times = {"baseline": {}, "current": {}}
            for i in range(args.rounds):
                for label, source in (("baseline", base), ("current", ROOT)):
                    for case, (wall, rms) in _run(source, Path(tmp), cases).items():
                        times[label].setdefault(case, []).append((wall, rms))
                print(f"[{i + 1}/{args.rounds}] done", file=sys.stderr, flush=True)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)],
                           check=False, capture_output=True)
    print(f"median sim_wall_s over {args.rounds} alternating rounds, 10 s simulated")
    print(f"{'case':14} {'baseline [s]':>12} {'current [s]':>12} {'ratio':>7}  RMS equal")
    ratios = []
    for case in times["current"]:
        b = statistics.median(w for w, _ in times["baseline"][case])
        c = statistics.median(w for w, _ in times["current"][case])
        same = times["baseline"][case][0][1] == times["current"][case][0][1]
        ratios.append(c / b)
        print(f"{case:14} {b:12.4f} {c:12.4f} {c / b:7.3f}  {'yes' if same else 'NO'}")
    print(f"median ratio current / baseline: {statistics.median(ratios):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
