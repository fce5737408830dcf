"""A study that survives its end: runs.csv made durable batch by batch, the signals, resuming.

* :class:`RunsFile` writes ``runs.csv`` itself (no temporary file): the
  header when the runs start, then each finished batch's rows, complete
  lines in run order, flushed and ``fsync``'d before the next batch is
  awaited. Whatever ends the process, even ``SIGKILL``, the file holds the
  header and complete rows; what is missing is the batches in flight.
* :class:`StopSignals` makes ``SIGINT``, ``SIGTERM`` and ``SIGHUP`` stop a
  study as Ctrl-C does (a :class:`Stopped` in the main thread), never in the
  middle of writing a batch, and puts the previous handlers back afterwards.
  A study stopped so raises :class:`StudyInterrupted`, which says how many
  runs were saved.
* :func:`read_saved` reads the runs.csv an interrupted study left, checks
  that it is this study's (the header, each row's run index and its drawn or
  grid values) and returns what the study needs to run only the missing runs.
"""

from __future__ import annotations

import csv
import math
import os
import signal
import threading
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from pneumatic_ctrl.studies.montecarlo.runs import RESULT_COLUMNS

__all__ = ["RunsFile", "StopSignals", "Stopped", "StudyInterrupted", "ResumeMismatch",
           "SavedRuns", "read_saved", "header_line", "row_line", "value_cell", "SIGNALS",
           "exit_status"]

#: The signals that stop a study cleanly: Ctrl-C, ``kill``/``timeout``/a CI cancel, a closed
#: terminal. (``SIGKILL`` cannot be caught: runs.csv is made durable batch by batch for it.)
SIGNALS = ("SIGINT", "SIGTERM", "SIGHUP")


def exit_status(signum: int) -> int:
    """The exit status of a process a signal stopped: 128 + its number, as shells report it."""
    return 128 + int(signum)


def value_cell(v: float) -> str:
    """A drawn or grid value as runs.csv writes it: 10 significant digits."""
    return f"{v:.10g}"


def _result_cell(v) -> str:
    if isinstance(v, float):
        return value_cell(v)
    # one line per row, always: resuming reads runs.csv line by line
    text = " ".join(str(v).splitlines())
    return '"' + text.replace('"', "'") + '"' if "," in text else text


def header_line(value_columns) -> str:
    """runs.csv's first line, its newline included."""
    return ",".join(["run", *value_columns, *RESULT_COLUMNS]) + "\n"


def row_line(index, values, result) -> str:
    """One run's line of runs.csv, its newline included."""
    return ",".join([str(index), *(value_cell(v) for v in values),
                     *(_result_cell(result[c]) for c in RESULT_COLUMNS)]) + "\n"


class Stopped(KeyboardInterrupt):
    """A signal asked the study to stop (a KeyboardInterrupt, so that it stops any run)."""

    def __init__(self, signum):
        self.signum = signum
        super().__init__(f"stopped by {signal.Signals(signum).name}")


class StudyInterrupted(KeyboardInterrupt):
    """A study stopped by a signal after saving ``saved`` of its ``runs`` runs in ``path``.

    Attributes
    ----------
    signum : int
        The signal (``signal.SIGINT`` for a KeyboardInterrupt without one).
    saved : int
        Rows in ``path``: runs 0 to ``saved - 1``, complete.
    runs : int
        The study's runs.
    path : pathlib.Path
        Its runs.csv.
    """

    def __init__(self, signum, saved, runs, path):
        self.signum, self.saved, self.runs, self.path = int(signum), saved, runs, Path(path)
        name = signal.Signals(self.signum).name
        super().__init__(f"interrupted by {name}: {saved} of {runs} runs saved in {self.path}"
                         if saved else f"interrupted by {name} before any run was saved")


class ResumeMismatch(ValueError):
    """The runs.csv to resume from is not this study's: the message says where it differs."""


class StopSignals:
    """While entered, :data:`SIGNALS` stop the study: the first raises :class:`Stopped`.

    Only a signal whose handler is Python's default is taken over: one the
    application handles itself, or ignores (``nohup`` ignores ``SIGHUP``), is
    left to it. The previous handlers are put back on exit. Outside the main
    thread (where Python runs handlers) nothing is installed.

    Inside :meth:`holding` (a batch being written) a signal is only noted,
    and raised when the block ends, so that a row is never cut. After the
    first, further signals are noted, not raised: the study is already
    stopping, closing its cluster.
    """

    def __init__(self):
        self.received = None
        self._previous = {}
        self._holding = False
        self._raised = False

    def __enter__(self):
        if threading.current_thread() is not threading.main_thread():
            return self
        for name in SIGNALS:
            signum = getattr(signal, name, None)       # no SIGHUP on Windows
            if signum is None:
                continue
            previous = signal.getsignal(signum)
            if previous not in (signal.SIG_DFL, signal.default_int_handler):
                continue
            signal.signal(signum, self._handle)
            self._previous[signum] = previous
        return self

    def __exit__(self, *exc):
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)
        self._previous.clear()
        return False

    def _handle(self, signum, frame):
        if self.received is None:
            self.received = signum
        if not (self._holding or self._raised):
            self._raised = True
            raise Stopped(signum)

    @property
    def signum(self) -> int:
        """The signal received, ``SIGINT`` if none (a KeyboardInterrupt raised otherwise)."""
        return signal.SIGINT if self.received is None else self.received

    @contextmanager
    def holding(self):
        """A block no signal interrupts: one received meanwhile is raised when it ends."""
        self._holding = True
        try:
            yield
        finally:
            self._holding = False
        if self.received is not None and not self._raised:
            self._raised = True
            raise Stopped(self.received)

    @contextmanager
    def as_study(self, path, runs, saved):
        """Turn a KeyboardInterrupt in the block into :class:`StudyInterrupted`.

        ``saved`` is called then: the number of rows runs.csv holds.
        """
        try:
            yield
        except StudyInterrupted:
            raise
        except KeyboardInterrupt:
            raise StudyInterrupted(self.signum, saved(), runs, path) from None


