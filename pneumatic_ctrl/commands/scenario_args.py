"""What the parsed options make: the bench, the design specification, the reference, the Scenario.

Each function reads an :class:`argparse.Namespace` built by the options of
:mod:`pneumatic_ctrl.commands.options` and returns the toolbox's object, or
raises :class:`~pneumatic_ctrl.commands.usage.UsageError` naming the flag
that is wrong (:func:`flag_message` turns a Scenario field in a message into
its flag). The modules behind them (controllers, estimators, references,
the closed loop) load numba and are imported only when a function is called.
"""

from __future__ import annotations

import dataclasses

from pneumatic_ctrl.commands.options import DEFAULT_DT, DEFAULT_T_FINAL, FL_SPEC_OPTIONS
from pneumatic_ctrl.commands.usage import UsageError
from pneumatic_ctrl.plant.bench_io import BenchFileError, load_bench
from pneumatic_ctrl.plant.paper import paper_bench
from pneumatic_ctrl.plant.plausibility import (DURATION_BAND, check_duration, check_run_length,
                                               check_sample_time, implausible_cause)

__all__ = ["bench_from_args", "bench_file", "meant_or_refused", "sensor_bench",
           "estimator_settings", "spec_values", "spec_for", "read_two_columns", "read_trajectory", "read_load", "numbers", "reference_from_args",
           "scenario_from_args", "check_durations", "SCENARIO_FLAGS", "flag_message"]

#: Each sensor option -> the [sensors] fields it sets (a pressure option sets both chambers').
_SENSOR_FIELDS = (("quantization", ("quantization",)),
                  ("noise_position", ("noise_position",)),
                  ("noise_pressure", ("noise_p1", "noise_p2")),
                  ("pressure_bias", ("bias_p1", "bias_p2")))

#: Scenario field -> the option that sets it, so that an error names the flag.
SCENARIO_FLAGS = {"sample_time": "--sample-time", "delay": "--delay",
                  "noise_seed": "--noise-seed", "mismatch": "--mismatch",
                  "estimator": "--estimator", "t_final": "--t-final", "y0": "--y0"}


#: What the command line says after a refused implausible value.
_MEANT_HINT = "give --i-mean-it if the value is meant"


def meant_or_refused(args, exc, where):
    """The bench behind an implausible-value refusal if ``--i-mean-it``, else its UsageError.

    Parameters
    ----------
    args : argparse.Namespace
        With ``i_mean_it`` (missing: False).
    exc : Exception
        The error a bench's construction raised.
    where : str
        What the message starts with (the option or file of the values).

    Returns
    -------
    pneumatic_ctrl.plant.params.Bench
        The bench with the refused values taken as meant.

    Raises
    ------
    UsageError
        ``WHERE: field = value: ...; did you mean ...?; give --i-mean-it if the
        value is meant``, without ``--i-mean-it``.
    Exception
        ``exc`` itself when it is no implausible-value refusal.
    """
    cause = implausible_cause(exc)
    if cause is None:
        raise exc
    if getattr(args, "i_mean_it", False):
        try:
            return cause.as_meant()
        except ValueError as again:            # a rule the values meant still break
            raise UsageError(f"{where}: {again}") from None
    raise UsageError(f"{where}: {cause.text}; {_MEANT_HINT}") from None


def bench_from_args(args):
    """The bench of ``--config``, or the paper's without it.

    Values outside their plausible bands are refused unless ``--i-mean-it``.

    Parameters
    ----------
    args : argparse.Namespace
        With ``config`` and ``i_mean_it`` (missing: False).

    Returns
    -------
    pneumatic_ctrl.plant.params.Bench
    """
    return bench_file(args, args.config) if args.config else paper_bench()


def bench_file(args, path):
    """The bench of the file ``path``, its implausible values refused unless ``--i-mean-it``.

    For any option naming a bench file (``--config``, ``--controller-config``).

    Parameters
    ----------
    args : argparse.Namespace
        With ``i_mean_it`` (missing: False).
    path : str or pathlib.Path

    Returns
    -------
    pneumatic_ctrl.plant.params.Bench

    Raises
    ------
    UsageError
        For a value outside its plausible band, without ``--i-mean-it``.
    BenchFileError
        For a file the loader refuses otherwise.
    """
    try:
        return load_bench(path)
    except BenchFileError as exc:
        return meant_or_refused(args, exc, str(path))


