"""``pneumatic-ctrl controllers``: the registered controllers, their gains, states and design."""

from __future__ import annotations

import re

from pneumatic_ctrl.commands.options import add_format
from pneumatic_ctrl.commands.outputs import print_json

__all__ = ["SUMMARY", "add_parser", "run"]

#: The line ``pneumatic-ctrl --help`` lists (also in :data:`pneumatic_ctrl.cli.COMMANDS`).
SUMMARY = "list the registered controllers"


def add_parser(sub):
    """Add the ``controllers`` command and its options.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's commands.
    """
    p = sub.add_parser("controllers", help=SUMMARY,
                       description="List every registered controller: name, description, "
                                   "gains, states, recorded outputs and design specification "
                                   "with its defaults.")
    add_format(p)


def _gain_groups(gains):
    """``name [unit]`` for each gain; a run ``k_0 .. k_9`` of one unit is written as a range."""
    out, i = [], 0
    while i < len(gains):
        base = re.fullmatch(r"(.*)_(\d+)", gains[i]["name"])
        j = i + 1
        if base:
            while (j < len(gains) and gains[j]["unit"] == gains[i]["unit"]
                   and re.fullmatch(rf"{re.escape(base.group(1))}_\d+", gains[j]["name"])):
                j += 1
        if j - i > 2:
            out.append(f"{gains[i]['name']} .. {gains[j - 1]['name']} [{gains[i]['unit']}]")
        else:
            out += [f"{g['name']} [{g['unit']}]" for g in gains[i:j]]
        i = j
    return out


def run(args) -> int:
    """List the registered controllers as text or JSON.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0.
    """
    from pneumatic_ctrl.control.controllers import CONTROLLERS
    from pneumatic_ctrl.loop.signals import recorded_signals
    listing = [{**c.as_dict(), "recorded_signals": list(recorded_signals(c.name))}
               for c in CONTROLLERS.values()]
    if args.format == "json":
        print_json(listing)
        return 0
    for c in listing:
        print(f"{c['name']:6}  {c['description']}")
        print("        gains:   " + ", ".join(_gain_groups(c["gains"]))
              + (f"  (gain sets: {', '.join(c['gain_sets'])})" if len(c["gain_sets"]) > 1 else ""))
        print("        states:  " + (", ".join(f"{s['name']} [{s['unit']}]" for s in c["states"])
                                     or "none"))
        print("        outputs: u [V], saturated" + "".join(
            f", {s['name']} [{s['unit']}]" for s in c["outputs"]))
        spec = [f"{k} = {v['default']:g}" + (f" {v['unit']}" if v["unit"] != "1" else "")
                for k, v in c["design_spec"].items()]
        lines = [""]
        for item in spec:      # wrap between fields, never inside one
            if lines[-1] and len(lines[-1]) + len(item) > 68:
                lines.append("")
            lines[-1] += (", " if lines[-1] else "") + item
        print("        design:  " + ",\n                 ".join(lines))
    return 0
