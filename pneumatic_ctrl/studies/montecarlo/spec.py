"""The Monte Carlo spec: a scenario and distributions over bench fields, read from TOML.

::

    [scenario]
    controller = "fl-df"          # any Scenario field, and sine = [c, a, w] or move = [y0, y1, T]
    t_final = 2.0
    config = "my_bench.toml"      # optional: the nominal bench (default the paper's); a
                                  # relative path is taken from the spec file's folder

    [plant.M]                     # a field by its bench-file name (or section.field), or
    distribution = "normal"       # an alias with _scale: mass_scale, friction_scale,
    mean = 3.66                   # valve_scale (a factor on the fields it stands for)
    std = 0.3

    [plant.F_C]
    distribution = "uniform"
    low = 20.0
    high = 40.0

    [controller.M]                # optional: the controller's model drawn too (default:
    distribution = "normal"       # the nominal bench)
    mean = 3.66
    std = 0.1

Distributions (``distribution``):

* ``normal``: ``mean``, ``std``;
* ``uniform``: ``low``, ``high``;
* ``lognormal``: ``median``, ``sigma`` (of the logarithm).

``relative = true`` makes the numbers factors on the nominal value (``mean = 1.0,
std = 0.1`` is 10 %). ``bounds = [low, high]`` clips each draw into the range; a
distribution that can draw a value the field refuses (a negative mass) is
refused unless bounds keep it out.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Distribution", "MonteCarloSpec", "SpecError", "load_spec", "spec_from_dict",
           "parse_grid", "SCALE_SUFFIX"]

#: The suffix that makes an alias of ``--mismatch`` a factor: ``friction_scale``.
SCALE_SUFFIX = "_scale"

_SHAPES = {"normal": ("mean", "std"), "uniform": ("low", "high"),
           "lognormal": ("median", "sigma")}

#: Probability above which a distribution is said to draw values the field refuses.
_REFUSED_PROBABILITY = 1e-9

#: What [scenario] may hold besides the Scenario fields: the reference and the engine's.
_SCENARIO_EXTRAS = ("sine", "move", "config", "dt", "decimate")
_SCENARIO_FIELDS = ("controller", "estimator", "filters", "t_final", "pva_gains", "y0",
                    "sample_time", "delay", "noise_seed", "friction")


class SpecError(ValueError):
    """A spec that cannot be run: the message names the table, the key and the value."""


@dataclass(frozen=True)
class Distribution:
    """One field's distribution: its kind, its two numbers, relative or not, its bounds."""

    name: str                  # as the spec names it (M, friction_scale, cylinder.M)
    paths: tuple               # the bench fields it sets
    kind: str
    a: float
    b: float
    relative: bool = False
    bounds: tuple | None = None
    is_scale: bool = False     # an alias: a factor on its fields' nominal values

    def draw(self, rng, nominal: float) -> float:
        """One value: the field's (or, for a scale, the factor) from ``rng``."""
        if self.kind == "normal":
            x = rng.normal(self.a, self.b)
        elif self.kind == "uniform":
            x = rng.uniform(self.a, self.b)
        else:
            x = self.a * math.exp(self.b * rng.standard_normal())
        if self.relative and not self.is_scale:
            x *= nominal
        if self.bounds is not None:
            x = min(max(x, self.bounds[0]), self.bounds[1])
        return float(x)

    def value_range(self, nominal: float) -> tuple:
        """``(low, high)`` the draws can take, up to a tail of 1e-9 for the unbounded ones."""
        z = 6.0
        if self.kind == "normal":
            lo, hi = self.a - z * self.b, self.a + z * self.b
        elif self.kind == "uniform":
            lo, hi = self.a, self.b
        else:
            lo, hi = self.a * math.exp(-z * self.b), self.a * math.exp(z * self.b)
        if self.relative and not self.is_scale:
            lo, hi = sorted((lo * nominal, hi * nominal))
        if self.bounds is not None:
            lo, hi = max(lo, self.bounds[0]), min(hi, self.bounds[1])
        return lo, hi


@dataclass(frozen=True)
class MonteCarloSpec:
    """A scenario, the nominal bench, and the distributions of the plant and the controller."""

    scenario: dict
    bench: object
    plant: tuple
    controller: tuple = ()
    dt: float = 1e-4
    decimate: int = 10
    source: str = "<spec>"

    def columns(self) -> list:
        """The drawn values' column names in runs.csv: ``M``, ``controller.M``, ..."""
        return [d.name for d in self.plant] + [f"controller.{d.name}" for d in self.controller]


def _number(table, key, where):
    value = table.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SpecError(f"{where}.{key} = {value!r}: must be a finite number")
    return float(value)


