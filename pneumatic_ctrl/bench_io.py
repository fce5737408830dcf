"""Reading and writing a bench as TOML.

The file has one table per section (``[cylinder]``, ``[supply]``, ``[valve]``,
``[friction]``, ``[filters]``) and exactly the fields of the matching
dataclass, in SI units. :func:`bench_to_toml` writes each value with its unit
and provenance as a comment, so ``pneumatic-ctrl params > my_bench.toml`` is
a starting point for a user's own cylinder.
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
from pathlib import Path

from .params import SECTIONS, Bench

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
    for name, kind in SECTIONS.items():
        if name not in data:
            raise BenchFileError(f"{source}: missing section [{name}]")
        table = data[name]
        if not isinstance(table, dict):
            raise BenchFileError(f"{source}: {name} must be a table [{name}]")
        fields = {f.name: f for f in dataclasses.fields(kind)}
        extra = sorted(set(table) - set(fields))
        if extra:
            raise BenchFileError(f"{source}: unknown key {name}.{extra[0]}; "
                                 f"expected {', '.join(fields)}")
        missing = [k for k in fields if k not in table]
        if missing:
            raise BenchFileError(f"{source}: missing key {name}.{missing[0]}")
        for key, value in table.items():
            _check_type(source, f"{name}.{key}", value, fields[key].metadata["rule"])
        try:
            sections[name] = kind(**table)
        except ValueError as exc:
            raise BenchFileError(f"{source}: {exc}") from None
    prov = {f"{name}.{f.name}": f"read from {source}"
            for name, kind in SECTIONS.items() for f in dataclasses.fields(kind)}
    return Bench(**sections, provenance=prov)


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
    written with ``repr``, which round-trips.
    """
    lines = ["# pneumatic-ctrl bench: SI units throughout; pressures absolute.",
             "# Edit the values for your own cylinder; every key is required."]
    for name, kind in SECTIONS.items():
        section = getattr(bench, name)
        lines += ["", f"[{name}]"]
        for f in dataclasses.fields(kind):
            meta = f.metadata
            prov = bench.provenance.get(f"{name}.{f.name}", "")
            comment = f"{meta['unit']}; {meta['doc']}" + (f". {prov}" if prov else "")
            lines.append(f"{f.name} = {_fmt(getattr(section, f.name))}  # {comment}")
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
