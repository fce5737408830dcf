"""The options several commands take, each written once: functions that add them to a parser.

The bench file (:func:`add_config`, with ``--i-mean-it``), the design specification
(:func:`add_spec`), the sampled controller (:func:`add_sampling`), the sensors
(:func:`add_sensors`), the realistic loop of ``simulate``
(:func:`add_realistic_loop`), ``--estimator-setting``, ``--dt``, ``--format``
and ``--quiet``. Every default a help text states is formatted from the value
the option (or the code reading it) uses. :mod:`pneumatic_ctrl.commands.scenario_args`
turns what these options parse into the toolbox's objects.

Only light modules are imported here: every command's parser is built from
these, ``params``'s too, which loads nothing of numba.
"""

from __future__ import annotations

import argparse
import dataclasses

from pneumatic_ctrl.commands.declared_names import estimator_names
from pneumatic_ctrl.plant.paper import PAPER_DESIGN_SPEC
from pneumatic_ctrl.plant.params import Sensors

__all__ = ["DEFAULT_DT", "DEFAULT_T_FINAL", "FORMAT_HELP", "FL_SPEC_OPTIONS", "add_config",
           "add_spec", "add_sampling", "add_sensors", "add_estimator_setting",
           "add_realistic_loop", "add_dt", "add_format", "add_quiet", "add_force",
           "add_i_mean_it"]

#: Every ``--dt``'s default [s]: the RK4 step of the simulations (the engines' own default,
#: ``pneumatic_ctrl.engines.simulate.simulate``; written here because importing an engine
#: loads numba, which ``--help`` does not need).
DEFAULT_DT = 1e-4

#: The duration [s] of a ``simulate`` run without ``--t-final`` (the Scenario's default).
DEFAULT_T_FINAL = 10.0

#: The help of ``--format`` wherever it is text or json.
FORMAT_HELP = "text for a reader (default) or json for a script"

#: The FL specification's fields, also given as options of their own: (field, metavar, help).
FL_SPEC_OPTIONS = (("settling_time", "S", "2 %% settling time of the dominant pair [s]"),
                   ("overshoot", "X", "step overshoot of the dominant pair, a fraction"),
                   ("third_pole_factor", "F", "third pole / real part of the pair"))

# what an ideal sensor reads, the [sensors] defaults a bench file may leave out
_SENSOR_DEFAULTS = {f.name: f.default for f in dataclasses.fields(Sensors)}


def add_config(p):
    """Add ``--config BENCH.toml``, the bench a command works on.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    """
    p.add_argument("--config", metavar="BENCH.toml",
                   help="bench file (default: the paper's bench; see 'pneumatic-ctrl params')")
    add_i_mean_it(p)


def add_i_mean_it(p):
    """Add ``--i-mean-it``: take values outside their plausible bands as meant.

    Every option that reads a bench or sensor values adds it (once: a second
    call on the same parser does nothing), so each such command has it.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    """
    try:
        p.add_argument("--i-mean-it", action="store_true",
                       help="take a value outside its plausible band (a stroke of 300 m, a "
                            "supply of 6e5 Pa that reads as 6 bar gauge, a sample time of "
                            "1 s, ...) as meant instead of refusing it as a likely unit slip "
                            "(the bands: docs/own_cylinder.rst)")
    except argparse.ArgumentError:          # already added by another shared option
        pass


def add_spec(p):
    """Add the design specification: ``--spec FIELD=VALUE`` and the FL fields as options.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    """
    for name, metavar, text in FL_SPEC_OPTIONS:
        p.add_argument("--" + name.replace("_", "-"), type=float, metavar=metavar,
                       help=f"design: {text} ({PAPER_DESIGN_SPEC[name]:g}); same as "
                            f"--spec {name}=VALUE")
    p.add_argument("--spec", action="append", default=[], metavar="FIELD=VALUE",
                   help="design specification field, e.g. settling_time=0.8 or "
                        "mass_uncertainty=0.4 (repeatable; 'pneumatic-ctrl controllers' lists "
                        "each controller's fields and defaults)")


def add_sampling(p, default_ts=None, default_delay=0.0):
    """Add ``--sample-time`` and ``--delay``, the controller run at samples.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    default_ts : float or None
        The default sample time [s]; None: the continuous controller, and the
        sample time is then a multiple of the command's own ``--dt``.
    default_delay : float
        The default computation delay [s].
    """
    ts = "none: the paper's continuous controller" if default_ts is None else f"{default_ts:g}"
    step = "--dt" if default_ts is None else f"the engine's dt, {DEFAULT_DT:g} s"
    p.add_argument("--sample-time", type=float, default=default_ts, metavar="TS",
                   help="run the controller (sensors, estimator, law, valve inversion) at the "
                        "samples k TS and hold its voltage between them [s], a multiple of "
                        f"{step} (default {ts})")
    p.add_argument("--delay", type=float, default=default_delay, metavar="S",
                   help="computation delay from a sample to its voltage reaching the valve "
                        f"[s], a multiple of {step}, at most one sample (default "
                        f"{default_delay:g}; one sample is typical of a target that sends "
                        "the voltage at the next sample)")
    add_i_mean_it(p)