def _distribution(bench, name, table, where) -> Distribution:
    from pneumatic_ctrl.plant.mismatch import ALIASES, field_paths
    if not isinstance(table, dict):
        raise SpecError(f"{where} = {table!r}: must be a table with a distribution")
    is_scale = name.endswith(SCALE_SUFFIX) and name[:-len(SCALE_SUFFIX)] in ALIASES
    try:
        paths = field_paths(bench, name[:-len(SCALE_SUFFIX)] if is_scale else name,
                            what=f"{where}:", exclude=("filters", "sensors"),
                            alias_suffix=SCALE_SUFFIX)
    except ValueError as exc:
        raise SpecError(str(exc)) from None
    if not is_scale and name in ALIASES:
        raise SpecError(f"{where}: {name!r} is an alias of several fields; draw its factor as "
                        f"{name}{SCALE_SUFFIX}")
    kind = table.get("distribution")
    if kind not in _SHAPES:
        raise SpecError(f"{where}.distribution = {kind!r}: must be one of "
                        f"{', '.join(_SHAPES)}")
    known = {"distribution", "relative", "bounds", *_SHAPES[kind]}
    unknown = sorted(set(table) - known)
    if unknown:
        raise SpecError(f"{where}.{unknown[0]}: not a key of a {kind} distribution (it takes "
                        f"{', '.join(sorted(known))})")
    a, b = (_number(table, k, where) for k in _SHAPES[kind])
    relative = table.get("relative", False)
    if not isinstance(relative, bool):
        raise SpecError(f"{where}.relative = {relative!r}: must be true or false")
    if kind == "normal" and not b > 0:
        raise SpecError(f"{where}.std = {b!r}: must be positive")
    if kind == "uniform" and not b > a:
        raise SpecError(f"{where}.high = {b!r}: must be above low = {a!r}")
    if kind == "lognormal" and not (a > 0 and b > 0):
        raise SpecError(f"{where}: a lognormal needs median > 0 and sigma > 0 (got {a!r}, "
                        f"{b!r})")
    bounds = table.get("bounds")
    if bounds is not None:
        if (not isinstance(bounds, list) or len(bounds) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                           and math.isfinite(v) for v in bounds) or not bounds[0] < bounds[1]):
            raise SpecError(f"{where}.bounds = {bounds!r}: must be [low, high], low < high")
        bounds = (float(bounds[0]), float(bounds[1]))
    d = Distribution(name, paths, kind, a, b, relative, bounds, is_scale)
    _check_reach(bench, d, where)
    return d


def _check_reach(bench, d, where):
    """Refuse a distribution that draws values a field refuses, unless bounds keep them out."""
    from pneumatic_ctrl.studies.montecarlo.runs import refusal
    section, fname = d.paths[0].split(".")
    for value in d.value_range(getattr(getattr(bench, section), fname)):
        # a scale's fields scaled together: the relations between them hold
        exc = refusal(bench, [(d.paths, d.is_scale, value)])
        if exc is not None:
            shown = (f"a factor {value:.6g} on {', '.join(d.paths)}" if d.is_scale
                     else f"{d.paths[0]} = {value:.6g}")
            fix = (f"its bounds {list(d.bounds)} let it: narrow them" if d.bounds is not None
                   else "give bounds = [low, high] to clip the draws, or another distribution")
            raise SpecError(
                f"{where}: this {d.kind} distribution can draw {shown} (at its 6-sigma or "
                f"range end), which the bench refuses ({exc}); {fix}") from None


def _scenario(table, folder, where="scenario"):
    from pneumatic_ctrl.plant.paper import paper_bench
    if not isinstance(table, dict):
        raise SpecError(f"[{where}] must name a controller (controller = \"fl-df\")")
    unknown = sorted(set(table) - set(_SCENARIO_FIELDS) - set(_SCENARIO_EXTRAS))
    if unknown:
        raise SpecError(f"{where}.{unknown[0]}: not a key of [scenario] (it takes "
                        f"{', '.join(_SCENARIO_FIELDS + _SCENARIO_EXTRAS)})")
    if "controller" not in table:
        raise SpecError(f"[{where}] must name a controller (controller = \"fl-df\")")
    if "config" in table:
        from pneumatic_ctrl.plant.bench_io import load_bench
        path = Path(table["config"])
        bench = load_bench(path if path.is_absolute() else folder / path)
    else:
        bench = paper_bench()
    return {k: v for k, v in table.items() if k != "config"}, bench


