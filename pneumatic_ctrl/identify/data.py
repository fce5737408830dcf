"""Reading measured data: a CSV file with a header row of column names, SI units.

Lines that start with ``#`` are comments. A header may carry units in
brackets (``v [m/s]``), which are dropped. Every error names the file and,
for a bad value, the line.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = ["DataError", "read_columns"]


class DataError(ValueError):
    """Measured data that cannot be used: the message names the file and what is wrong."""


def _name(cell: str) -> str:
    return cell.split("[")[0].strip().strip('"').strip("'").strip()


def _unit(cell: str) -> str | None:
    if "[" not in cell:
        return None
    return cell.split("[", 1)[1].split("]")[0].replace(" ", "")


#: The SI unit each known column must be in, where a header gives one in brackets.
SI_UNITS = {"t": "s", "v": "m/s", "F": "N", "y": "m", "p": "Pa", "p1": "Pa", "p2": "Pa",
            "a": "m/s^2", "u": "V", "q": "kg/s"}


def read_columns(path, *, required, optional=(), alternatives=None, min_rows: int = 1,
                 words=(), increasing=None) -> dict:
    """The named columns of a measured CSV file, as float arrays.

    Parameters
    ----------
    path : path
    required : tuple of str
        Columns that must be there.
    optional : tuple of str
        Columns read when present.
    alternatives : str, optional
        How the expected columns are described in the error message
        (default ``required`` joined by commas).
    min_rows : int
        Fewest data rows accepted.
    words : tuple of str
        Required columns that hold words, not numbers (returned as lists of str).
    increasing : str, optional
        A column (time) that must increase from row to row.

    Raises
    ------
    DataError
        Missing file, missing columns (saying which were expected), a row with
        a value that is not a finite number (saying which line), a column
        ``increasing`` that does not (saying which line), or too few rows.
    """
    path = Path(path)
    try:
        # utf-8-sig drops the byte-order mark a spreadsheet writes
        text = path.read_text(encoding="utf-8-sig", errors="replace")
    except OSError:
        raise DataError(f"{path}: no such file, unreadable, or not a text file") from None
    lines = [(i + 1, line.strip()) for i, line in enumerate(text.splitlines())]
    lines = [(n, line) for n, line in lines if line and not line.startswith("#")]
    expected = alternatives or ",".join(required)
    if not lines:
        raise DataError(f"{path}: empty; expected a header line {expected}, then rows")
    header_line, header = lines[0]
    cells = header.split(",")
    names = [_name(c) for c in cells]
    for cell, name in zip(cells, names):
        unit = _unit(cell)
        want = SI_UNITS.get(name)
        if unit is not None and want is not None and unit != want.replace(" ", ""):
            raise DataError(f"{path}: column {name} is in [{unit}]: give it in {want} (the "
                            "columns are in SI units)")
    repeated = sorted({n for n in names if names.count(n) > 1 and n})
    if repeated:
        raise DataError(f"{path}: column {repeated[0]} appears twice in the header")
    missing = [c for c in (*words, *required) if c not in names]
    if missing:
        raise DataError(f"{path}: missing column{'s' if len(missing) > 1 else ''} "
                        f"{', '.join(missing)} (header line {header_line}: {header[:60]!r}); "
                        f"expected {expected}")
    wanted = [c for c in (*required, *optional) if c in names]
    index = {c: names.index(c) for c in wanted}
    rows, said = [], {c: [] for c in words}
    previous = None
    for n, line in lines[1:]:
        cells = line.split(",")
        if len(cells) != len(names):
            raise DataError(f"{path} line {n}: {len(cells)} values, the header has "
                            f"{len(names)}")
        for c in words:
            said[c].append(cells[names.index(c)].strip())
        try:
            values = [float(cells[index[c]]) for c in wanted]
        except ValueError:
            raise DataError(f"{path} line {n}: not a number in {line[:60]!r}") from None
        bad = [c for c, x in zip(wanted, values) if not math.isfinite(x)]
        if bad:
            raise DataError(f"{path} line {n}: {bad[0]} is not a finite number ({line[:60]!r})")
        if increasing is not None:
            now = values[wanted.index(increasing)]
            if previous is not None and not now > previous:
                raise DataError(f"{path} line {n}: {increasing} = {now!r} does not increase "
                                f"(the row before has {previous!r})")
            previous = now
        rows.append(values)
    if len(rows) < min_rows:
        raise DataError(f"{path}: {len(rows)} data rows, at least {min_rows} needed")
    data = np.array(rows, dtype=float).reshape(len(rows), len(wanted))
    return {**said, **{c: data[:, i] for i, c in enumerate(wanted)}}
