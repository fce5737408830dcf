"""Writing generated files, and compiling C with the system compiler.

``export`` refuses to write into a folder that exists and holds anything
unless told to (``force``), so that a second export never mixes its files
with another's. The compiler is the one the system has (``$CC``, else ``cc``);
:func:`find_compiler` says when there is none.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

from pneumatic_ctrl.plant.bench_io import write_bytes_atomic, write_text_atomic

__all__ = ["write_files", "check_out_dir", "check_out_file", "find_compiler", "compile_shared",
           "CompilerMissing", "C_FLAGS"]

#: Flags the generated C is compiled with so that it computes what numba computes:
#: no fused multiply-add (numba does not contract), no fast-math reassociation.
C_FLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fno-fast-math")


class CompilerMissing(RuntimeError):
    """No C compiler on this machine."""


def check_out_dir(out_dir, force: bool = False) -> Path:
    """``out_dir`` as a Path, or ValueError when it is a file, or a folder that is not empty
    and ``force`` is false."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out}: is a file, not a folder")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise ValueError(f"--out {out}: the folder exists and is not empty; choose another "
                         "or give --force to write over its files")
    return out


def check_out_file(path, suffix: str, what: str, force: bool = False) -> Path:
    """``path`` as a Path, or ValueError when it does not end in ``suffix``, is a folder, or
    exists and ``force`` is false."""
    path = Path(path)
    if path.suffix != suffix:
        raise ValueError(f"--out {path}: {what}'s file name ends in {suffix}")
    if path.is_dir():
        raise ValueError(f"--out {path}: is a folder")
    if path.exists() and not force:
        raise ValueError(f"--out {path}: exists; choose another name or give --force to "
                         "replace it")
    return path


def write_files(out_dir, files: dict, force: bool = False) -> list:
    """Write ``{file name: text or bytes}`` into ``out_dir``; the paths written.

    Raises
    ------
    ValueError
        As :func:`check_out_dir`.
    """
    out = check_out_dir(out_dir, force)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, content in files.items():
        path = out / name
        path.parent.mkdir(parents=True, exist_ok=True)
        # atomically, as every result: a killed export leaves the old file or the new one
        if isinstance(content, bytes):
            write_bytes_atomic(path, content)
        else:
            write_text_atomic(path, content)
        written.append(path)
    return written


def find_compiler() -> str:
    """The C compiler: ``$CC`` if set, else ``cc``; CompilerMissing if neither is found."""
    cc = os.environ.get("CC") or "cc"
    path = shutil.which(cc)
    if path is None:
        raise CompilerMissing(f"no C compiler: {cc!r} is not on PATH (install gcc or clang, "
                              "or set CC)")
    return path


def compile_shared(sources, output, flags=(), include=()) -> Path:
    """Compile C ``sources`` into the shared library ``output`` with the system compiler.

    Raises
    ------
    CompilerMissing
        Without a compiler.
    RuntimeError
        With the compiler's messages when it fails.
    """
    cmd = [find_compiler(), *C_FLAGS, "-Wall", "-Werror=implicit-function-declaration",
           "-fPIC", "-shared", *flags, *(f"-I{d}" for d in include),
           *(str(s) for s in sources), "-o", str(output), "-lm"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{done.stderr}")
    return Path(output)