def sensor_bench(args, bench):
    """``bench`` with the sensor options applied to its ``[sensors]``.

    Parameters
    ----------
    args : argparse.Namespace
        With any of ``quantization``, ``noise_position``, ``noise_pressure``,
        ``pressure_bias`` (None or missing: the bench's).
    bench : pneumatic_ctrl.plant.params.Bench

    Returns
    -------
    pneumatic_ctrl.plant.params.Bench

    Raises
    ------
    UsageError
        Naming the option whose value the sensors refuse.
    """
    values = {}
    for option, fields in _SENSOR_FIELDS:
        value = getattr(args, option, None)
        if value is not None:
            values.update({f: value for f in fields})
    if not values:
        return bench
    try:
        return bench.replace(sensors=dataclasses.replace(bench.sensors, **values))
    except ValueError as exc:
        if implausible_cause(exc) is not None:
            key = implausible_cause(exc).keys[0].split(".")[1]
            option = next((o for o, fs in _SENSOR_FIELDS if key in fs), None)
            where = (f"--{option.replace('_', '-')} {getattr(args, option):g}" if option
                     else "--config")
            return meant_or_refused(args, exc, where)
        # the option of the first field the message names
        flag = next(f"--{o.replace('_', '-')}" for o, fs in (
            ("quantization", ("quantization",)), ("noise_position", ("noise_position",)),
            ("noise_pressure", ("noise_p1", "noise_p2")), ("pressure_bias", ("bias_p1",)))
            if any(f in str(exc) for f in fs))
        raise UsageError(f"{flag}: {exc}") from None


def estimator_settings(name, items):
    """``--estimator-setting FIELD=VALUE`` items as the estimator's settings (None: defaults).

    Parameters
    ----------
    name : str
        A registered estimator.
    items : list of str
        The ``FIELD=VALUE`` items, in the order given.

    Returns
    -------
    object or None
        The estimator's settings record; None without items.

    Raises
    ------
    UsageError
        For an item that is not FIELD=NUMBER, a field the estimator does not
        have, or a value it refuses.
    """
    if not items:
        return None
    from pneumatic_ctrl.control.estimators import get_estimator
    est = get_estimator(name)
    fields = {f.name for f in est.setting_fields()}
    values = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        try:
            if not sep:
                raise ValueError
            values[key] = float(text)
        except ValueError:
            raise UsageError(f"--estimator-setting {item!r}: must be FIELD=NUMBER") from None
        if key not in fields:
            raise UsageError(f"--estimator-setting {key}: estimator {name!r} has "
                             + (f"the settings {', '.join(sorted(fields))}" if fields
                                else "nothing to set"))
    try:
        return est.settings(**values)
    except ValueError as exc:
        raise UsageError(f"--estimator-setting: {exc}") from None


def spec_values(args) -> dict:
    """``--spec FIELD=VALUE`` options, then the FL fields' own options, as a dict of floats.

    Parameters
    ----------
    args : argparse.Namespace
        With ``spec`` and the fields of :data:`~pneumatic_ctrl.commands.options.FL_SPEC_OPTIONS`.

    Returns
    -------
    dict
        Field name -> value; an FL field's own option wins over ``--spec``.

    Raises
    ------
    UsageError
        For an item that is not FIELD=NUMBER.
    """
    values = {}
    for item in args.spec:
        key, sep, text = item.partition("=")
        try:
            if not sep:
                raise ValueError
            value = float(text)
        except ValueError:
            raise UsageError(f"--spec {item!r}: must be FIELD=NUMBER") from None
        if key.strip() in values:
            raise UsageError(f"--spec {item!r}: {key.strip()} is given twice (first "
                             f"{values[key.strip()]!r}); give each field once")
        values[key.strip()] = value
    for name, _, _ in FL_SPEC_OPTIONS:
        if getattr(args, name) is not None:
            values[name] = getattr(args, name)
    return values


def spec_for(name, values):
    """Controller ``name``'s design specification with the given fields replaced.

    Parameters
    ----------
    name : str
        A registered controller.
    values : dict
        Field name -> value, from :func:`spec_values`.

    Returns
    -------
    object
        The controller's specification record.

    Raises
    ------
    UsageError
        For a field the controller's specification does not have, or a value
        it refuses.
    """
    from pneumatic_ctrl.control.controllers import get_controller
    spec_type = get_controller(name).spec_type
    fields = {f.name for f in dataclasses.fields(spec_type)}
    unknown = sorted(set(values) - fields)
    if unknown:
        raise UsageError(f"design field {unknown[0]}: {name} has no such field (it has "
                         f"{', '.join(sorted(fields))})")
    try:
        return spec_type(**values)
    except ValueError as exc:
        raise UsageError(f"design specification: {exc}") from None


