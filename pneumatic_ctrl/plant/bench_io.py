"""Reading and writing a bench as TOML.

The file has one table per section (``[cylinder]``, ``[supply]``, ``[valve]``,
``[friction]``, ``[filters]``, and optionally ``[load]`` and ``[sensors]``) with the fields of
the matching dataclass, in SI units; ``[valve] law`` chooses the valve law
(default ``"polynomial"``, the paper's Eq. 3) and so the table's fields. :func:`bench_to_toml` writes each value with its unit
and provenance as a comment, so ``pneumatic-ctrl params > my_bench.toml`` is
a starting point for a user's own cylinder.
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
from pathlib import Path

from pneumatic_ctrl.plant.params import OPTIONAL_SECTIONS, SECTIONS, Bench
from pneumatic_ctrl.plant.valve_laws import VALVE_LAWS

__all__ = ["BenchFileError", "bench_from_toml", "load_bench", "bench_to_toml"]


class BenchFileError(ValueError):
    """A bench file that cannot be read: missing, malformed or invalid."""


def bench_from_toml(text: str, *, source: str = "<string>") -> Bench:
    """Parse a bench from TOML text.

    Raises
    ------
    BenchFileError
        On malformed TOML, a missing or unknown section or key, a value of the
        wrong type, or a value that breaks a rule of its dataclass. The
        message names the file, the key and the problem.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise BenchFileError(f"{source}: malformed TOML: {exc}") from None
    unknown = sorted(set(data) - set(SECTIONS))
    if unknown:
        raise BenchFileError(f"{source}: unknown section [{unknown[0]}]; "
                             f"expected {', '.join(SECTIONS)}")
    sections = {}
    read = []
    defaults = {}
    for name in SECTIONS:
        if name not in data:
            if name in OPTIONAL_SECTIONS:
                continue
            raise BenchFileError(f"{source}: missing section [{name}]")
        table = data[name]
        if not isinstance(table, dict):
            raise BenchFileError(f"{source}: {name} must be a table [{name}]")
        table = dict(table)
        kind = _section_kind(source, name, table)
        fields = {f.name: f for f in dataclasses.fields(kind)}
        allowed = set(fields) | ({"A"} if name == "cylinder" else set())
        extra = sorted(set(table) - allowed)
        if extra:
            raise BenchFileError(f"{source}: unknown key {name}.{extra[0]}"
                                 f"{_other_law_hint(name, extra[0], kind)}; "
                                 f"expected {', '.join(_keys(name, kind))}")
        if name == "cylinder" and "A" in table:
            both = [k for k in ("A1", "A2") if k in table]
            if both:
                raise BenchFileError(f"{source}: cylinder.A and cylinder.{both[0]} both given: "
                                     "A means both areas (A1 = A2 = A); give A, or A1 and A2")
        required = [k for k, f in fields.items()
                    if f.default is dataclasses.MISSING
                    and f.default_factory is dataclasses.MISSING]
        if name == "cylinder":
            required = [k for k in required if k not in ("A1", "A2")]
            if "A" not in table:
                required = ["A1", "A2"] + required
        missing = [k for k in required if k not in table]
        if missing:
            hint = " (or cylinder.A for both areas)" if missing[0] in ("A1", "A2") else ""
            raise BenchFileError(f"{source}: missing key {name}.{missing[0]}{hint}")
        for key, value in table.items():
            rule = fields[key].metadata["rule"] if key in fields else "positive"
            _check_type(source, f"{name}.{key}", value, rule)
        try:
            sections[name] = kind(**table)
        except ValueError as exc:
            raise BenchFileError(f"{source}: {exc}") from None
        read += [f"{name}.{key}" for key in table if key != "A"]
        if name == "cylinder" and "A" in table:
            read += ["cylinder.A1", "cylinder.A2"]
        defaults.update({f"{name}.{k}": f.metadata["provenance"] for k, f in fields.items()
                         if k not in table and "provenance" in f.metadata})
    for name in OPTIONAL_SECTIONS:
        if name not in data:
            defaults.update({f"{name}.{f.name}": f.metadata["provenance"]
                             for f in dataclasses.fields(SECTIONS[name])
                             if "provenance" in f.metadata})
    prov = {**defaults, **{key: f"read from {source}" for key in read}}
    # a value an identification wrote says so in its comment: keep where it came from
    for key, note in _identified_notes(text).items():
        if key in prov:
            prov[key] = f"read from {source}; {note}"
    try:
        return Bench(**sections, provenance=prov)
    except ValueError as exc:
        raise BenchFileError(f"{source}: {exc}") from None


def _identified_notes(text: str) -> dict:
    """``"section.key" -> "identified from ..."`` for each value whose comment says so."""
    notes, section = {}, None
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("[") and stripped.endswith("]"):
            section = stripped[1:-1].strip()
            continue
        if section is None or "=" not in stripped or stripped.startswith("#"):
            continue
        key = stripped.split("=", 1)[0].strip()
        _, hash_, comment = stripped.partition("#")
        where = comment.find("identified from ")
        if hash_ and where >= 0:
            notes[f"{section}.{key}"] = comment[where:].strip()
    return notes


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
        keys = ["A (or A1, A2)"] + [k for k in keys if k not in ("A1", "A2")]
    return keys


def _other_law_hint(section, key, kind):
    if section != "valve":
        return ""
    for law in VALVE_LAWS.values():
        if law.params is not kind and key in {f.name for f in dataclasses.fields(law.params)}:
            return (f" for law {kind.law!r}: it belongs to law {law.name!r} "
                    f"(set valve.law = {law.name!r} to use it)")
    return ""


def _check_type(source, key, value, rule):
    def is_number(x):
        return isinstance(x, (int, float)) and not isinstance(x, bool)
    if rule == "cubic":
        if not (isinstance(value, list) and len(value) == 4 and all(map(is_number, value))):
            raise BenchFileError(f"{source}: {key} = {value!r}: must be a list of 4 numbers "
                                 "[c0, c1, c2, c3]")
    elif not is_number(value):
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


def bench_to_toml(bench: Bench) -> str:
    """The bench as TOML, each value followed by its unit, meaning and provenance.

    ``bench_from_toml(bench_to_toml(b)) == b`` holds exactly: floats are
    written with ``repr``, which round-trips. Optional fields left unset are
    written as comments, ready to be filled in.
    """
    lines = ["# pneumatic-ctrl bench: SI units throughout; pressures absolute.",
             "# Edit the values for your own cylinder; commented keys are optional."]
    for name in SECTIONS:
        section = getattr(bench, name)
        lines += ["", f"[{name}]"]
        if name == "valve":
            lines.append(f'law = "{section.law}"  # valve law: '
                         + ", ".join(VALVE_LAWS))
        for f in dataclasses.fields(section):
            meta = f.metadata
            prov = bench.provenance.get(f"{name}.{f.name}", "")
            comment = f"{meta['unit']}; {meta['doc']}" + (f". {prov}" if prov else "")
            value = getattr(section, f.name)
            if value is None:
                lines.append(f"# {f.name} =  # {comment}")
            else:
                lines.append(f"{f.name} = {_fmt(value)}  # {comment}")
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
