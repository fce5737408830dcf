"""``pneumatic-ctrl estimators``: the registered estimators, their states and settings."""

from __future__ import annotations

from pneumatic_ctrl.commands.options import add_format
from pneumatic_ctrl.commands.outputs import print_json

__all__ = ["SUMMARY", "add_parser", "run"]

#: The line ``pneumatic-ctrl --help`` lists (also in :data:`pneumatic_ctrl.cli.COMMANDS`).
SUMMARY = "list the registered estimators"


def add_parser(sub):
    """Add the ``estimators`` command and its options.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's commands.
    """
    p = sub.add_parser("estimators", help=SUMMARY,
                       description="List every registered estimator: name, description, "
                                   "states, tuning settings with their defaults, and whether "
                                   "it needs a sampled controller (--sample-time).")
    add_format(p)


def run(args) -> int:
    """List the registered estimators as text or JSON.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0.
    """
    from pneumatic_ctrl.control.estimators import ESTIMATORS
    listing = []
    for e in ESTIMATORS.values():
        listing.append({
            "name": e.name, "label": e.label, "description": e.description,
            "needs_sample_time": not e.continuous, "analog_filters": e.analog_filters,
            "states": [{"name": s.name, "unit": s.unit, "doc": s.doc} for s in e.states],
            "settings": {f.name: {"default": f.default, "unit": f.metadata["unit"],
                                  "doc": f.metadata["doc"],
                                  "provenance": f.metadata["provenance"]}
                         for f in e.setting_fields()},
            "citation": e.citation})
    if args.format == "json":
        print_json(listing)
        return 0
    for e in listing:
        need = "needs --sample-time" if e["needs_sample_time"] else "continuous or sampled"
        print(f"{e['name']:11}  {e['description']} ({need})")
        print("             states:   " + (", ".join(f"{s['name']} [{s['unit']}]"
                                                     for s in e["states"]) or "none"))
        print("             settings: " + (", ".join(
            f"{k} = {v['default']:g} {v['unit']}" for k, v in e["settings"].items())
            or "none"))
        if e["citation"]:
            print("             source:   " + e["citation"])
    return 0
