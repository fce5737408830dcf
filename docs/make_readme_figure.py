"""Draw the README's figure (Fig. 3 of the reproduction) and record the numbers it shows.

Run: python docs/make_readme_figure.py
A test reruns the six cases and fails if the recorded RMS values no longer match,
so the committed picture cannot drift from the code unnoticed.
"""

import json
from pathlib import Path

from pneumatic_ctrl import paper_bench
from pneumatic_ctrl.loop.scenario import Scenario
from pneumatic_ctrl.studies.plots import plot_fig3
from pneumatic_ctrl.engines.simulate import simulate

HERE = Path(__file__).resolve().parent
FIGURE = HERE / "_static" / "readme_fig3.png"
NUMBERS = HERE / "_static" / "readme_fig3.json"
T_FINAL = 10.0


def runs():
    bench = paper_bench()
    return {row: {ctrl: simulate(bench, Scenario(controller=ctrl, filters=row == "on",
                                                 t_final=T_FINAL))
                  for ctrl in ("pva", "fl-pd", "fl-df")} for row in ("on", "off")}


def numbers(base):
    return {row: {ctrl: r.rms_error_mm() for ctrl, r in cases.items()}
            for row, cases in base.items()}


if __name__ == "__main__":
    base = runs()
    plot_fig3(base, FIGURE, T_FINAL)
    NUMBERS.write_text(json.dumps(numbers(base), indent=2) + "\n")
    print(f"wrote {FIGURE} and {NUMBERS}")