def _fsync_folder(folder):
    # the new file's entry in its folder is durable too (POSIX; Windows cannot open folders)
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


class RunsFile:
    """runs.csv written in place: the header, then whole batches, each flushed and fsync'd.

    Parameters
    ----------
    path : pathlib.Path
        The file.
    header : str
        Its first line (:func:`header_line`).
    keep : int or None
        None: a new file (an existing one is replaced). Otherwise the byte
        length of the part an interrupted study saved (:attr:`SavedRuns.size`):
        the file is cut there and the new rows follow.
    saved : int
        The rows that part holds.
    """

    def __init__(self, path, header, keep=None, saved=0):
        self.path = Path(path)
        self.count = saved
        if keep is None:
            self.f = open(self.path, "wb")
            self.f.write(header.encode())
            self._sync()
            _fsync_folder(self.path.parent)
        else:
            self.f = open(self.path, "r+b")
            self.f.truncate(keep)
            self.f.seek(keep)
            self._sync()

    def _sync(self):
        self.f.flush()
        os.fsync(self.f.fileno())

    def write_batch(self, rows):
        """Append ``rows`` (``(index, values, result)``), in one write, and make them durable.

        A process killed during the write leaves complete lines: the kernel has
        the bytes of a ``write`` call once it returns, and a batch is one call.
        """
        text = "".join(row_line(i, v, r) for i, v, r in rows)
        self.f.write(text.encode())
        self._sync()
        self.count += len(rows)

    def close(self):
        """Close the file (every batch written is already on disk)."""
        self.f.close()


@dataclass(frozen=True)
class SavedRuns:
    """What an interrupted study's runs.csv holds, checked against the study.

    ``rows`` are ``(index, rms [mm] or nan, outcome)`` of runs 0 to
    ``len(rows) - 1``; ``size`` is the byte length of the header and those rows
    (0: not even the header, start afresh). What follows them, a line a kill
    cut or runs lost to dead workers and those after them, is run again:
    ``dropped`` such lines. ``last_line`` is the last row's text.
    """

    rows: tuple
    size: int
    last_line: str
    dropped: int


def read_saved(path, header, runs, expected_values) -> SavedRuns:
    """Read the runs.csv of an interrupted study and check it is this study's.

    Parameters
    ----------
    path : pathlib.Path
        The runs.csv.
    header : str
        The header this study writes (:func:`header_line`).
    runs : int
        The study's runs.
    expected_values : callable
        ``expected_values(index)``: the values run ``index`` has (drawn from
        the seed, or the grid's point), a tuple of floats in column order.

    Returns
    -------
    SavedRuns

    Raises
    ------
    ResumeMismatch
        The header, a row's run index or values differ from this study's, a
        row is malformed, or the file holds more runs than the study.
    """
    data = Path(path).read_bytes()
    lines = data.split(b"\n")
    # the last element is what follows the last newline: empty, or a line a kill cut
    complete, tail = lines[:-1], lines[-1]
    if not complete and header.encode().startswith(tail):
        return SavedRuns((), 0, "", 0)      # killed while the header was written: start
    if not complete:
        raise ResumeMismatch(f"{path}: no complete header line: not a runs.csv this "
                             "study wrote")
    got_header = complete[0].decode(errors="replace") + "\n"
    if got_header != header:
        raise ResumeMismatch(f"{path}: its columns are {got_header.strip()!r}, this study "
                             f"writes {header.strip()!r}: not this study's runs")
    rows, size, last = [], len(complete[0]) + 1, ""
    n_values = len(header.split(",")) - 1 - len(RESULT_COLUMNS)
    stop = False
    for k, raw in enumerate(complete[1:]):
        text = raw.decode(errors="replace")
        cells = next(csv.reader([text]), [])
        where = f"{path}, line {k + 2}"
        if len(cells) != len(header.split(",")):
            raise ResumeMismatch(f"{where}: {len(cells)} cells, the header has "
                                 f"{len(header.split(','))}: not a row this study wrote")
        if cells[0] != str(k):
            raise ResumeMismatch(f"{where}: run {cells[0]!r} where run {k} belongs: "
                                 "not this study's runs")
        if k >= runs:
            raise ResumeMismatch(f"{path}: holds more runs than the study's {runs}; "
                                 "ask for at least as many")
        want = [value_cell(v) for v in expected_values(k)]
        got = cells[1:1 + n_values]
        if got != want:
            j = next(j for j, (a, b) in enumerate(zip(got, want)) if a != b)
            name = header.split(",")[1 + j]
            raise ResumeMismatch(f"{where}: run {k} has {name} = {got[j]}, this study's "
                                 f"run {k} has {name} = {want[j]}: not this study's runs "
                                 "(another seed, spec or grid?)")
        result = dict(zip(RESULT_COLUMNS, cells[1 + n_values:]))
        if stop or result["outcome"].startswith("lost"):
            # a batch no worker finished is not a result: it and what follows run again
            stop = True
            continue
        try:
            rms = float(result["rms_error_mm"])
        except ValueError:
            raise ResumeMismatch(f"{where}: rms_error_mm = {result['rms_error_mm']!r} is "
                                 "not a number: not a row this study wrote") from None
        rows.append((k, rms if result["outcome"] == "ok" else math.nan, result["outcome"]))
        size += len(raw) + 1
        last = text + "\n"
    dropped = len(complete) - 1 - len(rows) + (1 if tail else 0)
    return SavedRuns(tuple(rows), size, last, dropped)
