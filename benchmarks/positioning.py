"""Positioning on every docs bench: moves that end on target, and a load step at rest.

Run from a checkout (the project installed)::

    python benchmarks/positioning.py                 # the tables of docs/positioning.rst
    python benchmarks/positioning.py --out pos.json  # and the rows, for a script

The study is :func:`pneumatic_ctrl.studies.positioning.run_positioning` with its
defaults (:class:`~pneumatic_ctrl.studies.positioning.PositioningSettings`, each with its
provenance) on the benches of ``docs/_ext/positioning.py``; the tables and the goals'
verdicts are the page's.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", metavar="FILE.json", help="write the rows as JSON")
    parser.add_argument("--force", action="store_true", help="replace an existing --out")
    args = parser.parse_args(argv)
    if args.out and Path(args.out).exists() and not args.force:
        parser.error(f"--out {args.out}: exists; give --force to replace it")
    sys.path.insert(0, str(ROOT / "docs"))
    from _ext.positioning import docs_benches, tables
    from pneumatic_ctrl.studies.positioning import POSITIONING_DEFAULTS, run_positioning
    rows = run_positioning(docs_benches(ROOT / "docs"), POSITIONING_DEFAULTS,
                           progress=lambda line: print(line, file=sys.stderr, flush=True))
    print(tables(rows, POSITIONING_DEFAULTS))
    if args.out:
        clean = [{k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                  for k, v in r.items()} for r in rows]
        Path(args.out).write_text(json.dumps(clean, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