def read_two_columns(option, path, names):
    """The first two columns of a CSV file (header line first) as float arrays.

    Parameters
    ----------
    option : str
        The flag that named the file, for the message.
    path : str
        The file.
    names : str
        What the two columns hold, for the message, e.g. ``"t [s], y [m]"``.

    Returns
    -------
    tuple of numpy.ndarray

    Raises
    ------
    UsageError
        If the file cannot be read or is not a header line and rows of two
        numbers.
    """
    import numpy as np

    try:
        with open(path) as f:
            lines = [line.strip() for line in f if line.strip()]
        data = np.genfromtxt(lines[1:], delimiter=",", dtype=float, ndmin=2)
    except OSError:
        raise UsageError(f"{option} {path}: no such file or unreadable") from None
    except UnicodeDecodeError:
        raise UsageError(f"{option} {path}: not a text file") from None
    if (len(lines) < 2 or data.shape[1] != 2
            or np.all(np.isnan(data[:, :2]), axis=0).any()):
        first = lines[1] if len(lines) > 1 else (lines[0] if lines else "")
        raise UsageError(f"{option} {path}: expected a header line, then rows of two "
                         f"comma-separated numbers {names}; the first data line is "
                         f"{first[:40]!r}")
    return data[:, 0], data[:, 1]


def read_trajectory(path, smoothing=0.0):
    """A sampled reference from a CSV file with columns t, y (header line first).

    Parameters
    ----------
    path : str
        The file of ``--reference``.
    smoothing : float
        The spline's smoothing factor (``--smoothing``).

    Returns
    -------
    pneumatic_ctrl.loop.references.SampledReference
    """
    from pneumatic_ctrl.loop.references import SampledReference

    t, y = read_two_columns("--reference", path, "t [s], y [m]")
    try:
        return SampledReference(t, y, smoothing=smoothing)
    except ValueError as exc:
        raise UsageError(f"--reference {path}: {exc}") from None


def read_load(path):
    """A load profile from a CSV file with columns t, F (header line first).

    Parameters
    ----------
    path : str
        The file of ``--load``.

    Returns
    -------
    pneumatic_ctrl.plant.loads.LoadProfile
    """
    from pneumatic_ctrl.plant.loads import LoadProfile

    t, F = read_two_columns("--load", path, "t [s], F [N]")
    try:
        return LoadProfile(t, F)
    except ValueError as exc:
        raise UsageError(f"--load {path}: {exc}") from None


def numbers(option, text, count):
    """``count`` comma-separated numbers of an option's value.

    Parameters
    ----------
    option : str
        The flag, for the message.
    text : str
        Its value.
    count : int
        How many numbers it must hold.

    Returns
    -------
    list of float

    Raises
    ------
    UsageError
        If ``text`` is not ``count`` numbers.
    """
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != count:
        raise UsageError(f"{option} {text!r}: must be {count} comma-separated numbers")
    return values


def reference_from_args(args):
    """The reference the options ask for, and the initial position it implies.

    Parameters
    ----------
    args : argparse.Namespace
        With ``reference``, ``smoothing``, ``sine``, ``move``, ``y0`` and, where the
        command offers it, ``scurve``.

    Returns
    -------
    tuple
        ``(reference, y0)``: reference None for the paper's sine; a move or an
        S-curve starts at its Y0 unless ``--y0`` says otherwise.
    """
    from pneumatic_ctrl.loop.references import MoveReference, SCurveReference, SineReference
    try:
        if args.reference:
            return read_trajectory(args.reference, args.smoothing), args.y0
        if args.sine:
            return SineReference(*numbers("--sine", args.sine, 3)), args.y0
        if args.move:
            y0, y1, duration = numbers("--move", args.move, 3)
            return MoveReference(y0, y1, t0=0.0, T=duration), y0 if args.y0 is None else args.y0
        if getattr(args, "scurve", None):
            y0, y1, vmax, amax, jmax = numbers("--scurve", args.scurve, 5)
            try:
                ref = SCurveReference.from_limits(y0, y1, vmax, amax, jmax)
            except ValueError as exc:
                raise UsageError(f"--scurve {args.scurve}: {exc}") from None
            return ref, y0 if args.y0 is None else args.y0
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    return None, args.y0


