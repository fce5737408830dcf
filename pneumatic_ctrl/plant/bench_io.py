"""Reading and writing a bench as TOML, keeping the file's comments and provenance.

The file has one table per section (``[cylinder]``, ``[supply]``, ``[valve]``,
``[friction]``, ``[filters]``, and optionally ``[load]`` and ``[sensors]``) with the fields of
the matching dataclass, in SI units; ``[valve] law`` chooses the valve law
(default ``"polynomial"``, the paper's Eq. 3) and so the table's fields. A value
may also be a string with its unit (``L = "300 mm"``, ``ps = "6 bar gauge"``),
converted to the field's SI unit by :mod:`pneumatic_ctrl.plant.units` (needs
pint); ``[cylinder]`` may give ``bore`` and ``rod`` instead of the areas
(:func:`pneumatic_ctrl.plant.catalogue.piston_areas`).

:func:`bench_to_toml` writes each value with its unit, meaning and provenance as
a comment, so ``pneumatic-ctrl params > my_bench.toml`` is a starting point for
a user's own cylinder. A bench read from a file remembers the file
(:data:`SOURCE_NAME_KEY`, :data:`SOURCE_TEXT_KEY` in its provenance), and
writing it back carries the file's comments into the output: the header, the
comment lines of each section and above each key, and each key's own comment,
which became the value's provenance when read. A value that changed since
(an identification sets its new provenance) keeps the one it replaces as
``previously: VALUE, PROVENANCE`` (and the first of them as ``originally:``).
"""

from __future__ import annotations

import dataclasses
import os
import re
import tomllib
from pathlib import Path

from pneumatic_ctrl.plant.params import OPTIONAL_SECTIONS, SECTIONS, Bench
from pneumatic_ctrl.plant.units import parse_quantity
from pneumatic_ctrl.plant.valve_laws import VALVE_LAWS

__all__ = ["BenchFileError", "bench_from_toml", "load_bench", "bench_to_toml",
           "SOURCE_NAME_KEY", "SOURCE_TEXT_KEY"]

#: Provenance key of the name of the file a bench was read from (not a field: no section
#: is called ``file``, so :meth:`Bench.replace` and the identifications keep it).
SOURCE_NAME_KEY = "file.name"

#: Provenance key of the text of that file, which :func:`bench_to_toml` takes its
#: comments and the values' first provenance from.
SOURCE_TEXT_KEY = "file.text"

#: The first lines of every file :func:`bench_to_toml` writes.
STANDARD_HEADER = ("# pneumatic-ctrl bench: SI units throughout; pressures absolute.",
                   "# Edit the values for your own cylinder; commented keys are optional.")

#: Fields that are absolute pressures: a string value says ``abs`` or ``gauge``.
ABSOLUTE_PRESSURES = ("supply.ps", "supply.p0")

_SECTION_LINE = re.compile(r"^\[\s*([A-Za-z0-9_-]+)\s*\]\s*(?:#(.*))?$")
_KEY_LINE = re.compile(r"^([A-Za-z0-9_-]+)\s*=")
# the writer's own line for an optional field left unset: "# name =  # unit; meaning..."
_UNSET_LINE = re.compile(r"^# [A-Za-z_]\w* =  # ")

# the cylinder's keys that stand for its two areas (A: both; bore and rod: computed)
_AREA_KEYS = ("A", "bore", "rod")


class BenchFileError(ValueError):
    """A bench file that cannot be read: missing, malformed or invalid."""


