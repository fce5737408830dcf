"""pneumatic-ctrl: design and simulation of controllers for pneumatic positioners.

Built on python-control. Implements the model and controllers of Sobczyk,
Perondi and Suzuki, *Feedback linearization control with friction
compensation applied to a pneumatic positioning system*.
"""

from pneumatic_ctrl.plant.params import Bench, Cylinder, Filters, Friction, ServoValve, Supply
from pneumatic_ctrl.plant.paper import paper_bench

__all__ = ["Bench", "Cylinder", "Filters", "Friction", "ServoValve", "Supply",
           "paper_bench", "cylinder_block"]
__version__ = "0.1.0"


def __getattr__(name):
    # the plant block on first use: importing it loads numba, which printing a bench
    # or the CLI's --help does not need
    if name == "cylinder_block":
        from pneumatic_ctrl.plant.cylinder import cylinder_block
        return cylinder_block
    raise AttributeError(f"module 'pneumatic_ctrl' has no attribute {name!r}")