def spec_from_dict(data: dict, *, folder=".", source: str = "<spec>") -> MonteCarloSpec:
    """The spec of a parsed TOML document (see the module's text); checks every entry."""
    unknown = sorted(set(data) - {"scenario", "plant", "controller"})
    if unknown:
        raise SpecError(f"[{unknown[0]}]: not a table of a spec (it takes [scenario], "
                        "[plant.FIELD], [controller.FIELD])")
    scenario, bench = _scenario(data.get("scenario"), Path(folder))
    dt = scenario.pop("dt", 1e-4)
    decimate = scenario.pop("decimate", 10)
    try:
        build_scenario(scenario)
    except (TypeError, ValueError) as exc:
        raise SpecError(f"[scenario]: {exc}") from None
    plant = tuple(_distribution(bench, n, t, f"plant.{n}")
                  for n, t in (data.get("plant") or {}).items())
    controller = tuple(_distribution(bench, n, t, f"controller.{n}")
                       for n, t in (data.get("controller") or {}).items())
    return MonteCarloSpec(scenario, bench, plant, controller, float(dt), int(decimate), source)


def build_scenario(scenario: dict):
    """The :class:`~pneumatic_ctrl.loop.scenario.Scenario` of a spec's [scenario] table."""
    from pneumatic_ctrl.loop.scenario import Scenario
    from pneumatic_ctrl.loop.references import MoveReference, SineReference
    kw = dict(scenario)
    reference = None
    if "sine" in kw:
        reference = SineReference(*[float(v) for v in kw.pop("sine")])
    if "move" in kw:
        y0, y1, T = (float(v) for v in kw.pop("move"))
        reference = MoveReference(y0, y1, t0=0.0, T=T)
        kw.setdefault("y0", y0)
    return Scenario(reference=reference, **kw)


def load_spec(path) -> MonteCarloSpec:
    """Read and check the spec in ``path`` (TOML); a :class:`SpecError` names what is wrong."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError:
        raise SpecError(f"{path}: no such file or unreadable") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: not valid TOML ({exc})") from None
    try:
        return spec_from_dict(data, folder=path.parent, source=str(path))
    except SpecError as exc:
        raise SpecError(f"{path}: {exc}") from None


def parse_grid(text: str, bench) -> tuple:
    """``((name, paths, values, is_scale), ...)`` of ``"NAME=lo:hi:n,NAME=lo:hi:n"`` (1 or 2 axes).

    Every point is checked as its run would set it
    (:func:`~pneumatic_ctrl.studies.montecarlo.runs.refusal`): one the bench
    refuses is a :class:`SpecError` naming the values and the bench's rule,
    before any run.
    """
    import numpy as np

    from pneumatic_ctrl.plant.mismatch import ALIASES, field_paths
    axes = []
    for item in str(text).split(","):
        name, sep, rng = item.strip().partition("=")
        parts = rng.split(":")
        try:
            if not sep or len(parts) != 3:
                raise ValueError
            lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise SpecError(f"grid item {item.strip()!r}: must be NAME=LOW:HIGH:N") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and n >= 1 and (hi > lo or n == 1)):
            raise SpecError(f"grid item {item.strip()!r}: needs LOW < HIGH and N >= 1")
        name = name.strip()
        is_scale = name.endswith(SCALE_SUFFIX) and name[:-len(SCALE_SUFFIX)] in ALIASES
        if not is_scale and name in ALIASES:
            raise SpecError(f"grid item {item.strip()!r}: {name!r} is an alias of several "
                            f"fields; sweep its factor as {name}{SCALE_SUFFIX}")
        try:
            paths = field_paths(bench, name[:-len(SCALE_SUFFIX)] if is_scale else name,
                                what="grid", exclude=("filters", "sensors"),
                                alias_suffix=SCALE_SUFFIX)
        except ValueError as exc:
            raise SpecError(str(exc)) from None
        axes.append((name, paths, np.linspace(lo, hi, n), is_scale))
    if not 1 <= len(axes) <= 2:
        raise SpecError(f"grid {text!r}: one or two axes (NAME=LOW:HIGH:N, comma-separated)")
    if len(axes) == 2 and axes[0][0] == axes[1][0]:
        raise SpecError(f"grid {text!r}: the two axes name the same field")
    _check_points(bench, axes, text)
    return tuple(axes)


def _check_points(bench, axes, text):
    """Refuse a grid with a point the bench refuses, before any run (as a distribution's range).

    Every point is checked, not each axis alone: two values the bench takes
    apart may not go together (``F_C`` above ``F_S``). A point costs what
    building its bench does (measured 0.04 ms for one field, 0.26 ms for
    friction_scale and M, on a loaded 2-core machine), a run milliseconds.
    """
    import itertools

    from pneumatic_ctrl.studies.montecarlo.runs import refusal
    for point in itertools.product(*(a[2] for a in axes)):
        exc = refusal(bench, [(a[1], a[3], float(v)) for a, v in zip(axes, point)])
        if exc is None:
            continue
        shown = ", ".join(f"{a[0]} = {v:.6g}" for a, v in zip(axes, point))
        where = f"item {text.strip()!r}" if len(axes) == 1 else repr(text)
        raise SpecError(f"grid {where}: {shown} is a point the bench refuses ({exc}); "
                        "choose a range it takes")