def bench_from_toml(text: str, *, source: str = "<string>", intended=frozenset()) -> Bench:
    """Parse a bench from TOML text.

    A value is a number in the field's SI unit, or a string with its unit
    (``"300 mm"``; absolute pressures say ``abs`` or ``gauge``, gauge adding
    the file's ``supply.patm``). Each value's provenance is the key's comment
    in the file (the unit and meaning that :func:`bench_to_toml` writes left
    out) followed by ``read from SOURCE`` and, for a string, ``as 'TEXT'``; a
    comment that already says where the value was read from is kept as it is,
    so a value keeps its first file through any number of write cycles.
    ``intended`` is passed on to :class:`~pneumatic_ctrl.plant.params.Bench`:
    the ``"section.field"`` values meant although outside their plausible band.

    Raises
    ------
    BenchFileError
        On malformed TOML, a missing or unknown section or key, a value of the
        wrong type or dimension, or a value that breaks a rule of its
        dataclass. The message names the file, the key and the problem.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise BenchFileError(f"{source}: malformed TOML: {exc}") from None
    unknown = sorted(set(data) - set(SECTIONS))
    if unknown:
        raise BenchFileError(f"{source}: unknown section [{unknown[0]}]; "
                             f"expected {', '.join(SECTIONS)}")
    layout = _layout(text)
    sections = {}
    prov = {}
    for name in SECTIONS:
        if name not in data:
            if name in OPTIONAL_SECTIONS:
                prov.update({f"{name}.{f.name}": f.metadata["provenance"]
                             for f in dataclasses.fields(SECTIONS[name])
                             if "provenance" in f.metadata})
                continue
            raise BenchFileError(f"{source}: missing section [{name}]")
        table = data[name]
        if not isinstance(table, dict):
            raise BenchFileError(f"{source}: {name} must be a table [{name}]")
        table = dict(table)
        kind = _section_kind(source, name, table)
        fields = {f.name: f for f in dataclasses.fields(kind)}
        _check_keys(source, name, kind, fields, table)
        units = {k: f.metadata["unit"] for k, f in fields.items()}
        if name == "cylinder":
            units.update(A="m^2", bore="m", rod="m")
        quantities = _read_quantities(source, name, table, units)
        for key, value in table.items():
            rule = fields[key].metadata["rule"] if key in fields else "positive"
            _check_type(source, f"{name}.{key}", value, rule)
        words = {k: _own_words(c, units.get(k, ""), fields[k].metadata["doc"] if k in fields
                               else "")
                 for k, c in layout.section(name).inline.items()}
        if name == "cylinder":
            _cylinder_areas(source, table, quantities, words)
        try:
            sections[name] = kind(**table)
        except ValueError as exc:
            raise BenchFileError(f"{source}: {exc}") from None
        where = f"read from {source}"
        for key in table:
            if key not in fields:
                continue
            f, said = fields[key], words.get(key, "")
            if said and said == f.metadata.get("provenance") and table[key] == f.default:
                prov[f"{name}.{key}"] = said      # a default written out: still the default
            else:
                prov[f"{name}.{key}"] = _read_provenance(said, where, quantities.get(key))
        prov.update({f"{name}.{k}": f.metadata["provenance"] for k, f in fields.items()
                     if k not in table and "provenance" in f.metadata})
    prov[SOURCE_NAME_KEY], prov[SOURCE_TEXT_KEY] = source, text
    try:
        return Bench(**sections, provenance=prov, intended=intended)
    except ValueError as exc:
        raise BenchFileError(f"{source}: {exc}") from None


def _check_keys(source, name, kind, fields, table):
    """Refuse an unknown key, two ways of giving the areas at once, or a missing key."""
    allowed = set(fields) | (set(_AREA_KEYS) if name == "cylinder" else set())
    extra = sorted(set(table) - allowed)
    if extra:
        raise BenchFileError(f"{source}: unknown key {name}.{extra[0]}"
                             f"{_other_law_hint(name, extra[0], kind)}; "
                             f"expected {', '.join(_keys(name, kind))}")
    required = [k for k, f in fields.items()
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    if name == "cylinder":
        ways = {"A": "A", "A1": "A1", "A2": "A1", "bore": "bore", "rod": "bore"}
        seen = []
        for k in table:
            if k in ways and ways[k] not in seen:
                seen.append(ways[k])
        if len(seen) > 1:
            first, second = (next(k for k in table if ways.get(k) == w) for w in seen[:2])
            raise BenchFileError(f"{source}: cylinder.{first} and cylinder.{second} both "
                                 "given: give the areas one way: A (both areas, A1 = A2 = A), "
                                 "A1 and A2, or bore and rod")
        for a, b in (("bore", "rod"), ("rod", "bore")):
            if a in table and b not in table:
                raise BenchFileError(f"{source}: cylinder.{a} without cylinder.{b}: give both "
                                     "(rod = 0 for a rodless cylinder)")
        required = [k for k in required if k not in ("A1", "A2")]
        if not any(k in table for k in ("A", "bore")):
            required = ["A1", "A2"] + required
    missing = [k for k in required if k not in table]
    if missing:
        hint = (" (or cylinder.A for both areas, or cylinder.bore and cylinder.rod)"
                if missing[0] in ("A1", "A2") else "")
        raise BenchFileError(f"{source}: missing key {name}.{missing[0]}{hint}")


def _read_quantities(source, name, table, units):
    """Replace each string value with its SI number; ``{key: Quantity}`` of those replaced."""
    patm = None                                         # gauge is for [supply] only
    keys = sorted(table, key=lambda k: k != "patm")     # patm first: gauge adds it
    quantities = {}
    for key in keys:
        value = table[key]
        if isinstance(value, str) and key in units:
            path = f"{name}.{key}"
            try:
                q = parse_quantity(value, units[key], name=path,
                                   absolute_pressure=path in ABSOLUTE_PRESSURES,
                                   patm=patm, patm_name="supply.patm")
            except ValueError as exc:
                raise BenchFileError(f"{source}: {exc}") from None
            quantities[key], table[key] = q, q.value
        if name == "supply" and key == "patm" and _is_number(table[key]):
            patm = float(table[key])
    return quantities


def _cylinder_areas(source, table, quantities, words):
    """Turn ``A`` or ``bore`` and ``rod`` into ``A1`` and ``A2``, with their provenance words."""
    def said(key):
        q = quantities.get(key)
        return q.described() if q is not None else repr(table[key])
    if "A" in table:
        table["A1"] = table["A2"] = table.pop("A")
        if "A" in quantities:
            quantities["A1"] = quantities["A2"] = quantities.pop("A")
        for side in ("A1", "A2"):
            words[side] = words.get("A", "")
    elif "bore" in table:
        from pneumatic_ctrl.plant.catalogue import piston_areas
        try:
            table["A1"], table["A2"] = piston_areas(table["bore"], table["rod"])
        except ValueError as exc:
            raise BenchFileError(f"{source}: cylinder.{exc}") from None
        bore, rod = said("bore"), said("rod")
        own = "; ".join(w for w in (words.get("bore", ""), words.get("rod", "")) if w)
        words["A1"] = "; ".join(w for w in (own, f"derived: pi/4 bore^2, bore = {bore}") if w)
        words["A2"] = "; ".join(w for w in (own, f"derived: pi/4 (bore^2 - rod^2), bore = "
                                                 f"{bore}, rod = {rod}") if w)
        for key in ("bore", "rod"):
            del table[key]
            quantities.pop(key, None)


def _read_provenance(words, where, quantity):
    """The provenance of a value read from a file: its comment's words, then where from."""
    if quantity is not None:
        where += f" as {quantity.described()}"
    elif "read from " in words:
        return words      # written by bench_to_toml from an earlier file: keep that file
    return f"{words}; {where}" if words else where


