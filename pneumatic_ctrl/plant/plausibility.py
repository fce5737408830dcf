"""Plausible bands: a value more likely a unit slip than a bench is refused unless meant.

Each bench field whose unit is commonly confused declares, where it is declared
(:func:`pneumatic_ctrl.core.fields.declare`), its plausible band, why those
limits, and the slips that would put a value outside it. :func:`bench_issues`
checks a whole bench (some bands are fractions of the stroke or of the
pressure range); every :class:`~pneumatic_ctrl.plant.params.Bench` runs it at
construction and refuses with :class:`ImplausibleValue`, e.g.
``cylinder.L = 300 m: outside the plausible 0.005-5 m; did you mean 300 mm (0.3 m)?``,
unless the bench says the value is meant: ``Bench(..., intended={"cylinder.L"})``
(the command line's ``--i-mean-it``).

The bounds on what a command runs (the number of steps, the sample time) are
here too: :func:`check_run_length` and :func:`check_sample_time`.
"""

from __future__ import annotations

import dataclasses
import math

from pneumatic_ctrl.core.fields import SLIPS

__all__ = ["ImplausibleValue", "Issue", "bench_issues", "band_rows", "GAUGE_SETTINGS",
           "MAX_STEPS", "SAMPLE_TIME_BAND", "DURATION_BAND", "check_run_length",
           "check_sample_time", "check_duration", "implausible_cause"]

#: What a relative bound is a fraction of: name -> (its words, its value from the sections).
REFERENCES = {
    "L": ("the stroke L", "m", lambda s: s["cylinder"].L),
    "ps - patm": ("the range ps - patm", "Pa", lambda s: s["supply"].ps - s["supply"].patm),
}

#: Supply pressures [Pa] that are a usual gauge setting typed as if absolute: 6 bar, the
#: setting catalogues rate cylinders and valves at. Absolute, 6e5 Pa is 4.99 bar gauge, which
#: few regulators are set to; the paper's bench and the examples use 7e5 Pa (6 bar gauge).
GAUGE_SETTINGS = (6e5,)

#: Most steps of dt [s] a command runs without ``--i-mean-it``: 1e10. Measured, the fast
#: engine takes 2e5 steps (the paper's bench, FL-DF, 20 s at dt = 1e-4) in 0.12 s on a shared
#: 2-core machine, 1.7e6 steps/s: 1e10 steps is 1.6 h of computing. It is also above what
#: the recording's memory check refuses at the default dt and decimate (1e6 s at 1e-4 s is
#: 1e10 steps), so that check keeps its own message where it applies.
MAX_STEPS = 10**10

#: Plausible sample times [s] of a sampled controller: at most 0.1 s (10 Hz). The pneumatic
#: spring of a positioning axis rings at 5-50 Hz (the paper's bench: see ``design``), so a
#: slower sample sees less than one sample per period; 1 is a millisecond typed in seconds.
SAMPLE_TIME_BAND = (None, 0.1)

#: Plausible durations [s] of one simulated run or experiment: at most an hour. The paper's
#: runs are 10 s and a duty cycle of many moves is minutes; 10000 is 10 s typed in ms.
DURATION_BAND = (None, 3600.0)


@dataclasses.dataclass(frozen=True)
class Issue:
    """One value outside its band: ``key`` (``"section.field"``) and the sentence that says so."""

    key: str
    message: str


