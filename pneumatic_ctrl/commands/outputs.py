"""Where a command's results go: JSON on stdout, files and folders checked first, progress.

An output file or folder is checked (:func:`check_out_file`,
:func:`check_out_dir`) before any work starts, so that a long run is not
lost to a path it could not write; progress goes to stderr only when a
person watches it (:func:`progress_stream`).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from pneumatic_ctrl.commands.usage import UsageError

__all__ = ["print_json", "save_failed_run", "can_create_in", "check_out_file", "check_out_dir",
           "progress_stream", "progress_bar"]


def save_failed_run(exc, out) -> None:
    """Save the trajectory a failed run carries to ``out`` (if given) and say so in ``exc``.

    ``exc`` is the :class:`~pneumatic_ctrl.core.errors.SimulationError`; its
    message, printed by the command line, gains "trajectory up to then saved to OUT".
    """
    if out:
        exc.result.save(out)
        exc.args = (f"{exc.args[0]}; trajectory up to then saved to {out}",)


def print_json(data):
    """Write ``data`` to stdout as indented JSON, one newline after it.

    Parameters
    ----------
    data : object
        Anything :func:`json.dump` takes.
    """
    json.dump(data, sys.stdout, indent=2, default=_plain)
    sys.stdout.write("\n")


def _plain(value):
    """A numpy scalar as the Python number or bool it holds (json.dump's ``default``)."""
    import numpy as np
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"Object of type {type(value).__name__} is not JSON serializable")


def can_create_in(folder) -> bool:
    """Whether a file can be created in ``folder``.

    Tried, as results are written (atomically, through a temporary file beside
    the target): permissions alone do not tell (a read-only mount, an ACL).

    Parameters
    ----------
    folder : str or pathlib.Path
        An existing folder.

    Returns
    -------
    bool
    """
    import tempfile
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".pneumatic-ctrl-probe"):
            return True
    except OSError:
        return False


def check_out_file(option, path, suffixes, force=False):
    """Refuse an output file that could not be written or would be replaced unasked.

    Checked before any work starts: a long run is not lost to a path it
    could not write, and a user's earlier result is not replaced without
    ``--force``.

    Parameters
    ----------
    option : str
        The flag that named the file, for the message.
    path : str
        The file.
    suffixes : tuple of str
        The endings it may have, e.g. ``(".csv", ".npz")``.
    force : bool, optional
        Whether an existing file may be replaced (``--force``).

    Raises
    ------
    UsageError
        If ``path`` has another ending, is a folder, exists and ``force`` is
        false, or its folder does not exist or cannot be written.
    """
    p = Path(path)
    if p.suffix not in suffixes:
        raise UsageError(f"{option} {path!r}: must end in {' or '.join(suffixes)}")
    if p.is_dir():
        raise UsageError(f"{option} {path!r}: is a directory")
    if p.exists() and not force:
        raise UsageError(f"{option} {path!r}: exists; choose another name or give --force "
                         "to replace it")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise UsageError(f"{option} {path!r}: the folder {str(folder)!r} does not exist")
    if not can_create_in(folder) or (p.exists() and not os.access(p, os.W_OK)):
        raise UsageError(f"{option} {path!r}: cannot write in {str(folder)!r}")


def check_out_dir(option, path, force=False):
    """Create the output folder now, or refuse it, before any work starts.

    Parameters
    ----------
    option : str
        The flag that named the folder, for the message.
    path : str
        The folder; created with its parents if missing.
    force : bool, optional
        Whether a folder that already holds files may be written into, its
        files of the same names replaced (``--force``).

    Raises
    ------
    UsageError
        If ``path`` is a file, holds files and ``force`` is false, cannot be
        created, or cannot be written in.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UsageError(f"{option} {path!r}: exists and is not a folder")
    if p.is_dir() and not force and any(p.iterdir()):
        raise UsageError(f"{option} {path!r}: the folder holds files already; choose another "
                         "or give --force to write over them")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"{option} {path!r}: cannot create the folder "
                         f"({exc.strerror or exc})") from None
    if not can_create_in(p):
        raise UsageError(f"{option} {path!r}: cannot write in the folder")


def progress_stream(args):
    """Where progress goes: stderr when it is a terminal and ``--quiet`` is not given.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``quiet`` is optional).

    Returns
    -------
    file or None
        None: no progress (a pipe or a log file would collect every redraw).
    """
    return sys.stderr if sys.stderr.isatty() and not getattr(args, "quiet", False) else None


def progress_bar(stream, label):
    """A one-line bar redrawn in place on ``stream``; None when there is no stream.

    Parameters
    ----------
    stream : file or None
        From :func:`progress_stream`.
    label : str
        Written before the bar.

    Returns
    -------
    callable or None
        ``draw(fraction)``, fraction done in [0, 1].
    """
    if stream is None:
        return None

    def draw(fraction):
        done = int(30 * fraction)
        stream.write(f"\r{label} [{'#' * done}{'.' * (30 - done)}] {100 * fraction:3.0f} %")
        stream.flush()
    return draw