def _own_words(comment, unit, doc):
    """A key's comment less what :func:`bench_to_toml` writes before the provenance.

    ``"m; stroke. read from a.toml"`` -> ``"read from a.toml"``; a user's
    ``"m^3; assumed: 3 cm^3 in the end cap"`` -> ``"assumed: 3 cm^3 in the end cap"``.
    """
    c = comment.strip()
    written = f"{unit}; {doc}"
    if doc and c.startswith(written):
        c = c[len(written):]
        c = c[1:] if c.startswith(".") else c
    elif unit and c.startswith(f"{unit};"):
        c = c[len(unit) + 1:]
    elif c == unit:
        c = ""
    return c.strip()


@dataclasses.dataclass(frozen=True)
class _SectionLayout:
    """The comments of one section: above its header, on it, above and on each key, after."""

    before: tuple = ()
    header: str = ""
    above: tuple = ()          # ((key, (line, ...)), ...)
    inline: dict = dataclasses.field(default_factory=dict)
    trailing: tuple = ()


@dataclasses.dataclass(frozen=True)
class _Layout:
    """The comments of a bench file, less the lines :func:`bench_to_toml` writes itself."""

    header: tuple = ()
    sections: dict = dataclasses.field(default_factory=dict)

    def section(self, name) -> _SectionLayout:
        return self.sections.get(name, _SectionLayout())