def scenario_from_args(args):
    """The closed-loop Scenario of ``simulate``'s options.

    Parameters
    ----------
    args : argparse.Namespace
        ``simulate``'s parsed options.

    Returns
    -------
    pneumatic_ctrl.loop.scenario.Scenario

    Raises
    ------
    UsageError
        For options that contradict each other or a value the Scenario
        refuses, named as its flag.
    """
    from pneumatic_ctrl.loop.scenario import Scenario
    reference, y0 = reference_from_args(args)
    controller, gain_set = args.controller, args.pva_gains
    if args.load_feedforward and not args.load:
        raise UsageError("--load-feedforward: there is no --load profile to tell the "
                         "controller of")
    if args.load_feedforward and controller in ("pva", "pva-scheduled"):
        import warnings
        warnings.warn(f"--load-feedforward: {controller} has no feed-forward of the load "
                      "(a linear law of the error); the profile acts as a disturbance",
                      RuntimeWarning, stacklevel=2)
    if controller == "pva-scheduled" and gain_set == "paper":
        raise UsageError("--pva-gains paper: the printed gains are for --controller pva; "
                         "pva-scheduled designs the rule along the stroke")
    if gain_set == "scheduled":
        if controller not in ("pva", "pva-scheduled"):
            raise UsageError(f"--pva-gains scheduled: only for --controller pva, not "
                             f"{controller!r}")
        # scheduling changes the law (it interpolates): a controller of its own
        controller, gain_set = "pva-scheduled", "rule"
    spec = spec_for(controller, spec_values(args))
    if args.estimator is not None and args.filters is not None:
        raise UsageError(f"--filters {args.filters} and --estimator {args.estimator}: give one "
                         "(--filters on is --estimator filters, --filters off is --estimator "
                         "ideal)")
    estimator = args.estimator or ("ideal" if args.filters == "off" else "filters")
    settings = estimator_settings(estimator, args.estimator_setting)
    check_durations(args, controller)
    try:
        return Scenario(controller=controller, estimator=estimator,
                        t_final=DEFAULT_T_FINAL if args.t_final is None else args.t_final,
                        pva_gains=gain_set, reference=reference,
                        spec=spec, y0=y0, load=read_load(args.load) if args.load else None,
                        load_feedforward=args.load_feedforward,
                        sample_time=args.sample_time, delay=args.delay,
                        noise_seed=args.noise_seed, estimator_settings=settings,
                        mismatch=(None if args.mismatch is None
                                  or args.mismatch.strip().lower() == "none"
                                  else args.mismatch))
    except (ValueError, TypeError) as exc:
        raise UsageError(flag_message(str(exc))) from None


def check_durations(args, controller=None):
    """Refuse a run too long to start, or a duration or sample time in ms, unless ``--i-mean-it``.

    Reads ``t_final`` (None: the default), ``dt`` and ``sample_time`` where the
    options have them; checked before anything of the run's size is allocated.
    A duration above the plausible band that the recording could not hold
    anyway gets the recording's refusal (with the ``--decimate`` that fits),
    which the run would give: that needs ``controller`` and the options
    ``engine`` and ``decimate``.

    Parameters
    ----------
    args : argparse.Namespace
    controller : str, optional
        The controller that will run.

    Raises
    ------
    UsageError
        Naming the option, the value and the bound.
    """
    import math
    meant = getattr(args, "i_mean_it", False)
    t_final = getattr(args, "t_final", None)
    t_final = DEFAULT_T_FINAL if t_final is None else t_final
    dt = getattr(args, "dt", DEFAULT_DT)
    try:
        check_sample_time("--sample-time", getattr(args, "sample_time", None), meant)
        # a duration or step the Scenario or the run refuses is named there
        if not all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0
                   for v in (t_final, dt)):
            return
        if t_final > DURATION_BAND[1] and not meant:
            _recording_first(args, controller, t_final, dt)
        check_duration("--t-final", t_final, meant)
    except ValueError as exc:
        raise UsageError(f"{exc}; {_MEANT_HINT}") from None
    try:
        check_run_length("--t-final", t_final, dt)      # a bound on computing: not liftable
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _recording_first(args, controller, t_final, dt):
    """The run's own refusal of a recording too large, where it applies (UsageError)."""
    engine, decimate = getattr(args, "engine", None), getattr(args, "decimate", None)
    if controller is None or engine is None or not isinstance(decimate, int) or decimate < 1:
        return
    from pneumatic_ctrl.loop.prepared import check_memory, step_count
    from pneumatic_ctrl.loop.signals import loop_layout, recorded_signals
    try:
        check_memory(engine, loop_layout(controller).n_states,
                     1 + len(recorded_signals(controller, getattr(args, "sample_time", None)
                                              is not None)),
                     step_count(t_final, dt, decimate),
                     dt, decimate)
    except ValueError as exc:
        raise UsageError(flag_message(str(exc))) from None


def flag_message(message: str) -> str:
    """``message`` with a leading ``field = value`` of a Scenario field named as its flag.

    Parameters
    ----------
    message : str
        An error's message, e.g. ``"sample_time = 0.5: must be ..."``.

    Returns
    -------
    str
        E.g. ``"--sample-time 0.5: must be ..."``; any other message unchanged.
    """
    if message.startswith("mismatch"):
        return "--" + message
    for field_name, flag in SCENARIO_FLAGS.items():
        if message.startswith(f"{field_name} = "):
            return flag + " " + message[len(field_name) + 3:]
    return message