class ImplausibleValue(ValueError):
    """A bench with values outside their plausible bands, none of them said to be meant.

    ``issues`` are the :class:`Issue` found, ``text`` their sentences, ``bench`` the
    bench as given (built but refused); :meth:`as_meant` is that bench with the
    values taken as meant. Pickled (from a worker process), it keeps its issues
    but not the bench, which unpickling would refuse again.
    """

    def __init__(self, issues, bench=None):
        self.issues = tuple(issues)
        self.bench = bench
        self.text = "; ".join(i.message for i in self.issues)
        keys = ", ".join(repr(k) for k in self.keys)
        super().__init__(f"{self.text} (if meant, say so: Bench(..., intended={{{keys}}}))")

    @property
    def keys(self) -> tuple:
        """The ``"section.field"`` of each value refused."""
        return tuple(i.key for i in self.issues)

    def __reduce__(self):
        return (type(self), (self.issues,))

    def as_meant(self):
        """The bench as given, with the values refused said to be meant."""
        if self.bench is None:
            raise ValueError(f"{self.text}: the bench as given did not come with this "
                             "refusal (it was pickled); build it with intended= instead")
        return dataclasses.replace(self.bench, intended=set(self.bench.intended) | set(self.keys))


def implausible_cause(exc):
    """The :class:`ImplausibleValue` behind ``exc`` (itself, its cause or context), or None.

    A bench file's loader reports a refused bench as its own error, raised while
    handling this one.
    """
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, ImplausibleValue):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None


def _bound(bound, sections):
    """``(value, words)`` of a declared bound: a number, or a fraction of a reference."""
    if bound is None or isinstance(bound, (int, float)):
        return bound, ""
    factor, ref = bound
    words, unit, value = REFERENCES[ref]
    return (factor * value(sections),
            f"{100 * abs(factor):g} % of {words} = {value(sections):g} {unit}")


def _band_text(lo, hi, unit):
    if lo is None:
        return f"at most {hi:g} {unit}"
    if hi is None:
        return f"at least {lo:g} {unit}"
    return f"{lo:g}-{hi:g} {unit}" if lo >= 0 else f"{lo:g} to {hi:g} {unit}"


def _inside(value, lo, hi) -> bool:
    return (lo is None or value >= lo) and (hi is None or value <= hi)


def _field_issue(section, f, value, sections):
    """The sentence for one field's value outside its band, or None."""
    meta = f.metadata
    if value is None or (value == 0 and meta["rule"] == "nonnegative"):
        return None                          # unset, or 0: an ideal sensor, no leakage
    (lo, lo_words), (hi, hi_words) = (_bound(b, sections) for b in meta["plausible"])
    if _inside(value, lo, hi):
        return None
    unit = meta["unit"]
    words = " and ".join(dict.fromkeys(w for w in (lo_words, hi_words) if w))
    # a band of a nonnegative field without a lower bound starts at 0
    shown_lo = 0.0 if lo is None and meta["rule"] in ("nonnegative", "positive") else lo
    patm = sections["supply"].patm
    meant = []
    for name in meta["slips"]:
        label, convert = SLIPS[name]
        with_slip = convert(value, patm)
        if _inside(with_slip, lo, hi):
            meant.append(f"{value:.6g} {label} ({with_slip:.6g} {unit})")
    return (f"{section}.{f.name} = {value:.6g} {unit}: outside the plausible "
            f"{_band_text(shown_lo, hi, unit)}" + (f" ({words})" if words else "")
            + (f"; did you mean {' or '.join(meant)}?" if meant else ""))


def bench_issues(sections) -> tuple:
    """Every value of a bench outside its plausible band, and a gauge supply pressure.

    Parameters
    ----------
    sections : Mapping[str, object]
        Section name -> its dataclass (a bench's sections, valve included).

    Returns
    -------
    tuple of Issue
        In section and field order; empty when every value is plausible.
    """
    found = []
    for section, obj in sections.items():
        for f in dataclasses.fields(obj):
            if "plausible" not in f.metadata:
                continue
            message = _field_issue(section, f, getattr(obj, f.name), sections)
            if message:
                found.append(Issue(f"{section}.{f.name}", message))
    supply = sections["supply"]
    if supply.ps in GAUGE_SETTINGS:
        found.append(Issue("supply.ps", (
            f"supply.ps = {supply.ps:.6g} Pa: {supply.ps / 1e5:g} bar, the usual gauge setting "
            f"of a supply line, but pressures here are absolute; did you mean "
            f"{supply.ps / 1e5:g} bar gauge ({supply.ps + supply.patm:.6g} Pa)?")))
    return tuple(found)