def _layout(text: str) -> _Layout:
    """Where each comment of ``text`` stands.

    Comment lines before the first section are the header; in a section, comment
    lines go with the key below them, or, after the last key, with the section
    header below them when no blank line parts them (else they close the
    section). Lines the writer makes itself (its header, the lines of unset
    optional keys) are left out, so that they are not doubled on the next write.
    """
    header, sections, current, pending, gap = [], {}, None, [], False
    for raw in text.splitlines():
        line = raw.strip()
        if not line:
            if current is None:
                header.append("")
            gap = bool(pending)
            continue
        if line.startswith("#"):
            if current is None:
                if line not in STANDARD_HEADER:
                    header.append(line)
            elif not _UNSET_LINE.match(line):
                pending.append(line)
                gap = False
            continue
        match = _SECTION_LINE.match(line)
        if match:
            before = ()
            if current is not None:
                if gap:
                    current["trailing"] += pending
                else:
                    before = tuple(pending)
            pending, gap = [], False
            current = sections.setdefault(match.group(1), {
                "before": before, "header": (match.group(2) or "").strip(), "above": [],
                "inline": {}, "trailing": []})
            continue
        match = _KEY_LINE.match(line)
        if match and current is not None:
            key = match.group(1)
            if pending:
                current["above"].append((key, tuple(pending)))
            pending, gap = [], False
            comment = _split_comment(line)
            if comment:
                current["inline"][key] = comment
        # else: a continuation line of a multi-line value (its comments are not kept)
    if current is not None:
        current["trailing"] += pending
    while header and not header[0]:
        header.pop(0)
    while header and not header[-1]:
        header.pop()
    return _Layout(header=tuple(header), sections={
        name: _SectionLayout(before=s["before"], header=s["header"], above=tuple(s["above"]),
                             inline=s["inline"], trailing=tuple(s["trailing"]))
        for name, s in sections.items()})


def _split_comment(line: str) -> str:
    """The comment of a TOML line (after a ``#`` outside strings), or ``""``."""
    quote, i = None, 0
    while i < len(line):
        ch = line[i]
        if quote:
            if ch == "\\" and quote == '"':
                i += 1
            elif ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            return line[i + 1:].strip()
        i += 1
    return ""


def _section_kind(source, name, table):
    """The dataclass of a table; the ``[valve]`` one chosen (and removed) by its ``law`` key."""
    if name != "valve":
        return SECTIONS[name]
    law = table.pop("law", "polynomial")
    if not isinstance(law, str) or law not in VALVE_LAWS:
        raise BenchFileError(f"{source}: valve.law = {law!r}: must be one of "
                             f"{', '.join(VALVE_LAWS)}")
    return VALVE_LAWS[law].params


def _keys(name, kind):
    keys = [f.name for f in dataclasses.fields(kind)]
    if name == "valve":
        keys = ["law"] + keys
    if name == "cylinder":
        keys = ["A (or A1, A2, or bore, rod)"] + [k for k in keys if k not in ("A1", "A2")]
    return keys


def _other_law_hint(section, key, kind):
    if section != "valve":
        return ""
    for law in VALVE_LAWS.values():
        if law.params is not kind and key in {f.name for f in dataclasses.fields(law.params)}:
            return (f" for law {kind.law!r}: it belongs to law {law.name!r} "
                    f"(set valve.law = {law.name!r} to use it)")
    return ""


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _check_type(source, key, value, rule):
    if rule == "cubic":
        if not (isinstance(value, list) and len(value) == 4 and all(map(_is_number, value))):
            raise BenchFileError(f"{source}: {key} = {value!r}: must be a list of 4 numbers "
                                 "[c0, c1, c2, c3]")
    elif not _is_number(value):
        raise BenchFileError(f"{source}: {key} = {value!r}: must be a number, "
                             f"got {type(value).__name__}")