def add_sensors(p, defaults=None, note=""):
    """Add the sensor options: encoder resolution, noise, and (for a run) bias and seed.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    defaults : dict or None
        None: the options of a run, each defaulting to the bench's ``[sensors]``,
        with ``--pressure-bias`` and ``--noise-seed``. A dict (maybe empty): only
        the resolution and the two noises, defaulting to the values it holds
        (``quantization``, ``noise_position``, ``noise_pressure``) and otherwise
        to the bench's.
    note : str, optional
        Said after a default from ``defaults``, e.g. what takes its place.
    """
    d = defaults or {}

    def shown(name):
        return (f"{d[name]:g}{note}" if name in d
                else "the bench's [sensors], ideal by default")
    p.add_argument("--quantization", type=float, default=d.get("quantization"), metavar="M",
                   help=f"encoder resolution [m] (default {shown('quantization')})")
    p.add_argument("--noise-position", type=float, default=d.get("noise_position"),
                   metavar="SD", help="standard deviation of the position noise [m] "
                                      f"(default {shown('noise_position')})")
    p.add_argument("--noise-pressure", type=float, default=d.get("noise_pressure"),
                   metavar="SD", help="standard deviation of the noise on each pressure [Pa] "
                                      f"(default {shown('noise_pressure')})")
    add_i_mean_it(p)
    if defaults is not None:
        return
    p.add_argument("--pressure-bias", type=float, default=None, metavar="PA",
                   help="offset of each pressure sensor [Pa] (default: the bench's, "
                        f"{_SENSOR_DEFAULTS['bias_p1']:g})")
    p.add_argument("--noise-seed", type=int, default=0, metavar="N",
                   help="seed of the sensor noise: the same seed gives the same readings in "
                        "both engines (default %(default)s)")


def add_estimator_setting(p):
    """Add ``--estimator-setting FIELD=VALUE`` (repeatable), an estimator's tuning.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    """
    p.add_argument("--estimator-setting", action="append", default=[], metavar="FIELD=VALUE",
                   help="an estimator's tuning value, e.g. bandwidth=200 for high-gain "
                        "(repeatable; 'pneumatic-ctrl estimators' lists them)")


def add_realistic_loop(p):
    """Add what makes a simulated loop run as on a bench.

    Sampling, the estimator and its settings, the sensors and the plant's
    mismatch to the controller's model.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    """
    add_sampling(p)
    p.add_argument("--estimator", choices=estimator_names(), default=None,
                   help="where the law's y, v, a come from (see 'pneumatic-ctrl estimators'); "
                        "default filters (ideal with --filters off); all but ideal and "
                        "filters need --sample-time")
    add_estimator_setting(p)
    add_sensors(p)
    p.add_argument("--mismatch", metavar="CHANGES",
                   help="how the plant differs from the bench the controller is given, e.g. "
                        "mass=+0.2,friction=x1.5,valve=-0.1 (+R/-R relative, xK a factor; "
                        "mass, friction, valve (its flow rating) or any numeric bench field)")


def add_dt(p, text, note=""):
    """Add ``--dt S``, defaulting to :data:`DEFAULT_DT`.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    text : str
        What the step is, for this command.
    note : str
        Said after the default, inside its parentheses.
    """
    p.add_argument("--dt", type=float, default=DEFAULT_DT, metavar="S",
                   help=f"{text} (default {DEFAULT_DT:g}{note})")


def add_format(p, text=FORMAT_HELP):
    """Add ``--format text|json`` (default text).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    text : str
        Its help.
    """
    p.add_argument("--format", choices=("text", "json"), default="text", help=text)


def add_quiet(p):
    """Add ``--quiet``: no progress on stderr.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    """
    p.add_argument("--quiet", action="store_true",
                   help="no progress on stderr (it is shown only when stderr is a terminal)")


def add_force(p, what="--out"):
    """Add ``--force``: replace an existing output (refused without it).

    Parameters
    ----------
    p : argparse.ArgumentParser
    what : str, optional
        The outputs it applies to, for the help text.
    """
    p.add_argument("--force", action="store_true",
                   help=f"replace {what} if it exists (refused without it, before any work)")
