"""Tidying a translated function's C lines: locals never read, copies of temporaries.

:class:`~pneumatic_ctrl.export.c_body.FunctionBody` writes every call and array read
into a temporary of its own, in Python's order; these passes drop what C compilers
warn of (a local stored and never read) and give a call's result the Python name it
is assigned to, without changing what the C computes.
"""

from __future__ import annotations

import re

__all__ = ["drop_unread", "merge_copies"]


def drop_unread(out: list, declared: dict, arrays: dict, prefix: str) -> list:
    """``out`` (a function's C lines) without the locals of ``declared`` (changed in
    place) that are stored and never read; ``prefix`` names the translated calls.

    Removes locals that are stored and never read (``e`` of ``e, s1 = f()``): C warns
    of them. A right-hand side is a pure expression or a translated call (always in a
    temporary of its own), which is kept as a statement for what it stores."""
    while True:
        text = "\n".join(out)
        dead = []
        for name in declared:
            if name in arrays:
                continue
            # a struct's field of the same name (``r.s0``) is not a read of the local
            reads = len(re.findall(rf"(?<![.\w]){re.escape(name)}\b", text)) - sum(
                1 for line in out if line.lstrip().startswith(f"{name} = "))
            if reads == 0:
                dead.append(name)
        if not dead:
            return out
        calls = re.compile(rf"\b{re.escape(prefix)}_\w+\(")
        for name in dead:
            del declared[name]
            kept = []
            for line in out:
                if line.lstrip().startswith(f"{name} = "):
                    # a translated call may store into its arrays: keep it, drop the result
                    if calls.search(line):
                        kept.append(line.replace(f"{name} = ", "", 1))
                    continue
                kept.append(line)
            out = kept


def merge_copies(out: list, declared: dict) -> list:
    """``tmpN = call(...);`` followed by ``name = tmpN;`` (tmpN read nowhere else, of
    the same C type) as ``name = call(...);``: the Python name on the call. ``declared``
    loses the temporaries merged."""
    out = list(out)
    text = "\n".join(out)
    i = 0
    while i + 1 < len(out):
        m = re.fullmatch(r"(\s*)(tmp\d+) = (.*);", out[i])
        nxt = re.fullmatch(r"(\s*)(\w+) = (tmp\d+);", out[i + 1])
        if m and nxt and m.group(2) == nxt.group(3) and m.group(1) == nxt.group(1) \
                and declared.get(m.group(2)) == declared.get(nxt.group(2)) \
                and len(re.findall(rf"\b{m.group(2)}\b", text)) == 2:
            out[i:i + 2] = [f"{m.group(1)}{nxt.group(2)} = {m.group(3)};"]
            del declared[m.group(2)]
        i += 1
    return out