def load_bench(path) -> Bench:
    """Read a bench from a TOML file (see :func:`bench_from_toml`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise BenchFileError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise BenchFileError(f"{path}: cannot read: {exc}") from None
    return bench_from_toml(text, source=str(path))


def _fmt(value) -> str:
    if isinstance(value, tuple):
        return "[" + ", ".join(repr(float(c)) for c in value) + "]"
    return repr(float(value))


def _said(value, unit) -> str:
    """A value as a provenance quotes it (6 digits): ``20 N``, ``[0, 1, 0, 0]``, ``unset``."""
    if value is None:
        return "unset"
    if isinstance(value, tuple):
        return "[" + ", ".join(f"{c:.6g}" for c in value) + "]"
    return f"{value:.6g}" + ("" if unit == "1" else f" {unit}")


@dataclasses.dataclass(frozen=True)
class _Source:
    """The file a bench was read from: its comments, and its values as read (or None)."""

    layout: _Layout
    read: Bench | None

    @classmethod
    def of(cls, bench):
        name = bench.provenance.get(SOURCE_NAME_KEY, "<string>")
        text = bench.provenance[SOURCE_TEXT_KEY]
        try:
            read = bench_from_toml(text, source=name, intended=bench.intended)
        except BenchFileError:      # e.g. pint since uninstalled: keep the comments only
            read = None
        return cls(_layout(text), read)

    def provenance(self, path, value, now, unit) -> str:
        """The provenance to write for ``path``, which has ``value`` and provenance ``now``."""
        if self.read is None:
            return now
        section, key = path.split(".")
        read = getattr(self.read, section)
        if key not in {f.name for f in dataclasses.fields(read)}:
            return now                          # another valve law's field
        old, said = getattr(read, key), self.read.provenance.get(path, "")
        if value == old and now in (said, ""):
            return said
        if now == said:     # the file's words, about the value it had, not about this one
            now = ""
        return _previously(now or "changed after the file was read (no provenance given)",
                           _said(old, unit), said)


def _previously(now, old_value, said) -> str:
    """``now; previously: OLD, SAID`` with at most one earlier value kept, as ``originally``."""
    head, sep, rest = said.partition("; previously: ")
    if not sep:
        return f"{now}; previously: {old_value}" + (f", {said}" if said else "")
    first = rest.partition("; originally: ")[2] or rest
    return f"{now}; previously: {old_value}, {head}; originally: {first}"


def bench_to_toml(bench: Bench, *, keep_comments: bool = True) -> str:
    """The bench as TOML, each value followed by its unit, meaning and provenance.

    ``bench_from_toml(bench_to_toml(b)) == b`` holds exactly: floats are
    written with ``repr``, which round-trips. Optional fields left unset are
    written as comments, ready to be filled in.

    Parameters
    ----------
    bench : Bench
        The bench to write.
    keep_comments : bool
        For a bench read from a file (:func:`bench_from_toml`), carry that
        file's comments into the output: its header after the writer's, each
        section's comment lines and header comment, the comment lines above
        each key; each key's own comment is in its provenance. A value whose
        value or provenance changed since it was read is written with its new
        provenance and ``previously: OLD VALUE, OLD PROVENANCE``. False: the
        plain form, as for a bench made in Python.
    """
    source = (_Source.of(bench) if keep_comments and SOURCE_TEXT_KEY in bench.provenance
              else None)
    layout = source.layout if source is not None else _Layout()
    lines = list(STANDARD_HEADER) + list(layout.header)
    for name in SECTIONS:
        section = getattr(bench, name)
        kept = layout.section(name)
        above = {}
        for key, comments in kept.above:
            # a comment over A, bore or rod goes over A1, which they give
            above.setdefault("A1" if key in _AREA_KEYS else key, []).extend(comments)
        lines += ["", *kept.before, f"[{name}]" + (f"  # {kept.header}" if kept.header else "")]
        if name == "valve":
            lines += above.pop("law", [])
            own = kept.inline.get("law", "")
            own = own.split(". ", 1)[1] if own.startswith("valve law: ") and ". " in own else (
                "" if own.startswith("valve law: ") else own)
            lines.append(f'law = "{section.law}"  # valve law: ' + ", ".join(VALVE_LAWS)
                         + (f". {own}" if own else ""))
        for f in dataclasses.fields(section):
            meta = f.metadata
            path = f"{name}.{f.name}"
            value = getattr(section, f.name)
            prov = bench.provenance.get(path, "")
            if source is not None:
                prov = source.provenance(path, value, prov, meta["unit"])
            comment = f"{meta['unit']}; {meta['doc']}" + (f". {prov}" if prov else "")
            lines += above.pop(f.name, [])
            if value is None:
                lines.append(f"# {f.name} =  # {comment}")
            else:
                lines.append(f"{f.name} = {_fmt(value)}  # {comment}")
        for comments in above.values():       # over keys no longer written (another law's)
            lines += comments
        lines += kept.trailing
    return "\n".join(lines) + "\n"


def write_text_atomic(path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file, so a crash leaves the old file."""
    write_bytes_atomic(path, text.encode("utf-8"))


def write_bytes_atomic(path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder, then rename.

    A crash or an error part-way leaves the previous file as it was (and no
    temporary file behind).
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
