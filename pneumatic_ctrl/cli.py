"""The ``pneumatic-ctrl`` command line."""

from __future__ import annotations

import argparse
import json
import sys

from .bench_io import BenchFileError, bench_to_toml, load_bench
from .paper import PAPER_EQ33, PAPER_FL_GAINS, paper_bench

__all__ = ["main", "build_parser"]


class UsageError(Exception):
    """A user error: reported as one line on stderr, exit status 2."""


def _bench(args):
    return load_bench(args.config) if args.config else paper_bench()


def _add_config(p):
    p.add_argument("--config", metavar="BENCH.toml",
                   help="bench file (default: the paper's bench; see 'pneumatic-ctrl params')")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pneumatic-ctrl",
        description="Design and simulate controllers of a pneumatic positioning system "
                    "(Sobczyk, Perondi and Suzuki).")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("design", help="linear model (Eq. 33), FL and PVA gains, Lyapunov bound",
                       description="Linearize the plant at mid-stroke, place the poles of the "
                                   "FL error dynamics and of the PVA loop, and solve the "
                                   "Lyapunov equation of Eq. 31.")
    _add_config(p)
    p.add_argument("--format", choices=("text", "json"), default="text",
                   help="text table (default) or JSON for scripts (SI units)")
    p.set_defaults(run=_cmd_design)

    p = sub.add_parser("params", help="print a bench as TOML, with each value's provenance",
                       description="Print a bench as TOML (the paper's by default), each value "
                                   "with its unit and provenance as a comment: the starting "
                                   "point for your own bench file.")
    _add_config(p)
    p.set_defaults(run=_cmd_params)
    return parser


def _cmd_params(args):
    sys.stdout.write(bench_to_toml(_bench(args)))


def _fmt_poles(poles):
    return ", ".join(f"{z.real:.3f}{z.imag:+.3f}j" if abs(z.imag) > 0 else f"{z.real:.3f}"
                     for z in poles)


def _cmd_design(args):
    from .design import design, pva_closed_loop_poles
    import numpy as np

    d = design(_bench(args))
    if args.format == "json":
        json.dump(d.as_dict(), sys.stdout, indent=2)
        sys.stdout.write("\n")
        return
    m, fl, op = d.model, d.fl, d.operating_point
    out = [
        f"Operating point: y = {op.y:.4g} m, p1 = p2 = p0 = {op.p0:.6g} Pa, ps = {op.ps:.6g} Pa",
        "",
        "Linear model (Eq. 33): Y/U = b0 / (s (s^2 + a2 s + a1))",
        f"  {'':4} {'ours':>12} {'paper':>10}",
    ]
    for key in ("b0", "a1", "a2"):
        out.append(f"  {key:4} {getattr(m, key):12.5g} {PAPER_EQ33[key]:10.5g}")
    out += [
        "",
        f"FL gains (ts = 0.6 s, 2 % overshoot -> zeta = {fl.zeta:.4f}, wn = {fl.wn:.4f} rad/s)",
        f"  {'':4} {'ours':>12} {'paper':>10}",
    ]
    for key in ("k1", "k2", "k3"):
        out.append(f"  {key:4} {getattr(fl, key):12.6g} {PAPER_FL_GAINS[key]:10.6g}")
    out.append(f"  poles: {_fmt_poles(np.linalg.eigvals(fl.Am))}")
    out += ["", "PVA gains (Eq. 32)", f"  {'':10} {'kp':>8} {'kv':>8} {'ka':>8}  closed-loop poles"]
    for label, g in (("rule", d.pva_rule), ("paper", d.pva_paper)):
        poles = pva_closed_loop_poles(m, g)
        out.append(f"  {label:10} {g.kp:8.4g} {g.kv:8.4g} {g.ka:8.4g}  {_fmt_poles(poles)}")
    ly = d.lyapunov
    out += ["", "Lyapunov bound (Eq. 31, Q = I): ||x|| <= 2 lmax(P)/lmin(Q) * Gamma",
            f"  lambda_max(P) = {ly.lambda_max_P:.6g}, lambda_min(Q) = {ly.lambda_min_Q:.6g}, "
            f"factor = {ly.factor:.6g}"]
    print("\n".join(out))


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args.run(args)
    except (BenchFileError, UsageError) as exc:
        print(f"pneumatic-ctrl: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