def band_rows(classes) -> list:
    """``(field, unit, band, slips, why)`` of every declared band, for the documentation.

    Parameters
    ----------
    classes : Mapping[str, type]
        Section name (``"valve (iso6358)"`` for a law's table) -> its dataclass.
    """
    rows = []
    for section, kind in classes.items():
        for f in dataclasses.fields(kind):
            meta = f.metadata
            if "plausible" not in meta:
                continue
            bounds = []
            for b in meta["plausible"]:
                if b is None:
                    bounds.append("0" if meta["rule"] in ("nonnegative", "positive") and not
                                  bounds else "any")
                elif isinstance(b, (int, float)):
                    bounds.append(f"{b:g}")
                else:
                    bounds.append(f"{b[0]:g} ({b[1]})" if b[1] != "L" else f"{b[0]:g} L")
            band = " to ".join(bounds)
            rows.append((f"{section}.{f.name}", meta["unit"], band,
                         ", ".join(SLIPS[s][0] for s in meta["slips"]), meta["band"]))
    return rows


def check_run_length(option: str, duration: float, dt: float) -> int:
    """The steps of ``dt`` in ``duration``, refused above :data:`MAX_STEPS`.

    Checked before anything of the run's size is allocated. Not lifted by
    ``--i-mean-it``: it bounds the computing, not a slip of units, and a run
    beyond it would not end in a working day.

    Parameters
    ----------
    option : str
        The flag or field of the duration, for the message (``"--t-final"``).
    duration, dt : float
        The run's duration and step [s], positive.

    Returns
    -------
    int
        The number of steps.

    Raises
    ------
    ValueError
        Naming the option, the value and the bound.
    """
    steps = math.ceil(duration / dt - 1e-9)
    if steps <= MAX_STEPS:
        return steps
    # no "did you mean ms?": a duration in ms is 1000 times too long, and that is refused
    # here only from 1e6 s (1000 s meant) on: the band is a bound on computing, not a slip's
    raise ValueError(f"{option} {duration:g}: {steps:.3g} steps of dt = {dt:g} s, above the "
                     f"{MAX_STEPS:.0e} a run may take (about {MAX_STEPS / 1.7e6 / 3600:.2g} h "
                     f"at 1.7e6 steps/s)")


def check_sample_time(option: str, value: float | None, intended: bool = False) -> None:
    """Refuse a sample time [s] above :data:`SAMPLE_TIME_BAND` unless meant (None: continuous).

    Raises
    ------
    ValueError
        Naming the option, the value, the band and the value in milliseconds.
    """
    hi = SAMPLE_TIME_BAND[1]
    if value is None or intended or not value > hi:
        return
    ms = f"; did you mean {value:g} ms ({value * 1e-3:g} s)?" if value * 1e-3 <= hi else ""
    raise ValueError(f"{option} {value:g}: above the plausible {hi:g} s (10 Hz, slower than "
                     f"the pneumatic spring of a positioning axis){ms}")


def check_duration(option: str, value: float, intended: bool = False) -> None:
    """Refuse a duration [s] above :data:`DURATION_BAND` unless meant.

    Parameters
    ----------
    option : str
        The flag or field, for the message (``"--duration"``).
    value : float
        The duration [s].
    intended : bool
        The user says it is meant (``--i-mean-it``).

    Raises
    ------
    ValueError
        Naming the option, the value, the band and the value in milliseconds.
    """
    hi = DURATION_BAND[1]
    if intended or not value > hi:
        return
    ms = f"; did you mean {value:g} ms ({value * 1e-3:g} s)?" if value * 1e-3 <= hi else ""
    raise ValueError(f"{option} {value:g}: above the plausible {hi:g} s of one run (an hour)"
                     f"{ms}")
